/* llog_limits.c — prs.log.read_limits: the limits of the text readers
 * (src/sim/prs_text_lines.h) from Lua. Its own file because the limits are
 * the readers' (prs.log.load and prs.profile.csv share them), not a log's. */
#include "llog.h"
#include "prs_text_lines.h"

#include <math.h>
#include <string.h>

/* prs.log.read_limits([{max_line = n, max_size = n}]) -> {max_line, max_size} */
static int l_read_limits(lua_State *L) {
  prs_text_limits lim = prs_text_limits_get();
  if (!lua_isnoneornil(L, 1)) {
    luaL_checktype(L, 1, LUA_TTABLE);
    lua_pushnil(L);
    while (lua_next(L, 1)) {
      const char *k = lua_type(L, -2) == LUA_TSTRING ? lua_tostring(L, -2) : "?";
      int is_line = !strcmp(k, "max_line"), is_size = !strcmp(k, "max_size");
      if (!is_line && !is_size)
        return luaL_argerror(L, 1, lua_pushfstring(L, "unknown option '%s' (known: max_line, max_size)", k));
      int ok;
      lua_Number v = lua_tonumberx(L, -1, &ok);
      if (!ok || !(v >= 1) || v != floor(v) || v > 9007199254740992.0 || (is_line && v > 1073741824.0))
        return luaL_argerror(L, 1, lua_pushfstring(L, "%s: a whole number of bytes, 1 .. %s", k,
                                                   is_line ? "2^30" : "2^53"));
      if (is_line)
        lim.max_line = (size_t)v;
      else
        lim.max_size = (uint64_t)v;
      lua_pop(L, 1);
    }
    prs_text_limits_set(lim);
  }
  lua_createtable(L, 0, 2);
  lua_pushinteger(L, (lua_Integer)lim.max_line);
  lua_setfield(L, -2, "max_line");
  lua_pushinteger(L, (lua_Integer)lim.max_size);
  lua_setfield(L, -2, "max_size");
  return 1;
}

const prs_lua_fn prs_lua_log_limits_fns[] = {
    {"read_limits", l_read_limits, "prs.log.read_limits([{max_line = bytes, max_size = bytes}]) -> {max_line, max_size}",
     "The limits of the text readers (prs.log.load, prs.profile.csv): the longest line (default 16 MiB = 16777216 "
     "bytes, at most 2^30) and the largest file (default 4 GiB = 4294967296 bytes) they read; past either the read "
     "stops with an error naming the limit, so no file (a FIFO of zeros, a runaway log) reads forever. Given a "
     "table, sets them for the rest of the session; returns the limits in force.\n"
     "  prs.log.read_limits{max_size = 16 * 2^30}   -- read a 16 GiB log"},
    {NULL, NULL, NULL, NULL}};
