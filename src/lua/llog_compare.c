/* llog_compare.c — prs.log.delay and prs.log.score: the numerical kernels
 * of prs.compare (src/sim/log_compare.c) from Lua. The binding converts
 * vectors and results only; windows, checks and arithmetic are C. */
#include "llog.h"

#include <math.h>


static int l_delay(lua_State *L) {
  lua_settop(L, 5);
  size_t nx, ny;
  const double *x = prs_lua_checkvector(L, 1, &nx, "x");
  const double *y = prs_lua_checkvector(L, 2, &ny, "y");
  double dt = luaL_checknumber(L, 3);
  if (nx != ny) return luaL_error(L, "prs.log.delay: x has %d samples, y has %d", (int)nx, (int)ny);
  /* the work limit and Ctrl-C (h-bounded, issue 10) */
  prs_delay_opts o = {0, prs_lua_cancelled, NULL};
  prs_lua_readparams(L, 5, prs_delay_opts_table, &o, "prs.log.delay", NULL);
  prs_lua_cancel cancel;
  prs_lua_cancel_init(&cancel);
  o.cancel_ud = &cancel;
  prs_delay d;
  prs_error e;
  double used;
  if (prs_delay_find_opts(x, y, nx, dt, luaL_optnumber(L, 4, NAN), &o, &d, &used, &e))
    return prs_lua_raise(L, "prs.log.delay", &e);
  lua_createtable(L, 0, 9);
  prs_lua_setfields(L, -1, (const prs_lua_field[]){PRS_LUA_NUM("delay", d.delay), PRS_LUA_NUM("corr", d.corr),
      PRS_LUA_NUM("second", d.second), PRS_LUA_NUM("distinct", d.distinct), PRS_LUA_NUM("confidence", d.confidence),
      PRS_LUA_INT("lag", d.lag), PRS_LUA_BOOL("at_edge", d.at_edge), PRS_LUA_NUM("rival_delay", d.rival_delay),
      PRS_LUA_NUM("max_lag", used), {0}});
  return 1;
}

static int l_score(lua_State *L) {
  lua_settop(L, 2);
  size_t ny, nh;
  const double *y = prs_lua_checkvector(L, 1, &ny, "y");
  const double *yh = prs_lua_checkvector(L, 2, &nh, "yhat");
  if (ny != nh) return luaL_error(L, "prs.log.score: y has %d samples, yhat has %d", (int)ny, (int)nh);
  prs_fit f;
  prs_fit_score(y, yh, ny, &f);
  lua_createtable(L, 0, 4);
  prs_lua_setfields(L, -1, (const prs_lua_field[]){PRS_LUA_NUM("rms", f.rms), PRS_LUA_NUM("max", f.max_abs),
      PRS_LUA_NUM("fit", f.fit), PRS_LUA_INT("n", (lua_Integer)f.n), {0}});
  return 1;
}

const prs_lua_fn prs_lua_log_compare_fns[] = {
    {"delay", l_delay, "prs.log.delay(x, y, dt [, max_lag] [, {max_work = 2e10}]) -> {delay, corr, distinct, confidence, ...}",
     "Delay (s) of y relative to x (y(t) ~ x(t - delay)) by normalised cross-correlation over +-max_lag s (default "
     "min(1 s, a quarter of the span)), parabolic sub-sample peak. corr = peak correlation, second = best rival "
     "(highest other local maximum, at rival_delay), distinct = 1 - (1 - corr^2)/(1 - second^2) (0 = another lag "
     "fits as well: ambiguous), confidence = corr*distinct, at_edge = peak on the window's edge. A search of more than max_work = 2e10 "
     "multiply-adds (samples x lags, ~6 s) is refused before it starts (raise max_work); Ctrl-C stops it."},
    {"score", l_score, "prs.log.score(y, yhat) -> {rms, max, fit, n}",
     "RMS and max of y - yhat and the NRMSE fit % 100(1 - |y - yhat|/|y - mean y|); NaN pairs skipped."},
    {NULL, NULL, NULL, NULL}};
