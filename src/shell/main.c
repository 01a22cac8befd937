/* main.c — prsh: the Lua 5.4 interpreter with the prs module preloaded.
 * Minimal runner (file, -e); the interactive shell replaces this. */
#include "prs_lua.h"

#include <lualib.h>
#include <stdio.h>
#include <string.h>

static int report(lua_State *L, int status) {
  if (status != LUA_OK) {
    const char *msg = lua_tostring(L, -1);
    fprintf(stderr, "prsh: %s\n", msg ? msg : "(error object is not a string)");
    lua_pop(L, 1);
  }
  return status;
}

static int traceback(lua_State *L) {
  const char *msg = lua_tostring(L, 1);
  luaL_traceback(L, L, msg ? msg : "(error object is not a string)", 1);
  return 1;
}

static int docall(lua_State *L, int nargs) {
  int base = lua_gettop(L) - nargs;
  lua_pushcfunction(L, traceback);
  lua_insert(L, base);
  int st = lua_pcall(L, nargs, 0, base);
  lua_remove(L, base);
  return st;
}

int main(int argc, char **argv) {
  lua_State *L = luaL_newstate();
  if (!L) return 1;
  luaL_openlibs(L);
  /* the Lua half of prs, from the source tree */
  lua_getglobal(L, "package");
  lua_pushfstring(L, "%s/?.lua;%s/?/init.lua;", PRSH_LUA_DIR, PRSH_LUA_DIR);
  lua_getfield(L, -2, "path");
  lua_concat(L, 2);
  lua_setfield(L, -2, "path");
  lua_pop(L, 1);
  luaopen_prs(L);
  lua_pop(L, 1);
  int rc = 0;
  for (int i = 1; i < argc && !rc; i++) {
    if (!strcmp(argv[i], "-e") && i + 1 < argc) {
      if (report(L, luaL_loadbuffer(L, argv[i + 1], strlen(argv[i + 1]), "=(command line)") || docall(L, 0))) rc = 1;
      i++;
    } else {
      if (report(L, luaL_loadfile(L, argv[i]) || docall(L, 0))) rc = 1;
      break;
    }
  }
  lua_close(L);
  return rc;
}
