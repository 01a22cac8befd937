/* co_nmt.c — NMT slave state machine and heartbeat producer (CiA 301
 * 7.2.8.3 and 7.2.8.3.2.2): boot-up, start/stop/pre-operational from the
 * master's NMT frames, the heartbeat at the period of 0x1017, and the
 * error behaviour 0x1029:1 (what a communication error does to the NMT
 * state).
 *
 * The resets are reported to the owner rather than done here: what a
 * reset node restores (the whole dictionary, or only the communication
 * area) belongs to the device, this object only knows its own state. */
#include "prs_co_slave.h"

#include <math.h>

void prs_nmt_slave_boot(prs_nmt_slave *n, double now, prs_can_frame *bootup) {
  *bootup = (prs_can_frame){0};
  bootup->id = prs_cob_heartbeat(n->id);
  bootup->len = 1;
  bootup->data[0] = PRS_NMT_S_BOOTUP;
  n->state = PRS_NMT_S_PREOP;
  n->next_hb = now + n->hb_ms * 1e-3;
}

int prs_nmt_slave_rx(prs_nmt_slave *n, const prs_can_frame *f) {
  if (f->id != PRS_CO_NMT || f->len < 2 || (f->data[1] != 0 && f->data[1] != n->id)) return 0;
  switch (f->data[0]) {
  case PRS_NMT_START: n->state = PRS_NMT_S_OPERATIONAL; break;
  case PRS_NMT_STOP: n->state = PRS_NMT_S_STOPPED; break;
  case PRS_NMT_PREOP: n->state = PRS_NMT_S_PREOP; break;
  case PRS_NMT_RESET:
  case PRS_NMT_RESET_COMM: break;
  default: return 0;
  }
  return f->data[0];
}

void prs_nmt_slave_hb_set(prs_nmt_slave *n, double now) { n->next_hb = now + n->hb_ms * 1e-3; }

int prs_nmt_slave_heartbeat(prs_nmt_slave *n, double now, prs_can_frame *hb) {
  if (!n->hb_ms || now < n->next_hb - 1e-9) return 0;
  *hb = (prs_can_frame){0};
  hb->id = prs_cob_heartbeat(n->id);
  hb->len = 1;
  hb->data[0] = n->state;
  n->next_hb += n->hb_ms * 1e-3;
  if (n->next_hb < now) n->next_hb = now + n->hb_ms * 1e-3; /* late (a stall): no burst of catch-up beats */
  return 1;
}

double prs_nmt_slave_next(const prs_nmt_slave *n) { return n->hb_ms ? n->next_hb : INFINITY; }

int prs_nmt_slave_comm_error(prs_nmt_slave *n) {
  uint8_t was = n->state;
  if (n->err_comm == PRS_ERRBEH_PREOP && was == PRS_NMT_S_OPERATIONAL) n->state = PRS_NMT_S_PREOP;
  else if (n->err_comm == PRS_ERRBEH_STOPPED) n->state = PRS_NMT_S_STOPPED;
  return n->state != was;
}
