/* llog.c — prs.log: the shared log type (src/sim/prs_log.h) in Lua.
 *
 * A full userdata holding one prs_log pointer; Lua owns the log (__gc frees
 * it), so logs made by the simulation, the rig, a file or a script live and
 * die like any Lua value. log.meta is a live view (reads and writes go to the
 * C metadata), not a copy, so `log.meta.operator = "me"` is saved with the
 * log. Everything numerical that scales with the log's length (CSV, slice,
 * resample, correlation) is C; plot and compare are Lua modules that call
 * back in here (the compare kernels' bindings are llog_compare.c, the
 * schema's llog_schema.c, the Ctrl-C parking of pushlog lintr.c). Errors name the argument, the column or the file:line:col. */
#include "llog.h"

#include "prs_lua.h"

#include <errno.h>
#include <stdarg.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
  prs_log *log;
} log_ud;

prs_log *prs_lua_testlog(lua_State *L, int idx) {
  log_ud *u = luaL_testudata(L, idx, PRS_LOG_MT);
  return u ? u->log : NULL;
}

#define FREED_MSG "the prs.log was closed or collected (a <close> variable went out of scope, or __gc ran): its rows are gone"

prs_log *prs_lua_checklog(lua_State *L, int idx) {
  log_ud *u = luaL_checkudata(L, idx, PRS_LOG_MT);
  if (!u->log) luaL_argerror(L, idx, FREED_MSG);
  return u->log;
}

/* lua_pushfstring with the full printf format; returns the string. */
static const char *pushf(lua_State *L, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static const char *pushf(lua_State *L, const char *fmt, ...) {
  char m[512];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(m, sizeof m, fmt, ap);
  va_end(ap);
  return lua_pushstring(L, m);
}

/* The log of a log.meta view (its upvalue): not an argument, so no
 * "bad argument #-1001001" when the log is gone. */
static prs_log *meta_log(lua_State *L) {
  log_ud *u = lua_touserdata(L, lua_upvalueindex(1));
  if (!u || !u->log) luaL_error(L, "log.meta: " FREED_MSG);
  return u->log;
}

static int push_raw(lua_State *L) {
  prs_log *log = lua_touserdata(L, 1);
  log_ud *u = lua_newuserdatauv(L, sizeof *u, 0);
  u->log = log;
  luaL_setmetatable(L, PRS_LOG_MT);
  return 1;
}

prs_log *prs_lua_pushlog(lua_State *L, prs_log *owned) {
  if (!owned) luaL_error(L, "prs.log: no log to push (out of memory?)");
  /* protected, so that a memory error while making the userdata still frees
   * the log we were handed; parked, so that a Ctrl-C during the C work that
   * made the log stops the chunk after this returns, log in hand (lintr.c) */
  lua_pushcfunction(L, push_raw);
  lua_pushlightuserdata(L, owned);
  if (prs_lua_pcall_parked(L, 1, 1) != LUA_OK) {
    prs_log_free(owned);
    lua_error(L);
  }
  return owned;
}

static int l_gc(lua_State *L) {
  log_ud *u = luaL_checkudata(L, 1, PRS_LOG_MT);
  prs_log_free(u->log);
  u->log = NULL;
  return 0;
}

/* ---- helpers ---- */

static int checkcol(lua_State *L, prs_log *log, int arg) {
  const char *name = luaL_checkstring(L, arg);
  int c = prs_log_find(log, name);
  if (c >= 0) return c;
  luaL_Buffer b;
  luaL_buffinit(L, &b);
  for (int i = 0; i < prs_log_cols(log) && i < 40; i++) {
    if (i) luaL_addstring(&b, ", ");
    luaL_addstring(&b, prs_log_name(log, i));
  }
  if (prs_log_cols(log) > 40) luaL_addstring(&b, ", ...");
  luaL_pushresult(&b);
  return luaL_argerror(L, arg, lua_pushfstring(L, "no column \"%s\" in the log (columns: %s)", name, lua_tostring(L, -1)));
}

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

static const char *meta_string(lua_State *L, int idx, const char *key) {
  int t = lua_type(L, idx);
  if (t != LUA_TSTRING && t != LUA_TNUMBER && t != LUA_TBOOLEAN)
    luaL_error(L, "prs.log meta \"%s\": expected a string, number or boolean, got %s", key, luaL_typename(L, idx));
  return luaL_tolstring(L, idx, NULL); /* left on the stack */
}

static void set_meta_checked(lua_State *L, prs_log *log, const char *key, int vidx) {
  if (!prs_log_valid_meta_key(key))
    luaL_error(L, "prs.log meta key \"%s\": keys have no blanks, '=' or control characters (at most %d characters)", key,
               PRS_LOG_NAME_MAX);
  const char *v = meta_string(L, vidx, key);
  if (prs_log_set_meta(log, key, v)) luaL_error(L, "prs.log meta \"%s\": out of memory", key);
  lua_pop(L, 1);
}

/* ---- construction ---- */

/* prs.log.new{columns = {...}, units = {...} | {name = unit}, meta = {...}} */
static int l_new(lua_State *L) {
  luaL_checktype(L, 1, LUA_TTABLE);
  if (lua_getfield(L, 1, "columns") != LUA_TTABLE)
    return luaL_argerror(L, 1, "expected {columns = {\"t\", ...}, units = {\"s\", ...}}: columns missing");
  int cols = lua_gettop(L);
  lua_Integer nc = luaL_len(L, cols);
  if (nc < 1) return luaL_argerror(L, 1, "columns: at least one column name");
  int units_t = lua_getfield(L, 1, "units");
  int units = lua_gettop(L);
  if (units_t != LUA_TNIL && units_t != LUA_TTABLE)
    return luaL_argerror(L, 1, lua_pushfstring(L, "units: expected a table, got %s", luaL_typename(L, units)));
  int units_array = units_t == LUA_TTABLE && luaL_len(L, units) > 0;
  if (units_array && luaL_len(L, units) != nc)
    return luaL_argerror(L, 1, lua_pushfstring(L, "units: %d units for %d columns", (int)luaL_len(L, units), (int)nc));
  prs_log *log = prs_lua_pushlog(L, prs_log_new());
  for (lua_Integer i = 1; i <= nc; i++) {
    if (lua_geti(L, cols, i) != LUA_TSTRING)
      return luaL_argerror(L, 1, lua_pushfstring(L, "columns[%d] is %s, not a name", (int)i, luaL_typename(L, -1)));
    const char *name = lua_tostring(L, -1);
    const char *unit = "";
    if (units_array) {
      if (lua_geti(L, units, i) != LUA_TSTRING)
        return luaL_argerror(L, 1, lua_pushfstring(L, "units[%d] is %s, not a string", (int)i, luaL_typename(L, -1)));
      unit = lua_tostring(L, -1);
    } else if (units_t == LUA_TTABLE) {
      int ut = lua_getfield(L, units, name);
      if (ut == LUA_TSTRING)
        unit = lua_tostring(L, -1);
      else if (ut != LUA_TNIL)
        return luaL_argerror(L, 1, lua_pushfstring(L, "units.%s is %s, not a string", name, luaL_typename(L, -1)));
    } else {
      lua_pushnil(L);
    }
    if (!prs_log_valid_name(name))
      return luaL_argerror(L, 1, lua_pushfstring(L, "columns[%d] = \"%s\": names are identifiers (letters, digits, _; "
                                                    "not starting with a digit; at most %d characters)",
                                                 (int)i, name, PRS_LOG_NAME_MAX));
    if (prs_log_find(log, name) >= 0)
      return luaL_argerror(L, 1, lua_pushfstring(L, "columns[%d] = \"%s\" appears twice", (int)i, name));
    if (!prs_log_valid_unit(unit))
      return luaL_argerror(L, 1, lua_pushfstring(L, "unit of %s = \"%s\": no commas, control characters or blanks at "
                                                    "either end",
                                                 name, unit));
    if (prs_log_add_column(log, name, unit) < 0) return luaL_error(L, "prs.log.new: out of memory");
    lua_pop(L, 2);
  }
  if (lua_getfield(L, 1, "meta") == LUA_TTABLE) {
    int m = lua_gettop(L);
    lua_pushnil(L);
    while (lua_next(L, m)) {
      if (lua_type(L, -2) != LUA_TSTRING) return luaL_argerror(L, 1, "meta: keys must be strings");
      set_meta_checked(L, log, lua_tostring(L, -2), lua_gettop(L));
      lua_pop(L, 1);
    }
  } else if (!lua_isnil(L, -1)) {
    return luaL_argerror(L, 1, "meta: expected a table of key = value strings");
  }
  lua_pop(L, 1);
  lua_Integer reserve = 0;
  if (lua_getfield(L, 1, "reserve") != LUA_TNIL) {
    int ok;
    lua_Number fr = lua_tonumberx(L, -1, &ok);
    if (!ok || !(fr >= 0) || fr != floor(fr))
      return luaL_argerror(L, 1, "reserve: a non-negative whole number of rows");
    if (fr > (lua_Number)PRS_LOG_ROWS_MAX)
      return luaL_argerror(L, 1, pushf(L, "reserve = %.17g rows: a log holds at most %zu rows (PRS_LOG_ROWS_MAX, "
                                                  "the rows of one prs.mat)", fr, PRS_LOG_ROWS_MAX));
    reserve = (lua_Integer)fr;
    if (prs_log_reserve(log, (size_t)reserve))
      return prs_lua_errorf(L, "prs.log.new: cannot reserve %lld rows x %d columns (%.3g GB): out of memory",
                            (long long)reserve, prs_log_cols(log), (double)reserve * 8 * prs_log_cols(log) / 1e9);
  }
  lua_pop(L, 1);
  return 1; /* the log pushed above is below the temporaries popped */
}

static int l_load(lua_State *L) {
  const char *path = luaL_checkstring(L, 1);
  prs_error e;
  prs_log *log = prs_log_load_csv(path, &e);
  if (!log) return prs_lua_raise(L, "prs.log.load", &e);
  prs_lua_pushlog(L, log);
  return 1;
}

static int l_islog(lua_State *L) {
  lua_pushboolean(L, prs_lua_testlog(L, 1) != NULL);
  return 1;
}

/* ---- methods ---- */

static int l_append(lua_State *L) {
  prs_log *log = prs_lua_checklog(L, 1);
  luaL_checktype(L, 2, LUA_TTABLE);
  int nc = prs_log_cols(log);
  double stackrow[64], *row = stackrow;
  if (nc > 64) row = lua_newuserdatauv(L, sizeof(double) * (size_t)nc, 0);
  lua_Integer len = luaL_len(L, 2);
  if (len > 0) {
    if (len != nc)
      return luaL_argerror(L, 2, lua_pushfstring(L, "%d values for %d columns", (int)len, nc));
    for (int c = 0; c < nc; c++) {
      lua_geti(L, 2, c + 1);
      int ok;
      row[c] = lua_tonumberx(L, -1, &ok);
      if (!ok)
        return luaL_argerror(L, 2, lua_pushfstring(L, "value %d (%s) is %s, not a number", c + 1, prs_log_name(log, c),
                                                   luaL_typename(L, -1)));
      lua_pop(L, 1);
    }
  } else {
    int given = 0;
    for (int c = 0; c < nc; c++) {
      int t = lua_getfield(L, 2, prs_log_name(log, c));
      if (t == LUA_TNIL)
        return luaL_argerror(L, 2, lua_pushfstring(L, "no value for column \"%s\" (give every column, NaN if unknown)",
                                                   prs_log_name(log, c)));
      int ok;
      row[c] = lua_tonumberx(L, -1, &ok);
      if (!ok)
        return luaL_argerror(L, 2, lua_pushfstring(L, "%s is %s, not a number", prs_log_name(log, c), luaL_typename(L, -1)));
      lua_pop(L, 1);
      given++;
    }
    /* a misspelt key would otherwise be dropped silently */
    lua_pushnil(L);
    while (lua_next(L, 2)) {
      lua_pop(L, 1);
      if (lua_type(L, -1) != LUA_TSTRING || prs_log_find(log, lua_tostring(L, -1)) < 0) {
        lua_pushvalue(L, -1);
        const char *k = luaL_tolstring(L, -1, NULL);
        return luaL_argerror(L, 2, lua_pushfstring(L, "\"%s\" is not a column of the log", k));
      }
    }
    (void)given;
  }
  /* a column t is the time every log operation (slice, resample, compare,
   * plot) reads as such: finite and strictly increasing, checked here where
   * the wrong value is typed rather than later where it is found */
  int tc = prs_log_find(log, "t");
  size_t nr = prs_log_rows(log);
  if (tc >= 0) {
    if (!isfinite(row[tc]))
      return luaL_argerror(L, 2, lua_pushfstring(L, "t = %f is not a finite time (row %I)", row[tc], (lua_Integer)nr + 1));
    if (nr && !(row[tc] > prs_log_col(log, tc)[nr - 1]))
      return prs_lua_errorf(L, "bad argument #2 to 'append' (t = %.17g s at row %zu does not increase: row %zu has t = %.17g s)",
                            row[tc], nr + 1, nr, prs_log_col(log, tc)[nr - 1]);
  }
  if (nr >= PRS_LOG_ROWS_MAX)
    return luaL_error(L, "log:append: the log is full: %I rows is the most a log holds (PRS_LOG_ROWS_MAX)",
                      (lua_Integer)PRS_LOG_ROWS_MAX);
  if (prs_log_append(log, row)) return luaL_error(L, "log:append: out of memory");
  lua_settop(L, 1);
  return 1;
}

static int l_save(lua_State *L) {
  prs_log *log = prs_lua_checklog(L, 1);
  const char *path = luaL_checkstring(L, 2);
  prs_error e;
  if (prs_log_save_csv(log, path, &e)) return prs_lua_raise(L, "log:save", &e);
  lua_settop(L, 1);
  return 1;
}

static int l_col(lua_State *L) {
  prs_log *log = prs_lua_checklog(L, 1);
  int c = checkcol(L, log, 2);
  size_t n = prs_log_rows(log);
  if (n > 0x7fffffff) return luaL_error(L, "log:col: %d rows do not fit a prs.mat", (int)n);
  prs_mat *m = prs_mat_push(L, (int)n, 1);
  if (n) memcpy(m->d, prs_log_col(log, c), sizeof(double) * n);
  return 1;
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
    cols[i - 1] = checkcol(L, log, lua_gettop(L));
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

static int l_names(lua_State *L) {
  prs_log *log = prs_lua_checklog(L, 1);
  lua_createtable(L, prs_log_cols(log), 0);
  for (int c = 0; c < prs_log_cols(log); c++) {
    lua_pushstring(L, prs_log_name(log, c));
    lua_rawseti(L, -2, c + 1);
  }
  return 1;
}

static int l_units(lua_State *L) {
  prs_log *log = prs_lua_checklog(L, 1);
  lua_createtable(L, 0, prs_log_cols(log));
  for (int c = 0; c < prs_log_cols(log); c++) {
    lua_pushstring(L, prs_log_unit(log, c));
    lua_setfield(L, -2, prs_log_name(log, c));
  }
  return 1;
}

static int l_unit(lua_State *L) {
  prs_log *log = prs_lua_checklog(L, 1);
  int c = checkcol(L, log, 2);
  if (!lua_isnoneornil(L, 3)) {
    if (lua_type(L, 3) != LUA_TSTRING) /* luaL_checkstring would turn 0/0 into the unit "-nan" */
      return luaL_typeerror(L, 3, "string (a unit such as \"m\")");
    const char *u = lua_tostring(L, 3);
    if (prs_log_set_unit(log, c, u))
      return luaL_argerror(L, 3, "a unit has no commas, control characters or blanks at either end");
  }
  lua_pushstring(L, prs_log_unit(log, c));
  return 1;
}

static int l_has(lua_State *L) {
  prs_log *log = prs_lua_checklog(L, 1);
  lua_pushboolean(L, prs_log_find(log, luaL_checkstring(L, 2)) >= 0);
  return 1;
}

static int l_rows(lua_State *L) {
  lua_pushinteger(L, (lua_Integer)prs_log_rows(prs_lua_checklog(L, 1)));
  return 1;
}

static int l_ncols(lua_State *L) {
  lua_pushinteger(L, prs_log_cols(prs_lua_checklog(L, 1)));
  return 1;
}

static int l_at(lua_State *L) {
  prs_log *log = prs_lua_checklog(L, 1);
  lua_Integer r = luaL_checkinteger(L, 2);
  int c = checkcol(L, log, 3);
  if (r < 1 || (size_t)r > prs_log_rows(log))
    return luaL_argerror(L, 2, lua_pushfstring(L, "row %I is outside the log's rows 1..%I", r,
                                               (lua_Integer)prs_log_rows(log)));
  lua_pushnumber(L, prs_log_col(log, c)[r - 1]);
  return 1;
}

static int l_row(lua_State *L) {
  prs_log *log = prs_lua_checklog(L, 1);
  lua_Integer r = luaL_checkinteger(L, 2);
  if (r < 1 || (size_t)r > prs_log_rows(log))
    return luaL_argerror(L, 2, lua_pushfstring(L, "row %I is outside the log's rows 1..%I", r,
                                               (lua_Integer)prs_log_rows(log)));
  lua_createtable(L, 0, prs_log_cols(log));
  for (int c = 0; c < prs_log_cols(log); c++) {
    lua_pushnumber(L, prs_log_col(log, c)[r - 1]);
    lua_setfield(L, -2, prs_log_name(log, c));
  }
  return 1;
}

static int call_module(lua_State *L, const char *mod) {
  int n = lua_gettop(L);
  lua_getglobal(L, "require");
  lua_pushstring(L, mod);
  lua_call(L, 1, 1);
  lua_insert(L, 1);
  lua_call(L, n, LUA_MULTRET);
  return lua_gettop(L);
}

static int l_plot(lua_State *L) {
  prs_lua_checklog(L, 1);
  return call_module(L, "prs.plot");
}

static int l_compare(lua_State *L) {
  prs_lua_checklog(L, 1);
  return call_module(L, "prs.compare");
}

/* ---- log.meta: a live view ---- */

static int meta_index(lua_State *L) {
  prs_log *log = meta_log(L);
  const char *v = lua_type(L, 2) == LUA_TSTRING ? prs_log_get_meta(log, lua_tostring(L, 2)) : NULL;
  if (v)
    lua_pushstring(L, v);
  else
    lua_pushnil(L);
  return 1;
}

static int meta_newindex(lua_State *L) {
  prs_log *log = meta_log(L);
  if (lua_type(L, 2) != LUA_TSTRING) return luaL_error(L, "log.meta: keys must be strings, got %s", luaL_typename(L, 2));
  if (lua_isnil(L, 3)) return luaL_error(L, "log.meta.%s = nil: metadata cannot be removed (set \"\" instead)", lua_tostring(L, 2));
  set_meta_checked(L, log, lua_tostring(L, 2), 3);
  return 0;
}

static int meta_next(lua_State *L) {
  prs_log *log = meta_log(L);
  size_t k = 0;
  if (!lua_isnil(L, 2)) {
    long at = lua_type(L, 2) == LUA_TSTRING ? prs_log_meta_find(log, lua_tostring(L, 2)) : -1;
    if (at < 0) return luaL_error(L, "log.meta: invalid key to 'next'");
    k = (size_t)at + 1; /* by the key's index, not a scan: pairs over n keys is O(n) */
  }
  if (k >= prs_log_meta_count(log)) return 0;
  lua_pushstring(L, prs_log_meta_key(log, k));
  lua_pushstring(L, prs_log_get_meta(log, prs_log_meta_key(log, k)));
  return 2;
}

static int meta_pairs(lua_State *L) {
  lua_getmetatable(L, 1);
  lua_getfield(L, -1, "__next");
  lua_pushvalue(L, 1);
  lua_pushnil(L);
  return 3;
}

static int meta_len(lua_State *L) {
  lua_pushinteger(L, (lua_Integer)prs_log_meta_count(meta_log(L)));
  return 1;
}

static int meta_tostring(lua_State *L) {
  prs_log *log = meta_log(L);
  luaL_Buffer b;
  luaL_buffinit(L, &b);
  luaL_addstring(&b, "log.meta {");
  for (size_t k = 0; k < prs_log_meta_count(log); k++) {
    const char *key = prs_log_meta_key(log, k);
    lua_pushfstring(L, "%s%s = ", k ? ", " : "", key);
    luaL_addvalue(&b);
    lua_getglobal(L, "string");
    lua_getfield(L, -1, "format");
    lua_remove(L, -2);
    lua_pushliteral(L, "%q");
    lua_pushstring(L, prs_log_get_meta(log, key));
    lua_call(L, 2, 1);
    luaL_addvalue(&b);
  }
  luaL_addstring(&b, "}");
  luaL_pushresult(&b);
  return 1;
}

static void push_meta_view(lua_State *L, int logidx) {
  lua_newtable(L);
  lua_createtable(L, 0, 6);
  static const luaL_Reg mm[] = {{"__index", meta_index},   {"__newindex", meta_newindex}, {"__pairs", meta_pairs},
                                {"__next", meta_next},     {"__len", meta_len},           {"__tostring", meta_tostring},
                                {NULL, NULL}};
  lua_pushvalue(L, logidx);
  luaL_setfuncs(L, mm, 1);
  lua_pushliteral(L, "prs.log.meta");
  lua_setfield(L, -2, "__name");
  lua_setmetatable(L, -2);
}

static int l_set_meta(lua_State *L) {
  prs_log *log = prs_lua_checklog(L, 1);
  set_meta_checked(L, log, luaL_checkstring(L, 2), 3);
  lua_settop(L, 1);
  return 1;
}

/* ---- summary ---- */

static void add_time(luaL_Buffer *b, double s) {
  double a = fabs(s);
  char buf[64];
  if (a != 0 && a < 1e-3)
    snprintf(buf, sizeof buf, "%.6g us", s * 1e6);
  else if (a != 0 && a < 1)
    snprintf(buf, sizeof buf, "%.6g ms", s * 1e3);
  else
    snprintf(buf, sizeof buf, "%.6g s", s);
  luaL_addstring(b, buf);
}

static int l_tostring(lua_State *L) {
  log_ud *u = luaL_checkudata(L, 1, PRS_LOG_MT);
  prs_log *log = u->log;
  if (!log) {
    lua_pushliteral(L, "prs.log (freed)");
    return 1;
  }
  luaL_Buffer b;
  luaL_buffinit(L, &b);
  size_t rows = prs_log_rows(log);
  int nc = prs_log_cols(log);
  char buf[160];
  snprintf(buf, sizeof buf, "prs.log: %zu rows x %d columns", rows, nc);
  luaL_addstring(&b, buf);
  int tc = prs_log_find(log, "t");
  if (tc >= 0 && rows) {
    const double *t = prs_log_col(log, tc);
    luaL_addstring(&b, ", t = ");
    add_time(&b, t[0]);
    luaL_addstring(&b, " .. ");
    add_time(&b, t[rows - 1]);
    luaL_addstring(&b, " (");
    add_time(&b, t[rows - 1] - t[0]);
    if (rows > 1) {
      luaL_addstring(&b, ", mean dt ");
      add_time(&b, (t[rows - 1] - t[0]) / (double)(rows - 1));
    }
    luaL_addstring(&b, ")");
  }
  luaL_addstring(&b, "\n  columns:");
  /* wrapped at ~78 characters; long logs are summarised, not flooded */
  size_t width = 11;
  int shown = 0;
  for (int c = 0; c < nc; c++) {
    const char *un = prs_log_unit(log, c);
    snprintf(buf, sizeof buf, "  %s%s%s%s", prs_log_name(log, c), *un ? " [" : "", un, *un ? "]" : "");
    if (width + strlen(buf) > 78) {
      if (shown >= 12 * 5 && c < nc) {
        snprintf(buf, sizeof buf, "\n    ... and %d more", nc - c);
        luaL_addstring(&b, buf);
        break;
      }
      luaL_addstring(&b, "\n   ");
      width = 3;
    }
    luaL_addstring(&b, buf);
    width += strlen(buf);
    shown++;
  }
  size_t nm = prs_log_meta_count(log);
  if (nm) {
    luaL_addstring(&b, "\n  meta:");
    width = 8;
    int lines = 1;
    for (size_t k = 0; k < nm; k++) {
      snprintf(buf, sizeof buf, " %s", prs_log_meta_key(log, k));
      if (width + strlen(buf) > 78) {
        if (lines == 4) { /* one screen: the rest is a pairs(log.meta) away */
          snprintf(buf, sizeof buf, "\n    ... and %zu more (pairs(log.meta))", nm - k);
          luaL_addstring(&b, buf);
          break;
        }
        luaL_addstring(&b, "\n   ");
        width = 3;
        lines++;
      }
      luaL_addstring(&b, buf);
      width += strlen(buf);
    }
  }
  luaL_pushresult(&b);
  return 1;
}

static int l_len(lua_State *L) { return l_rows(L); }

/* __index: methods first, then the "meta" view */
static int l_index(lua_State *L) {
  log_ud *u = luaL_checkudata(L, 1, PRS_LOG_MT);
  if (!u->log) return luaL_error(L, FREED_MSG);
  const char *k = luaL_checkstring(L, 2);
  if (!strcmp(k, "meta")) {
    push_meta_view(L, 1);
    return 1;
  }
  lua_getmetatable(L, 1);
  lua_getfield(L, -1, "methods");
  lua_getfield(L, -1, k);
  return 1;
}

static const prs_lua_fn log_methods[] = {
    {"append", l_append, "log:append{v1, v2, ...} | log:append{t = , x = , ...} -> log",
     "Appends one row: values in column order, or by name (every column, no unknown names). A column t is time: "
     "it must be finite and strictly increasing (what slice, resample, compare and plot need), so NaN or a time "
     "that repeats or goes backwards is refused. Does not allocate once rows are reserved (prs.log.new{..., "
     "reserve = n}). A log holds at most 2^31 - 1 rows (PRS_LOG_ROWS_MAX: one column must fit a prs.mat)."},
    {"save", l_save, "log:save(\"x.csv\") -> log",
     "Writes the log as CSV: '#' lines with format, metadata and units, one row of names, rows of numbers that read "
     "back bit for bit. Atomic: a failed save leaves any previous file as it was."},
    {"col", l_col, "log:col(name) -> prs.mat (rows x 1)", "One column as a column vector, in the column's unit (SI)."},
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
    {"names", l_names, "log:names() -> {\"t\", ...}", "The column names in order."},
    {"units", l_units, "log:units() -> {name = unit}", "The unit of every column."},
    {"unit", l_unit, "log:unit(name [, new]) -> unit", "The unit of a column; sets it when new (a string) is given."},
    {"has", l_has, "log:has(name) -> boolean", "Whether the log has that column."},
    {"rows", l_rows, "log:rows() -> n", "Number of rows (also #log)."},
    {"cols", l_ncols, "log:cols() -> n", "Number of columns."},
    {"at", l_at, "log:at(row, name) -> number", "One value (row 1-based)."},
    {"row", l_row, "log:row(i) -> {name = value}", "Row i as a table."},
    {"set_meta", l_set_meta, "log:set_meta(key, value) -> log",
     "Sets a metadata string (also log.meta.key = value). log.meta is a live view: pairs(log.meta) lists it."},
    {"plot", l_plot, "log:plot{channels = {...}, file = \"x.png\"|\"x.svg\", title = ...} -> file | text",
     "Plots columns against t with gnuplot (see prs.plot); no file: a text plot on the terminal."},
    {"compare", l_compare, "log:compare(meas, {channels = ..., align = true}) -> result", "prs.compare(log, meas, opts)."},
    {NULL, NULL, NULL, NULL}};

static const prs_lua_fn log_fns[] = {
    {"new", l_new, "prs.log.new{columns = {\"t\", ...}, units = {\"s\", ...} | {t = \"s\"}, meta = {...}, reserve = n} -> log",
     "An empty log with named columns (identifiers; COLLAB.md names), units and metadata. Add rows with log:append. "
     "reserve is a hint for writers in a hot loop: room for n rows is allocated at once (at most 2^31 - 1, "
     "PRS_LOG_ROWS_MAX) and the first 256 MiB of it is pre-faulted, so those appends take no page fault; the rest "
     "is address space the kernel maps as rows arrive (raise PRS_LOG_PREFAULT_MAX in src/sim/prs_log.h for a "
     "larger fault-free reserve). Any number of columns (names are hashed: 100,000 columns take milliseconds)."},
    {"load", l_load, "prs.log.load(\"x.csv\") -> log",
     "Reads a log saved by log:save (or any CSV with one header row of names and numeric rows). Errors say "
     "file:line:column and what is wrong. Reads regular files and pipes, not directories, devices or /proc, /sys "
     "files; a NUL byte is an error. Bounded: a line of at most 16 MiB, a file of at most 4 GiB (see "
     "prs.log.read_limits to raise them); time linear in the file's size."},
    {"islog", l_islog, "prs.log.islog(x) -> boolean", "Whether x is a prs.log."},
    {NULL, NULL, NULL, NULL}};

int luaopen_prs_log(lua_State *L) {
  if (luaL_newmetatable(L, PRS_LOG_MT)) {
    static const luaL_Reg meta[] = {{"__gc", l_gc},   {"__close", l_gc},  {"__len", l_len},
                                    {"__index", l_index}, {"__tostring", l_tostring}, {NULL, NULL}};
    luaL_setfuncs(L, meta, 0);
    lua_newtable(L);
    prs_lua_register(L, -1, "log:", log_methods);
    lua_setfield(L, -2, "methods");
  }
  lua_pop(L, 1);
  lua_newtable(L);
  prs_lua_register(L, -1, "prs.log.", log_fns);
  prs_lua_register(L, -1, "prs.log.", prs_lua_log_schema_fns);
  prs_lua_register(L, -1, "prs.log.", prs_lua_log_limits_fns);
  prs_lua_register(L, -1, "prs.log.", prs_lua_log_compare_fns);
  prs_lua_doc_value(L, -1, "prs.log", "prs.log.new{...}, prs.log.load(file); log:col, :slice, :resample, :save, :plot, ...",
                    "The log type shared by the simulation and the rig: named columns of doubles with units (doc/COLLAB.md "
                    "names) and string metadata (log.meta). CSV files that MATLAB, Octave, pandas and gnuplot read and that "
                    "load back bit for bit. help(\"log:resample\") etc. for each method.\n"
                    "  L = prs.log.load(\"fig8.csv\"); print(L); L:plot{channels = {\"motor_1\"}}");
  return 1;
}
