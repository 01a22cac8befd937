/* paths.c — where prsh's Lua library (lua/prs/<name>.lua) is.
 *
 * Decided at run time from the executable's own location, so that one
 * binary works both where it was built and after `cmake --install` to any
 * prefix: a binary still in its build directory uses the source tree's lua/;
 * otherwise <exe>/../share/prsh/lua (relocatable install), then the
 * configured install directory, then the source tree. PRSH_LUA_DIR (unless
 * -E) overrides all of them, for working on the library with an installed
 * binary. LUA_PATH keeps working as in lua. */
#include "prsh.h"

#include <lauxlib.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#ifndef PRSH_LUA_SRC_DIR
#define PRSH_LUA_SRC_DIR ""
#endif
#ifndef PRSH_LUA_INSTALL_DIR
#define PRSH_LUA_INSTALL_DIR ""
#endif
#ifndef PRSH_BUILD_BIN_DIR
#define PRSH_BUILD_BIN_DIR ""
#endif

static char g_dir[PATH_MAX];

static int has_prs_dir(const char *dir) {
  char p[PATH_MAX];
  struct stat st;
  if (!*dir || snprintf(p, sizeof p, "%s/prs", dir) >= (int)sizeof p) return 0;
  return stat(p, &st) == 0 && S_ISDIR(st.st_mode);
}

static int same_dir(const char *a, const char *b) {
  char ra[PATH_MAX], rb[PATH_MAX];
  return *a && *b && realpath(a, ra) && realpath(b, rb) && !strcmp(ra, rb);
}

static int pick(const char *dir) {
  if (!has_prs_dir(dir)) return 0;
  char r[PATH_MAX];
  snprintf(g_dir, sizeof g_dir, "%s", realpath(dir, r) ? r : dir);
  return 1;
}

static int find_dir(int noenv) {
  const char *env = noenv ? NULL : getenv("PRSH_LUA_DIR");
  if (env && *env) {
    snprintf(g_dir, sizeof g_dir, "%s", env);
    return 1;
  }
  char exe[PATH_MAX];
  ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
  if (n > 0) {
    exe[n] = 0;
    char *slash = strrchr(exe, '/');
    if (slash) *slash = 0;
    if (same_dir(exe, PRSH_BUILD_BIN_DIR) && pick(PRSH_LUA_SRC_DIR)) return 1;
    char rel[PATH_MAX];
    if (snprintf(rel, sizeof rel, "%s/../share/prsh/lua", exe) < (int)sizeof rel && pick(rel)) return 1;
  }
  return pick(PRSH_LUA_INSTALL_DIR) || pick(PRSH_LUA_SRC_DIR);
}

const char *prsh_set_paths(lua_State *L, int noenv) {
  if (!find_dir(noenv)) return NULL;
  lua_getglobal(L, "package");
  lua_pushfstring(L, "%s/?.lua;%s/?/init.lua;", g_dir, g_dir);
  lua_getfield(L, -2, "path");
  lua_concat(L, 2);
  lua_setfield(L, -2, "path");
  lua_pop(L, 1);
  return g_dir;
}
