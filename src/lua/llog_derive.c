/* llog_derive.c — the prs.log methods that make a new log from one:
 * slice, resample, select, with, copy; and log:dt, the time step a
 * resampling asks about.
 *
 * The work is src/sim's (prs_log_slice, prs_log_resample_at, ...); what is
 * here is the checking of times and grids before it (finite, increasing,
 * at most 1e8 rows) and the one rule for the result: a derived log is
 * pushed owned by Lua, or the error that made it NULL is raised, out of
 * memory when the C layer said nothing. prs_lua_checkvector, the one
 * reader of a vector argument (a prs.mat or a table of numbers), lives
 * here because resample and with are its first users. */
#include "llog.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Doubles of a prs.mat vector or a table of numbers at idx; the pointer
 * stays valid while the value at idx does (tables are copied into a new
 * prs.mat left on the stack). */
const double *prs_lua_checkvector(lua_State *L, int idx, size_t *n, const char *what) {
  idx = lua_absindex(L, idx);
  prs_mat *m = prs_mat_test(L, idx);
  if (m) {
    if (m->rows != 1 && m->cols != 1)
      luaL_argerror(L, idx, lua_pushfstring(L, "%s: expected a vector, got a %dx%d prs.mat", what, m->rows, m->cols));
    *n = (size_t)m->rows * (size_t)m->cols;
    return m->d;
  }
  if (lua_type(L, idx) != LUA_TTABLE)
    luaL_argerror(L, idx, lua_pushfstring(L, "%s: expected a prs.mat vector or a table of numbers, got %s", what,
                                          luaL_typename(L, idx)));
  lua_Integer len = luaL_len(L, idx);
  if (len < 1 || len > 100000000)
    luaL_argerror(L, idx, lua_pushfstring(L, "%s: expected 1..1e8 numbers, got a table of %d", what, (int)len));
  prs_mat *o = prs_mat_push(L, (int)len, 1);
  for (lua_Integer i = 1; i <= len; i++) {
    lua_geti(L, idx, i);
    int ok;
    o->d[i - 1] = lua_tonumberx(L, -1, &ok);
    if (!ok) luaL_argerror(L, idx, lua_pushfstring(L, "%s[%d] is %s, not a number", what, (int)i, luaL_typename(L, -1)));
    lua_pop(L, 1);
  }
  *n = (size_t)len;
  return o->d;
}

/* o, or the error that made it NULL (out of memory when e says nothing) */
static int push_derived(lua_State *L, prs_log *o, const char *what, prs_error *e) {
  if (!o) {
    prs_error oom;
    if (!e || e->code == PRS_OK) prs_error_set(e = &oom, PRS_DOM_SIM, PRS_ENOMEM, "out of memory");
    return prs_lua_raise(L, what, e);
  }
  prs_lua_pushlog(L, o);
  return 1;
}

static double checkfinite(lua_State *L, int arg, const char *what) {
  double v = luaL_checknumber(L, arg);
  if (isnan(v)) luaL_argerror(L, arg, lua_pushfstring(L, "%s is NaN", what));
  return v;
}

static int l_slice(lua_State *L) {
  prs_log *log = prs_lua_checklog(L, 1);
  double t0 = checkfinite(L, 2, "t0"), t1 = lua_isnoneornil(L, 3) ? HUGE_VAL : checkfinite(L, 3, "t1");
  prs_error e;
  prs_error_clear(&e);
  return push_derived(L, prs_log_slice(log, t0, t1, &e), "log:slice", &e);
}

static int l_resample(lua_State *L) {
  prs_log *log = prs_lua_checklog(L, 1);
  lua_settop(L, 4); /* checkvector may push a copy: keep the arguments where they are */
  prs_error e;
  prs_error_clear(&e);
  if (lua_isnumber(L, 2)) {
    double dt = lua_tonumber(L, 2);
    if (lua_isnoneornil(L, 3)) return push_derived(L, prs_log_resample(log, dt, &e), "log:resample", &e);
    /* an explicit grid t0 + k dt .. t1, which may reach outside the log */
    double t0 = checkfinite(L, 3, "t0"), t1 = checkfinite(L, 4, "t1");
    if (!(dt > 0) || !isfinite(dt)) return luaL_argerror(L, 2, "dt: a positive finite number of seconds");
    if (!isfinite(t0) || !isfinite(t1) || t1 < t0) return luaL_argerror(L, 4, "need finite t0 <= t1");
    double steps = floor((t1 - t0) / dt * (1 + 1e-12) + 1e-9);
    if (steps > 1e8) return luaL_argerror(L, 2, "more than 1e8 rows");
    size_t n = (size_t)steps + 1;
    double *t = lua_newuserdatauv(L, sizeof(double) * n, 0);
    for (size_t k = 0; k < n; k++) t[k] = t0 + (double)k * dt;
    return push_derived(L, prs_log_resample_at(log, t, n, &e), "log:resample", &e);
  }
  size_t n;
  const double *t = prs_lua_checkvector(L, 2, &n, "times");
  if (lua_isnoneornil(L, 3))
    return push_derived(L, prs_log_resample_at(log, t, n, &e), "log:resample", &e);
  /* The log shifted later by -offset, sampled at `times`: values at
   * times + offset, t = times. That is how prs.compare aligns a log by a
   * sub-sample delay. */
  double off = checkfinite(L, 3, "offset");
  double *ts = lua_newuserdatauv(L, sizeof(double) * n, 0);
  for (size_t k = 0; k < n; k++) ts[k] = t[k] + off;
  prs_log *o = prs_log_resample_at(log, ts, n, &e);
  if (o) memcpy(prs_log_col_mut(o, prs_log_find(o, "t")), t, sizeof(double) * n);
  return push_derived(L, o, "log:resample", &e);
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* log:dt() -> median step, uniform (steps within 1e-6 of the median) */
static int l_dt(lua_State *L) {
  prs_log *log = prs_lua_checklog(L, 1);
  prs_error e;
  int tc = prs_log_time_check(log, &e);
  if (tc < 0) return prs_lua_raise(L, "log:dt", &e);
  size_t n = prs_log_rows(log);
  if (n < 2) return luaL_error(L, "log:dt: %d rows, need at least 2 for a time step", (int)n);
  const double *t = prs_log_col(log, tc);
  double *d = lua_newuserdatauv(L, sizeof(double) * (n - 1), 0);
  for (size_t i = 0; i + 1 < n; i++) d[i] = t[i + 1] - t[i];
  qsort(d, n - 1, sizeof(double), cmp_double);
  double med = d[(n - 1) / 2], tol = 1e-6 * med;
  lua_pushnumber(L, med);
  lua_pushboolean(L, d[0] >= med - tol && d[n - 2] <= med + tol);
  return 2;
}

static int l_select(lua_State *L) {
  prs_log *log = prs_lua_checklog(L, 1);
  luaL_checktype(L, 2, LUA_TTABLE);
  lua_Integer n = luaL_len(L, 2);
  luaL_argcheck(L, n >= 1 && n <= 100000, 2, "expected a non-empty list of column names");
  int *cols = lua_newuserdatauv(L, sizeof(int) * (size_t)n, 0);
  unsigned char *seen = lua_newuserdatauv(L, (size_t)prs_log_cols(log) + 1, 0);
  memset(seen, 0, (size_t)prs_log_cols(log) + 1);
  for (lua_Integer i = 1; i <= n; i++) {
    lua_geti(L, 2, i);
    cols[i - 1] = prs_lua_log_checkcol(L, log, lua_gettop(L));
    if (seen[cols[i - 1]]++) return luaL_argerror(L, 2, lua_pushfstring(L, "column \"%s\" listed twice", lua_tostring(L, -1)));
    lua_pop(L, 1);
  }
  return push_derived(L, prs_log_select(log, cols, (int)n), "log:select", NULL);
}

/* log:with(name, values [, unit]) -> a new log with one more column */
static int l_with(lua_State *L) {
  prs_log *log = prs_lua_checklog(L, 1);
  const char *name = luaL_checkstring(L, 2);
  if (!lua_isnoneornil(L, 4) && lua_type(L, 4) != LUA_TSTRING) return luaL_typeerror(L, 4, "string (a unit)");
  const char *unit = luaL_optstring(L, 4, "");
  lua_settop(L, 4);
  if (!prs_log_valid_name(name))
    return luaL_argerror(L, 2, lua_pushfstring(L, "\"%s\": names are identifiers (letters, digits, _)", name));
  if (prs_log_find(log, name) >= 0) return luaL_argerror(L, 2, lua_pushfstring(L, "the log already has a column \"%s\"", name));
  if (!prs_log_valid_unit(unit)) return luaL_argerror(L, 4, "a unit has no commas, control characters or blanks at either end");
  size_t n = 0;
  const double *v = NULL;
  if (prs_log_rows(log) || !lua_isnoneornil(L, 3)) v = prs_lua_checkvector(L, 3, &n, "values");
  if (n != prs_log_rows(log))
    return luaL_argerror(L, 3, lua_pushfstring(L, "%d values for a log of %d rows", (int)n, (int)prs_log_rows(log)));
  return push_derived(L, prs_log_with_column(log, name, unit, v), "log:with", NULL);
}

static int l_copy(lua_State *L) { return push_derived(L, prs_log_copy(prs_lua_checklog(L, 1)), "log:copy", NULL); }

const prs_lua_fn prs_lua_log_derive_methods[] = {
    {"slice", l_slice, "log:slice(t0 [, t1]) -> log", "The rows with t0 <= t <= t1 (s), as a new log; t1 defaults to the end."},
    {"resample", l_resample, "log:resample(dt [, t0, t1] | times [, offset]) -> log",
     "A new log at t = t_first + k*dt (or t0 + k*dt up to t1, or at the given increasing times; with an offset, t = "
     "times and the values are those at times + offset: the log shifted by -offset), every column "
     "interpolated linearly in t; NaN outside the log's time span (no extrapolation)."},
    {"dt", l_dt, "log:dt() -> dt, uniform",
     "The median time step (s) and whether every step is within 1e-6 of it."},
    {"select", l_select, "log:select{names} -> log", "A new log with only the named columns (in that order)."},
    {"copy", l_copy, "log:copy() -> log", "An independent copy."},
    {"with", l_with, "log:with(name, values [, unit]) -> log",
     "A new log with one more column (values: a prs.mat vector or a table of #log numbers), e.g. a derived "
     "signal: L:with(\"motor_1_rel\", rel, \"rad\")."},
    {NULL, NULL, NULL, NULL}};
