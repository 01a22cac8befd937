/* complete.c — Tab.
 *
 * The word under the cursor is an identifier chain ("prs.mo", "m:inv",
 * "string.fo"); '.' and ':' are not word breaks, so readline hands us the
 * whole chain and we return whole chains. The chain before the last
 * separator is evaluated in protected mode (a failing __index must not
 * break the prompt); the candidates are then its string keys, the keys of
 * its metatable's __index tables, a "methods" table in the metatable (as
 * prs.model has), the metatable's own non-metamethod fields when __index is
 * a function (as prs.mat does), and for prs itself the Lua modules its lazy
 * __index would load (lua/prs/<name>.lua on package.path). After ':' only
 * functions are offered. The display shows the last component only. */
#include "prsh.h"

#include <ctype.h>
#include <lauxlib.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <readline/readline.h>

static lua_State *g_L;

static const char *const keywords[] = {"and",   "break", "do",    "else",   "elseif", "end",   "false",
                                       "for",   "function", "goto", "if",    "in",     "local", "nil",
                                       "not",   "or",    "repeat", "return", "then",   "true",  "until",
                                       "while", NULL};

static int is_ident(const char *s, size_t n) {
  if (!n || !(isalpha((unsigned char)s[0]) || s[0] == '_')) return 0;
  for (size_t i = 1; i < n; i++)
    if (!(isalnum((unsigned char)s[i]) || s[i] == '_')) return 0;
  return 1;
}

/* set[key] = true for string keys of table at t that start with partial;
 * functions only when fnonly */
static void add_keys(lua_State *L, int t, int set, const char *partial, int fnonly) {
  size_t pl = strlen(partial);
  lua_pushnil(L);
  while (lua_next(L, t)) {
    if (lua_type(L, -2) == LUA_TSTRING) {
      size_t kl;
      const char *k = lua_tolstring(L, -2, &kl);
      if (kl >= pl && !strncmp(k, partial, pl) && is_ident(k, kl) && strncmp(k, "__", 2) &&
          (!fnonly || lua_type(L, -1) == LUA_TFUNCTION)) {
        lua_pushvalue(L, -2);
        lua_pushboolean(L, 1);
        lua_rawset(L, set);
      }
    }
    lua_pop(L, 1);
  }
}

/* lua/prs/<name>.lua files on package.path, from prs.lua_modules() (the
 * list the lazy loader can load; one directory walk for help and Tab) */
static void add_modules(lua_State *L, int set, const char *partial) {
  size_t pl = strlen(partial);
  int top = lua_gettop(L);
  lua_getglobal(L, "prs");
  if (!lua_istable(L, -1) || lua_getfield(L, -1, "lua_modules") != LUA_TFUNCTION ||
      lua_pcall(L, 0, 1, 0) != LUA_OK || !lua_istable(L, -1)) {
    lua_settop(L, top);
    return;
  }
  lua_Integer n = luaL_len(L, -1);
  for (lua_Integer k = 1; k <= n; k++) {
    lua_rawgeti(L, -1, k);
    size_t el;
    const char *name = lua_tolstring(L, -1, &el);
    if (name && el >= pl && !strncmp(name, partial, pl) && is_ident(name, el)) {
      lua_pushboolean(L, 1);
      lua_rawset(L, set);
    } else {
      lua_pop(L, 1);
    }
  }
  lua_settop(L, top);
}

/* candidates of the value at v (absolute index) */
static void add_members(lua_State *L, int v, int set, const char *partial, int colon, int depth) {
  if (depth > 4) return;
  if (lua_type(L, v) == LUA_TTABLE) {
    add_keys(L, v, set, partial, colon);
    lua_getglobal(L, "prs");
    if (!colon && lua_rawequal(L, -1, v)) add_modules(L, set, partial);
    lua_pop(L, 1);
  }
  if (!lua_getmetatable(L, v)) return;
  int mt = lua_gettop(L);
  int idx = lua_getfield(L, mt, "__index");
  if (idx == LUA_TTABLE) add_members(L, lua_gettop(L), set, partial, colon, depth + 1);
  else if (idx == LUA_TFUNCTION && lua_type(L, v) != LUA_TTABLE) add_keys(L, mt, set, partial, colon);
  if (lua_getfield(L, mt, "methods") == LUA_TTABLE) {
    add_keys(L, lua_gettop(L), set, partial, colon);
    lua_pushnil(L); /* the methods table itself is not a field of the object */
    lua_setfield(L, set, "methods");
  }
  lua_settop(L, mt - 1);
}

/* [-0, +1] protected: text -> sorted array of full candidates */
static int collect(lua_State *L) {
  const char *text = luaL_checkstring(L, 1);
  lua_newtable(L);
  int set = lua_gettop(L);
  const char *sep = NULL;
  for (const char *c = text; *c; c++)
    if (*c == '.' || *c == ':') sep = c;
  const char *partial = sep ? sep + 1 : text;
  if (!sep) {
    lua_pushglobaltable(L);
    add_members(L, lua_gettop(L), set, partial, 0, 0);
    lua_pop(L, 1);
    size_t pl = strlen(partial);
    for (const char *const *k = keywords; *k; k++)
      if (!strncmp(*k, partial, pl)) {
        lua_pushboolean(L, 1);
        lua_setfield(L, set, *k);
      }
  } else {
    /* walk the chain: every component an identifier, ':' only last */
    lua_pushglobaltable(L);
    const char *p = text;
    while (p < sep + 1) {
      const char *e = p;
      while (e < sep && *e != '.' && *e != ':') e++;
      if (!is_ident(p, (size_t)(e - p))) return 0;
      if (e < sep && *e == ':') return 0;
      int t = lua_type(L, -1);
      if (t != LUA_TTABLE && t != LUA_TUSERDATA && t != LUA_TSTRING) return 0;
      lua_pushlstring(L, p, (size_t)(e - p));
      lua_gettable(L, -2);
      lua_remove(L, -2);
      p = e + 1;
    }
    add_members(L, lua_gettop(L), set, partial, *sep == ':', 0);
    lua_pop(L, 1);
  }
  lua_newtable(L);
  int n = 0;
  size_t plen = (size_t)(partial - text);
  lua_pushnil(L);
  while (lua_next(L, set)) {
    lua_pop(L, 1);
    lua_pushlstring(L, text, plen);
    lua_pushvalue(L, -2);
    lua_concat(L, 2);
    lua_rawseti(L, -3, ++n);
  }
  return 1;
}

char **prsh_complete_list(lua_State *L, const char *text) {
  int top = lua_gettop(L);
  lua_pushcfunction(L, collect);
  lua_pushstring(L, text);
  char **out = NULL;
  prsh_sigint_arm(1); /* an __index that loops must not freeze the prompt */
  int st = lua_pcall(L, 1, 1, 0);
  prsh_sigint_arm(0);
  if (st == LUA_OK && lua_istable(L, -1)) {
    lua_Integer n = luaL_len(L, -1);
    if (n > 0) {
      out = calloc((size_t)n + 1, sizeof *out);
      for (lua_Integer i = 0; out && i < n; i++) {
        lua_rawgeti(L, -1, i + 1);
        out[i] = strdup(lua_tostring(L, -1));
        lua_pop(L, 1);
      }
    }
  }
  lua_settop(L, top);
  return out;
}

/* readline glue */

static char **g_list;
static size_t g_pos;

static char *generator(const char *text, int state) {
  if (!state) {
    if (g_list) {
      for (size_t i = 0; g_list[i]; i++) free(g_list[i]);
      free(g_list);
    }
    g_list = prsh_complete_list(g_L, text);
    g_pos = 0;
  }
  if (!g_list || !g_list[g_pos]) return NULL;
  return strdup(g_list[g_pos++]);
}

static char **attempt(const char *text, int start, int end) {
  (void)start;
  (void)end;
  rl_attempted_completion_over = 1; /* never file names */
  rl_completion_append_character = '\0';
  return rl_completion_matches(text, generator);
}

static void display(char **matches, int n, int maxlen) {
  /* show the last component only: "model", not "prs.model" */
  (void)maxlen;
  int longest = 0;
  for (int i = 1; i <= n; i++) {
    char *m = matches[i], *s = strrchr(m, '.'), *c = strrchr(m, ':');
    char *tail = s > c ? s : c;
    if (tail) memmove(m, tail + 1, strlen(tail + 1) + 1);
    int l = (int)strlen(m);
    if (l > longest) longest = l;
  }
  rl_display_match_list(matches, n, longest);
  rl_forced_update_display();
}

void prsh_complete_install(lua_State *L) {
  g_L = L;
  rl_attempted_completion_function = attempt;
  rl_completion_display_matches_hook = display;
  rl_basic_word_break_characters = " \t\n\"\\'`@$><=;|&{}()[],+-*/%^~#";
  rl_completer_word_break_characters = rl_basic_word_break_characters;
}
