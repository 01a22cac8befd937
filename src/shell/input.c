/* input.c — reading lines at the prompt, and the history.
 *
 * On a terminal: GNU readline through its callback interface, polled
 * together with the Ctrl-C self-pipe, so Ctrl-C drops the line being edited
 * (or a half-typed multi-line chunk) without unwinding out of readline with
 * longjmp. Anything else (a pipe, a file) is read plainly with no prompt, so
 * a non-terminal stdin never waits on one.
 *
 * History (~/.prsh_history, or $PRSH_HISTFILE; "" disables; size
 * $PRSH_HISTSIZE, default 1000): every accepted line is appended to the file
 * at once, so it survives an error exit, os.exit() or a killed terminal, and
 * two sessions do not overwrite each other; earlier copies of a line are
 * dropped so Up never shows duplicates, and the file is merged, de-duplicated
 * and trimmed when the session ends. */
#include "prsh.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <readline/history.h>
#include <readline/readline.h>

static int g_rl;
static char g_hist[PATH_MAX];
static int g_histsize = 1000;
static char *g_line;
static int g_done;

static void dedupe(void) {
  /* keep the newest copy of each line */
  for (int i = history_length - 1; i > 0; i--) {
    HIST_ENTRY *e = history_get(history_base + i);
    if (!e) continue;
    for (int j = i - 1; j >= 0; j--) {
      HIST_ENTRY *o = history_get(history_base + j);
      if (o && !strcmp(o->line, e->line)) {
        HIST_ENTRY *r = remove_history(j);
        if (r) free_history_entry(r);
        i--;
      }
    }
  }
}

static void hist_open(void) {
  const char *f = getenv("PRSH_HISTFILE"), *home = getenv("HOME");
  if (f) snprintf(g_hist, sizeof g_hist, "%s", f);
  else if (home && *home) snprintf(g_hist, sizeof g_hist, "%s/.prsh_history", home);
  const char *sz = getenv("PRSH_HISTSIZE");
  if (sz && atoi(sz) > 0) g_histsize = atoi(sz);
  stifle_history(g_histsize);
  if (!*g_hist) return;
  int fd = open(g_hist, O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0600);
  if (fd < 0) {
    fprintf(stderr, "prsh: history disabled: cannot open %s: %s\n", g_hist, strerror(errno));
    g_hist[0] = 0;
    return;
  }
  close(fd);
  read_history(g_hist);
  dedupe();
}

static void on_line(char *line) {
  g_line = line;
  g_done = 1;
  rl_callback_handler_remove();
}

void prsh_input_open(lua_State *L, int use_readline) {
  g_rl = use_readline;
  if (!g_rl) return;
  rl_readline_name = "prsh"; /* $if prsh in ~/.inputrc */
  rl_catch_signals = 0;      /* Ctrl-C is ours (sigint.c) */
  rl_outstream = isatty(STDOUT_FILENO) ? stdout : stderr;
  using_history();
  prsh_complete_install(L);
  hist_open();
}

void prsh_input_history(const char *line) {
  if (!g_rl) return;
  const char *c = line;
  while (*c == ' ' || *c == '\t') c++;
  if (!*c) return;
  for (int i = history_length - 1; i >= 0; i--) {
    HIST_ENTRY *o = history_get(history_base + i);
    if (o && !strcmp(o->line, line)) {
      HIST_ENTRY *r = remove_history(i);
      if (r) free_history_entry(r);
    }
  }
  add_history(line);
  if (*g_hist) {
    append_history(1, g_hist);
    history_truncate_file(g_hist, 2 * g_histsize); /* exact trim at the end */
  }
}

void prsh_input_close(void) {
  if (!g_rl || !*g_hist) return;
  /* merge with what other sessions appended meanwhile */
  clear_history();
  read_history(g_hist);
  dedupe();
  write_history(g_hist);
  history_truncate_file(g_hist, g_histsize);
}

static int read_plain(char **out) {
  size_t cap = 0;
  char *buf = NULL;
  for (;;) {
    errno = 0;
    ssize_t n = getline(&buf, &cap, stdin);
    if (n >= 0) {
      if (n > 0 && buf[n - 1] == '\n') buf[n - 1] = 0;
      *out = buf;
      return PRSH_IN_LINE;
    }
    if (errno == EINTR) {
      clearerr(stdin);
      if (prsh_terminating()) {
        free(buf);
        return PRSH_IN_EOF;
      }
      if (prsh_sigint_take()) {
        free(buf);
        return PRSH_IN_INTR;
      }
      continue;
    }
    free(buf);
    return PRSH_IN_EOF;
  }
}

int prsh_input_read(const char *prompt, char **out) {
  *out = NULL;
  prsh_sigint_take(); /* a press while the last result printed is not for this line */
  prsh_sigcont_take();
  if (!g_rl) return read_plain(out);
  g_done = 0;
  g_line = NULL;
  rl_callback_handler_install(prompt, on_line);
  while (!g_done) {
    struct pollfd p[2] = {{STDIN_FILENO, POLLIN, 0}, {prsh_sigint_fd(), POLLIN, 0}};
    int r = poll(p, p[1].fd >= 0 ? 2 : 1, -1);
    int hit = prsh_sigint_take();
    if (prsh_terminating()) {
      rl_free_line_state();
      rl_callback_sigcleanup();
      rl_callback_handler_remove();
      return PRSH_IN_EOF;
    }
    if (prsh_sigcont_take() && !hit) { /* back from Ctrl-Z: readline's terminal mode again */
      rl_deprep_terminal();
      rl_prep_terminal(1);
      rl_forced_update_display();
      continue;
    }
    if (hit) {
      /* drop the line, as bash and python do */
      rl_free_line_state();
      rl_callback_sigcleanup();
      rl_callback_handler_remove();
      fputs("^C\n", rl_outstream);
      fflush(rl_outstream);
      return PRSH_IN_INTR;
    }
    if (r < 0) {
      if (errno == EINTR) continue;
      rl_callback_handler_remove();
      return PRSH_IN_EOF;
    }
    if (p[0].revents & (POLLIN | POLLHUP | POLLERR)) rl_callback_read_char();
  }
  *out = g_line;
  return g_line ? PRSH_IN_LINE : PRSH_IN_EOF;
}
