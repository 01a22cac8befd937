/* test_interrupt.c — the Ctrl-C registry (prs_interrupt.h) and the shell's
 * signal path, in-process: the handle rules of the registry; a SIGINT
 * from another thread stopping a pure-Lua loop; and the case the registry
 * exists for, Lua blocked inside a C call (as a rig waiting for a move) that
 * only on_signal can wake, with on_return run once after unwinding. */
#include "../check.h"
#include "prs_interrupt.h"
#include "prsh.h"

#include <lauxlib.h>
#include <pthread.h>
#include <signal.h>
#include <string.h>
#include <stdatomic.h>
#include <time.h>
#include <unistd.h>

static atomic_int sig_calls, ret_calls, stop_flag, ret_after_sig;

static void on_sig(void *ctx) {
  atomic_fetch_add(&sig_calls, 1);
  atomic_store(&stop_flag, 1);
  (void)ctx;
}
static void on_ret(void *ctx) {
  /* must come after the signal side, on the main thread */
  if (atomic_load(&sig_calls) > 0) atomic_store(&ret_after_sig, 1);
  atomic_fetch_add(&ret_calls, 1);
  *(int *)ctx += 1;
}

static void test_registry(void) {
  int ctx = 0;
  prs_interrupt_handler h = {on_sig, on_ret, &ctx}, none = {NULL, NULL, NULL};
  CHECK(prs_interrupt_add(NULL) == -1, "NULL handler refused");
  CHECK(prs_interrupt_add(&none) == -1, "a handler without callbacks refused");
  int ids[PRS_INTERRUPT_MAX];
  for (int i = 0; i < PRS_INTERRUPT_MAX; i++) ids[i] = prs_interrupt_add(&h);
  int distinct = 1;
  for (int i = 0; i < PRS_INTERRUPT_MAX; i++)
    for (int j = 0; j < i; j++) distinct &= ids[i] != ids[j] && ids[i] >= 0;
  CHECK(distinct, "%d distinct handles", PRS_INTERRUPT_MAX);
  CHECK(prs_interrupt_add(&h) == -1, "full registry refuses");
  for (int i = 1; i < PRS_INTERRUPT_MAX; i++) prs_interrupt_remove(ids[i]);
  prs_interrupt_remove(-1);
  prs_interrupt_remove(PRS_INTERRUPT_MAX + 5);
  unsigned long before = prs_interrupt_count();
  atomic_store(&sig_calls, 0);
  prs_interrupt_fire();
  CHECK(atomic_load(&sig_calls) == 1, "only the live handler runs: %d", atomic_load(&sig_calls));
  CHECK(prs_interrupt_count() == before + 1, "counted");
  CHECK(prs_interrupt_settle() == 1 && ctx == 1, "settle runs on_return once: %d", ctx);
  CHECK(prs_interrupt_settle() == 0 && ctx == 1, "and not again without a new interrupt");
  prs_interrupt_remove(ids[0]);
  prs_interrupt_fire();
  CHECK(atomic_load(&sig_calls) == 1, "removed handler not called");
  prs_interrupt_settle();
  int again = prs_interrupt_add(&h);
  CHECK(again >= 0, "a freed slot is reused");
  prs_interrupt_remove(again);
}

/* a thread that sends SIGINT to the process after ms, with SIGINT
 * blocked itself so the main thread takes it (as a rig's RT thread would) */
static void *sender(void *arg) {
  sigset_t s;
  sigemptyset(&s);
  sigaddset(&s, SIGINT);
  pthread_sigmask(SIG_BLOCK, &s, NULL);
  usleep((useconds_t)(*(int *)arg) * 1000);
  kill(getpid(), SIGINT);
  return NULL;
}

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + t.tv_nsec * 1e-9;
}

static int run(const char *code, int delay_ms, lua_CFunction extra, double *secs) {
  lua_State *L = luaL_newstate();
  if (extra) {
    /* prsh_main opens the libraries itself; the extra function goes in
     * through PRSH_INIT-free means: a preloaded global set after start */
    lua_pushcfunction(L, extra);
    lua_setfield(L, LUA_REGISTRYINDEX, "test.extra");
  }
  char *argv[] = {"prsh", "-E", "-e", "wait_in_c = debug.getregistry()['test.extra']", "-e", (char *)code, NULL};
  pthread_t th;
  pthread_create(&th, NULL, sender, &delay_ms);
  double t0 = now();
  int rc = prsh_main(L, 6, argv);
  *secs = now() - t0;
  pthread_join(th, NULL);
  lua_close(L);
  return rc;
}

static void test_lua_loop(void) {
  double secs;
  int rc = run("local t = os.time() while os.time() - t < 30 do end", 100, NULL, &secs);
  CHECK(rc == PRSH_EXIT_ERROR, "interrupted chunk fails with status 1: %d", rc);
  CHECK(secs < 20, "stopped long before the loop's own end: %.1f s", secs);
}

/* blocks like a move waiting for the drives: only on_signal can end it */
static int l_wait_in_c(lua_State *L) {
  double t0 = now();
  while (!atomic_load(&stop_flag) && now() - t0 < 20) usleep(1000);
  lua_pushboolean(L, atomic_load(&stop_flag));
  return 1;
}

static void test_blocked_in_c(void) {
  int ctx = 0;
  prs_interrupt_handler h = {on_sig, on_ret, &ctx};
  int id = prs_interrupt_add(&h);
  CHECK(id >= 0, "registered");
  atomic_store(&sig_calls, 0);
  atomic_store(&ret_calls, 0);
  atomic_store(&stop_flag, 0);
  atomic_store(&ret_after_sig, 0);
  double secs;
  /* after the C call returns, Lua must still be stopped by the hook */
  int rc = run("assert(wait_in_c()); reached = true; while true do end", 100, l_wait_in_c, &secs);
  CHECK(rc == PRSH_EXIT_ERROR, "status 1: %d", rc);
  CHECK(secs < 15, "the C wait was ended by on_signal: %.1f s", secs);
  CHECK(atomic_load(&sig_calls) == 1, "on_signal once: %d", atomic_load(&sig_calls));
  CHECK(atomic_load(&ret_calls) == 1 && ctx == 1, "on_return once: %d", atomic_load(&ret_calls));
  CHECK(atomic_load(&ret_after_sig), "on_return after on_signal");
  prs_interrupt_remove(id);
}

/* termination fires the same registry (the quick stop) and records the
 * first cause only */
static int term_sig, term_ret;
static void term_on_signal(void *ctx) { (void)ctx; term_sig++; }
static void term_on_return(void *ctx) { (void)ctx; term_ret = prs_interrupt_reason(); }
static void test_terminate_reason(void) {
  prs_interrupt_handler h = {term_on_signal, term_on_return, NULL};
  int id = prs_interrupt_add(&h);
  CHECK(id >= 0, "slot");
  CHECK(prs_interrupt_reason() == 0, "no reason before");
  prs_interrupt_terminate(SIGTERM);
  prs_interrupt_terminate(SIGHUP);
  CHECK(term_sig == 2, "on_signal ran for each: %d", term_sig);
  CHECK(prs_interrupt_settle() == 1 && term_ret == SIGTERM, "on_return sees the first cause: %d", term_ret);
  CHECK(!strcmp(prs_interrupt_reason_name(SIGTERM), "SIGTERM") && !strcmp(prs_interrupt_reason_name(SIGHUP), "SIGHUP") &&
            !strcmp(prs_interrupt_reason_name(PRS_INTERRUPT_EXIT), "os.exit"),
        "names");
  prs_interrupt_remove(id);
}

int main(void) {
  RUN(test_registry);
  RUN(test_lua_loop);
  RUN(test_blocked_in_c);
  RUN(test_terminate_reason); /* last: the reason is process-wide and sticks */
  return CHECK_DONE();
}
