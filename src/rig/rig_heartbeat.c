/* rig_heartbeat.c — the host's heartbeat on a real bus: a thread and a
 * socket of its own.
 *
 * Why its own thread: the drives' heartbeat consumer (0x1016) is what stops
 * them when the host goes, so the heartbeat must stop exactly when the
 * process does (killed, crashed, frozen) and at no other time: not while
 * the real-time loop is stopped for homing or SDO work, not while Lua
 * thinks, not between runs. A thread that does nothing else, sending
 * 0x700 + node = 0x05 (operational) on absolute CLOCK_MONOTONIC deadlines,
 * has that property; a heartbeat sent from the loop would not.
 *
 * Why its own socket: the CANopen master and its transport belong to
 * whichever thread owns them (rig_internal.h); a second SocketCAN socket on
 * the same interface shares nothing with them. Its receive queue is
 * filtered to the heartbeat's own id (which it does not receive back unless
 * own messages are enabled) and drained each period in case they are.
 *
 * The virtual bus has no threads that may send; rig_virtual.c produces the
 * heartbeat in the bus's own time instead. */
#define _GNU_SOURCE
#include "rig_internal.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

struct rig_hb_thread {
  prs_can_transport *t;
  pthread_t th;
  atomic_int stop;
  atomic_ullong sent, failed;
  int node;
  double period;
};

static void *hb_main(void *arg) {
  rig_hb_thread *h = arg;
  sigset_t ss;
  sigfillset(&ss);
  pthread_sigmask(SIG_BLOCK, &ss, NULL); /* every signal is the main thread's */
  prs_can_frame f = {.id = PRS_CO_HEARTBEAT + (uint32_t)h->node, .len = 1, .data = {PRS_NMT_S_OPERATIONAL}};
  struct timespec next;
  clock_gettime(CLOCK_MONOTONIC, &next);
  long step = (long)llround(h->period * 1e9);
  while (!atomic_load(&h->stop)) {
    prs_can_frame junk;
    while (prs_can_recv(h->t, &junk, NULL) > 0) {
    }
    if (prs_can_send(h->t, &f, NULL) == 0) atomic_fetch_add(&h->sent, 1);
    else atomic_fetch_add(&h->failed, 1); /* link down: the drives' consumers will see it */
    next.tv_nsec += step;
    while (next.tv_nsec >= 1000000000L) {
      next.tv_nsec -= 1000000000L;
      next.tv_sec++;
    }
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL) == EINTR) {
    }
  }
  return NULL;
}

rig_hb_thread *rig_hb_thread_start(const char *spec, int node, double period, int priority, prs_error *err) {
  rig_hb_thread *h = calloc(1, sizeof *h);
  if (!h) {
    prs_fail(err, PRS_ENOMEM, "out of memory for the heartbeat thread");
    return NULL;
  }
  h->node = node;
  h->period = period;
  prs_can_err ce;
  if (!(h->t = prs_can_open(spec, &ce))) {
    if (err) *err = ce;
    prs_error_wrap(err, "host heartbeat: ");
    free(h);
    return NULL;
  }
  uint32_t id = PRS_CO_HEARTBEAT + (uint32_t)node;
  if (h->t->ops->set_filter) h->t->ops->set_filter(h->t, &id, 1, NULL);
  /* above the real-time loop's priority when allowed: the heartbeat is the
   * last thing that should starve */
  pthread_attr_t at;
  pthread_attr_init(&at);
  struct sched_param sp = {.sched_priority = priority < 99 ? priority + 1 : 99};
  pthread_attr_setinheritsched(&at, PTHREAD_EXPLICIT_SCHED);
  pthread_attr_setschedpolicy(&at, SCHED_FIFO);
  pthread_attr_setschedparam(&at, &sp);
  int e = pthread_create(&h->th, &at, hb_main, h);
  pthread_attr_destroy(&at);
  if (e) e = pthread_create(&h->th, NULL, hb_main, h); /* SCHED_FIFO not permitted: normal priority */
  if (e) {
    prs_can_close(h->t);
    free(h);
    prs_fail(err, e == EAGAIN ? PRS_ENOMEM : PRS_EINVAL, "cannot start the host heartbeat thread: %s", strerror(e));
    return NULL;
  }
  return h;
}

void rig_hb_thread_stop(rig_hb_thread *h) {
  if (!h) return;
  atomic_store(&h->stop, 1);
  pthread_join(h->th, NULL);
  prs_can_close(h->t);
  free(h);
}

uint64_t rig_hb_thread_sent(const rig_hb_thread *h) { return h ? atomic_load(&((rig_hb_thread *)h)->sent) : 0; }
