/* ltable.c — the tables a binding builds: result tables, the metatables
 * of its userdata types, callable modules.
 *
 * Every binding returns results as plain tables and registers its types'
 * metatables; written out each time that is a run of push/setfield pairs
 * per field and the same five lines per metatable, which hide what a
 * result holds and differ by accident (one type without __close). These
 * are the one way to do each (prs_lua.h). */
#include "prs_lua.h"

void prs_lua_setfields(lua_State *L, int t, const prs_lua_field *f) {
  t = lua_absindex(L, t);
  for (; f->name; f++) {
    switch (f->type) {
    case PRS_LUA_FNUM: lua_pushnumber(L, f->num); break;
    case PRS_LUA_FINT: lua_pushinteger(L, f->i); break;
    case PRS_LUA_FBOOL: lua_pushboolean(L, (int)f->i); break;
    default: lua_pushstring(L, f->str); break;
    }
    lua_setfield(L, t, f->name);
  }
}

void prs_lua_newclass(lua_State *L, const char *tname, const char *prefix, const prs_lua_fn *methods, const luaL_Reg *mm) {
  luaL_newmetatable(L, tname);
  if (methods) {
    lua_newtable(L);
    prs_lua_register(L, -1, prefix, methods);
    lua_setfield(L, -2, "__index");
  }
  if (mm) luaL_setfuncs(L, mm, 0);
  lua_pop(L, 1);
}

void prs_lua_setcall(lua_State *L, int idx, lua_CFunction fn) {
  idx = lua_absindex(L, idx);
  lua_newtable(L);
  lua_pushcfunction(L, fn);
  lua_setfield(L, -2, "__call");
  lua_setmetatable(L, idx);
}
