/* vbus.c — the virtual CAN bus: an in-process broadcast medium with a
 * simulated clock.
 *
 * Every frame sent on one endpoint is copied, in send order, into the
 * receive ring of every other endpoint (as on a real bus, a node does not
 * hear itself). Delivery is instantaneous and deterministic: no threads, no
 * wall clock. Agents (drive simulators) are run from recv() and wait(), so
 * a request sent to a simulated drive is answered before the sender looks
 * for the answer, and wait() moves the clock from one agent event to the
 * next instead of sleeping: lockstep, faster than real time.
 *
 * The bus is single-threaded by design: whoever drives it (the shell, or the
 * rig's loop) must be the only thread touching its endpoints. Rings are
 * allocated when an endpoint is created; send/recv/wait never allocate. */
#include "prs_can.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct vep vep;

struct prs_vbus {
  vep *ep[PRS_VBUS_MAX_ENDPOINTS];
  prs_vbus_agent agent[PRS_VBUS_MAX_AGENTS];
  int nagents;
  int refs; /* open endpoints + 1 while the owner holds it */
  int pumping;
  uint64_t sent; /* frames sent on the bus, to see if agents talked to each other */
  double now;
};

struct vep {
  prs_can_transport t;
  prs_vbus *bus;
  int slot;
  unsigned head, tail; /* ring indices, tail - head = queued */
  uint32_t filter[64];
  int nfilter;
  prs_can_frame ring[PRS_VBUS_QUEUE];
};

static const prs_can_ops vops;

prs_vbus *prs_vbus_new(void) {
  prs_vbus *b = calloc(1, sizeof *b);
  if (b) b->refs = 1;
  return b;
}

static void unref(prs_vbus *b) {
  if (--b->refs == 0) free(b);
}

void prs_vbus_free(prs_vbus *b) {
  if (b) unref(b);
}

prs_vbus *prs_vbus_of(prs_can_transport *t) { return t && t->ops == &vops ? ((vep *)t)->bus : NULL; }

double prs_vbus_now(const prs_vbus *b) { return b->now; }

static int accepts(const vep *v, uint32_t id) {
  if (!v->nfilter) return 1;
  for (int i = 0; i < v->nfilter; i++)
    if (v->filter[i] == id) return 1;
  return 0;
}

static int vsend(prs_can_transport *t, const prs_can_frame *f, prs_can_err *e) {
  vep *me = (vep *)t;
  if (f->len > 8) return prs_can_fail(e, PRS_CAN_EINVAL, "%s: frame length %u > 8", t->name, f->len);
  prs_vbus *b = me->bus;
  prs_can_frame c = *f;
  c.t = b->now;
  for (int i = 0; i < PRS_VBUS_MAX_ENDPOINTS; i++) {
    vep *o = b->ep[i];
    if (!o || o == me || !accepts(o, c.id)) continue;
    if (o->tail - o->head >= PRS_VBUS_QUEUE) { o->t.stats.rx_dropped++; continue; }
    o->ring[o->tail++ % PRS_VBUS_QUEUE] = c;
  }
  t->stats.tx++;
  b->sent++;
  prs_can_trace(t, &c);
  return 0;
}

void prs_vbus_pump(prs_vbus *b) {
  if (b->pumping) return; /* an agent's own recv must not re-enter the agents */
  b->pumping = 1;
  /* Agents may answer each other (a frame from one triggers another), so
   * run until nobody has anything queued, bounded against ping-pong loops. */
  for (int round = 0; round < 16; round++) {
    uint64_t before = b->sent;
    for (int i = 0; i < b->nagents; i++) b->agent[i].step(b->agent[i].ctx, b->now);
    if (b->sent == before || b->nagents < 2) break;
  }
  b->pumping = 0;
}

static int vrecv(prs_can_transport *t, prs_can_frame *f, prs_can_err *e) {
  (void)e;
  vep *me = (vep *)t;
  if (me->head == me->tail) prs_vbus_pump(me->bus);
  if (me->head == me->tail) return 0;
  *f = me->ring[me->head++ % PRS_VBUS_QUEUE];
  t->stats.rx++;
  prs_can_trace(t, f);
  return 1;
}

static double next_event(prs_vbus *b) {
  double n = INFINITY;
  for (int i = 0; i < b->nagents; i++) {
    double x = b->agent[i].next_event(b->agent[i].ctx, b->now);
    if (x < n) n = x;
  }
  return n;
}

void prs_vbus_advance_to(prs_vbus *b, double t) {
  prs_vbus_pump(b);
  for (;;) {
    double n = next_event(b);
    if (!(n > b->now)) n = b->now + 1e-6; /* an agent that is always due still lets time pass */
    if (n > t) break;
    b->now = n;
    prs_vbus_pump(b);
  }
  if (t > b->now) b->now = t;
  prs_vbus_pump(b);
}

static int vwait(prs_can_transport *t, double deadline) {
  vep *me = (vep *)t;
  prs_vbus *b = me->bus;
  prs_vbus_pump(b);
  while (me->head == me->tail) {
    if (b->now >= deadline) return 0;
    double n = next_event(b);
    if (!(n > b->now)) n = b->now + 1e-6;
    b->now = n < deadline ? n : deadline;
    prs_vbus_pump(b);
  }
  return 1;
}

static double vnow(prs_can_transport *t) { return ((vep *)t)->bus->now; }

static int vfilter(prs_can_transport *t, const uint32_t *ids, int n, prs_can_err *e) {
  vep *me = (vep *)t;
  if (n < 0 || n > 64) return prs_can_fail(e, PRS_CAN_EINVAL, "%s: %d filters (0..64 allowed)", t->name, n);
  for (int i = 0; i < n; i++) me->filter[i] = ids[i];
  me->nfilter = n;
  return 0;
}

static void vclose(prs_can_transport *t) {
  vep *me = (vep *)t;
  prs_vbus *b = me->bus;
  b->ep[me->slot] = NULL;
  free(me);
  unref(b);
}

static const prs_can_ops vops = {vsend, vrecv, vwait, vnow, vfilter, vclose};

prs_can_transport *prs_vbus_endpoint(prs_vbus *b, prs_can_err *e) {
  int slot = -1;
  for (int i = 0; i < PRS_VBUS_MAX_ENDPOINTS && slot < 0; i++)
    if (!b->ep[i]) slot = i;
  if (slot < 0) {
    prs_can_fail(e, PRS_CAN_EINVAL, "virtual: all %d endpoints in use", PRS_VBUS_MAX_ENDPOINTS);
    return NULL;
  }
  vep *v = calloc(1, sizeof *v);
  if (!v) {
    prs_can_fail(e, PRS_CAN_ENOMEM, "virtual: out of memory");
    return NULL;
  }
  v->t.ops = &vops;
  snprintf(v->t.name, sizeof v->t.name, "virtual");
  v->bus = b;
  v->slot = slot;
  b->ep[slot] = v;
  b->refs++;
  return &v->t;
}

int prs_vbus_add_agent(prs_vbus *b, const prs_vbus_agent *a, prs_can_err *e) {
  if (b->nagents == PRS_VBUS_MAX_AGENTS)
    return prs_can_fail(e, PRS_CAN_EINVAL, "virtual: all %d agent slots in use", PRS_VBUS_MAX_AGENTS);
  b->agent[b->nagents++] = *a;
  return 0;
}

void prs_vbus_remove_agent(prs_vbus *b, void *ctx) {
  for (int i = 0; i < b->nagents; i++)
    if (b->agent[i].ctx == ctx) {
      memmove(&b->agent[i], &b->agent[i + 1], (size_t)(b->nagents - i - 1) * sizeof b->agent[0]);
      b->nagents--;
      i--;
    }
}
