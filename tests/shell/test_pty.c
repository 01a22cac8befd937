/* test_pty.c — the prompt, driven on a pseudo-terminal as a user would:
 * Tab completion (a global, a field, a method, the Tab-Tab listing),
 * multi-line continuation, history across two sessions (temporary HOME),
 * Ctrl-C stopping `while true do end` and clearing a half-typed line,
 * errors that do not end the shell, printing of a matrix and a pose,
 * ~/.inputrc, and Ctrl-D. The truths are the effects: a completed line is
 * checked by running it (a wrong completion is a Lua error), the history by
 * recalling a line with Up in a new process and running it.
 * usage: test_pty <path to prsh> */
#include "../check.h"
#include "proc.h"

#include <termios.h>

static char *prsh;
static char *g_term = "TERM=dumb"; /* the suite runs on dumb and on xterm */
static char home[PROC_HOME_MAX], envhome[PROC_HOME_MAX + 8], inputrc[300], envinputrc[320];

static int start(pty_sess *s) {
  char *argv[] = {prsh, NULL};
  char *env[] = {envhome, envinputrc, g_term, NULL};
  if (pty_start(s, argv, env)) return 0;
  return pty_expect(s, "> ");
}

static pty_sess S;

/* Ctrl-D at a fresh prompt (typed ahead while code runs, the tty would
 * take it as its own end-of-file) and the exit status */
static int quit(pty_sess *s) {
  if (!pty_expect(s, "> ")) return -2;
  pty_send(s, "\x04");
  return pty_wait(s);
}

static void test_eval_and_print(void) {
  pty_sess *s = &S;
  CHECK(start(s), "prompt");
  pty_send(s, "1 + 1\r");
  CHECK(pty_expect(s, "\n2\n"), "an expression prints its value");
  pty_send(s, "m = prs.model()\r");
  CHECK(pty_expect(s, "> "), "prompt");
  pty_send(s, "prs.mat{{1, 2.5}, {-3, 4}}\r");
  CHECK(pty_expect(s, "prs.mat 2x2\n    1  2.5\n   -3    4\n"), "a matrix prints aligned");
  pty_send(s, "m:fk(m:ik{pz = 78*mm, psi = 0.5*deg})\r");
  CHECK(pty_expect(s, "pose{pz = 78.000000 mm, psi = 0.500000 deg, theta = 0.000000 deg"), "a pose in mm/deg");
  pty_send(s, "prs.pretty.raw((m:fk(m:ik{pz = 78*mm})))\r");
  CHECK(pty_expect(s, "pz = 0.078"), "the same pose in SI");
  pty_send(s, "{b = 2, a = 'x', {3, {4}}}\r");
  CHECK(pty_expect(s, "{{3, {4}}, a = \"x\", b = 2}"), "a table: array first, sorted keys");
  pty_send(s, "t = {}; t.me = t\r");
  CHECK(pty_expect(s, "> "), "prompt");
  pty_send(s, "t\r");
  CHECK(pty_expect(s, "{me = <cycle: table 0x"), "a cycle is marked");
  pty_send(s, "1, nil, 'two'\r");
  CHECK(pty_expect(s, "1\tnil\ttwo\n"), "several results");
  CHECK(quit(s) == 0, "Ctrl-D exits with status 0");
}

static void test_complete(void) {
  pty_sess *s = &S;
  CHECK(start(s), "prompt");
  /* a global: "prin" + Tab must become print */
  pty_send(s, "prin\t(6*7)\r");
  CHECK(pty_expect(s, "\n42\n"), "global completed");
  /* a field through dots, then a method through a colon on the userdata */
  pty_send(s, "m = prs.mo\t()\r");
  CHECK(pty_expect(s, "> "), "prompt");
  pty_send(s, "m\r");
  CHECK(pty_expect(s, "prs.model (a = "), "prs.mo<Tab> completed to prs.model");
  pty_send(s, "m:inv\t(m:ik{}, {0, 0, 0}, {0, 0, 0})\r");
  CHECK(pty_expect(s, "prs.mat 3x1"), "m:inv<Tab> completed to m:inverse_dynamics");
  /* Tab Tab lists the candidates, last component only */
  pty_send(s, "m:\t\t");
  {
    size_t from = s->mark;
    CHECK(pty_expect(s, "stiffness") && pty_expect(s, "> m:"), "listing, then the line is redisplayed");
    const char *list = s->buf + from;
    CHECK(strstr(list, "inverse_dynamics") && strstr(list, "stiffness") && strstr(list, "energy"), "listing: %s",
          list);
    CHECK(!strstr(list, "m:energy") && !strstr(list, "__index"), "last components, no metamethods: %s", list);
  }
  pty_send(s, "\x15"); /* Ctrl-U: kill the line */
  pty_send(s, "prs.\t\t");
  {
    size_t from = s->mark;
    CHECK(pty_expect(s, "version") && pty_expect(s, "> prs."), "listing of prs, then the line again");
    const char *list = s->buf + from;
    CHECK(strstr(list, "help") && strstr(list, "model") && strstr(list, "docs"),
          "prs.<Tab><Tab> lists C functions and the Lua modules on disk (help is not loaded yet): %s", list);
  }
  pty_send(s, "\x15");
  pty_send(s, "string.fo\t('%d', 5)\r");
  CHECK(pty_expect(s, "\n5\n"), "string.fo<Tab> -> string.format");
  CHECK(quit(s) == 0, "exit");
}

static void test_multiline(void) {
  pty_sess *s = &S;
  CHECK(start(s), "prompt");
  pty_send(s, "x = 0\r");
  CHECK(pty_expect(s, "> "), "prompt");
  pty_send(s, "for i = 1, 3 do\r");
  CHECK(pty_expect(s, ">> "), "continuation prompt");
  pty_send(s, "x = x + i\r");
  CHECK(pty_expect(s, ">> "), "still continuing");
  pty_send(s, "end\r");
  CHECK(pty_expect(s, "> "), "back to the prompt");
  pty_send(s, "x\r");
  CHECK(pty_expect(s, "\n6\n"), "the loop ran once, completely");
  pty_send(s, "{1,\r");
  CHECK(pty_expect(s, ">> "), "an open table continues");
  pty_send(s, "2}\r");
  CHECK(pty_expect(s, "{1, 2}"), "and prints as an expression");
  pty_send(s, "function f(\r");
  CHECK(pty_expect(s, ">> "), "continue");
  pty_send(s, "\x03");
  CHECK(pty_expect(s, "^C"), "Ctrl-C drops the pending chunk");
  pty_send(s, "f\r");
  CHECK(pty_expect(s, "\nnil\n"), "f was never defined");
  CHECK(quit(s) == 0, "exit");
}

static void test_errors_and_interrupt(void) {
  pty_sess *s = &S;
  CHECK(start(s), "prompt");
  pty_send(s, "error('boom')\r");
  CHECK(pty_expect(s, "stdin:1: boom\n"), "message");
  CHECK(!strstr(pty_rest(s, 100), "stack traceback"), "no traceback for an error in the line itself");
  pty_send(s, "function g() error('deep') end; local function h() g() end; h()\r");
  CHECK(pty_expect(s, "stdin:1: deep"), "message");
  CHECK(pty_expect(s, "in function 'g'"), "short traceback through the functions");
  pty_send(s, "prs.model():ik{pz = 1}\r");
  CHECK(pty_expect(s, "unreachable"), "a binding's error message");
  CHECK(!strstr(pty_rest(s, 100), "stack traceback"), "no traceback that only repeats the message");
  pty_send(s, "x = = 1\r");
  CHECK(pty_expect(s, "unexpected symbol"), "syntax error reported");
  pty_send(s, "nosuch.field\r");
  CHECK(pty_expect(s, "attempt to index a nil value"), "runtime error reported");
  pty_send(s, "print('still ' .. 'here')\r");
  CHECK(pty_expect(s, "still here"), "the shell survived");
  /* Ctrl-C while code runs */
  pty_send(s, "print('looping'); while true do end\r");
  CHECK(pty_expect(s, "looping\n"), "the loop started");
  pty_send(s, "\x03");
  CHECK(pty_expect(s, "interrupted"), "Ctrl-C stops it");
  pty_send(s, "2 + 2\r");
  CHECK(pty_expect(s, "\n4\n"), "and the shell is intact");
  /* a result whose __tostring never returns: Ctrl-C, and the prompt lives */
  pty_send(s, "setmetatable({}, {__tostring = function() io.write('printing\\n') while true do end end})\r");
  CHECK(pty_expect(s, "printing\n"), "the printer runs the __tostring");
  pty_send(s, "\x03");
  CHECK(pty_expect(s, "interrupted"), "Ctrl-C stops the printer");
  pty_send(s, "5 + 5\r");
  CHECK(pty_expect(s, "\n10\n"), "and the shell is intact");
  /* Ctrl-C at the prompt clears the line. Typed as a person does: after
   * the prompt, and Ctrl-C once the text shows. (Sent at once, under ASan
   * the key came before the prompt, where a press is taken as the last
   * result's, not this line's; CI failed on it once.) */
  CHECK(pty_expect(s, "> "), "the prompt after the result");
  pty_send(s, "this is not lua");
  CHECK(pty_expect(s, "this is not lua"), "the typed text shows");
  pty_send(s, "\x03");
  CHECK(pty_expect(s, "^C"), "^C shown");
  pty_send(s, "3 + 3\r");
  CHECK(pty_expect(s, "\n6\n"), "the half-typed line was dropped");
  CHECK(!strstr(s->buf, "not lua3"), "not kept in front of the next line");
  CHECK(quit(s) == 0, "exit");
}

static void test_history(void) {
  pty_sess *s = &S;
  char hist[300];
  snprintf(hist, sizeof hist, "%s/.prsh_history", home);
  unlink(hist);
  CHECK(start(s), "session 1");
  pty_send(s, "marker = 41 + 1\r");
  CHECK(pty_expect(s, "> "), "prompt");
  pty_send(s, "marker = 41 + 1\r");
  CHECK(pty_expect(s, "> "), "prompt");
  pty_send(s, "other = 1\r");
  CHECK(pty_expect(s, "> "), "prompt");
  pty_send(s, "marker = 41 + 1\r");
  CHECK(pty_expect(s, "> "), "prompt");
  /* the line is on disk before the session ends: survives any exit */
  const char *h = read_file(hist);
  CHECK(count_lines_equal(h, "marker = 41 + 1") >= 1, "appended at once: [%s]", h);
  pty_send(s, "\x04"); /* the prompt is already there */
  CHECK(pty_wait(s) == 0, "exit");
  h = read_file(hist);
  CHECK(count_lines_equal(h, "marker = 41 + 1") == 1, "no duplicates in the file: [%s]", h);
  CHECK(count_lines_equal(h, "other = 1") == 1, "other line kept: [%s]", h);

  CHECK(start(s), "session 2");
  pty_send(s, "\033[A\r"); /* Up: the last line of yesterday */
  CHECK(pty_expect(s, "> "), "prompt");
  pty_send(s, "marker\r");
  CHECK(pty_expect(s, "\n42\n"), "Up recalled and ran session 1's last line");
  pty_send(s, "\033[A\033[A\r"); /* Up Up: "marker", then the line before it */
  CHECK(pty_expect(s, "> "), "prompt");
  pty_send(s, "gone = 'before exit'\r");
  CHECK(pty_expect(s, "> "), "prompt");
  pty_send(s, "os.exit(3)\r"); /* ended abruptly */
  CHECK(pty_wait(s) == 3, "os.exit status");
  h = read_file(hist);
  CHECK(count_lines_equal(h, "gone = 'before exit'") == 1, "saved despite os.exit: [%s]", h);
  /* a size limit */
  char lim[] = "PRSH_HISTSIZE=3";
  char *argv[] = {prsh, NULL};
  char *env[] = {envhome, envinputrc, g_term, lim, NULL};
  CHECK(pty_start(s, argv, env) == 0 && pty_expect(s, "> "), "session 3");
  for (int i = 0; i < 5; i++) {
    char line[32];
    snprintf(line, sizeof line, "n%d = %d\r", i, i);
    pty_send(s, line);
    CHECK(pty_expect(s, "> "), "prompt");
  }
  pty_send(s, "\x04"); /* the prompt is already there */
  CHECK(pty_wait(s) == 0, "exit");
  h = read_file(hist);
  int lines = 0;
  for (const char *p = h; *p; p++) lines += *p == '\n';
  CHECK(lines == 3 && count_lines_equal(h, "n4 = 4") == 1 && count_lines_equal(h, "n2 = 2") == 1,
        "trimmed to the newest 3: [%s]", h);
}

/* Ctrl-Z then fg: the job-control shell puts the terminal back in cooked
 * mode while prsh is stopped; after SIGCONT line editing must work again.
 * (A pty session of its own is an orphaned process group, where the tty's
 * Ctrl-Z is ignored, so the test stops and continues it by hand.) */
static void test_stop_continue(void) {
  pty_sess *s = &S;
  CHECK(start(s), "prompt");
  pty_send(s, "1 + 2");
  CHECK(pty_expect(s, "1 + 2"), "typed");
  kill(s->pid, SIGSTOP);
  int st;
  CHECK(waitpid(s->pid, &st, WUNTRACED) == s->pid && WIFSTOPPED(st), "stopped");
  struct termios t;
  tcgetattr(s->fd, &t);
  t.c_lflag |= ICANON | ECHO; /* what bash does for itself */
  tcsetattr(s->fd, TCSANOW, &t);
  kill(s->pid, SIGCONT);
  CHECK(pty_expect(s, "1 + 2"), "the line is shown again");
  pty_send(s, "\x01" "40 + \r"); /* Ctrl-A: needs readline's raw mode back */
  CHECK(pty_expect(s, "\n43\n"), "editing works after fg");
  CHECK(quit(s) == 0, "exit");
}

static void test_inputrc(void) {
  pty_sess *s = &S;
  write_file(inputrc, "$if prsh\n\"\\C-t\": \"6*7\"\n$endif\n");
  CHECK(start(s), "prompt");
  pty_send(s, "\x14\r"); /* Ctrl-T: the macro from ~/.inputrc */
  CHECK(pty_expect(s, "\n42\n"), "~/.inputrc macro");
  CHECK(quit(s) == 0, "exit");
  write_file(inputrc, "");
}

int main(int argc, char **argv) {
  if (proc_begin(argc, argv, "pty", &prsh, home, envhome)) return 2;
  snprintf(inputrc, sizeof inputrc, "%s/.inputrc", home);
  snprintf(envinputrc, sizeof envinputrc, "INPUTRC=%s", inputrc);
  write_file(inputrc, "");
  char *terms[] = {"TERM=dumb", "TERM=xterm-256color"};
  for (int t = 0; t < 2; t++) {
    g_term = terms[t];
    fprintf(stderr, "-- %s\n", g_term);
    RUN(test_eval_and_print);
    RUN(test_complete);
    RUN(test_multiline);
    RUN(test_errors_and_interrupt);
    RUN(test_history);
    RUN(test_stop_continue);
    RUN(test_inputrc);
  }
  tmpdir_remove(home);
  return CHECK_DONE();
}
