/* test_runner.c — prsh as a script runner, against lua.c's documented
 * conventions (the lua(1) man page and the reference manual §7): arg and
 * ..., option order, stdin, exit codes 0 / 1 (Lua error, message and
 * traceback on stderr) / 2 (usage), PRSH_INIT and ~/.prshrc, and Ctrl-C
 * (SIGINT) ending a script with status 1 rather than killing it.
 * usage: test_runner <path to prsh> */
#include "../check.h"
#include "proc.h"

static char *prsh;
static char home[PROC_HOME_MAX], envhome[PROC_HOME_MAX + 8];
static proc_result r;

#define RUN_PRSH(in, ...)                                  \
  do {                                                     \
    char *argv_[] = {prsh, __VA_ARGS__, NULL};             \
    char *env_[] = {envhome, NULL};                        \
    proc_run(&r, argv_, env_, in, NULL);                   \
  } while (0)

static char script[300];

static void test_args(void) {
  write_file(script, "print('n', #arg, select('#', ...), arg[0] == (...) and 'bad' or 'ok')\n"
                     "print('a', arg[0]:match('[^/]*$'), arg[1], arg[2], (...), select(2, ...))\n"
                     "print('neg', arg[-1] == arg[-1] and arg[-1]:match('[^/]*$'))\n");
  RUN_PRSH(NULL, script, "x y", "z");
  CHECK(r.status == 0, "status %d, stderr %s", r.status, r.err);
  CHECK(strstr(r.out, "n\t2\t2\tok\n") != NULL, "out: %s", r.out);
  CHECK(strstr(r.out, "a\targs.lua\tx y\tz\tx y\tz\n") != NULL, "out: %s", r.out);
  CHECK(strstr(r.out, "neg\tprsh\n") != NULL, "arg[-1] should be the interpreter: %s", r.out);
  /* options before the script get negative indices, -- ends options */
  RUN_PRSH(NULL, "-e", "x=1", "--", script, "-e");
  CHECK(r.status == 0 && strstr(r.out, "a\targs.lua\t-e\tnil\t-e\n") != NULL, "-- then -e as argument: %d %s %s",
        r.status, r.out, r.err);
}

static void test_exit_codes(void) {
  RUN_PRSH(NULL, "-e", "x = 1");
  CHECK(r.status == 0, "ok chunk: %d", r.status);
  RUN_PRSH(NULL, "-e", "local function f() error('boom here') end f()");
  CHECK(r.status == 1, "error: %d", r.status);
  CHECK(strstr(r.err, "boom here") && strstr(r.err, "stack traceback:") && strstr(r.err, "in local 'f'"),
        "message and traceback on stderr: %s", r.err);
  CHECK(r.out[0] == 0, "nothing on stdout: %s", r.out);
  RUN_PRSH(NULL, "-e", "error({})");
  CHECK(r.status == 1 && strstr(r.err, "error object is a table value"), "%d %s", r.status, r.err);
  RUN_PRSH(NULL, "-e", "x = = 1");
  CHECK(r.status == 1 && strstr(r.err, "unexpected symbol"), "syntax error: %d %s", r.status, r.err);
  RUN_PRSH(NULL, "/nonexistent/x.lua");
  CHECK(r.status == 1 && strstr(r.err, "cannot open /nonexistent/x.lua"), "missing file: %d %s", r.status, r.err);
  RUN_PRSH(NULL, "-e", "os.exit(7)");
  CHECK(r.status == 7, "os.exit(7): %d", r.status);
  RUN_PRSH(NULL, "-x");
  CHECK(r.status == 2 && strstr(r.err, "unrecognized option '-x'") && strstr(r.err, "usage:"), "bad option: %d %s",
        r.status, r.err);
  RUN_PRSH(NULL, "-e");
  CHECK(r.status == 2 && strstr(r.err, "'-e' needs an argument"), "-e without argument: %d %s", r.status, r.err);
  RUN_PRSH(NULL, "-l");
  CHECK(r.status == 2, "-l without argument: %d", r.status);
  RUN_PRSH(NULL, "-ix");
  CHECK(r.status == 2, "-ix: %d", r.status);
  RUN_PRSH(NULL, "-h");
  CHECK(r.status == 0 && strstr(r.out, "usage: prsh") && strstr(r.out, "-E"), "-h: %d %s", r.status, r.out);
  RUN_PRSH(NULL, "-v");
  CHECK(r.status == 0 && strstr(r.out, "prsh ") && strstr(r.out, "Lua 5.4"), "-v: %d %s", r.status, r.out);
}

static void test_stdin(void) {
  RUN_PRSH("print('from stdin', ...)\n", "-", "a", "b");
  CHECK(r.status == 0 && strstr(r.out, "from stdin\ta\tb\n"), "prsh - a b: %d %s %s", r.status, r.out, r.err);
  {
    char *argv_[] = {prsh, NULL};
    char *env_[] = {envhome, NULL};
    proc_run(&r, argv_, env_, "io.write(6*7, '\\n')\n", NULL);
  }
  CHECK(r.status == 0 && !strcmp(r.out, "42\n"), "piped stdin runs as a script, no prompt: %d [%s] %s", r.status,
        r.out, r.err);
  {
    char *argv_[] = {prsh, NULL};
    char *env_[] = {envhome, NULL};
    proc_run(&r, argv_, env_, NULL, NULL); /* /dev/null: must not wait for a prompt */
  }
  CHECK(r.status == 0 && r.out[0] == 0, "empty stdin: %d %s", r.status, r.out);
  RUN_PRSH("error('from pipe')\n", "-");
  CHECK(r.status == 1 && strstr(r.err, "stdin:1: from pipe"), "error from stdin: %d %s", r.status, r.err);
  /* the shebang line of an executable script is skipped */
  write_file(script, "#!/usr/bin/env prsh\nprint('shebang ok')\n");
  RUN_PRSH(NULL, script);
  CHECK(r.status == 0 && strstr(r.out, "shebang ok"), "%d %s %s", r.status, r.out, r.err);
}

static void test_e_l_i(void) {
  RUN_PRSH(NULL, "-e", "x = 20", "-e", "print(x + 22)");
  CHECK(r.status == 0 && !strcmp(r.out, "42\n"), "-e in order: %s %s", r.out, r.err);
  RUN_PRSH(NULL, "-eprint(1)");
  CHECK(r.status == 0 && !strcmp(r.out, "1\n"), "-e attached: %s", r.out);
  RUN_PRSH(NULL, "-l", "pp=prs.pretty", "-e", "print(pp.format{b = 2, a = 1})");
  CHECK(r.status == 0 && strstr(r.out, "{a = 1, b = 2}"), "-l g=mod: %d %s %s", r.status, r.out, r.err);
  RUN_PRSH(NULL, "-l", "string", "-e", "print(string == require 'string')");
  CHECK(r.status == 0 && strstr(r.out, "true"), "-l mod: %s %s", r.out, r.err);
  RUN_PRSH(NULL, "-l", "no_such_module_x");
  CHECK(r.status == 1 && strstr(r.err, "module 'no_such_module_x' not found"), "-l missing: %d %s", r.status, r.err);
  /* -e before a failing -e stops there */
  RUN_PRSH(NULL, "-e", "error('first')", "-e", "print('second')");
  CHECK(r.status == 1 && !strstr(r.out, "second"), "stops at the first error: %s", r.out);
  /* -i: the prompt after the script, reading the (non-terminal) stdin */
  write_file(script, "y = 5\n");
  RUN_PRSH("y * 2\nerror('at prompt')\ny + 1\n", "-i", script);
  CHECK(r.status == 0, "-i status %d %s", r.status, r.err);
  CHECK(strstr(r.out, "10\n") && strstr(r.out, "6\n"), "-i evaluates lines after the script: [%s]", r.out);
  CHECK(strstr(r.err, "at prompt"), "an error at the prompt is reported and the loop goes on: %s", r.err);
  CHECK(!strstr(r.out, "> "), "no prompt is printed for a non-terminal: [%s]", r.out);
}

static void test_init(void) {
  char rc[300], initf[300], e1[300], e2[400];
  snprintf(rc, sizeof rc, "%s/.prshrc", home);
  snprintf(initf, sizeof initf, "%s/init.lua", home);
  write_file(rc, "order = (order or '') .. 'rc'\n");
  write_file(initf, "order = 'file'\n");
  char *argv_[] = {prsh, "-e", "print(order)", NULL};
  char *argvE[] = {prsh, "-E", "-e", "print(order)", NULL};
  snprintf(e1, sizeof e1, "PRSH_INIT=order = 'init,'");
  char *env1[] = {envhome, e1, NULL};
  proc_run(&r, argv_, env1, NULL, NULL);
  CHECK(r.status == 0 && !strcmp(r.out, "init,rc\n"), "PRSH_INIT then ~/.prshrc: [%s] %s", r.out, r.err);
  snprintf(e2, sizeof e2, "PRSH_INIT=@%s", initf);
  char *env2[] = {envhome, e2, NULL};
  proc_run(&r, argv_, env2, NULL, NULL);
  CHECK(r.status == 0 && !strcmp(r.out, "filerc\n"), "PRSH_INIT=@file: [%s] %s", r.out, r.err);
  proc_run(&r, argvE, env1, NULL, NULL);
  CHECK(r.status == 0 && !strcmp(r.out, "nil\n"), "-E ignores both: [%s] %s", r.out, r.err);
  char e3[] = "PRSH_INIT=error('bad init')";
  char *env3[] = {envhome, e3, NULL};
  proc_run(&r, argv_, env3, NULL, NULL);
  CHECK(r.status == 1 && strstr(r.err, "PRSH_INIT:1: bad init") && !strstr(r.out, "rc"),
        "an error in PRSH_INIT stops a script: %d %s", r.status, r.err);
  write_file(rc, "error('bad rc')\n");
  RUN_PRSH(NULL, "-e", "print('ran')");
  CHECK(r.status == 1 && strstr(r.err, ".prshrc:1: bad rc") && !strstr(r.out, "ran"), "bad ~/.prshrc: %d %s",
        r.status, r.err);
  /* ...but the prompt still opens after it */
  RUN_PRSH("print('prompt ok')\n", "-i");
  CHECK(r.status == 0 && strstr(r.out, "prompt ok") && strstr(r.err, "bad rc"), "-i after a bad rc: %d %s %s",
        r.status, r.out, r.err);
  unlink(rc);
}

static void test_sigint(void) {
  /* SIGINT while a script runs: "interrupted" error, status 1, not a kill */
  char *argv_[] = {prsh, "-e", "io.write('ready\\n') io.stdout:flush() while true do end", NULL};
  char *env_[] = {envhome, NULL};
  proc_run(&r, argv_, env_, NULL, "ready");
  CHECK(r.status == 1, "status %d (128+2 = killed by SIGINT)", r.status);
  CHECK(strstr(r.err, "interrupted") != NULL, "stderr: %s", r.err);
}

static void test_paths(void) {
  /* the build tree's lua/ comes first on package.path, whatever the cwd */
  RUN_PRSH(NULL, "-e", "print(package.searchpath('prs.pretty', package.path))");
  CHECK(r.status == 0 && strstr(r.out, "/lua/prs/pretty.lua"), "prs.pretty found: %s %s", r.out, r.err);
  RUN_PRSH(NULL, "-e", "print(type(prs.help), type(help))");
  CHECK(r.status == 0 && strstr(r.out, "table\tfunction"), "%s %s", r.out, r.err);
}

/* whatever is typed, the prompt neither crashes nor hangs: 400 lines of
 * random Lua-ish tokens (a fixed-seed LCG, so a failure reproduces), plus
 * the classic traps, through -i on a pipe; under ASan this is the crash test */
static void test_garbage(void) {
  static const char *const tok[] = {"(", ")", "{", "}", "[", "]", "=", "==", ".", "..", "...", ":", ";", ",", "'",
                                    "\"", "\\", " ", "x", "m", "prs", "mm", "1", "0", "1e308", "-", "+", "*", "/",
                                    "//", "%", "^", "#", "<", ">", "~=", "not", "nil", "end", "do", "function",
                                    "return", "local", "if", "then", "--", "[[", "]]", "--[[", "\t", "goto", "::",
                                    "m:ik", "m:fk", "help", "prs.mat", "<close>", "<const>", "0x", "..."};
  static char in[1 << 16];
  size_t n = 0;
  n += (size_t)snprintf(in + n, sizeof in - n, "m = prs.model()\n");
  unsigned long x = 12345;
  for (int line = 0; line < 400 && n < sizeof in - 256; line++) {
    int k = 1 + (int)((x >> 16) % 12);
    for (int i = 0; i < k; i++) {
      x = x * 6364136223846793005UL + 1442695040888963407UL;
      n += (size_t)snprintf(in + n, sizeof in - n, "%s", tok[(x >> 33) % (sizeof tok / sizeof tok[0])]);
    }
    in[n++] = '\n';
  }
  n += (size_t)snprintf(in + n, sizeof in - n,
                        "]]\nend\nend\n)\n}\nhelp(nil)\nhelp(help)\nhelp{}\nhelp(\"\")\nm:ik{pz = 0/0}\n"
                        "m:fk{1, 2, 3}\nprs.mat(0, 0)\nprs.pretty.format(setmetatable({}, {__index = error}))\n"
                        "print('survived')\n");
  in[n] = 0;
  RUN_PRSH(in, "-i");
  CHECK(r.status == 0, "status %d; stderr tail: %s", r.status, r.err + (strlen(r.err) > 2000 ? strlen(r.err) - 2000 : 0));
  CHECK(strstr(r.out, "survived") != NULL, "reached the end");
  CHECK(strlen(r.err) > 2000 && strstr(r.err, "stdin:"), "the garbage was evaluated and reported (%zu bytes)",
        strlen(r.err));
  CHECK(!strstr(r.err, "Sanitizer") && !strstr(r.err, "runtime error"), "no sanitizer report");
}

int main(int argc, char **argv) {
  if (proc_begin(argc, argv, "runner", &prsh, home, envhome)) return 2;
  snprintf(script, sizeof script, "%s/args.lua", home);
  RUN(test_args);
  RUN(test_exit_codes);
  RUN(test_stdin);
  RUN(test_e_l_i);
  RUN(test_init);
  RUN(test_sigint);
  RUN(test_paths);
  RUN(test_garbage);
  tmpdir_remove(home);
  return CHECK_DONE();
}
