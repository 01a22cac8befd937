/* co_hbconsumer.c — heartbeat consumer, 0x1016 (CiA 301 7.2.8.3.2.2): the
 * slave watches other nodes' heartbeats (typically the master's) and
 * reports when one stays away longer than its entry's time.
 *
 * Monitoring of an entry starts with the first heartbeat seen after it was
 * written (as CiA 301 says: a consumer does not time out a node that never
 * spoke), and a timeout is reported once, until that node is heard again. */
#include "prs_co_slave.h"

#include <math.h>

void prs_hb_consumer_init(prs_hb_consumer *c) {
  c->n = PRS_HBC_MAX;
  for (int k = 0; k < PRS_HBC_MAX; k++) {
    c->entry[k] = 0;
    c->last[k] = -1;
  }
}

uint32_t prs_hb_consumer_check_entry(const prs_hb_consumer *c, int sub, uint32_t v) {
  if (v & 0xFF800000u) return PRS_SDO_AB_VALUE; /* bits 24..31 reserved, node ids 0..127 */
  if (!(v >> 16 & 0x7F) || !(v & 0xFFFF)) return 0; /* node 0 or time 0: the entry is unused */
  for (int k = 0; k < PRS_HBC_MAX; k++)
    if (k != sub - 1 && (c->entry[k] & 0xFFFF) && (c->entry[k] >> 16 & 0x7F) == (v >> 16 & 0x7F)) return PRS_SDO_AB_PARAM_INCOMPAT;
  return 0;
}

void prs_hb_consumer_written(prs_hb_consumer *c, int sub) {
  if (sub >= 1 && sub <= PRS_HBC_MAX) c->last[sub - 1] = -1;
}

static unsigned entry_node(uint32_t e) { return e >> 16 & 0x7F; }
static double entry_time(uint32_t e) { return (e & 0xFFFF) * 1e-3; }

void prs_hb_consumer_rx(prs_hb_consumer *c, const prs_can_frame *f, double now) {
  if (prs_cob_function(f->id) != PRS_CO_HEARTBEAT || f->len < 1) return;
  for (int k = 0; k < PRS_HBC_MAX; k++)
    if (c->entry[k] && entry_node(c->entry[k]) == prs_cob_node(f->id)) c->last[k] = now;
}

int prs_hb_consumer_check(prs_hb_consumer *c, double now) {
  int lost = 0;
  for (int k = 0; k < PRS_HBC_MAX; k++) {
    double tmo = entry_time(c->entry[k]);
    if (c->entry[k] && tmo > 0 && c->last[k] >= 0 && now - c->last[k] > tmo + 1e-9) {
      c->last[k] = -1;
      lost++;
    }
  }
  return lost;
}

double prs_hb_consumer_next(const prs_hb_consumer *c) {
  double t = INFINITY;
  for (int k = 0; k < PRS_HBC_MAX; k++)
    if (c->entry[k] && c->last[k] >= 0) {
      double d = c->last[k] + entry_time(c->entry[k]) + 2e-6; /* just past the deadline: check sees it expired */
      if (d < t) t = d;
    }
  return t;
}
