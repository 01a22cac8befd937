/* cli.c — the command line, as lua.c has it, and running chunks.
 *
 *   prsh [options] [script [args]]
 *     -e stat  run stat          -l mod   require mod (-l g=mod: as global g)
 *     -i       prompt after       -v       version       -h  help
 *     -E       ignore PRSH_INIT, ~/.prshrc, PRSH_LUA_DIR and LUA_PATH/LUA_CPATH
 *     -W       warnings on        --       stop options  -   script from stdin
 *
 * Exit status: 0 success, 1 a Lua error (message and traceback on stderr), 2
 * a usage error. Start-up order: PRSH_INIT (code, or @file), ~/.prshrc, then
 * -e/-l/-W in order, the script, and the prompt (with -i, or with no script
 * on a terminal); with no script and a non-terminal stdin, stdin is the
 * script, so nothing ever waits on a prompt nobody sees. An error in a
 * start-up file is reported; a script then stops (status 1) but a prompt
 * still opens, so a broken ~/.prshrc never locks you out. */
#include "prs_interrupt.h"
#include "prs_lua.h"
#include "prs_model.h"
#include "prsh.h"

#include <lauxlib.h>
#include <lualib.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static const char *progname = "prsh";

static void usage(FILE *f) {
  fprintf(f,
          "usage: %s [options] [script [args]]\n"
          "  -e stat   execute string 'stat'\n"
          "  -i        enter the prompt after running 'script'\n"
          "  -l mod    require library 'mod' into global 'mod' (-l g=mod: into global 'g')\n"
          "  -v        show version information\n"
          "  -E        ignore PRSH_INIT, ~/.prshrc, PRSH_LUA_DIR, LUA_PATH and LUA_CPATH\n"
          "  -W        turn warnings on\n"
          "  -h        show this help\n"
          "  --        stop handling options\n"
          "  -         run stdin as the script and stop handling options\n"
          "With no script: the prompt on a terminal, else stdin is run. Exit status: 0 ok, 1 Lua error, 2 usage.\n",
          progname);
}

/* ---- running chunks ---- */

static int msghandler(lua_State *L) {
  const char *msg = lua_tostring(L, 1);
  if (!msg) {
    if (luaL_callmeta(L, 1, "__tostring") && lua_type(L, -1) == LUA_TSTRING) return 1;
    msg = lua_pushfstring(L, "(error object is a %s value)", luaL_typename(L, 1));
  }
  luaL_traceback(L, L, msg, 1);
  return 1;
}

int prsh_docall(lua_State *L, int nargs, int nres) {
  int base = lua_gettop(L) - nargs;
  lua_pushcfunction(L, msghandler);
  lua_insert(L, base);
  prsh_sigint_arm(1);
  int st = lua_pcall(L, nargs, nres, base);
  prsh_sigint_arm(0);
  lua_remove(L, base);
  prs_interrupt_settle(); /* the rig's after-Ctrl-C work, once unwound */
  return st;
}

/* At the prompt the traceback is cut to the frames that say something: no
 * REPL frames, nothing at all for an error in the typed line itself. */
static void print_short(const char *msg) {
  const char *tb = strstr(msg, "\nstack traceback:\n");
  if (!tb) {
    fprintf(stderr, "%s\n", msg);
    return;
  }
  fprintf(stderr, "%.*s\n", (int)(tb - msg), msg);
  const char *p = tb + strlen("\nstack traceback:\n");
  const char *frames[12];
  int lens[12], n = 0, more = 0, useful = 0;
  while (*p) {
    const char *e = strchr(p, '\n');
    int l = e ? (int)(e - p) : (int)strlen(p);
    const char *f = p;
    while (*f == '\t' || *f == ' ') f++, l--;
    /* a frame worth showing is a Lua function's: C frames and the typed
     * line itself only repeat what the message says */
    int repl = !strncmp(f, "[C]:", 4) || (l >= 13 && !strncmp(f + l - 13, "in main chunk", 13)) ||
               !strncmp(f, "(...tail calls...)", 18);
    if (!repl) useful = 1;
    if (n < 12) {
      frames[n] = f;
      lens[n++] = l;
    } else {
      more++;
    }
    p = e ? e + 1 : p + strlen(p);
  }
  if (!useful) return;
  fprintf(stderr, "stack traceback:\n");
  for (int i = 0; i < n; i++) {
    if (!strncmp(frames[i], "[C]: in ?", 9) || !strncmp(frames[i], "(...tail calls...)", 18)) continue;
    fprintf(stderr, "  %.*s\n", lens[i], frames[i]);
  }
  if (more) fprintf(stderr, "  ... (%d more)\n", more);
}

int prsh_report(lua_State *L, int status, int at_prompt) {
  if (status == LUA_OK) return status;
  const char *msg = lua_tostring(L, -1);
  if (!msg) msg = "(error object is not a string)";
  if (at_prompt) print_short(msg);
  else fprintf(stderr, "%s: %s\n", progname, msg);
  fflush(stderr);
  lua_pop(L, 1);
  return status;
}

static int dochunk(lua_State *L, int status) {
  if (status == LUA_OK) status = prsh_docall(L, 0, 0);
  return prsh_report(L, status, 0);
}

static int dostring(lua_State *L, const char *s, const char *name) {
  return dochunk(L, luaL_loadbuffer(L, s, strlen(s), name));
}

static int dofile(lua_State *L, const char *name) { return dochunk(L, luaL_loadfile(L, name)); }

/* ---- the command line ---- */

enum { HAS_ERROR = 1, HAS_I = 2, HAS_V = 4, HAS_E = 8, HAS_BIGE = 16, HAS_H = 32 };

/* lua.c's rules; returns the index of the script (argc when none) */
static int collectargs(char **argv, int argc, int *first, int *flags) {
  *flags = 0;
  for (int i = 1; i < argc; i++) {
    *first = i;
    const char *a = argv[i];
    if (a[0] != '-') return i;
    switch (a[1]) {
    case '-':
      if (!strcmp(a, "--help")) {
        *flags |= HAS_H;
        break;
      }
      if (a[2]) return *flags |= HAS_ERROR, i;
      *first = i + 1;
      return i + 1;
    case '\0': return i;
    case 'E':
      if (a[2]) return *flags |= HAS_ERROR, i;
      *flags |= HAS_BIGE;
      break;
    case 'W':
      if (a[2]) return *flags |= HAS_ERROR, i;
      break;
    case 'i':
      if (a[2]) return *flags |= HAS_ERROR, i;
      *flags |= HAS_I;
      break;
    case 'v':
      if (a[2]) return *flags |= HAS_ERROR, i;
      *flags |= HAS_V;
      break;
    case 'h':
      if (a[2]) return *flags |= HAS_ERROR, i;
      *flags |= HAS_H;
      break;
    case 'e':
      *flags |= HAS_E;
      /* fall through */
    case 'l':
      if (!a[2]) {
        i++;
        if (i >= argc || (a[1] == 'l' && argv[i][0] == '-')) return *flags |= HAS_ERROR, *first = i - 1, i - 1;
      }
      break;
    default: return *flags |= HAS_ERROR, i;
    }
  }
  *first = argc;
  return argc;
}

static void argtable(lua_State *L, char **argv, int argc, int script) {
  if (script == argc) script = 0; /* no script: arg[0] is the program */
  lua_createtable(L, argc - script - 1 > 0 ? argc - script - 1 : 0, script + 1);
  for (int i = 0; i < argc; i++) {
    lua_pushstring(L, argv[i]);
    lua_rawseti(L, -2, i - script);
  }
  lua_setglobal(L, "arg");
}

static int dolibrary(lua_State *L, const char *spec) {
  const char *eq = strchr(spec, '=');
  const char *mod = eq ? eq + 1 : spec;
  lua_getglobal(L, "require");
  lua_pushstring(L, mod);
  int st = prsh_docall(L, 1, 1);
  if (st == LUA_OK) {
    if (eq) lua_pushlstring(L, spec, (size_t)(eq - spec));
    else lua_pushstring(L, mod);
    lua_insert(L, -2);
    lua_setglobal(L, lua_tostring(L, -2));
    lua_pop(L, 1);
  }
  return prsh_report(L, st, 0);
}

/* -e, -l, -W in order, up to the script */
static int runargs(lua_State *L, char **argv, int n) {
  for (int i = 1; i < n; i++) {
    const char *a = argv[i];
    if (a[0] != '-') continue;
    int opt = a[1];
    if (opt == 'W') {
      lua_warning(L, "@on", 0);
      continue;
    }
    if (opt != 'e' && opt != 'l') continue;
    const char *extra = a[2] ? a + 2 : argv[++i];
    int st = opt == 'e' ? dostring(L, extra, "=(command line)") : dolibrary(L, extra);
    if (st != LUA_OK) return 0;
  }
  return 1;
}

static int pushargs(lua_State *L) {
  if (lua_getglobal(L, "arg") != LUA_TTABLE) luaL_error(L, "'arg' is not a table");
  int n = (int)luaL_len(L, -1);
  luaL_checkstack(L, n + 3, "too many arguments to script");
  for (int i = 1; i <= n; i++) lua_rawgeti(L, -i, i);
  lua_remove(L, -n - 1);
  return n;
}

static int runscript(lua_State *L, char **argv, int script) {
  const char *fname = argv[script];
  if (!strcmp(fname, "-") && strcmp(argv[script - 1], "--")) fname = NULL; /* stdin */
  int st = luaL_loadfile(L, fname);
  if (st == LUA_OK) {
    int n = pushargs(L);
    st = prsh_docall(L, n, LUA_MULTRET);
  }
  return prsh_report(L, st, 0);
}

/* os.exit closes the Lua state by default in prsh (Lua's default is not
 * to), so open rigs are stopped, disabled and their logs written by their
 * __gc, and the interrupt registry's handlers run first with the reason
 * "os.exit": a script that exits mid-experiment stops the machine. */
static int l_exit(lua_State *L) {
  int close = lua_isnoneornil(L, 2) ? 1 : lua_toboolean(L, 2);
  prs_interrupt_terminate(PRS_INTERRUPT_EXIT);
  prs_interrupt_settle();
  lua_settop(L, 1);
  lua_pushboolean(L, close);
  lua_pushvalue(L, lua_upvalueindex(1));
  lua_insert(L, 1);
  lua_call(L, 2, 0);
  return 0;
}

static void wrap_exit(lua_State *L) {
  if (lua_getglobal(L, "os") != LUA_TTABLE) {
    lua_pop(L, 1);
    return;
  }
  lua_getfield(L, -1, "exit");
  lua_pushcclosure(L, l_exit, 1);
  lua_setfield(L, -2, "exit");
  lua_pop(L, 1);
}

/* help(...) forwards to prs.help (lua/prs/help.lua), loaded on first use */
static int l_help(lua_State *L) {
  int n = lua_gettop(L);
  lua_getglobal(L, "prs");
  if (lua_istable(L, -1)) lua_getfield(L, -1, "help");
  else lua_pushnil(L);
  if (lua_isnil(L, -1)) return luaL_error(L, "help: prs.help is not available (lua/prs/help.lua not found on package.path)");
  lua_insert(L, 1);
  lua_settop(L, n + 1);
  lua_call(L, n, LUA_MULTRET);
  return lua_gettop(L);
}

static int startup(lua_State *L) {
  const char *init = getenv("PRSH_INIT");
  if (init && *init) {
    if (init[0] == '@') {
      if (dofile(L, init + 1) != LUA_OK) return 0;
    } else if (dostring(L, init, "=PRSH_INIT") != LUA_OK) {
      return 0;
    }
  }
  const char *home = getenv("HOME");
  if (home && *home) {
    char rc[4096];
    snprintf(rc, sizeof rc, "%s/.prshrc", home);
    if (access(rc, F_OK) == 0 && dofile(L, rc) != LUA_OK) return 0;
  }
  return 1;
}

static int pmain(lua_State *L) {
  int argc = (int)lua_tointeger(L, 1);
  char **argv = lua_touserdata(L, 2);
  int first, flags;
  int script = collectargs(argv, argc, &first, &flags);
  if (flags & HAS_ERROR) {
    const char *bad = first < argc ? argv[first] : "";
    if (bad[0] == '-' && (bad[1] == 'e' || bad[1] == 'l') && !bad[2])
      fprintf(stderr, "%s: '%s' needs an argument\n", progname, bad);
    else
      fprintf(stderr, "%s: unrecognized option '%s'\n", progname, bad);
    usage(stderr);
    return lua_pushinteger(L, PRSH_EXIT_USAGE), 1;
  }
  if (flags & HAS_H) {
    usage(stdout);
    return lua_pushinteger(L, PRSH_EXIT_OK), 1;
  }
  int noenv = (flags & HAS_BIGE) != 0;
  if (noenv) {
    lua_pushboolean(L, 1);
    lua_setfield(L, LUA_REGISTRYINDEX, "LUA_NOENV");
  }
  luaL_openlibs(L);
  wrap_exit(L);
  argtable(L, argv, argc, script);
  lua_gc(L, LUA_GCRESTART);
  lua_gc(L, LUA_GCGEN, 0, 0);
  const char *dir = prsh_set_paths(L, noenv);
  luaopen_prs(L);
  lua_pop(L, 1);
  lua_pushcfunction(L, l_help);
  prs_lua_doc_value(L, -1, "help", "help([f | value | \"name\"])",
                    "Documentation at the prompt. help() lists the API; help(prs.model), help(m.ik), help(m) or "
                    "help \"ik\" print the signature, units and an example; help \"word\" searches the docs.\n"
                    "  help(prs.model); help \"fk\"");
  lua_setglobal(L, "help");
  prsh_sigint_install(L);

  int interactive = (flags & HAS_I) || (script == argc && !(flags & (HAS_E | HAS_V)) && isatty(0));
  if (flags & HAS_V) {
    printf("prsh %s (model %s), %s\n", PRSH_VERSION, prs_version(), LUA_RELEASE);
    fflush(stdout);
  }
  if (!dir && interactive)
    fprintf(stderr, "%s: warning: prsh's Lua library (lua/prs) was not found; help() and prs.<module> will not work\n",
            progname);
  if (!noenv && !startup(L) && !interactive) return lua_pushinteger(L, PRSH_EXIT_ERROR), 1;
  if (!runargs(L, argv, script)) return lua_pushinteger(L, PRSH_EXIT_ERROR), 1;
  if (script < argc && runscript(L, argv, script) != LUA_OK) return lua_pushinteger(L, PRSH_EXIT_ERROR), 1;
  if (prsh_terminating()) return lua_pushinteger(L, PRSH_EXIT_ERROR), 1;
  if (flags & HAS_I) {
    if (isatty(0)) prsh_print_version();
    prsh_repl(L);
  } else if (script == argc && !(flags & (HAS_E | HAS_V))) {
    if (isatty(0)) {
      prsh_print_version();
      prsh_repl(L);
    } else if (dofile(L, NULL) != LUA_OK) {
      return lua_pushinteger(L, PRSH_EXIT_ERROR), 1;
    }
  }
  return lua_pushinteger(L, PRSH_EXIT_OK), 1;
}

/* The whole program runs protected, as in lua.c, so even a memory error
 * while setting up is a message and status 1, not an abort. */
int prsh_main(lua_State *L, int argc, char **argv) {
  lua_gc(L, LUA_GCSTOP);
  lua_pushcfunction(L, pmain);
  lua_pushinteger(L, argc);
  lua_pushlightuserdata(L, argv);
  int st = lua_pcall(L, 2, 1, 0);
  if (st != LUA_OK) {
    const char *msg = lua_tostring(L, -1);
    fprintf(stderr, "%s: %s\n", progname, msg ? msg : "(error object is not a string)");
    return PRSH_EXIT_ERROR;
  }
  return (int)lua_tointeger(L, -1);
}
