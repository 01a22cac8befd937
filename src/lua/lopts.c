/* lopts.c — arguments and option tables, the way every binding reads them,
 * and the errors about them.
 *
 * Options and parameter overrides arrive as Lua tables. A misspelt key must
 * be an error that lists the known ones (a silent default moves a machine
 * differently than asked), a number must be a finite number, and parameter
 * tables go through the C name tables (prs_param_info) so that the names,
 * units and docs live in one place. These helpers are that policy, shared
 * by the bindings instead of each keeping its own copy. */
#include "prs_lua.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

int prs_lua_errorf(lua_State *L, const char *fmt, ...) {
  char buf[512];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(buf, sizeof buf, fmt, ap);
  va_end(ap);
  luaL_where(L, 1);
  lua_pushstring(L, buf);
  lua_concat(L, 2);
  return lua_error(L);
}

static void push_names(lua_State *L, const char *const *names) {
  luaL_Buffer b;
  luaL_buffinit(L, &b);
  for (; *names; names++) {
    luaL_addstring(&b, *names);
    if (names[1]) luaL_addchar(&b, ' ');
  }
  luaL_pushresult(&b);
}

int prs_lua_raise(lua_State *L, const char *fn, const prs_error *e) {
  /* "m:ik" + the core's "ik: ..." -> "m:ik: ..." (the core names itself for
   * C callers; do not say it twice) */
  const char *tail = strrchr(fn, ':');
  tail = tail ? tail + 1 : fn;
  const char *msg = e->msg;
  size_t n = strlen(tail);
  if (!strncmp(msg, tail, n) && msg[n] == ':' && msg[n + 1] == ' ') msg += n + 2;
  return prs_lua_errorf(L, "%s: %s", fn, msg);
}

void prs_lua_checkkeys(lua_State *L, int idx, const char *fn, const char *const *allowed) {
  idx = lua_absindex(L, idx);
  lua_pushnil(L);
  while (lua_next(L, idx)) {
    const char *k = lua_type(L, -2) == LUA_TSTRING ? lua_tostring(L, -2) : NULL;
    const char *const *a = allowed;
    while (k && *a && strcmp(*a, k)) a++;
    if (!k || !*a) {
      push_names(L, allowed);
      luaL_error(L, "%s: unknown option '%s' (known: %s)", fn, k ? k : luaL_typename(L, -3), lua_tostring(L, -1));
    }
    lua_pop(L, 1);
  }
}

double prs_lua_optnumfield(lua_State *L, int t, const char *k, double def, const char *fn) {
  int ty = lua_getfield(L, t, k);
  double v = def;
  if (ty == LUA_TNUMBER) v = lua_tonumber(L, -1);
  else if (ty != LUA_TNIL) luaL_error(L, "%s: %s must be a number, got %s", fn, k, luaL_typename(L, -1));
  lua_pop(L, 1);
  if (!isfinite(v)) luaL_error(L, "%s: %s = %f is not finite", fn, k, v);
  return v;
}

void prs_lua_readparams(lua_State *L, int idx, const prs_param_info *table, void *base, const char *fn,
                        const char *what) {
  idx = lua_absindex(L, idx);
  if (lua_isnoneornil(L, idx)) return;
  if (!lua_istable(L, idx)) luaL_error(L, "%s: %s must be a table, got %s", fn, what, luaL_typename(L, idx));
  lua_pushnil(L);
  while (lua_next(L, idx)) {
    if (lua_type(L, -2) != LUA_TSTRING) luaL_error(L, "%s: %s keys must be names, got a %s", fn, what, luaL_typename(L, -2));
    const char *k = lua_tostring(L, -2);
    const prs_param_info *pi = table;
    while (pi->name && strcmp(pi->name, k)) pi++;
    if (!pi->name) {
      luaL_Buffer b;
      luaL_buffinit(L, &b);
      for (const prs_param_info *q = table; q->name; q++) {
        luaL_addstring(&b, q->name);
        if (q[1].name) luaL_addchar(&b, ' ');
      }
      luaL_pushresult(&b);
      luaL_error(L, "%s: unknown %s parameter '%s' (known: %s)", fn, what, k, lua_tostring(L, -1));
    }
    if (lua_type(L, -1) != LUA_TNUMBER)
      luaL_error(L, "%s: %s.%s must be a number (%s), got %s", fn, what, k, pi->unit, luaL_typename(L, -1));
    double v = lua_tonumber(L, -1);
    if (!isfinite(v)) luaL_error(L, "%s: %s.%s = %f is not finite", fn, what, k, v);
    *(double *)((char *)base + pi->offset) = v;
    lua_pop(L, 1);
  }
}
