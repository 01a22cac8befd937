/* proc.h — running the real prsh binary from a test: on pipes (the script
 * runner) or on a pseudo-terminal (the prompt, as a user sees it), with a
 * private HOME that proc_begin makes at the start of main.
 *
 * Everything waits on output with a deadline instead of sleeping, because
 * CI is a loaded 2-core machine: a test that passes only when the machine
 * is idle is worse than none. A child that outlives its deadline is killed
 * and reported as a hang. */
#ifndef PRS_TEST_PROC_H
#define PRS_TEST_PROC_H

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "../tmpdir.h"

#define PROC_TIMEOUT_MS 15000

static inline double proc_now_ms(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec * 1e3 + t.tv_nsec / 1e6;
}

/* env: NULL-terminated "K=V" list laid over a minimal environment */
static inline void proc_setenv(char *const *env) {
  clearenv();
  setenv("PATH", "/usr/bin:/bin", 1);
  setenv("LC_ALL", "C", 1);
  for (; env && *env; env++) putenv(*env);
}

/* ---- pipes ---- */

typedef struct {
  int status; /* exit code, 128+signal, or -1 for a hang */
  char out[1 << 16], err[1 << 16];
} proc_result;

/* Runs argv with stdin fed from `in` (NULL: /dev/null); when intr_after is
 * not NULL, sends SIGINT once stdout contains it. */
static inline void proc_run(proc_result *r, char *const *argv, char *const *env, const char *in, const char *intr_after) {
  int pin[2], pout[2], perr[2];
  memset(r, 0, sizeof *r);
  if (pipe(pin) || pipe(pout) || pipe(perr)) {
    r->status = -2;
    return;
  }
  pid_t pid = fork();
  if (pid == 0) {
    dup2(pin[0], 0);
    dup2(pout[1], 1);
    dup2(perr[1], 2);
    close(pin[1]);
    close(pout[0]);
    close(perr[0]);
    if (!in) {
      int dn = open("/dev/null", O_RDONLY);
      dup2(dn, 0);
    }
    setsid(); /* no controlling terminal: stdin is really not a tty */
    proc_setenv(env);
    execv(argv[0], argv);
    _exit(127);
  }
  close(pin[0]);
  close(pout[1]);
  close(perr[1]);
  if (in) {
    ssize_t w = write(pin[1], in, strlen(in));
    (void)w;
  }
  close(pin[1]);
  size_t no = 0, ne = 0;
  int open_o = 1, open_e = 1, sent = 0;
  double end = proc_now_ms() + PROC_TIMEOUT_MS;
  while (open_o || open_e) {
    struct pollfd p[2] = {{pout[0], POLLIN, 0}, {perr[0], POLLIN, 0}};
    int left = (int)(end - proc_now_ms());
    if (left <= 0) break;
    if (poll(p, 2, left) < 0 && errno != EINTR) break;
    if (open_o && (p[0].revents & (POLLIN | POLLHUP))) {
      ssize_t n = read(pout[0], r->out + no, sizeof r->out - 1 - no);
      if (n <= 0) open_o = 0;
      else no += (size_t)n;
      r->out[no] = 0;
    }
    if (open_e && (p[1].revents & (POLLIN | POLLHUP))) {
      ssize_t n = read(perr[0], r->err + ne, sizeof r->err - 1 - ne);
      if (n <= 0) open_e = 0;
      else ne += (size_t)n;
      r->err[ne] = 0;
    }
    if (intr_after && !sent && strstr(r->out, intr_after)) {
      kill(pid, SIGINT);
      sent = 1;
    }
  }
  close(pout[0]);
  close(perr[0]);
  int st = 0;
  for (;;) {
    pid_t w = waitpid(pid, &st, WNOHANG);
    if (w == pid) break;
    if (proc_now_ms() > end) {
      kill(pid, SIGKILL);
      waitpid(pid, &st, 0);
      r->status = -1;
      return;
    }
    usleep(2000);
  }
  r->status = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

/* ---- a pseudo-terminal ---- */

typedef struct {
  int fd;
  pid_t pid;
  size_t len, mark; /* output so far; expect() looks after mark */
  size_t clean;     /* buf[0, clean) has its escape sequences removed */
  char buf[1 << 18];
} pty_sess;

/* Terminal control sequences (CSI "ESC [ ... final", OSC "ESC ] ... BEL",
 * two-byte "ESC x") and carriage returns carry no text: drop them so
 * expectations are about what the user reads ("\n" ends a line), on any
 * TERM. An incomplete sequence waits for more output. */
static inline void pty_strip(pty_sess *s) {
  size_t r = s->clean, w = s->clean;
  while (r < s->len) {
    char c = s->buf[r];
    if (c == '\r') {
      r++;
      continue;
    }
    if (c != '\033') {
      s->buf[w++] = s->buf[r++];
      continue;
    }
    size_t e = r + 1;
    if (e >= s->len) break;
    if (s->buf[e] == '[') {
      e++;
      while (e < s->len && !(s->buf[e] >= 0x40 && s->buf[e] <= 0x7e)) e++;
      if (e >= s->len) break;
      e++;
    } else if (s->buf[e] == ']') {
      while (e < s->len && s->buf[e] != '\a') e++;
      if (e >= s->len) break;
      e++;
    } else {
      e++;
    }
    r = e;
  }
  size_t keep = s->len - r; /* an unfinished sequence */
  memmove(s->buf + w, s->buf + r, keep);
  s->clean = w;
  s->len = w + keep;
  s->buf[s->len] = 0;
  if (s->mark > s->clean) s->mark = s->clean;
}

static inline int pty_start(pty_sess *s, char *const *argv, char *const *env) {
  memset(s, 0, sizeof *s);
  struct winsize ws = {40, 100, 0, 0};
  s->pid = forkpty(&s->fd, NULL, NULL, &ws);
  if (s->pid < 0) return -1;
  if (s->pid == 0) {
    proc_setenv(env);
    execv(argv[0], argv);
    _exit(127);
  }
  return 0;
}

/* reads whatever is there within ms; 0 on EOF */
static inline int pty_pump(pty_sess *s, int ms) {
  struct pollfd p = {s->fd, POLLIN, 0};
  if (poll(&p, 1, ms) <= 0) return 1;
  ssize_t n = read(s->fd, s->buf + s->len, sizeof s->buf - 1 - s->len);
  if (n <= 0) return 0; /* EIO when the child closed the pty */
  s->len += (size_t)n;
  s->buf[s->len] = 0;
  pty_strip(s);
  return 1;
}

/* waits until needle appears after the mark; moves the mark past it */
static inline int pty_expect(pty_sess *s, const char *needle) {
  double end = proc_now_ms() + PROC_TIMEOUT_MS;
  for (;;) {
    char *hit = strstr(s->buf + s->mark, needle);
    if (hit) {
      s->mark = (size_t)(hit - s->buf) + strlen(needle);
      return 1;
    }
    int left = (int)(end - proc_now_ms());
    if (left <= 0 || !pty_pump(s, left > 50 ? 50 : left)) {
      if (!strstr(s->buf + s->mark, needle)) {
        fprintf(stderr, "pty: timed out waiting for \"%s\"; output after mark:\n-----\n%s\n-----\n", needle,
                s->buf + s->mark);
        return 0;
      }
    }
  }
}

/* output after the mark so far (after giving it ms to arrive) */
static inline const char *pty_rest(pty_sess *s, int ms) {
  double end = proc_now_ms() + ms;
  while (proc_now_ms() < end && pty_pump(s, 20)) {
  }
  return s->buf + s->mark;
}

static inline void pty_send(pty_sess *s, const char *keys) {
  ssize_t w = write(s->fd, keys, strlen(keys));
  (void)w;
}

/* exit code of the session (after EOF), -1 if it does not end */
static inline int pty_wait(pty_sess *s) {
  double end = proc_now_ms() + PROC_TIMEOUT_MS;
  int st;
  for (;;) {
    pty_pump(s, 20);
    pid_t w = waitpid(s->pid, &st, WNOHANG);
    if (w == s->pid) break;
    if (proc_now_ms() > end) {
      kill(s->pid, SIGKILL);
      waitpid(s->pid, &st, 0);
      close(s->fd);
      return -1;
    }
  }
  close(s->fd);
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

/* ---- main ---- */

#define PROC_HOME_MAX 256

/* main's start in a test of prsh: argv[1] is the prsh under test (*prsh),
 * home a new private HOME /tmp/prsh_<name>_XXXXXX (tmpdir_remove at the
 * end), envhome "HOME=<home>" for the children's environment. 0, or 2 for
 * main to return (no prsh given, or no directory). */
static inline int proc_begin(int argc, char **argv, const char *name, char **prsh, char home[PROC_HOME_MAX],
                             char envhome[PROC_HOME_MAX + 8]) {
  if (argc < 2) {
    fprintf(stderr, "usage: test_%s <prsh>\n", name);
    return 2;
  }
  *prsh = argv[1];
  snprintf(home, PROC_HOME_MAX, "/tmp/prsh_%s_XXXXXX", name);
  if (tmpdir_make(home)) return 2;
  snprintf(envhome, PROC_HOME_MAX + 8, "HOME=%s", home);
  return 0;
}

static inline void write_file(const char *path, const char *text) {
  FILE *f = fopen(path, "w");
  if (!f) return;
  fputs(text, f);
  fclose(f);
}

static inline char *read_file(const char *path) {
  static char buf[1 << 16];
  buf[0] = 0;
  FILE *f = fopen(path, "r");
  if (!f) return buf;
  size_t n = fread(buf, 1, sizeof buf - 1, f);
  buf[n] = 0;
  fclose(f);
  return buf;
}

static inline int count_lines_equal(const char *text, const char *line) {
  int n = 0;
  size_t l = strlen(line);
  for (const char *p = text; *p;) {
    const char *e = strchr(p, '\n');
    size_t len = e ? (size_t)(e - p) : strlen(p);
    if (len == l && !strncmp(p, line, l)) n++;
    p = e ? e + 1 : p + len;
  }
  return n;
}

#endif
