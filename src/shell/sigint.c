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
#include <string.h>
#include <unistd.h>

static lua_State *volatile g_L;
static volatile sig_atomic_t g_running, g_pending, g_prompt_hit, g_stopped, g_cont;
static int g_pipe[2] = {-1, -1};

static void stop_hook(lua_State *L, lua_Debug *ar) {
  (void)ar;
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
}

void prsh_sigint_arm(int running) {
  if (!running && g_L) lua_sethook(g_L, NULL, 0, 0); /* a press that came as the chunk ended */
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
