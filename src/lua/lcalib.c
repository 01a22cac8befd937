/* lcalib.c — prs.calib: kinematic calibration from Lua (src/calib).
 *
 * prs.calib.kinematic identifies the error model from a data set (a prs.log
 * or a CSV path: s_1..s_3 and the measured px..phi, NaN = not measured) and
 * returns the calibrated model with a report: a plain table holding the
 * numbers (parameters, standard deviations, identifiability, residuals
 * before/after/cross-validated), printed readably by its __tostring.
 * prs.calib.design picks the configurations to measure; save/load write
 * and read the calibration file (src/calib/prs_calfile.h), which runs no
 * code. The calibrated model is made by prs.model itself (its geometry
 * option), so that this file never knows the model's userdata layout. */
#include "prs_calfile.h"
#include "prs_kcal.h"
#include "prs_log.h"
#include "prs_lua.h"
#include "prs_rig.h" /* prs.calib.rig_options: the rig's defaults */

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define REPORT_MT "prs.calib.report"
#define CTOR_KEY "prs.calib.model"

/* ---- options ------------------------------------------------------------- */

typedef struct {
  double px, py, pz, psi, theta, phi;
} sigmas;
#define SG(f, u) {.name = #f, .offset = offsetof(sigmas, f), .unit = u, .doc = "standard deviation of " #f, .lo = 1e-15, .hi = 1}
static const prs_param_info sigma_table[] = {SG(px, "m"), SG(py, "m"), SG(pz, "m"), SG(psi, "rad"), SG(theta, "rad"), SG(phi, "rad"), {0}};
#undef SG

/* free = "geometry offset" or {"L", "A1.x"} */
static void read_free(lua_State *L, int t, const char *fn, unsigned char free[PRS_KC_NPAR]) {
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

static void read_sigma(lua_State *L, int t, const char *fn, double sigma[PRS_KC_NCOL]) {
  sigmas s = {1e-6, 1e-6, 1e-6, 5e-6, 5e-6, 5e-6};
  if (t && lua_getfield(L, t, "sigma") != LUA_TNIL) prs_lua_readparams(L, -1, sigma_table, &s, fn, "sigma");
  if (t) lua_pop(L, 1);
  memcpy(sigma, &s, sizeof s);
}

/* columns = {"pz", "psi", "theta"}: the measured columns */
static void read_columns(lua_State *L, int t, const char *fn, unsigned char mask[PRS_KC_NCOL]) {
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

typedef struct {
  int n;
  double (*s)[3], (*y)[PRS_KC_NCOL];
  char name[256];
} dset;

static void dset_free(dset *d) { free(d->s), free(d->y), d->s = NULL, d->y = NULL; }

/* the data at idx: a prs.log or a CSV path; raises (freeing nothing it
 * kept: the arrays are owned by a userdata box on the stack) */
static int gc_dset(lua_State *L) {
  dset_free(lua_touserdata(L, 1));
  return 0;
}
static dset *read_data(lua_State *L, int idx, const char *fn) {
  dset *d = lua_newuserdatauv(L, sizeof *d, 0);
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

/* ---- the report ---------------------------------------------------------- */


static void put_cols(lua_State *L, const double *v) {
  lua_createtable(L, 0, PRS_KC_NCOL);
  for (int c = 0; c < PRS_KC_NCOL; c++)
    if (isfinite(v[c])) lua_pushnumber(L, v[c]), lua_setfield(L, -2, prs_kcal_cols[c]);
}

static void push_geometry(lua_State *L, const prs_geometry *g) {
  lua_newtable(L);
  for (const prs_param_info *pi = prs_geometry_table; pi->name; pi++)
    if (pi->type == PRS_PT_DOUBLE)
      lua_pushnumber(L, prs_param_get(pi, g)), lua_setfield(L, -2, pi->name);
}

static void summary(luaL_Buffer *b, const prs_kcal_result *r, const dset *d) {
  char line[512];
#define OUT(...) (snprintf(line, sizeof line, __VA_ARGS__), luaL_addstring(b, line))
  OUT("kinematic calibration: %d rows of %s, %d free parameters\n", r->rows, d->name, r->n_free);
  OUT("identifiable: rank %d of %d, condition number %.3g (scaled: 0.5 mm, 0.5 deg, 1e-3)\n", r->lsq.rank, r->n_free,
      r->lsq.cond);
  if (r->nnull) {
    OUT("not identifiable from these measurements (held at their initial values):\n");
    const char *p = r->null_text;
    while (*p) {
      const char *nl = strchr(p, '\n');
      size_t n = nl ? (size_t)(nl - p) : strlen(p);
      OUT("  %.*s\n", (int)n, p);
      p += n + (nl ? 1 : 0);
    }
  }
  OUT("residuals RMS     %8s %8s %8s %8s %8s %8s\n", "px um", "py um", "pz um", "psi urad", "theta urad", "phi urad");
  const double *rows[3] = {r->rms0, r->rms, r->cv_rms};
  static const char *const what[3] = {"before", "after", "held out"};
  for (int k = 0; k < 3; k++) {
    if (k == 2 && !r->folds) continue;
    luaL_addstring(b, "  ");
    OUT("%-15s", k == 2 ? "held out (CV)" : what[k]);
    for (int c = 0; c < PRS_KC_NCOL; c++) {
      if (isfinite(rows[k][c])) OUT(" %8.3f", rows[k][c] * 1e6); /* um and urad alike */
      else OUT(" %8s", "-");
    }
    luaL_addstring(b, "\n");
  }
  if (r->folds) OUT("  (held out: %d-fold cross-validation, each fold fitted without its rows)\n", r->folds);
  OUT("parameters (estimate - initial, standard deviation):\n");
  for (int j = 0; j < r->n_free; j++) {
    int k = r->idx[j];
    double dlt = r->theta[k] - r->theta0[k], sd = r->stdv[k];
    const char *u = prs_kcal_unit(k);
    double f = 1e6; /* um, urad, ppm */
    const char *su = !strcmp(u, "m") ? "um" : !strcmp(u, "rad") ? "urad" : "ppm";
    if (sd > 0) OUT("  %-9s %+9.1f %-4s +- %.1f\n", prs_kcal_name(k), dlt * f, su, sd * f);
    else OUT("  %-9s %+9.1f %-4s (not identifiable)\n", prs_kcal_name(k), dlt * f, su);
  }
  if (r->ncorr) {
    OUT("strongest correlations:");
    for (int q = 0; q < r->ncorr && q < 4; q++) OUT(" %s/%s %+.3f", prs_kcal_name(r->corr_a[q]), prs_kcal_name(r->corr_b[q]), r->corr[q]);
    luaL_addstring(b, "\n");
  }
#undef OUT
}

static int report_tostring(lua_State *L) {
  lua_getfield(L, 1, "summary");
  if (!lua_isstring(L, -1)) lua_pushliteral(L, "prs.calib report");
  return 1;
}

static void push_report(lua_State *L, const prs_kcal_result *r, const dset *d, const prs_kcal_opts *o) {
  lua_newtable(L);
  int t = lua_gettop(L);
  lua_pushinteger(L, r->rows), lua_setfield(L, t, "rows");
  lua_pushstring(L, d->name), lua_setfield(L, t, "data");
  lua_pushinteger(L, r->n_free), lua_setfield(L, t, "n_free");
  lua_pushinteger(L, r->lsq.rank), lua_setfield(L, t, "rank");
  lua_pushnumber(L, r->lsq.cond), lua_setfield(L, t, "cond");
  lua_pushinteger(L, r->lsq.iters), lua_setfield(L, t, "iters");
  lua_pushnumber(L, r->lsq.cost0), lua_setfield(L, t, "cost0");
  lua_pushnumber(L, r->lsq.cost), lua_setfield(L, t, "cost");
  lua_pushinteger(L, r->folds), lua_setfield(L, t, "folds");
  luaL_Buffer b;
  luaL_buffinit(L, &b);
  for (int j = 0; j < r->n_free; j++) {
    if (j) luaL_addchar(&b, ' ');
    luaL_addstring(&b, r->names[j]);
  }
  luaL_pushresult(&b), lua_setfield(L, t, "free");
  /* every parameter's value (the full vector: save and residuals read it) */
  lua_newtable(L);
  for (int k = 0; k < PRS_KC_NPAR; k++) lua_pushnumber(L, r->theta[k]), lua_setfield(L, -2, prs_kcal_name(k));
  lua_setfield(L, t, "values");
  lua_newtable(L);
  for (int k = 0; k < PRS_KC_NPAR; k++) lua_pushnumber(L, r->theta0[k]), lua_setfield(L, -2, prs_kcal_name(k));
  lua_setfield(L, t, "initial");
  lua_newtable(L);
  for (int j = 0; j < r->n_free; j++) lua_pushnumber(L, r->stdv[r->idx[j]]), lua_setfield(L, -2, r->names[j]);
  lua_setfield(L, t, "std");
  lua_newtable(L);
  {
    const char *p = r->null_text;
    int i = 1;
    while (*p) {
      const char *nl = strchr(p, '\n');
      size_t n = nl ? (size_t)(nl - p) : strlen(p);
      lua_pushlstring(L, p, n), lua_rawseti(L, -2, i++);
      p += n + (nl ? 1 : 0);
    }
  }
  lua_setfield(L, t, "null");
  lua_newtable(L);
  for (int q = 0; q < r->ncorr; q++) {
    lua_createtable(L, 0, 3);
    lua_pushstring(L, prs_kcal_name(r->corr_a[q])), lua_setfield(L, -2, "a");
    lua_pushstring(L, prs_kcal_name(r->corr_b[q])), lua_setfield(L, -2, "b");
    lua_pushnumber(L, r->corr[q]), lua_setfield(L, -2, "rho");
    lua_rawseti(L, -2, q + 1);
  }
  lua_setfield(L, t, "correlations");
  lua_newtable(L);
  put_cols(L, r->rms0), lua_setfield(L, -2, "before");
  put_cols(L, r->rms), lua_setfield(L, -2, "after");
  put_cols(L, r->cv_rms), lua_setfield(L, -2, "cv");
  lua_setfield(L, t, "residuals");
  put_cols(L, o->sigma), lua_setfield(L, t, "sigma");
  push_geometry(L, &r->geometry), lua_setfield(L, t, "geometry");
  lua_newtable(L);
  lua_createtable(L, 3, 0);
  for (int i = 0; i < 3; i++) lua_pushnumber(L, r->theta[PRS_KC_OFFSET + i]), lua_rawseti(L, -2, i + 1);
  lua_setfield(L, -2, "offset");
  lua_createtable(L, 3, 0);
  for (int i = 0; i < 3; i++) lua_pushnumber(L, r->theta[PRS_KC_SCALE + i]), lua_rawseti(L, -2, i + 1);
  lua_setfield(L, -2, "scale");
  lua_setfield(L, t, "encoder");
  luaL_buffinit(L, &b);
  summary(&b, r, d);
  luaL_pushresult(&b), lua_setfield(L, t, "summary");
  luaL_setmetatable(L, REPORT_MT);
}

/* The calibrated model: prs.model(m.params + geometry = g), by the model's
 * own constructor (its userdata is lmodel.c's alone). */
static void push_model(lua_State *L, int midx, const prs_geometry *g) {
  lua_getfield(L, LUA_REGISTRYINDEX, CTOR_KEY);
  lua_getfield(L, midx, "params");
  push_geometry(L, g);
  lua_setfield(L, -2, "geometry");
  lua_call(L, 1, 1);
}

static int l_kinematic(lua_State *L) {
  static const char *fn = "prs.calib.kinematic";
  const prs_model *m = prs_lua_checkmodel(L, 1);
  static const char *const extra[] = {"free", "sigma", NULL};
  prs_kcal_settings ks;
  prs_kcal_settings_default(&ks);
  prs_lua_optset set = {prs_kcal_settings_table, &ks};
  int has = !lua_isnoneornil(L, 3);
  prs_lua_readopts(L, 3, fn, NULL, &set, 1, extra);
  dset *d = read_data(L, 2, fn);
  prs_kcal_opts o;
  prs_kcal_opts_default(&o);
  if (has) read_free(L, 3, fn, o.free);
  read_sigma(L, has ? 3 : 0, fn, o.sigma);
  prs_kcal_settings_apply(&ks, &o);
  prs_kcal_result *r = lua_newuserdatauv(L, sizeof *r, 0); /* ~10 kB: not on the C stack */
  prs_error e;
  prs_status rc = prs_kcal_identify(m, &(prs_kcal_data){d->n, (const double(*)[3])d->s, (const double(*)[6])d->y}, &o, r, &e);
  if (rc) {
    prs_kcal_result_free(r);
    return prs_lua_raise(L, fn, &e);
  }
  push_report(L, r, d, &o);
  prs_geometry g = r->geometry;
  prs_kcal_result_free(r);
  push_model(L, 1, &g);
  lua_insert(L, -2);
  return 2;
}

/* theta (full vector) from a report's values, a calibration file's path, or
 * a model's geometry */
static void theta_of(lua_State *L, int idx, const prs_model *m, double th[PRS_KC_NPAR], const char *fn) {
  const prs_model *mm = prs_lua_testmodel(L, idx);
  if (mm) {
    prs_kcal_from_geometry(&mm->p, &mm->g, th);
    return;
  }
  prs_kcal_from_geometry(&m->p, &m->g, th);
  if (lua_type(L, idx) == LUA_TSTRING) {
    prs_calfile *cf;
    prs_error e;
    prs_geometry nom;
    prs_geometry_nominal(&m->p, &nom);
    prs_kcal_from_geometry(&m->p, &nom, th);
    if (prs_calfile_read(lua_tostring(L, idx), &cf, &e)) prs_lua_raise(L, fn, &e);
    prs_status rc = prs_calfile_kinematic(cf, th, NULL, NULL, &e);
    prs_calfile_free(cf);
    if (rc) prs_lua_raise(L, fn, &e);
    return;
  }
  if (!lua_istable(L, idx) || lua_getfield(L, idx, "values") != LUA_TTABLE)
    luaL_argerror(L, idx, lua_pushfstring(L, "%s: a calibration report, a calibration file or a prs.model expected", fn));
  for (int k = 0; k < PRS_KC_NPAR; k++) {
    if (lua_getfield(L, -1, prs_kcal_name(k)) == LUA_TNUMBER) th[k] = lua_tonumber(L, -1);
    lua_pop(L, 1);
  }
  lua_pop(L, 1);
}

static int l_residuals(lua_State *L) {
  static const char *fn = "prs.calib.residuals";
  const prs_model *m = prs_lua_checkmodel(L, 1);
  double th[PRS_KC_NPAR];
  if (lua_isnoneornil(L, 3)) prs_kcal_from_geometry(&m->p, &m->g, th);
  else theta_of(L, 3, m, th, fn);
  dset *d = read_data(L, 2, fn);
  double(*y)[PRS_KC_NCOL] = lua_newuserdatauv(L, sizeof(double[6]) * (size_t)d->n, 0);
  prs_error e;
  if (prs_kcal_predict(m, th, d->n, (const double(*)[3])d->s, y, &e)) return prs_lua_raise(L, fn, &e);
  double s2[PRS_KC_NCOL] = {0}, rms[PRS_KC_NCOL];
  int cnt[PRS_KC_NCOL] = {0};
  for (int r = 0; r < d->n; r++)
    for (int c = 0; c < PRS_KC_NCOL; c++)
      if (isfinite(d->y[r][c])) {
        double v = y[r][c] - d->y[r][c];
        if (c >= 3) v = remainder(v, 2 * M_PI);
        s2[c] += v * v, cnt[c]++;
      }
  for (int c = 0; c < PRS_KC_NCOL; c++) rms[c] = cnt[c] ? sqrt(s2[c] / cnt[c]) : NAN;
  put_cols(L, rms);
  return 1;
}

static void design_progress(void *ud, double done, double total) {
  prs_progress *line = ud;
  line->total = total;
  prs_progress_update(line, done, NULL);
}

static int l_design(lua_State *L) {
  static const char *fn = "prs.calib.design";
  const prs_model *m = prs_lua_checkmodel(L, 1);
  lua_Integer n = luaL_checkinteger(L, 2);
  prs_kcal_design_opts o;
  prs_kcal_design_opts_default(&o);
  prs_kcal_design_settings ds;
  prs_kcal_design_settings_default(&ds);
  prs_lua_optset set = {prs_kcal_design_settings_table, &ds};
  static const char *const extra[] = {"free", "sigma", "columns", NULL};
  int has = !lua_isnoneornil(L, 3);
  prs_lua_readopts(L, 3, fn, NULL, &set, 1, extra);
  if (has) {
    read_free(L, 3, fn, o.free);
    read_sigma(L, 3, fn, o.sigma);
    read_columns(L, 3, fn, o.mask);
  }
  if (n < 1 || n > 100000) return luaL_argerror(L, 2, "prs.calib.design: n must be 1..100000");
  prs_kcal_design_settings_apply(&ds, &o);
  prs_kcal_design d;
  prs_error e;
  prs_lua_cancel cancel;
  prs_lua_cancel_init(&cancel);
  o.design.cancel = prs_lua_cancelled; /* Ctrl-C stops a long design */
  o.design.cancel_ud = &cancel;
  prs_progress line;
  prs_progress_begin(&line, fn, 0, "steps");
  o.design.progress = design_progress;
  o.design.progress_ud = &line;
  prs_status rc = prs_kcal_design_run(m, (int)n, &o, &d, &e);
  prs_progress_end(&line);
  if (rc) return prs_lua_raise(L, fn, &e);
  lua_createtable(L, d.n, 0);
  for (int q = 0; q < d.n; q++) {
    lua_createtable(L, 0, 2);
    lua_createtable(L, 3, 0);
    for (int i = 0; i < 3; i++) lua_pushnumber(L, d.s[q][i]), lua_rawseti(L, -2, i + 1);
    lua_setfield(L, -2, "s");
    prs_lua_pushpose(L, &d.pose[q]);
    lua_setfield(L, -2, "pose");
    lua_rawseti(L, -2, q + 1);
  }
  lua_newtable(L);
  lua_pushinteger(L, d.n), lua_setfield(L, -2, "n");
  lua_pushinteger(L, d.ncand), lua_setfield(L, -2, "candidates");
  lua_pushinteger(L, d.rank), lua_setfield(L, -2, "rank");
  lua_pushnumber(L, d.index), lua_setfield(L, -2, "index");
  lua_pushnumber(L, d.smin), lua_setfield(L, -2, "smin");
  lua_pushnumber(L, d.random_index), lua_setfield(L, -2, "random_index");
  lua_pushnumber(L, d.random_smin), lua_setfield(L, -2, "random_smin");
  char buf[640];
  snprintf(buf, sizeof buf,
           "design: %d of %d checked candidate poses (pz +- %.3g mm, tilt +- %.3g deg), rank %d\n"
           "  index (geometric mean of the singular values of the scaled identification Jacobian): %.4g\n"
           "  smallest singular value: %.4g\n"
           "  random selections of %d of the same candidates (median of %d): index %.4g, smallest %.4g\n",
           d.n, d.ncand, o.dz * 1e3, o.tilt * 180 / M_PI, d.rank, d.index, d.smin, d.n, o.nrandom, d.random_index,
           d.random_smin);
  lua_pushstring(L, buf), lua_setfield(L, -2, "summary");
  luaL_setmetatable(L, REPORT_MT);
  prs_kcal_design_free(&d);
  return 2;
}

/* ---- files ------------------------------------------------------------------ */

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
  push_geometry(L, &g);
  lua_newtable(L);
  for (int s = 0; s < PRS_CAL_NSECT; s++) push_section(L, *box, s), lua_setfield(L, -2, prs_cal_section_names[s]);
  lua_newtable(L);
  for (int k = 0; k < PRS_KC_NPAR; k++)
    if (given[k] && sd[k] > 0) lua_pushnumber(L, sd[k]), lua_setfield(L, -2, prs_kcal_name(k));
  lua_setfield(L, -2, "std");
  return 2;
}

/* the configurations at idx: {{s = {..}}, ...} (design's) or {{s1, s2, s3}, ...} */
static double (*read_configs(lua_State *L, int idx, int *n, const char *fn))[3] {
  luaL_checktype(L, idx, LUA_TTABLE);
  int k = (int)lua_rawlen(L, idx);
  if (k < 1) luaL_argerror(L, idx, lua_pushfstring(L, "%s: no configuration", fn));
  double(*s)[3] = lua_newuserdatauv(L, sizeof(double[3]) * (size_t)k, 0);
  for (int q = 0; q < k; q++) {
    lua_rawgeti(L, idx, q + 1);
    if (lua_istable(L, -1)) { /* {s = {...}, pose = ...} or the triple itself */
      if (lua_getfield(L, -1, "s") == LUA_TNIL) lua_pop(L, 1);
      else lua_remove(L, -2);
    }
    char what[64];
    snprintf(what, sizeof what, "%s: configuration %d", fn, q + 1);
    prs_lua_checkvec3(L, -1, s[q], what);
    lua_pop(L, 1);
  }
  *n = k;
  return s;
}

static uint64_t xs(uint64_t *st) {
  *st ^= *st << 13, *st ^= *st >> 7, *st ^= *st << 17;
  return *st;
}
static double gauss(uint64_t *st) {
  double u1 = ((xs(st) >> 11) + 0.5) / 9007199254740992.0, u2 = ((xs(st) >> 11) + 0.5) / 9007199254740992.0;
  return sqrt(-2 * log(u1)) * cos(2 * M_PI * u2);
}

/* errors = {name = delta}: calibration parameter deltas (SI) added to th */
static void read_errors(lua_State *L, int idx, const char *fn, double th[PRS_KC_NPAR]) {
  idx = lua_absindex(L, idx);
  luaL_checktype(L, idx, LUA_TTABLE);
  lua_pushnil(L);
  while (lua_next(L, idx)) {
    int k = lua_type(L, -2) == LUA_TSTRING ? prs_kcal_find(lua_tostring(L, -2)) : -1;
    if (k < 0) luaL_error(L, "%s: errors: unknown parameter '%s' (see prs.calib.params())", fn, lua_tostring(L, -2));
    if (lua_type(L, -1) != LUA_TNUMBER || !isfinite(lua_tonumber(L, -1)))
      luaL_error(L, "%s: errors.%s must be a finite number (%s)", fn, prs_kcal_name(k), prs_kcal_unit(k));
    th[k] += lua_tonumber(L, -1);
    lua_pop(L, 1);
  }
}

/* prs.calib.measure's seed: mixed into the instrument's generator (no C struct) */
typedef struct {
  double seed;
} mopts;
static const prs_param_info mopts_table[] = {
    PRS_PARAM(mopts, seed, PRS_PT_DOUBLE, 0, 9007199254740992.0, "", "noise seed (a whole number)"), {.name = NULL}};

/* prs.calib.measure: a virtual instrument on a machine with hidden errors */
static int l_measure(lua_State *L) {
  static const char *fn = "prs.calib.measure";
  const prs_model *m = prs_lua_checkmodel(L, 1);
  static const char *const extra[] = {"errors", "noise", "columns", NULL};
  mopts mo = {0};
  prs_lua_optset set = {mopts_table, &mo};
  prs_lua_readopts(L, 3, fn, NULL, &set, 1, extra);
  int n;
  double(*s)[3] = read_configs(L, 2, &n, fn);
  double th[PRS_KC_NPAR], noise[PRS_KC_NCOL];
  unsigned char mask[PRS_KC_NCOL];
  memset(mask, 1, sizeof mask);
  prs_kcal_from_geometry(&m->p, &m->g, th);
  int has = lua_istable(L, 3);
  read_sigma(L, 0, fn, noise);
  uint64_t seed = 88172645463325252ull;
  if (has) {
    if (lua_getfield(L, 3, "noise") != LUA_TNIL) {
      sigmas sg;
      memcpy(&sg, noise, sizeof sg);
      prs_param_info tab[PRS_KC_NCOL + 1];
      memcpy(tab, sigma_table, sizeof tab);
      for (int c = 0; c < PRS_KC_NCOL; c++) tab[c].lo = 0; /* noise may be 0 */
      prs_lua_readparams(L, -1, tab, &sg, fn, "noise");
      memcpy(noise, &sg, sizeof sg);
    }
    lua_pop(L, 1);
    if (lua_getfield(L, 3, "errors") != LUA_TNIL) read_errors(L, -1, fn, th);
    lua_pop(L, 1);
    read_columns(L, 3, fn, mask);
    seed += (uint64_t)mo.seed * 0x9E3779B97F4A7C15ull;
  }
  double(*y)[PRS_KC_NCOL] = lua_newuserdatauv(L, sizeof(double[6]) * (size_t)n, 0);
  prs_error e;
  if (prs_kcal_predict(m, th, n, (const double(*)[3])s, y, &e)) return prs_lua_raise(L, fn, &e);
  prs_log *lg = prs_lua_pushlog(L, prs_log_new());
  if (!lg) return luaL_error(L, "%s: out of memory", fn);
  int ok = 1;
  for (int i = 0; i < 3; i++) {
    char nm[8];
    snprintf(nm, sizeof nm, "s_%d", i + 1);
    ok &= prs_log_add_column(lg, nm, "m") >= 0;
  }
  for (int c = 0; c < PRS_KC_NCOL; c++)
    if (mask[c]) ok &= prs_log_add_column(lg, prs_kcal_cols[c], c < 3 ? "m" : "rad") >= 0;
  ok &= prs_log_set_meta(lg, "name", "prs.calib.measure") == 0;
  for (int q = 0; q < n && ok; q++) {
    double row[9];
    int w = 0;
    for (int i = 0; i < 3; i++) row[w++] = s[q][i];
    for (int c = 0; c < PRS_KC_NCOL; c++)
      if (mask[c]) row[w++] = y[q][c] + noise[c] * gauss(&seed);
    ok &= prs_log_append(lg, row) == 0;
  }
  if (!ok) return luaL_error(L, "%s: out of memory", fn);
  return 1;
}

/* prs.calib.perturb(m, errors): the as-built machine of m plus errors */
static int l_perturb(lua_State *L) {
  static const char *fn = "prs.calib.perturb";
  const prs_model *m = prs_lua_checkmodel(L, 1);
  double th[PRS_KC_NPAR];
  prs_kcal_from_geometry(&m->p, &m->g, th);
  read_errors(L, 2, fn, th);
  for (int k = PRS_KC_SCALE; k < PRS_KC_NPAR; k++)
    if (th[k] != (k < PRS_KC_WORLD ? 1 : 0))
      return luaL_error(L, "%s: %s is not geometry (an encoder scale belongs to the rig's counts-to-slider "
                           "conversion, a frame to the instrument)", fn, prs_kcal_name(k));
  prs_geometry g;
  prs_kcal_to_geometry(&m->p, th, &m->g, 1, &g);
  push_model(L, 1, &g);
  return 1;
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
    prs_calfile *cf;
    prs_error e;
    if (prs_calfile_read(lua_tostring(L, 1), &cf, &e)) return prs_lua_raise(L, fn, &e);
    prs_status rc = prs_calfile_kinematic(cf, th, NULL, NULL, &e);
    prs_calfile_free(cf);
    if (rc) return prs_lua_raise(L, fn, &e);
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
    lua_getfield(L, LUA_REGISTRYINDEX, CTOR_KEY);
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
    {"kinematic", l_kinematic, "prs.calib.kinematic(m, data [, {free=, sigma=, folds=, max_iter=, rank_tol=}]) -> model, report",
     "Identifies the as-built geometry from measured poses. data: a prs.log or a CSV path with s_1 s_2 s_3 (m, the "
     "encoders) and any of px py pz (m) psi theta phi (rad), the measured pose in the base frame (NaN = not measured). "
     "free: names and groups (geometry A s0 m0 L PB offset scale frames world tool; default geometry, the 33). sigma: "
     "per column (default 1 um, 5 urad). folds: cross-validation (default 5 with >= 10 rows). Returns the calibrated "
     "model (prs.model with the calibrated geometry, encoder offsets folded into A_i) and a report: rank, cond, "
     "null (unidentifiable combinations in words), values, std, correlations, residuals.before/after/cv (SI), "
     "geometry; print(report) shows it in um and urad.\n  cal, r = prs.calib.kinematic(m, \"cmm.csv\"); print(r)"},
    {"design", l_design, "prs.calib.design(m, n [, {free=, columns=, sigma=, candidates=, dz=, tilt=, random=, seed=}]) -> configs, report",
     "Chooses n configurations to measure: candidates sampled in pz +- dz, psi, theta +- tilt (default 3 mm, 2.5 deg) "
     "that pass m:check's pose checks, D-optimal for the identification (index: geometric mean of the singular values "
     "of the scaled identification Jacobian; report.random_index: the median of random selections of n of the same "
     "candidates). configs[k].s (m), configs[k].pose.\n  c, r = prs.calib.design(m, 30); print(r)"},
    {"residuals", l_residuals, "prs.calib.residuals(m, data [, report | path | model]) -> rms",
     "RMS per column (SI) of the prediction errors of a geometry on a data set: the model's, a calibration report's "
     "or a calibration file's (validation on measurements the fit has not seen).\n"
     "  print(prs.calib.residuals(m, \"check.csv\", r).pz / um)"},
    {"save", l_save, "prs.calib.save(report | model, path [, {data=, note=, date=}])",
     "Writes the calibration file: [kinematic] with every parameter (value +- std), the data set, date, prsh version, "
     "the residuals and the unidentifiable combinations; an existing file's [dynamic] and [drive] are kept.\n"
     "  prs.calib.save(r, \"machine.cal\")"},
    {"load", l_load, "prs.calib.load(path [, m]) -> geometry, file",
     "Reads a calibration file (runs no code): the geometry (the core's names: A1.x, s0_1.x, L1, PB1.u, ...; encoder "
     "offsets folded into A_i) for m's parameters (default Table 1's) and the file's sections {kinematic, dynamic, "
     "drive, std}.\n  g, f = prs.calib.load(\"machine.cal\"); print(g.L1)"},
    {"measure", l_measure, "prs.calib.measure(m, configs [, {errors = {name = delta}, noise = {px = ...}, columns = {...}, seed = n}]) -> log",
     "A virtual instrument: the poses of a machine whose geometry is m's plus hidden errors (calibration parameter "
     "deltas by name, SI), at the configurations (design's list, or {s1, s2, s3} triples), with Gaussian noise "
     "(default 1 um, 5 urad; 0 allowed), as a data set for prs.calib.kinematic (columns s_1..s_3 and the measured "
     "ones). For rehearsing a calibration without the machine.\n"
     "  d = prs.calib.measure(m, c, {errors = {L1 = 0.2*mm, [\"A2.z\"] = -0.1*mm}})"},
    {"perturb", l_perturb, "prs.calib.perturb(m, errors) -> model",
     "The as-built machine of m plus errors (calibration parameter deltas by name, SI: prs.calib.params(); encoder "
     "offsets folded into A_i; scales and frames are not geometry and are refused): a plant for "
     "prs.rig.open{plant = ...} or prs.sim, hidden from the calibration.\n"
     "  hidden = prs.calib.perturb(m, {L1 = 0.3*mm, [\"PB2.w\"] = -0.2*mm})"},
    {"rig_options", l_rig_options, "prs.calib.rig_options(path | report [, opts]) -> opts",
     "prs.rig.open's options (a copy of opts) with the calibration's encoder scales applied where the rig turns "
     "counts into slider positions: counts_per_rev_i / scale_i and offset_i such that the rig reads scale_i x what it "
     "read during the calibration (s_home of opts.model). From a file, model defaults to "
     "prs.model{calibration = path}. Scales of 1 leave counts_per_rev and offset as they were.\n"
     "  rig = prs.rig.open(prs.calib.rig_options(\"machine.cal\", {bus = \"socketcan:can0\"}))"},
    {"params", l_params, "prs.calib.params() -> list",
     "The calibration parameters in order: {name, unit, typical} (typical: the scaling, 0.5 mm, 0.5 deg, 1e-3).\n"
     "  for _, p in ipairs(prs.calib.params()) do print(p.name) end"},
    {NULL, NULL, NULL, NULL}};

void prs_lua_open_calib(lua_State *L, int t) {
  t = lua_absindex(L, t);
  lua_getfield(L, t, "model");
  lua_setfield(L, LUA_REGISTRYINDEX, CTOR_KEY);
  luaL_newmetatable(L, REPORT_MT);
  lua_pushcfunction(L, report_tostring);
  lua_setfield(L, -2, "__tostring");
  lua_pop(L, 1);
  lua_newtable(L);
  prs_lua_register(L, -1, "prs.calib.", calib_fns);
  prs_lua_doc_value(L, -1, "prs.calib", "prs.calib.kinematic, design, residuals, save, load, params",
                    "Kinematic calibration: identify the as-built geometry from measured poses, choose the poses, "
                    "write and read the calibration file. See doc/calibration.md.");
  lua_setfield(L, t, "calib");
}
