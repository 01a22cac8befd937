/* lopts.c — arguments and option tables, the way every binding reads them,
 * and the errors about them.
 *
 * Options and parameter overrides arrive as Lua tables. A misspelt key must
 * be an error that lists the known ones (a silent default moves a machine
 * differently than asked), a number must be a finite number of the field's
 * type and range (65536 is not a uint16_t current threshold of 0 mA), and
 * the names live in the C name tables (prs_param_info) beside the structs
 * they fill, so that two bindings filling one struct share names and
 * defaults. prs_lua_readopts is that policy; everything else here is a
 * special case of it. */
#include "prs_lua.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

int prs_lua_errorf(lua_State *L, const char *fmt, ...) {
  char buf[PRS_ERROR_MSG + 256];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(buf, sizeof buf, fmt, ap);
  va_end(ap);
  luaL_where(L, 1);
  lua_pushstring(L, buf);
  lua_concat(L, 2);
  return lua_error(L);
}

int prs_lua_raise(lua_State *L, const char *fn, const prs_error *e) {
  /* The C layers say what failed; the binding's name goes in front once.
   * The error value is a string, as every Lua error of prsh; prs_lua_fail
   * returns the code as well, for nil, msg, code. */
  return prs_lua_errorf(L, "%s: %s", fn, e->msg);
}

int prs_lua_fail(lua_State *L, const char *fn, const prs_error *e) {
  lua_pushnil(L);
  lua_pushfstring(L, "%s: %s", fn, e->msg);
  lua_pushstring(L, prs_status_name(e->code));
  return 3;
}

/* "a b c" from the names of the sets and the extra keys. */
static void push_known(lua_State *L, const prs_lua_optset *sets, int nsets, const char *const *extra) {
  luaL_Buffer b;
  luaL_buffinit(L, &b);
  int first = 1;
  for (int s = 0; s < nsets; s++)
    for (const prs_param_info *pi = sets[s].table; pi->name; pi++) {
      int seen = 0; /* a name two sets share (one seed for two structs) is listed once */
      for (int r = 0; r < s && !seen; r++) seen = prs_param_find(sets[r].table, pi->name) != NULL;
      if (seen) continue;
      if (!first) luaL_addchar(&b, ' ');
      luaL_addstring(&b, pi->name);
      first = 0;
    }
  for (; extra && *extra; extra++) {
    if (!first) luaL_addchar(&b, ' ');
    luaL_addstring(&b, *extra);
    first = 0;
  }
  luaL_pushresult(&b);
}

static int is_extra(const char *k, const char *const *extra) {
  for (; extra && *extra; extra++)
    if (!strcmp(*extra, k)) return 1;
  return 0;
}

/* The value on top of the stack into the field pi of base, by type and range. */
static void set_field(lua_State *L, const prs_param_info *pi, void *base, const char *fn, const char *what) {
  double v = 0;
  if (pi->type == PRS_PT_BOOL && lua_type(L, -1) == LUA_TBOOLEAN) v = lua_toboolean(L, -1);
  else if (lua_type(L, -1) == LUA_TNUMBER) v = lua_tonumber(L, -1);
  else
    luaL_error(L, "%s: %s%s%s must be a %s%s%s%s, got %s", fn, what, *what ? "." : "", pi->name,
               pi->type == PRS_PT_BOOL ? "boolean" : pi->type == PRS_PT_DOUBLE ? "number" : "whole number",
               pi->unit && *pi->unit ? " (" : "", pi->unit ? pi->unit : "", pi->unit && *pi->unit ? ")" : "",
               luaL_typename(L, -1));
  prs_error e;
  if (prs_param_set(pi, base, v, what, &e)) luaL_error(L, "%s: %s", fn, e.msg);
}

void prs_lua_readopts(lua_State *L, int idx, const char *fn, const char *what, const prs_lua_optset *sets, int nsets,
                      const char *const *extra) {
  idx = lua_absindex(L, idx);
  if (lua_isnoneornil(L, idx)) return;
  if (!lua_istable(L, idx))
    luaL_error(L, "%s: %s must be a table, got %s", fn, what ? what : "options", luaL_typename(L, idx));
  if (!what) what = "";
  lua_pushnil(L);
  while (lua_next(L, idx)) {
    if (lua_type(L, -2) != LUA_TSTRING) {
      push_known(L, sets, nsets, extra);
      luaL_error(L, "%s: %s%soption keys must be names, got a %s key (known: %s)", fn, what, *what ? " " : "",
                 luaL_typename(L, -3), lua_tostring(L, -1));
    }
    const char *k = lua_tostring(L, -2);
    const prs_param_info *pi = NULL;
    void *base = NULL;
    for (int s = 0; s < nsets && !pi; s++)
      if ((pi = prs_param_find(sets[s].table, k))) base = sets[s].base;
    if (!pi) {
      if (!is_extra(k, extra)) {
        push_known(L, sets, nsets, extra);
        luaL_error(L, "%s: unknown %s%s '%s' (known: %s)", fn, what, *what ? " parameter" : "option", k, lua_tostring(L, -1));
      }
      lua_pop(L, 1);
      continue;
    }
    set_field(L, pi, base, fn, what);
    lua_pop(L, 1);
  }
}

void prs_lua_optparam(lua_State *L, int t, const prs_param_info *table, const char *name, void *base, const char *fn) {
  const prs_param_info *pi = prs_param_find(table, name);
  if (!pi) luaL_error(L, "%s: no parameter '%s' in the table (a bug)", fn, name);
  if (lua_getfield(L, t, name) != LUA_TNIL) set_field(L, pi, base, fn, "");
  lua_pop(L, 1);
}

void prs_lua_checkkeys(lua_State *L, int idx, const char *fn, const char *const *allowed) {
  prs_lua_readopts(L, idx, fn, NULL, NULL, 0, allowed);
}

void prs_lua_readparams(lua_State *L, int idx, const prs_param_info *table, void *base, const char *fn,
                        const char *what) {
  prs_lua_optset set = {table, base};
  prs_lua_readopts(L, idx, fn, what, &set, 1, NULL);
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

/* An integer option: a whole number in lo..hi, checked before the cast (a
 * double outside int's range has no int value: 1e308 must be an error that
 * says 1e308, not whatever the conversion makes of it). */
int prs_lua_optintfield(lua_State *L, int t, const char *k, int def, int lo, int hi, const char *fn) {
  double v = prs_lua_optnumfield(L, t, k, def, fn);
  if (!(v >= lo && v <= hi) || v != floor(v)) luaL_error(L, "%s: %s = %f must be a whole number in %d..%d", fn, k, v, lo, hi);
  return (int)v;
}

void prs_lua_optnum3(lua_State *L, int t, const char *k, double out[3], const char *fn) {
  int ty = lua_getfield(L, t, k);
  if (ty == LUA_TNUMBER) {
    out[0] = out[1] = out[2] = lua_tonumber(L, -1);
    if (!isfinite(out[0])) luaL_error(L, "%s: %s = %f is not finite", fn, k, out[0]);
  } else if (ty == LUA_TTABLE) {
    prs_lua_checkvec3(L, -1, out, k);
  } else if (ty != LUA_TNIL) {
    luaL_error(L, "%s: option %s must be a number or {a1, a2, a3}, got %s", fn, k, luaL_typename(L, -1));
  }
  lua_pop(L, 1);
}

void prs_lua_pushparams(lua_State *L, const prs_param_info *table, const void *base) {
  lua_newtable(L);
  for (const prs_param_info *pi = table; pi->name; pi++) {
    if (pi->type == PRS_PT_BOOL) lua_pushboolean(L, (int)prs_param_get(pi, base));
    else if (pi->type == PRS_PT_DOUBLE) lua_pushnumber(L, prs_param_get(pi, base));
    else lua_pushinteger(L, (lua_Integer)prs_param_get(pi, base));
    lua_setfield(L, -2, pi->name);
  }
}
