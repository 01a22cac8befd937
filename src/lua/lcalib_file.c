/* lcalib_file.c — prs.calib.save, load and rig_options: the calibration
 * file and what the machine takes from it.
 *
 * save and load write and read the calibration file (src/calib/
 * prs_calfile.h, a text file that runs no code): save keeps the sections
 * it does not own ([dynamic], [drive]) of an existing file; load gives the
 * geometry in the core's names. rig_options turns a calibration's encoder
 * scales into prs.rig.open's options (counts_per_rev and offset), because
 * the scales belong to the rig's counts-to-slider conversion, not to the
 * model's geometry. A calfile is held in a userdata box while it is read,
 * so that an error on the way frees it. */
#include "lcalib.h"

#include "prs_calfile.h"
#include "prs_rig.h" /* prs.calib.rig_options: the rig's defaults */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static void set_num(lua_State *L, prs_calfile *cf, const char *key, double v, const char *fn) {
  char b[64];
  prs_error e;
  snprintf(b, sizeof b, "%.6g", v);
  if (isfinite(v) && prs_calfile_set(cf, PRS_CAL_KINEMATIC, key, b, &e)) prs_lua_raise(L, fn, &e);
}

/* prefix<col> = value for the columns of the table on top (popped) */
static void set_cols(lua_State *L, prs_calfile *cf, const char *prefix, const char *fn) {
  for (int c = 0; c < PRS_KC_NCOL && lua_istable(L, -1); c++) {
    char key[32];
    snprintf(key, sizeof key, "%s%s", prefix, prs_kcal_cols[c]);
    if (lua_getfield(L, -1, prs_kcal_cols[c]) == LUA_TNUMBER) set_num(L, cf, key, lua_tonumber(L, -1), fn);
    lua_pop(L, 1);
  }
  lua_pop(L, 1);
}

static int gc_calfile(lua_State *L) {
  prs_calfile **p = lua_touserdata(L, 1);
  prs_calfile_free(*p);
  *p = NULL;
  return 0;
}

/* a box that frees the calfile when the stack unwinds */
static prs_calfile **calfile_box(lua_State *L) {
  prs_calfile **p = lua_newuserdatauv(L, sizeof *p, 0);
  *p = NULL;
  lua_newtable(L);
  lua_pushcfunction(L, gc_calfile);
  lua_setfield(L, -2, "__gc");
  lua_setmetatable(L, -2);
  return p;
}

void prs_lcalib_calfile_theta(lua_State *L, const char *path, double th[PRS_KC_NPAR], const char *fn) {
  prs_calfile *cf;
  prs_error e;
  if (prs_calfile_read(path, &cf, &e)) prs_lua_raise(L, fn, &e);
  prs_status rc = prs_calfile_kinematic(cf, th, NULL, NULL, &e);
  prs_calfile_free(cf);
  if (rc) prs_lua_raise(L, fn, &e);
}

static int l_save(lua_State *L) {
  static const char *fn = "prs.calib.save";
  const char *path = luaL_checkstring(L, 2);
  static const char *const mkeys[] = {"data", "note", "date", NULL};
  prs_lua_checkkeys(L, 3, fn, mkeys);
  prs_calfile **box = calfile_box(L);
  prs_error e;
  /* keep what the other sections of an existing file hold */
  FILE *f = fopen(path, "r");
  if (f) {
    fclose(f);
    prs_calfile *old;
    if (prs_calfile_read(path, &old, &e)) return prs_lua_raise(L, fn, &e);
    *box = old;
    int w = 0;
    for (int i = 0; i < old->n; i++)
      if (old->e[i].section != PRS_CAL_KINEMATIC) old->e[w++] = old->e[i];
    old->n = w;
  } else if (!(*box = prs_calfile_new()))
    return luaL_error(L, "%s: out of memory", fn);
  prs_calfile *cf = *box;
  double th[PRS_KC_NPAR], sd[PRS_KC_NPAR] = {0};
  unsigned char fr[PRS_KC_NPAR] = {0};
  const prs_model *m = prs_lua_testmodel(L, 1);
  const char *data = NULL;
  if (m) prs_kcal_from_geometry(&m->p, &m->g, th);
  else {
    if (!lua_istable(L, 1) || lua_getfield(L, 1, "values") != LUA_TTABLE)
      return luaL_argerror(L, 1, "prs.calib.save: a calibration report or a prs.model expected");
    for (int k = 0; k < PRS_KC_NPAR; k++) {
      if (lua_getfield(L, -1, prs_kcal_name(k)) != LUA_TNUMBER)
        return luaL_error(L, "%s: the report has no value of %s", fn, prs_kcal_name(k));
      th[k] = lua_tonumber(L, -1);
      lua_pop(L, 1);
    }
    lua_pop(L, 1);
    if (lua_getfield(L, 1, "std") == LUA_TTABLE)
      for (int k = 0; k < PRS_KC_NPAR; k++) {
        if (lua_getfield(L, -1, prs_kcal_name(k)) == LUA_TNUMBER) sd[k] = lua_tonumber(L, -1), fr[k] = 1;
        lua_pop(L, 1);
      }
    lua_pop(L, 1);
    static const char *const nums[] = {"rows", "rank", "cond", "iters", "folds", NULL};
    for (int i = 0; nums[i]; i++) {
      if (lua_getfield(L, 1, nums[i]) == LUA_TNUMBER) set_num(L, cf, nums[i], lua_tonumber(L, -1), fn);
      lua_pop(L, 1);
    }
    if (lua_getfield(L, 1, "free") == LUA_TSTRING && prs_calfile_set(cf, PRS_CAL_KINEMATIC, "free", lua_tostring(L, -1), &e))
      return prs_lua_raise(L, fn, &e);
    lua_pop(L, 1);
    if (lua_getfield(L, 1, "data") == LUA_TSTRING) data = lua_tostring(L, -1);
    lua_pop(L, 1);
    static const char *const res[][2] = {{"before", "rms_before."}, {"after", "rms_after."}, {"cv", "rms_cv."}};
    lua_getfield(L, 1, "residuals");
    for (int q = 0; q < 3 && lua_istable(L, -1); q++) {
      lua_getfield(L, -1, res[q][0]);
      set_cols(L, cf, res[q][1], fn);
    }
    lua_pop(L, 1);
    lua_getfield(L, 1, "sigma");
    set_cols(L, cf, "sigma.", fn);
    if (lua_getfield(L, 1, "null") == LUA_TTABLE)
      for (int i = 1; i <= (int)lua_rawlen(L, -1); i++) {
        char key[32];
        snprintf(key, sizeof key, "null.%d", i);
        lua_rawgeti(L, -1, i);
        char v[256];
        snprintf(v, sizeof v, "%s", lua_tostring(L, -1) ? lua_tostring(L, -1) : "");
        if (prs_calfile_set(cf, PRS_CAL_KINEMATIC, key, v, &e)) return prs_lua_raise(L, fn, &e);
        lua_pop(L, 1);
      }
    lua_pop(L, 1);
  }
  if (lua_istable(L, 3)) {
    if (lua_getfield(L, 3, "data") == LUA_TSTRING) data = lua_tostring(L, -1);
    lua_pop(L, 1);
    if (lua_getfield(L, 3, "note") == LUA_TSTRING && prs_calfile_set(cf, PRS_CAL_KINEMATIC, "note", lua_tostring(L, -1), &e))
      return prs_lua_raise(L, fn, &e);
    lua_pop(L, 1);
  }
  char date[64] = "";
  if (lua_istable(L, 3) && lua_getfield(L, 3, "date") == LUA_TSTRING) snprintf(date, sizeof date, "%s", lua_tostring(L, -1));
  else {
    time_t now = time(NULL);
    struct tm tm;
    gmtime_r(&now, &tm);
    strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%SZ", &tm);
  }
  if (lua_istable(L, 3)) lua_pop(L, 1);
  if ((data && prs_calfile_set(cf, PRS_CAL_KINEMATIC, "data", data, &e)) ||
      prs_calfile_set(cf, PRS_CAL_KINEMATIC, "date", date, &e) ||
      prs_calfile_set(cf, PRS_CAL_KINEMATIC, "prsh", prs_version(), &e) || prs_calfile_set_kinematic(cf, th, sd, fr, &e) ||
      prs_calfile_write(cf, path, &e))
    return prs_lua_raise(L, fn, &e);
  return 0;
}

static void push_section(lua_State *L, const prs_calfile *cf, int s) {
  lua_newtable(L);
  for (int i = 0; i < cf->n; i++)
    if (cf->e[i].section == s) {
      char *end;
      double v = strtod(cf->e[i].value, &end);
      if (s == PRS_CAL_KINEMATIC && prs_kcal_find(cf->e[i].key) >= 0) lua_pushnumber(L, v);
      else lua_pushstring(L, cf->e[i].value);
      lua_setfield(L, -2, cf->e[i].key);
    }
}

static int l_load(lua_State *L) {
  static const char *fn = "prs.calib.load";
  const char *path = luaL_checkstring(L, 1);
  const prs_model *m = lua_isnoneornil(L, 2) ? NULL : prs_lua_checkmodel(L, 2);
  prs_params p;
  if (m) p = m->p;
  else prs_params_default(&p);
  prs_calfile **box = calfile_box(L);
  prs_error e;
  if (prs_calfile_read(path, box, &e)) return prs_lua_raise(L, fn, &e);
  prs_geometry nom, g;
  prs_geometry_nominal(&p, &nom);
  double th[PRS_KC_NPAR], sd[PRS_KC_NPAR] = {0};
  unsigned char given[PRS_KC_NPAR];
  prs_kcal_from_geometry(&p, &nom, th);
  if (prs_calfile_kinematic(*box, th, sd, given, &e)) {
    prs_error_wrap(&e, "%s: ", path);
    return prs_lua_raise(L, fn, &e);
  }
  prs_kcal_to_geometry(&p, th, &nom, 1, &g);
  prs_lcalib_push_geometry(L, &g);
  lua_newtable(L);
  for (int s = 0; s < PRS_CAL_NSECT; s++) push_section(L, *box, s), lua_setfield(L, -2, prs_cal_section_names[s]);
  lua_newtable(L);
  for (int k = 0; k < PRS_KC_NPAR; k++)
    if (given[k] && sd[k] > 0) lua_pushnumber(L, sd[k]), lua_setfield(L, -2, prs_kcal_name(k));
  lua_setfield(L, -2, "std");
  return 2;
}

/* prs.calib.rig_options(cal [, opts]): prs.rig.open's options with the
 * calibration's encoder scales applied where the rig turns counts into a
 * slider position. The rig reads s = s_home + (sign c 2 pi / cpr + offset)
 * / i_R (prs_rig.h, "Home"); the calibration says the slider is scale x
 * that reading (offsets folded into A_i). So cpr / scale and offset
 * scale offset + i_R (scale - 1) s_home give scale x the old reading
 * exactly, for every count; the limits, the following-error window and
 * rig:pose() then use the corrected slider too. */
static int l_rig_options(lua_State *L) {
  static const char *fn = "prs.calib.rig_options";
  prs_params p;
  prs_params_default(&p);
  prs_geometry nom;
  prs_geometry_nominal(&p, &nom);
  double th[PRS_KC_NPAR];
  prs_kcal_from_geometry(&p, &nom, th);
  int is_path = lua_type(L, 1) == LUA_TSTRING;
  if (is_path) {
    prs_lcalib_calfile_theta(L, lua_tostring(L, 1), th, fn);
  } else if (lua_istable(L, 1) && lua_getfield(L, 1, "values") == LUA_TTABLE) {
    for (int i = 0; i < 3; i++) {
      if (lua_getfield(L, -1, prs_kcal_name(PRS_KC_SCALE + i)) == LUA_TNUMBER) th[PRS_KC_SCALE + i] = lua_tonumber(L, -1);
      lua_pop(L, 1);
    }
    lua_pop(L, 1);
  } else {
    return luaL_argerror(L, 1, "prs.calib.rig_options: a calibration file or a calibration report expected");
  }
  if (!lua_isnoneornil(L, 2)) luaL_checktype(L, 2, LUA_TTABLE);
  lua_settop(L, 2);
  lua_newtable(L); /* 3: the copy */
  if (lua_istable(L, 2)) {
    lua_pushnil(L);
    while (lua_next(L, 2)) {
      lua_pushvalue(L, -2);
      lua_insert(L, -2);
      lua_settable(L, 3);
    }
  }
  if (lua_getfield(L, 3, "model") == LUA_TNIL && is_path) { /* the file's machine */
    lua_pop(L, 1);
    lua_getfield(L, LUA_REGISTRYINDEX, PRS_LCALIB_CTOR_KEY);
    lua_createtable(L, 0, 1);
    lua_pushvalue(L, 1);
    lua_setfield(L, -2, "calibration");
    lua_call(L, 1, 1);
    lua_pushvalue(L, -1);
    lua_setfield(L, 3, "model");
  }
  const prs_model *m = lua_isnil(L, -1) ? NULL : prs_lua_checkmodel(L, -1);
  lua_pop(L, 1);
  prs_rig_cfg *c = lua_newuserdatauv(L, sizeof *c, 0); /* holds a prs_model: not on the C stack; freed on errors */
  prs_rig_cfg_default(c);
  prs_lua_optparam(L, 3, prs_rig_cfg_table, "gear", c, fn); /* checked as prs.rig.open checks them */
  prs_lua_optparam(L, 3, prs_rig_cfg_table, "pitch", c, fn);
  double cpr[3], off[3] = {0, 0, 0}, gear = c->gear, pitch = c->pitch;
  for (int i = 0; i < 3; i++) cpr[i] = c->units[i].counts_per_rev;
  lua_pop(L, 1);
  prs_lua_optnum3(L, 3, "counts_per_rev", cpr, fn);
  prs_lua_optnum3(L, 3, "offset", off, fn);
  double iR = 2 * M_PI * gear / pitch, s_home = m ? m->s_home : p.a - p.b - p.L * cos(p.alpha0);
  lua_createtable(L, 3, 0);
  lua_createtable(L, 3, 0);
  for (int i = 0; i < 3; i++) {
    double k = th[PRS_KC_SCALE + i];
    if (!(k > 0.5 && k < 2)) return luaL_error(L, "%s: scale%d = %g is not an encoder scale near 1", fn, i + 1, k);
    lua_pushnumber(L, cpr[i] / k), lua_rawseti(L, -3, i + 1);
    lua_pushnumber(L, k * off[i] + iR * (k - 1) * s_home), lua_rawseti(L, -2, i + 1);
  }
  lua_setfield(L, 3, "offset");
  lua_setfield(L, 3, "counts_per_rev");
  return 1;
}

const prs_lua_fn prs_lcalib_file_fns[] = {
    {"save", l_save, "prs.calib.save(report | model, path [, {data=, note=, date=}])",
     "Writes the calibration file: [kinematic] with every parameter (value +- std), the data set, date, prsh version, "
     "the residuals and the unidentifiable combinations; an existing file's [dynamic] and [drive] are kept.\n"
     "  prs.calib.save(r, \"machine.cal\")"},
    {"load", l_load, "prs.calib.load(path [, m]) -> geometry, file",
     "Reads a calibration file (runs no code): the geometry (the core's names: A1.x, s0_1.x, L1, PB1.u, ...; encoder "
     "offsets folded into A_i) for m's parameters (default Table 1's) and the file's sections {kinematic, dynamic, "
     "drive, std}.\n  g, f = prs.calib.load(\"machine.cal\"); print(g.L1)"},
    {"rig_options", l_rig_options, "prs.calib.rig_options(path | report [, opts]) -> opts",
     "prs.rig.open's options (a copy of opts) with the calibration's encoder scales applied where the rig turns "
     "counts into slider positions: counts_per_rev_i / scale_i and offset_i such that the rig reads scale_i x what it "
     "read during the calibration (s_home of opts.model). From a file, model defaults to "
     "prs.model{calibration = path}. Scales of 1 leave counts_per_rev and offset as they were.\n"
     "  rig = prs.rig.open(prs.calib.rig_options(\"machine.cal\", {bus = \"socketcan:can0\"}))"},
    {NULL, NULL, NULL, NULL}};
