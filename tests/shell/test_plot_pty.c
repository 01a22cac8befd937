/* test_plot_pty.c — a plot on a terminal, as a user makes it (issue 10):
 * prsh on a pseudo-terminal draws a PNG from a script (prsh -e) and at the
 * prompt, and must come back. gnuplot pages `set terminal` on a tty ("Press
 * return for more:"), which hung the shell until a key was pressed; the
 * other tests run without a tty and never saw it. The deadline is
 * PROC_TIMEOUT_MS; a hang is a failure, and the child is killed.
 * usage: test_plot_pty <path to prsh> */
#include "../check.h"
#include "proc.h"

static char *prsh;
static char envhome[300];

#define PLOT_CODE                                                                                     \
  "L = prs.log.new{columns = {'t', 'x'}, units = {'s', 'm'}} "                                        \
  "for k = 0, 50 do L:append{k * 0.01, k} end "                                                       \
  "f = os.tmpname() .. '.png' L:plot{channels = {'x'}, file = f} "                                    \
  "h = io.open(f, 'rb') n = #h:read('a') h:close() os.remove(f) "                                     \
  "print('PLOT-' .. (n > 1000 and 'DONE' or 'EMPTY'))"

static void test_script_on_a_tty(void) {
  pty_sess s;
  char *argv[] = {prsh, "-e", PLOT_CODE, NULL};
  char *env[] = {envhome, "TERM=xterm-256color", NULL};
  CHECK(pty_start(&s, argv, env) == 0, "forkpty");
  CHECK(pty_expect(&s, "PLOT-DONE"), "prsh -e plotting a PNG on a tty returns (no pager waiting for a key)");
  CHECK(pty_wait(&s) == 0, "exit status 0");
}

static void test_prompt_on_a_tty(void) {
  pty_sess s;
  char *argv[] = {prsh, NULL};
  char *env[] = {envhome, "TERM=dumb", NULL};
  CHECK(pty_start(&s, argv, env) == 0, "forkpty");
  CHECK(pty_expect(&s, "> "), "prompt");
  pty_send(&s, PLOT_CODE "\r");
  CHECK(pty_expect(&s, "PLOT-DONE"), "the first plot at the prompt returns");
  pty_send(&s, PLOT_CODE "\r");
  CHECK(pty_expect(&s, "PLOT-DONE"), "and the second");
  CHECK(pty_expect(&s, "> "), "prompt");
  pty_send(&s, "\x04");
  CHECK(pty_wait(&s) == 0, "Ctrl-D exits with status 0");
}

int main(int argc, char **argv) {
  if (argc < 2) {
    fprintf(stderr, "usage: test_plot_pty <prsh>\n");
    return 2;
  }
  prsh = argv[1];
  if (system("command -v gnuplot >/dev/null 2>&1") != 0) {
    fprintf(stderr, "gnuplot is not installed (Debian package gnuplot-nox): skipped\n");
    return 77;
  }
  char home[] = "/tmp/prsh_plot_pty_XXXXXX";
  if (!mkdtemp(home)) return 2;
  snprintf(envhome, sizeof envhome, "HOME=%s", home);
  RUN(test_script_on_a_tty);
  RUN(test_prompt_on_a_tty);
  char cmd[300];
  snprintf(cmd, sizeof cmd, "rm -rf '%s'", home);
  if (system(cmd) != 0) fprintf(stderr, "could not remove %s\n", home);
  return CHECK_DONE();
}
