/* interrupt.c — the Ctrl-C callback registry (see prs_interrupt.h).
 *
 * Lock-free on purpose: the signal handler may run between any two
 * instructions of prs_interrupt_add, so each slot is claimed and published
 * with atomics (ctx and on_return written before on_signal goes live, and
 * the slot only freed after it is unpublished). */
#include "prs_interrupt.h"

#include <signal.h>
#include <stdatomic.h>
#include <stddef.h>

typedef void (*cb)(void *);

static struct {
  atomic_int used;          /* 0 free, 1 claimed */
  _Atomic(cb) on_signal;
  _Atomic(cb) on_return;
  void *_Atomic ctx;
} slots[PRS_INTERRUPT_MAX];

static atomic_ulong fired;
static atomic_int reason; /* first termination's cause; 0 none */
static unsigned long settled;

int prs_interrupt_add(const prs_interrupt_handler *h) {
  if (!h || (!h->on_signal && !h->on_return)) return -1;
  for (int i = 0; i < PRS_INTERRUPT_MAX; i++) {
    int expect = 0;
    if (atomic_compare_exchange_strong(&slots[i].used, &expect, 1)) {
      atomic_store(&slots[i].ctx, h->ctx);
      atomic_store(&slots[i].on_return, h->on_return);
      atomic_store(&slots[i].on_signal, h->on_signal);
      return i;
    }
  }
  return -1;
}

void prs_interrupt_remove(int handle) {
  if (handle < 0 || handle >= PRS_INTERRUPT_MAX) return;
  atomic_store(&slots[handle].on_signal, NULL);
  atomic_store(&slots[handle].on_return, NULL);
  atomic_store(&slots[handle].ctx, NULL);
  atomic_store(&slots[handle].used, 0);
}

void prs_interrupt_fire(void) {
  atomic_fetch_add(&fired, 1);
  for (int i = 0; i < PRS_INTERRUPT_MAX; i++) {
    cb f = atomic_load(&slots[i].on_signal);
    if (f) f(atomic_load(&slots[i].ctx));
  }
}

unsigned long prs_interrupt_count(void) { return atomic_load(&fired); }

int prs_interrupt_settle(void) {
  unsigned long now = atomic_load(&fired);
  if (now == settled) return 0;
  settled = now;
  for (int i = 0; i < PRS_INTERRUPT_MAX; i++) {
    cb f = atomic_load(&slots[i].on_return);
    if (f) f(atomic_load(&slots[i].ctx));
  }
  return 1;
}

void prs_interrupt_terminate(int why) {
  int expect = 0;
  atomic_compare_exchange_strong(&reason, &expect, why); /* the first cause is the one reported */
  prs_interrupt_fire();
}

int prs_interrupt_reason(void) { return atomic_load(&reason); }

const char *prs_interrupt_reason_name(int why) {
  switch (why) {
  case 0: return "Ctrl-C";
  case SIGHUP: return "SIGHUP";
  case SIGQUIT: return "SIGQUIT";
  case SIGTERM: return "SIGTERM";
  case PRS_INTERRUPT_EXIT: return "os.exit";
  case PRS_INTERRUPT_CLOSE: return "close";
  default: return "a signal";
  }
}
