/* repl.c — the prompt: read, evaluate, print, loop.
 *
 * As lua.c 5.4: a line is first tried as `return <line>` so expressions
 * print their values; an incomplete chunk (the syntax error ends at <eof>)
 * continues on a ">>" prompt. Unlike lua.c, the `return` form is retried on
 * every continuation, so a table constructor spread over lines prints too.
 * Values are shown by prs.pretty (lua/prs/pretty.lua), with a plain
 * tostring fallback so the prompt works even without the Lua library. No
 * error ends the loop: only Ctrl-D (end of input) or os.exit(). */
#include "prs_interrupt.h"
#include "prsh.h"

#include <lauxlib.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define EOFMARK "<eof>"

void prsh_print_version(void) {
  printf("prsh %s  (%s)  help() for the API, Tab completes, Ctrl-D exits\n", PRSH_VERSION, LUA_RELEASE);
  fflush(stdout);
}

/* _PROMPT / _PROMPT2 as in lua.c; copied, since a number converted by
 * lua_tostring would be a string nobody keeps alive */
static const char *prompt(lua_State *L, int first) {
  static char buf[256];
  lua_getglobal(L, first ? "_PROMPT" : "_PROMPT2");
  const char *p = lua_tostring(L, -1);
  snprintf(buf, sizeof buf, "%s", p ? p : first ? "> " : ">> ");
  lua_pop(L, 1);
  return buf;
}

static int incomplete(lua_State *L, int status) {
  if (status != LUA_ERRSYNTAX) return 0;
  size_t lmsg;
  const char *msg = lua_tolstring(L, -1, &lmsg);
  size_t lmark = sizeof(EOFMARK) - 1;
  return lmsg >= lmark && !strcmp(msg + lmsg - lmark, EOFMARK);
}

/* compiles `return <buf>`, else <buf>; leaves the function or the error.
 * *more is set when either form stops at <eof>: "{1," is incomplete only
 * as an expression, "x =" only as a statement. */
static int compile(lua_State *L, const char *buf, size_t len, int *more) {
  const char *b = buf;
  if (*b == '=') b++, len--; /* Lua 5.1's "=expr" still works */
  lua_pushfstring(L, "return %s", b);
  int st = luaL_loadbuffer(L, lua_tostring(L, -1), strlen(lua_tostring(L, -1)), "=stdin");
  lua_remove(L, -2);
  if (st == LUA_OK) {
    *more = 0;
    return st;
  }
  int ret_more = incomplete(L, st);
  lua_pop(L, 1);
  st = luaL_loadbuffer(L, b, len, "=stdin");
  *more = st != LUA_OK && (ret_more || incomplete(L, st));
  return st;
}

/* 1 = a chunk (or its error) is on the stack, 0 = end of input, -1 = cancelled */
static int read_chunk(lua_State *L, int *status) {
  char *line;
  int r = prsh_input_read(prompt(L, 1), &line);
  if (r != PRSH_IN_LINE) return r == PRSH_IN_EOF ? 0 : -1;
  prsh_input_history(line);
  luaL_Buffer b;
  lua_pushstring(L, line);
  free(line);
  for (;;) {
    size_t len;
    const char *buf = lua_tolstring(L, -1, &len);
    int more;
    *status = compile(L, buf, len, &more);
    if (!more) {
      lua_remove(L, -2); /* the source */
      return 1;
    }
    lua_pop(L, 1);
    r = prsh_input_read(prompt(L, 0), &line);
    if (r == PRSH_IN_INTR) {
      lua_pop(L, 1);
      return -1;
    }
    if (r == PRSH_IN_EOF) { /* report the incomplete chunk as lua does */
      buf = lua_tolstring(L, -1, &len);
      *status = luaL_loadbuffer(L, buf, len, "=stdin");
      lua_remove(L, -2);
      return 1;
    }
    prsh_input_history(line);
    luaL_buffinit(L, &b);
    lua_pushvalue(L, -2);
    luaL_addvalue(&b);
    luaL_addchar(&b, '\n');
    luaL_addstring(&b, line);
    free(line);
    luaL_pushresult(&b);
    lua_remove(L, -2);
  }
}

/* [-n, +0] protected, Ctrl-C armed: a __tostring that loops or fails must
 * not take the prompt down. prs.pretty.repl when it loads, else tostring. */
static int print_values(lua_State *L) {
  int n = lua_gettop(L);
  const char *s = NULL;
  size_t l = 0;
  lua_getglobal(L, "prs");
  if (lua_istable(L, -1)) {
    luaL_loadstring(L, "local p = ... ; p = p.pretty ; return p and p.repl");
    lua_insert(L, -2);
    if (lua_pcall(L, 1, 1, 0) == LUA_OK && lua_isfunction(L, -1)) {
      for (int i = 1; i <= n; i++) lua_pushvalue(L, i);
      lua_call(L, n, 1); /* its errors are this function's */
      s = lua_tolstring(L, -1, &l);
    }
  }
  if (!s) {
    luaL_Buffer b;
    luaL_buffinit(L, &b);
    for (int i = 1; i <= n; i++) {
      luaL_tolstring(L, i, NULL);
      luaL_addvalue(&b);
      if (i < n) luaL_addchar(&b, '\t');
    }
    luaL_pushresult(&b);
    s = lua_tolstring(L, -1, &l);
  }
  fwrite(s, 1, l, stdout);
  if (!l || s[l - 1] != '\n') fputc('\n', stdout);
  fflush(stdout);
  return 0;
}

static void print_results(lua_State *L, int n) {
  int base = lua_gettop(L) - n + 1;
  lua_pushcfunction(L, print_values);
  lua_insert(L, base);
  prsh_sigint_arm(1);
  int st = lua_pcall(L, n, 0, 0);
  prsh_sigint_arm(0);
  if (st != LUA_OK) {
    const char *msg = lua_tostring(L, -1);
    fprintf(stderr, "prsh: cannot print the result: %s\n", msg ? msg : "(error object is not a string)");
    fflush(stderr);
  }
  lua_settop(L, base - 1);
}

void prsh_repl(lua_State *L) {
  prsh_input_open(L, isatty(0));
  for (;;) {
    int status = LUA_OK;
    int top = lua_gettop(L);
    int r = read_chunk(L, &status);
    if (r == 0) break;
    if (r < 0) continue; /* Ctrl-C at the prompt: start over */
    prsh_sigint_stopped();
    if (status == LUA_OK) status = prsh_docall(L, 0, LUA_MULTRET);
    if (status == LUA_OK) {
      int n = lua_gettop(L) - top;
      if (n > 0) print_results(L, n);
    } else {
      if (prsh_sigint_stopped() && isatty(0)) fputc('\n', stderr); /* after the terminal's ^C */
      prsh_report(L, status, 1);
    }
    lua_settop(L, top);
    if (prsh_terminating()) break; /* SIGTERM/SIGHUP/SIGQUIT: the chunk unwound, the state closes next */
  }
  prsh_input_close();
  if (isatty(0)) fputc('\n', stdout);
  fflush(stdout);
}
