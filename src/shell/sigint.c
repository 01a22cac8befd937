/* sigint.c — Ctrl-C.
 *
 * While Lua code runs, SIGINT first calls the prs_interrupt registry (so a
 * rig can stop the motion even when Lua is blocked inside a C call), then
 * sets a count hook that raises "interrupted" at the next Lua instruction,
 * as lua.c does (lua_sethook is documented as safe from a signal handler).
 * At the prompt it writes a byte to a self-pipe that the line reader polls,
 * so the current line is dropped without longjmp out of readline. If three
 * presses go unanswered (Lua stuck in C), the next one kills the process:
 * there must always be a way out. */
#include "prs_interrupt.h"
#include "prsh.h"

#include <errno.h>
#include <fcntl.h>
#include <lauxlib.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

static lua_State *volatile g_L;
static volatile sig_atomic_t g_running, g_pending, g_prompt_hit, g_stopped, g_cont;
static int g_pipe[2] = {-1, -1};

static volatile sig_atomic_t g_term; /* the terminating signal, 0 while none */

static void stop_hook(lua_State *L, lua_Debug *ar) {
  (void)ar;
  if (g_term) {
    /* termination: the hook stays armed, so a pcall that catches this error
     * is stopped again at its next instruction; only C unwinds it */
    luaL_error(L, "terminated by %s", prs_interrupt_reason_name(g_term));
  }
  lua_sethook(L, NULL, 0, 0);
  g_pending = 0;
  g_stopped = 1;
  luaL_error(L, "interrupted");
}

static void say(const char *s) {
  ssize_t r = write(STDERR_FILENO, s, strlen(s));
  (void)r;
}

static void on_sigint(int sig) {
  int saved = errno;
  prs_interrupt_fire();
  if (g_running && g_L) {
    lua_sethook(g_L, stop_hook, LUA_MASKCALL | LUA_MASKRET | LUA_MASKCOUNT, 1);
    if (++g_pending >= 3) {
      say("\nprsh: the running code does not answer Ctrl-C (blocked in C?); press Ctrl-C again to kill prsh\n");
      signal(sig, SIG_DFL);
    }
  } else {
    g_prompt_hit = 1;
    if (g_pipe[1] >= 0) {
      ssize_t r = write(g_pipe[1], "", 1);
      (void)r;
    }
  }
  errno = saved;
}

/* SIGTERM, SIGHUP, SIGQUIT: stop the machine at once (the registry's
 * on_signal), then unwind Lua for good; the runner sees prsh_terminating()
 * and exits after the cleanup. A second such signal, or a cleanup that takes
 * longer than PRSH_TERM_GRACE seconds, ends the process by the signal's
 * default action: there must always be a way out. */
#define PRSH_TERM_GRACE 10
static void on_sigterm(int sig) {
  int saved = errno;
  if (g_term) {
    signal(sig, SIG_DFL);
    raise(sig);
  }
  g_term = sig;
  prs_interrupt_terminate(sig);
  signal(SIGALRM, SIG_DFL);
  alarm(PRSH_TERM_GRACE);
  if (g_running && g_L) lua_sethook(g_L, stop_hook, LUA_MASKCALL | LUA_MASKRET | LUA_MASKCOUNT, 1);
  g_prompt_hit = 1;
  if (g_pipe[1] >= 0) {
    ssize_t r = write(g_pipe[1], "", 1);
    (void)r;
  }
  errno = saved;
}

int prsh_terminating(void) { return g_term; }

void prsh_terminate_exit(void) {
  int sig = g_term;
  if (!sig) return;
  fflush(stdout);
  signal(sig, SIG_DFL);
  sigset_t m;
  sigemptyset(&m);
  sigaddset(&m, sig);
  sigprocmask(SIG_UNBLOCK, &m, NULL);
  raise(sig);
  _exit(128 + sig);
}

/* fg after Ctrl-Z: the job control shell has put the terminal back in its
 * own mode; the line reader re-applies readline's (see input.c) */
static void on_sigcont(int sig) {
  int saved = errno;
  (void)sig;
  g_cont = 1;
  if (g_pipe[1] >= 0) {
    ssize_t r = write(g_pipe[1], "", 1);
    (void)r;
  }
  errno = saved;
}

int prsh_sigcont_take(void) {
  int c = g_cont;
  g_cont = 0;
  return c;
}

void prsh_sigint_install(lua_State *L) {
  g_L = L;
  if (g_pipe[0] < 0 && pipe(g_pipe) == 0) {
    for (int i = 0; i < 2; i++) {
      fcntl(g_pipe[i], F_SETFL, fcntl(g_pipe[i], F_GETFL) | O_NONBLOCK);
      fcntl(g_pipe[i], F_SETFD, FD_CLOEXEC);
    }
  }
  struct sigaction sa;
  memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_sigint;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0; /* no SA_RESTART: a blocking read at the prompt must see EINTR */
  sigaction(SIGINT, &sa, NULL);
  sa.sa_handler = on_sigcont;
  sigaction(SIGCONT, &sa, NULL);
  sa.sa_handler = on_sigterm;
  sigaction(SIGTERM, &sa, NULL);
  sigaction(SIGHUP, &sa, NULL);
  sigaction(SIGQUIT, &sa, NULL);
}

void prsh_sigint_arm(int running) {
  if (!running && g_L) lua_sethook(g_L, NULL, 0, 0); /* a press that came as the chunk ended; termination re-arms at the next chunk */
  if (running && g_term && g_L) lua_sethook(g_L, stop_hook, LUA_MASKCALL | LUA_MASKRET | LUA_MASKCOUNT, 1);
  g_pending = 0;
  g_running = running;
  /* Ctrl-C between Enter and here was meant for this chunk: stop it at once */
  if (running && g_prompt_hit && g_L) {
    prsh_sigint_take();
    lua_sethook(g_L, stop_hook, LUA_MASKCALL | LUA_MASKRET | LUA_MASKCOUNT, 1);
  }
  if (!running) {
    struct sigaction sa;
    sigaction(SIGINT, NULL, &sa);
    if (sa.sa_handler == SIG_DFL) prsh_sigint_install(g_L);
  }
}

int prsh_sigint_fd(void) { return g_pipe[0]; }

int prsh_sigint_take(void) {
  char buf[64];
  while (g_pipe[0] >= 0 && read(g_pipe[0], buf, sizeof buf) > 0) {
  }
  int hit = g_prompt_hit;
  g_prompt_hit = 0;
  return hit;
}

int prsh_sigint_stopped(void) {
  int s = g_stopped;
  g_stopped = 0;
  return s;
}
