/* llog.c — prs.log: the shared log type (src/sim/prs_log.h) in Lua.
 *
 * A full userdata holding one prs_log pointer; Lua owns the log (__gc frees
 * it), so logs made by the simulation, the rig, a file or a script live and
 * die like any Lua value. This file is the type: its one check, push and
 * __gc, construction (new, load), the rows and columns (append, col, at,
 * row, names, units), the printed summary, and the module's registration.
 * The rest of prs.log is one concern a file: llog_derive.c (the methods
 * that make a new log: slice, resample, select, with, copy), llog_meta.c
 * (the live log.meta view), llog_compare.c (the compare kernels),
 * llog_schema.c, llog_limits.c; the Ctrl-C parking of pushlog is lintr.c's.
 * Everything numerical that scales with the log's length is C; plot and
 * compare are Lua modules that call back in here. Errors name the
 * argument, the column or the file:line:col. */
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

prs_log *prs_lua_checklog(lua_State *L, int idx) {
  log_ud *u = luaL_checkudata(L, idx, PRS_LOG_MT);
  if (!u->log) luaL_argerror(L, idx, PRS_LOG_FREED_MSG);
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

int prs_lua_log_checkcol(lua_State *L, prs_log *log, int arg) {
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
      prs_lua_log_set_meta(L, log, lua_tostring(L, -2), lua_gettop(L));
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
  int c = prs_lua_log_checkcol(L, log, 2);
  size_t n = prs_log_rows(log);
  if (n > 0x7fffffff) return luaL_error(L, "log:col: %d rows do not fit a prs.mat", (int)n);
  prs_mat *m = prs_mat_push(L, (int)n, 1);
  if (n) memcpy(m->d, prs_log_col(log, c), sizeof(double) * n);
  return 1;
}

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
  int c = prs_lua_log_checkcol(L, log, 2);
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
  int c = prs_lua_log_checkcol(L, log, 3);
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
  if (!u->log) return luaL_error(L, PRS_LOG_FREED_MSG);
  const char *k = luaL_checkstring(L, 2);
  if (!strcmp(k, "meta")) {
    prs_lua_log_push_meta(L, 1);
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
    {"names", l_names, "log:names() -> {\"t\", ...}", "The column names in order."},
    {"units", l_units, "log:units() -> {name = unit}", "The unit of every column."},
    {"unit", l_unit, "log:unit(name [, new]) -> unit", "The unit of a column; sets it when new (a string) is given."},
    {"has", l_has, "log:has(name) -> boolean", "Whether the log has that column."},
    {"rows", l_rows, "log:rows() -> n", "Number of rows (also #log)."},
    {"cols", l_ncols, "log:cols() -> n", "Number of columns."},
    {"at", l_at, "log:at(row, name) -> number", "One value (row 1-based)."},
    {"row", l_row, "log:row(i) -> {name = value}", "Row i as a table."},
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
    prs_lua_register(L, -1, "log:", prs_lua_log_derive_methods);
    prs_lua_register(L, -1, "log:", prs_lua_log_meta_methods);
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
