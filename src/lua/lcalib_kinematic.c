/* lcalib_kinematic.c — prs.calib.kinematic and residuals: the
 * identification and its report.
 *
 * prs.calib.kinematic identifies the error model from a data set (a prs.log
 * or a CSV path: s_1..s_3 and the measured px..phi, NaN = not measured) and
 * returns the calibrated model with a report: a plain table holding the
 * numbers (parameters, standard deviations, identifiability, residuals
 * before/after/cross-validated), printed readably by its __tostring. The
 * report is a table, not a userdata, so that a script can read, keep and
 * save it (prs.calib.save) without an accessor for each number.
 * prs.calib.residuals is the other half of a validation: the prediction
 * errors of a geometry on data the fit has not seen. */
#include "lcalib.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static void summary(luaL_Buffer *b, const prs_kcal_result *r, const prs_lcalib_data *d) {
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

static void push_report(lua_State *L, const prs_kcal_result *r, const prs_lcalib_data *d, const prs_kcal_opts *o) {
  lua_newtable(L);
  int t = lua_gettop(L);
  prs_lua_setfields(L, t, (const prs_lua_field[]){PRS_LUA_INT("rows", r->rows), PRS_LUA_STR("data", d->name),
      PRS_LUA_INT("n_free", r->n_free), PRS_LUA_INT("rank", r->lsq.rank), PRS_LUA_NUM("cond", r->lsq.cond),
      PRS_LUA_INT("iters", r->lsq.iters), PRS_LUA_NUM("cost0", r->lsq.cost0), PRS_LUA_NUM("cost", r->lsq.cost),
      PRS_LUA_INT("folds", r->folds), {0}});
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
  prs_lcalib_push_cols(L, r->rms0), lua_setfield(L, -2, "before");
  prs_lcalib_push_cols(L, r->rms), lua_setfield(L, -2, "after");
  prs_lcalib_push_cols(L, r->cv_rms), lua_setfield(L, -2, "cv");
  lua_setfield(L, t, "residuals");
  prs_lcalib_push_cols(L, o->sigma), lua_setfield(L, t, "sigma");
  prs_lcalib_push_geometry(L, &r->geometry), lua_setfield(L, t, "geometry");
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
  luaL_setmetatable(L, PRS_LCALIB_REPORT_MT);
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
  prs_lcalib_data *d = prs_lcalib_read_data(L, 2, fn);
  prs_kcal_opts o;
  prs_kcal_opts_default(&o);
  if (has) prs_lcalib_read_free(L, 3, fn, o.free);
  prs_lcalib_read_sigma(L, has ? 3 : 0, "sigma", 0, fn, o.sigma);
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
  prs_lcalib_push_model(L, 1, &g);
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
    prs_geometry nom;
    prs_geometry_nominal(&m->p, &nom);
    prs_kcal_from_geometry(&m->p, &nom, th);
    prs_lcalib_calfile_theta(L, lua_tostring(L, idx), th, fn);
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
  prs_lcalib_data *d = prs_lcalib_read_data(L, 2, fn);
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
  prs_lcalib_push_cols(L, rms);
  return 1;
}

const prs_lua_fn prs_lcalib_kinematic_fns[] = {
    {"kinematic", l_kinematic, "prs.calib.kinematic(m, data [, {free=, sigma=, folds=, max_iter=, rank_tol=}]) -> model, report",
     "Identifies the as-built geometry from measured poses. data: a prs.log or a CSV path with s_1 s_2 s_3 (m, the "
     "encoders) and any of px py pz (m) psi theta phi (rad), the measured pose in the base frame (NaN = not measured). "
     "free: names and groups (geometry A s0 m0 L PB offset scale frames world tool; default geometry, the 33). sigma: "
     "per column (default 1 um, 5 urad). folds: cross-validation (default 5 with >= 10 rows). Returns the calibrated "
     "model (prs.model with the calibrated geometry, encoder offsets folded into A_i) and a report: rank, cond, "
     "null (unidentifiable combinations in words), values, std, correlations, residuals.before/after/cv (SI), "
     "geometry; print(report) shows it in um and urad.\n  cal, r = prs.calib.kinematic(m, \"cmm.csv\"); print(r)"},
    {"residuals", l_residuals, "prs.calib.residuals(m, data [, report | path | model]) -> rms",
     "RMS per column (SI) of the prediction errors of a geometry on a data set: the model's, a calibration report's "
     "or a calibration file's (validation on measurements the fit has not seen).\n"
     "  print(prs.calib.residuals(m, \"check.csv\", r).pz / um)"},
    {NULL, NULL, NULL, NULL}};
