/* llog_meta.c — log.meta: a live view of a log's metadata.
 *
 * log.meta is not a copy: reads and writes go to the C metadata, so that
 * `log.meta.operator = "me"` is saved with the log and a log made in C
 * shows its keys at once. The view is a table with a metatable whose
 * upvalue is the log's userdata; __pairs walks the keys by their index,
 * not by a scan, so pairs over n keys is O(n). Keys and values are checked
 * here as the CSV file needs them (no blanks or '=' in a key). */
#include "llog.h"

#include <string.h>

/* The log of a log.meta view (its upvalue): not an argument, so no
 * "bad argument #-1001001" when the log is gone. */
static prs_log *meta_log(lua_State *L) {
  prs_log *log = prs_lua_testlog(L, lua_upvalueindex(1));
  if (!log) luaL_error(L, "log.meta: " PRS_LOG_FREED_MSG);
  return log;
}

static const char *meta_string(lua_State *L, int idx, const char *key) {
  int t = lua_type(L, idx);
  if (t != LUA_TSTRING && t != LUA_TNUMBER && t != LUA_TBOOLEAN)
    luaL_error(L, "prs.log meta \"%s\": expected a string, number or boolean, got %s", key, luaL_typename(L, idx));
  return luaL_tolstring(L, idx, NULL); /* left on the stack */
}

void prs_lua_log_set_meta(lua_State *L, prs_log *log, const char *key, int vidx) {
  if (!prs_log_valid_meta_key(key))
    luaL_error(L, "prs.log meta key \"%s\": keys have no blanks, '=' or control characters (at most %d characters)", key,
               PRS_LOG_NAME_MAX);
  const char *v = meta_string(L, vidx, key);
  if (prs_log_set_meta(log, key, v)) luaL_error(L, "prs.log meta \"%s\": out of memory", key);
  lua_pop(L, 1);
}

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
  prs_lua_log_set_meta(L, log, lua_tostring(L, 2), 3);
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

void prs_lua_log_push_meta(lua_State *L, int logidx) {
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
  prs_lua_log_set_meta(L, log, luaL_checkstring(L, 2), 3);
  lua_settop(L, 1);
  return 1;
}

const prs_lua_fn prs_lua_log_meta_methods[] = {
    {"set_meta", l_set_meta, "log:set_meta(key, value) -> log",
     "Sets a metadata string (also log.meta.key = value). log.meta is a live view: pairs(log.meta) lists it."},
    {NULL, NULL, NULL, NULL}};
