/* lcalib_design.c — prs.calib.design: which configurations to measure.
 *
 * The choice is src/calib's (prs_kcal_design_run: candidates that pass
 * m:check's pose checks, chosen D-optimally); this file reads the options
 * (prs_kcal_design_settings, by name), keeps Ctrl-C and the progress line
 * working through a design that can take seconds, and returns the
 * configurations with a report that compares them with random selections
 * of the same candidates (the number that says the design was worth it). */
#include "lcalib.h"

#include <math.h>
#include <stdio.h>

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
    prs_lcalib_read_free(L, 3, fn, o.free);
    prs_lcalib_read_sigma(L, 3, "sigma", 0, fn, o.sigma);
    prs_lcalib_read_columns(L, 3, fn, o.mask);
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
  prs_lua_setfields(L, -1, (const prs_lua_field[]){PRS_LUA_INT("n", d.n), PRS_LUA_INT("candidates", d.ncand),
      PRS_LUA_INT("rank", d.rank), PRS_LUA_NUM("index", d.index), PRS_LUA_NUM("smin", d.smin),
      PRS_LUA_NUM("random_index", d.random_index), PRS_LUA_NUM("random_smin", d.random_smin), {0}});
  char buf[640];
  snprintf(buf, sizeof buf,
           "design: %d of %d checked candidate poses (pz +- %.3g mm, tilt +- %.3g deg), rank %d\n"
           "  index (geometric mean of the singular values of the scaled identification Jacobian): %.4g\n"
           "  smallest singular value: %.4g\n"
           "  random selections of %d of the same candidates (median of %d): index %.4g, smallest %.4g\n",
           d.n, d.ncand, o.dz * 1e3, o.tilt * 180 / M_PI, d.rank, d.index, d.smin, d.n, o.nrandom, d.random_index,
           d.random_smin);
  lua_pushstring(L, buf), lua_setfield(L, -2, "summary");
  luaL_setmetatable(L, PRS_LCALIB_REPORT_MT);
  prs_kcal_design_free(&d);
  return 2;
}

const prs_lua_fn prs_lcalib_design_fns[] = {
    {"design", l_design, "prs.calib.design(m, n [, {free=, columns=, sigma=, candidates=, dz=, tilt=, random=, seed=}]) -> configs, report",
     "Chooses n configurations to measure: candidates sampled in pz +- dz, psi, theta +- tilt (default 3 mm, 2.5 deg) "
     "that pass m:check's pose checks, D-optimal for the identification (index: geometric mean of the singular values "
     "of the scaled identification Jacobian; report.random_index: the median of random selections of n of the same "
     "candidates). configs[k].s (m), configs[k].pose.\n  c, r = prs.calib.design(m, 30); print(r)"},
    {NULL, NULL, NULL, NULL}};
