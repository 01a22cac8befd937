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
 * stream. */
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
  case PRS_DSIM_CLEAR: n->inj_nohb = n->inj_nosdo = n->inj_silent = n->stuck = 0; break;
  default: return prs_can_fail(e, PRS_CAN_EINVAL, "unknown fault %d", (int)f);
  }
  dsim_update_sw(n);
  return 0;
}

int prs_dsim_inject_at(prs_dsim *s, double t, int node, prs_dsim_fault f, uint16_t code, prs_can_err *e) {
  if (!dsim_find_node(s, node)) return prs_can_fail(e, PRS_CAN_EINVAL, "no simulated drive with node id %d", node);
  if (f < PRS_DSIM_NO_HEARTBEAT || f > PRS_DSIM_CLEAR) return prs_can_fail(e, PRS_CAN_EINVAL, "unknown fault %d", (int)f);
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

int prs_dsim_fault_parse(const char *name) {
  static const char *const nm[] = {"no_heartbeat", "no_sdo", "silent", "emcy", "following_error", "stuck_fault", "clear"};
  for (int i = 0; i < 7; i++)
    if (!strcmp(name, nm[i])) return i + 1;
  return -1;
}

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

