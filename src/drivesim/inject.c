/* inject.c — fault injection: what a test (or prsh-drivesim's --inject)
 * makes a simulated drive do wrong, now (prs_dsim_inject) or at a bus time
 * (prs_dsim_inject_at).
 *
 * Scheduled faults live in the simulator, not in whoever drives the bus:
 * the simulator applies each in the step that reaches its time, so an
 * injection is part of the drive's behaviour and happens at the same
 * simulated instant whether the bus is stepped by a Lua script, the rig's
 * real-time loop or the standalone process. The queue is a small sorted
 * array (ties keep call order): a test schedules a handful, never a
 * stream.
 *
 * sdo_late models the busy device of issue 11 (CANopenNode's canopend
 * answering after the master's timeout x retries): each request is handled
 * when it arrives (a write is applied then) but its answer is held back
 * `code` ms, so the master sees an answer that belongs to a transfer it
 * has given up on, perhaps of the other kind. */
#include "dsim.h"

#include <math.h>
#include <string.h>

int prs_dsim_inject(prs_dsim *s, int node, prs_dsim_fault f, uint16_t code, prs_can_err *e) {
  dnode *n = dsim_find_node(s, node);
  if (!n) return prs_can_fail(e, PRS_CAN_EINVAL, "no simulated drive with node id %d", node);
  switch (f) {
  case PRS_DSIM_NO_HEARTBEAT: n->inj_nohb = 1; break;
  case PRS_DSIM_NO_SDO: n->inj_nosdo = 1; break;
  case PRS_DSIM_SILENT: n->inj_silent = 1; break;
  case PRS_DSIM_EMCY: dsim_enter_fault(n, code ? code : 0x2310); break;
  case PRS_DSIM_FOLLOWING_ERROR: n->fe_flag = 1; dsim_enter_fault(n, 0x8611); break;
  case PRS_DSIM_STUCK_FAULT: n->stuck = 1; dsim_enter_fault(n, code ? code : 0x4210); break;
  case PRS_DSIM_CLEAR: n->inj_nohb = n->inj_nosdo = n->inj_silent = n->stuck = 0; n->sdo_late_ms = 0; break; /* answers held back still go */
  case PRS_DSIM_SDO_LATE: n->sdo_late_ms = code ? code : 200; break;
  default: return prs_can_fail(e, PRS_CAN_EINVAL, "unknown fault %d", (int)f);
  }
  dsim_update_sw(n);
  return 0;
}

int prs_dsim_inject_at(prs_dsim *s, double t, int node, prs_dsim_fault f, uint16_t code, prs_can_err *e) {
  if (!dsim_find_node(s, node)) return prs_can_fail(e, PRS_CAN_EINVAL, "no simulated drive with node id %d", node);
  if (f < PRS_DSIM_NO_HEARTBEAT || f > PRS_DSIM_SDO_LATE) return prs_can_fail(e, PRS_CAN_EINVAL, "unknown fault %d", (int)f);
  if (!isfinite(t)) return prs_can_fail(e, PRS_CAN_EINVAL, "fault time %g is not finite", t);
  if (s->nsched >= PRS_DSIM_MAX_SCHEDULED)
    return prs_can_fail(e, PRS_CAN_EINVAL, "%d faults already scheduled (the limit)", PRS_DSIM_MAX_SCHEDULED);
  int k = s->nsched;
  while (k > 0 && s->sched[k - 1].t > t) k--;
  memmove(s->sched + k + 1, s->sched + k, (size_t)(s->nsched - k) * sizeof s->sched[0]);
  s->sched[k].t = t;
  s->sched[k].node = node;
  s->sched[k].fault = (int)f;
  s->sched[k].code = code;
  s->nsched++;
  return 0;
}

void prs_dsim_unschedule(prs_dsim *s) { s->nsched = 0; }
int prs_dsim_pending(const prs_dsim *s) { return s->nsched; }

static const char *const fault_nm[] = {"no_heartbeat", "no_sdo", "silent", "emcy", "following_error", "stuck_fault", "clear", "sdo_late"};
#define NFAULTS (int)(sizeof fault_nm / sizeof fault_nm[0])

int prs_dsim_fault_parse(const char *name) {
  for (int i = 0; i < NFAULTS; i++)
    if (!strcmp(name, fault_nm[i])) return i + 1;
  return -1;
}

const char *prs_dsim_fault_name(int f) { return f >= 1 && f <= NFAULTS ? fault_nm[f - 1] : "?"; }

void dsim_apply_scheduled(prs_dsim *s, double now) {
  int k = 0;
  while (k < s->nsched && s->sched[k].t <= now) {
    prs_dsim_inject(s, s->sched[k].node, (prs_dsim_fault)s->sched[k].fault, s->sched[k].code, NULL);
    k++;
  }
  if (k) {
    memmove(s->sched, s->sched + k, (size_t)(s->nsched - k) * sizeof s->sched[0]);
    s->nsched -= k;
  }
}


void dsim_sdo_answer(dnode *n, const prs_can_frame *rsp, double now) {
  if (!n->sdo_late_ms && !n->nlate) {
    dsim_send(n, rsp);
    return;
  }
  if (n->nlate == DSIM_MAX_LATE) { /* full: the oldest goes now */
    dsim_send(n, &n->late[0].f);
    memmove(n->late, n->late + 1, (size_t)(--n->nlate) * sizeof n->late[0]);
  }
  /* after sdo_late is cleared, answers still queue behind the held ones: a device answers in order */
  double t = now + n->sdo_late_ms * 1e-3;
  if (n->nlate && t < n->late[n->nlate - 1].t) t = n->late[n->nlate - 1].t;
  n->late[n->nlate].t = t;
  n->late[n->nlate].f = *rsp;
  n->nlate++;
}

void dsim_sdo_late_flush(dnode *n, double now) {
  int k = 0;
  while (k < n->nlate && n->late[k].t <= now + 1e-9) dsim_send(n, &n->late[k++].f);
  if (k) {
    memmove(n->late, n->late + k, (size_t)(n->nlate - k) * sizeof n->late[0]);
    n->nlate -= k;
  }
}

double dsim_sdo_late_next(const dnode *n) { return n->nlate ? n->late[0].t : INFINITY; }
