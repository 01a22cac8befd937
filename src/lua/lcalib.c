/* lcalib.c — prs.calib: kinematic calibration from Lua (src/calib).
 *
 * One module in five files, one concern each: this file (the module, the
 * readers every function shares: free parameters, sigmas, measured
 * columns, data sets; the calibrated model; prs.calib.params),
 * lcalib_kinematic.c (the identification and its report, residuals),
 * lcalib_design.c (the configurations to measure), lcalib_file.c (the
 * calibration file, the rig's options from it), lcalib_measure.c (the
 * virtual instrument and the perturbed machine). The calibrated model is
 * made by prs.model itself (its geometry option), so that no file here
 * knows the model's userdata layout. */
#include "lcalib.h"

#include "prs_log.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- options ------------------------------------------------------------- */

typedef struct {
  double px, py, pz, psi, theta, phi;
} sigmas;
#define SG(f, u) {.name = #f, .offset = offsetof(sigmas, f), .unit = u, .doc = "standard deviation of " #f, .lo = 1e-15, .hi = 1}
static const prs_param_info sigma_table[] = {SG(px, "m"), SG(py, "m"), SG(pz, "m"), SG(psi, "rad"), SG(theta, "rad"), SG(phi, "rad"), {0}};
#undef SG

/* free = "geometry offset" or {"L", "A1.x"} */
void prs_lcalib_read_free(lua_State *L, int t, const char *fn, unsigned char free[PRS_KC_NPAR]) {
  int ty = lua_getfield(L, t, "free");
  char spec[1024] = "";
  if (ty == LUA_TSTRING) snprintf(spec, sizeof spec, "%s", lua_tostring(L, -1));
  else if (ty == LUA_TTABLE) {
    size_t len = 0;
    for (lua_Integer i = 1; i <= (lua_Integer)lua_rawlen(L, -1); i++) {
      lua_rawgeti(L, -1, i);
      if (lua_type(L, -1) != LUA_TSTRING) luaL_error(L, "%s: free[%d] must be a name, got %s", fn, (int)i, luaL_typename(L, -1));
      len += (size_t)snprintf(spec + len, len < sizeof spec ? sizeof spec - len : 0, "%s ", lua_tostring(L, -1));
      lua_pop(L, 1);
    }
    if (len >= sizeof spec) luaL_error(L, "%s: free lists too many names", fn);
  } else if (ty != LUA_TNIL)
    luaL_error(L, "%s: free must be a string or a list of names, got %s", fn, luaL_typename(L, -1));
  lua_pop(L, 1);
  prs_error e;
  if (prs_kcal_select(spec, free, &e)) prs_lua_raise(L, fn, &e);
}

void prs_lcalib_read_sigma(lua_State *L, int t, const char *key, int zero_ok, const char *fn, double sigma[PRS_KC_NCOL]) {
  sigmas s = {1e-6, 1e-6, 1e-6, 5e-6, 5e-6, 5e-6};
  if (t && lua_getfield(L, t, key) != LUA_TNIL) {
    prs_param_info tab[PRS_KC_NCOL + 1];
    memcpy(tab, sigma_table, sizeof tab);
    for (int c = 0; c < PRS_KC_NCOL && zero_ok; c++) tab[c].lo = 0; /* noise may be 0 */
    prs_lua_readparams(L, -1, tab, &s, fn, key);
  }
  if (t) lua_pop(L, 1);
  memcpy(sigma, &s, sizeof s);
}

/* columns = {"pz", "psi", "theta"}: the measured columns */
void prs_lcalib_read_columns(lua_State *L, int t, const char *fn, unsigned char mask[PRS_KC_NCOL]) {
  if (lua_getfield(L, t, "columns") != LUA_TNIL) {
    memset(mask, 0, PRS_KC_NCOL);
    if (!lua_istable(L, -1)) luaL_error(L, "%s: columns must be a list like {\"pz\", \"psi\", \"theta\"}", fn);
    for (lua_Integer i = 1; i <= (lua_Integer)lua_rawlen(L, -1); i++) {
      lua_rawgeti(L, -1, i);
      const char *c = lua_tostring(L, -1);
      int k = 0;
      while (k < PRS_KC_NCOL && (!c || strcmp(c, prs_kcal_cols[k]))) k++;
      if (k == PRS_KC_NCOL) luaL_error(L, "%s: columns[%d] is not one of px py pz psi theta phi", fn, (int)i);
      mask[k] = 1;
      lua_pop(L, 1);
    }
  }
  lua_pop(L, 1);
}

/* ---- data ------------------------------------------------------------------ */

static void dset_free(prs_lcalib_data *d) { free(d->s), free(d->y), d->s = NULL, d->y = NULL; }

/* the data at idx: a prs.log or a CSV path; raises (freeing nothing it
 * kept: the arrays are owned by a userdata box on the stack) */
static int gc_dset(lua_State *L) {
  dset_free(lua_touserdata(L, 1));
  return 0;
}
prs_lcalib_data *prs_lcalib_read_data(lua_State *L, int idx, const char *fn) {
  prs_lcalib_data *d = lua_newuserdatauv(L, sizeof *d, 0);
  memset(d, 0, sizeof *d);
  lua_newtable(L);
  lua_pushcfunction(L, gc_dset);
  lua_setfield(L, -2, "__gc");
  lua_setmetatable(L, -2);
  prs_log *lg = prs_lua_testlog(L, idx), *owned = NULL;
  if (!lg) {
    if (lua_type(L, idx) != LUA_TSTRING)
      luaL_argerror(L, idx, lua_pushfstring(L, "%s: a prs.log or a CSV path expected, got %s", fn, luaL_typename(L, idx)));
    prs_error err;
    const char *path = lua_tostring(L, idx);
    owned = lg = prs_log_load_csv(path, &err);
    if (!lg) prs_lua_raise(L, fn, &err);
    snprintf(d->name, sizeof d->name, "%s", path);
  } else {
    const char *nm = prs_log_get_meta(lg, "name");
    snprintf(d->name, sizeof d->name, "%s", nm ? nm : "(prs.log)");
  }
  int cs[3], cy[PRS_KC_NCOL], n = (int)prs_log_rows(lg), any = 0;
  char msg[256] = "";
  for (int i = 0; i < 3 && !*msg; i++) {
    char nm[16], enc[16]; /* s_i, or the log schema's s_enc_i (a rig log) */
    snprintf(nm, sizeof nm, "s_%d", i + 1);
    snprintf(enc, sizeof enc, "s_enc_%d", i + 1);
    if ((cs[i] = prs_log_find(lg, nm)) < 0 && (cs[i] = prs_log_find(lg, enc)) < 0)
      snprintf(msg, sizeof msg, "the data has no column %s or %s (the encoders, m)", nm, enc);
  }
  for (int c = 0; c < PRS_KC_NCOL; c++) any |= (cy[c] = prs_log_find(lg, prs_kcal_cols[c])) >= 0;
  if (!*msg && !any) snprintf(msg, sizeof msg, "the data has none of the columns px py pz psi theta phi (the measured pose)");
  if (!*msg && n < 1) snprintf(msg, sizeof msg, "the data has no rows");
  if (!*msg) {
    d->s = malloc(sizeof(double[3]) * (size_t)n), d->y = malloc(sizeof(double[6]) * (size_t)n);
    if (!d->s || !d->y) snprintf(msg, sizeof msg, "out of memory for %d rows", n);
  }
  if (!*msg) {
    d->n = n;
    for (int r = 0; r < n; r++) {
      for (int i = 0; i < 3; i++) d->s[r][i] = prs_log_col(lg, cs[i])[r];
      for (int c = 0; c < PRS_KC_NCOL; c++) d->y[r][c] = cy[c] >= 0 ? prs_log_col(lg, cy[c])[r] : NAN;
    }
  }
  prs_log_free(owned);
  if (*msg) luaL_error(L, "%s: %s", fn, msg);
  return d;
}

/* ---- values -------------------------------------------------------------- */

void prs_lcalib_push_cols(lua_State *L, const double *v) {
  lua_createtable(L, 0, PRS_KC_NCOL);
  for (int c = 0; c < PRS_KC_NCOL; c++)
    if (isfinite(v[c])) lua_pushnumber(L, v[c]), lua_setfield(L, -2, prs_kcal_cols[c]);
}

void prs_lcalib_push_geometry(lua_State *L, const prs_geometry *g) {
  lua_newtable(L);
  for (const prs_param_info *pi = prs_geometry_table; pi->name; pi++)
    if (pi->type == PRS_PT_DOUBLE)
      lua_pushnumber(L, prs_param_get(pi, g)), lua_setfield(L, -2, pi->name);
}

static int report_tostring(lua_State *L) {
  lua_getfield(L, 1, "summary");
  if (!lua_isstring(L, -1)) lua_pushliteral(L, "prs.calib report");
  return 1;
}

/* The calibrated model: prs.model(m.params + geometry = g), by the model's
 * own constructor (its userdata is lmodel.c's alone). */
void prs_lcalib_push_model(lua_State *L, int midx, const prs_geometry *g) {
  lua_getfield(L, LUA_REGISTRYINDEX, PRS_LCALIB_CTOR_KEY);
  lua_getfield(L, midx, "params");
  prs_lcalib_push_geometry(L, g);
  lua_setfield(L, -2, "geometry");
  lua_call(L, 1, 1);
}

static int l_params(lua_State *L) {
  lua_createtable(L, PRS_KC_NPAR, 0);
  for (int k = 0; k < PRS_KC_NPAR; k++) {
    lua_createtable(L, 0, 3);
    lua_pushstring(L, prs_kcal_name(k)), lua_setfield(L, -2, "name");
    lua_pushstring(L, prs_kcal_unit(k)), lua_setfield(L, -2, "unit");
    lua_pushnumber(L, prs_kcal_typical(k)), lua_setfield(L, -2, "typical");
    lua_rawseti(L, -2, k + 1);
  }
  return 1;
}

static const prs_lua_fn calib_fns[] = {
    {"params", l_params, "prs.calib.params() -> list",
     "The calibration parameters in order: {name, unit, typical} (typical: the scaling, 0.5 mm, 0.5 deg, 1e-3).\n"
     "  for _, p in ipairs(prs.calib.params()) do print(p.name) end"},
    {NULL, NULL, NULL, NULL}};

void prs_lua_open_calib(lua_State *L, int t) {
  t = lua_absindex(L, t);
  lua_getfield(L, t, "model");
  lua_setfield(L, LUA_REGISTRYINDEX, PRS_LCALIB_CTOR_KEY);
  prs_lua_newclass(L, PRS_LCALIB_REPORT_MT, NULL, NULL, (const luaL_Reg[]){{"__tostring", report_tostring}, {NULL, NULL}});
  lua_newtable(L);
  prs_lua_register(L, -1, "prs.calib.", calib_fns);
  prs_lua_register(L, -1, "prs.calib.", prs_lcalib_kinematic_fns);
  prs_lua_register(L, -1, "prs.calib.", prs_lcalib_design_fns);
  prs_lua_register(L, -1, "prs.calib.", prs_lcalib_file_fns);
  prs_lua_register(L, -1, "prs.calib.", prs_lcalib_measure_fns);
  prs_lua_doc_value(L, -1, "prs.calib", "prs.calib.kinematic, design, residuals, save, load, params",
                    "Kinematic calibration: identify the as-built geometry from measured poses, choose the poses, "
                    "write and read the calibration file. See doc/calibration.md.");
  lua_setfield(L, t, "calib");
}
