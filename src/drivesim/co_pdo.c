/* co_pdo.c — process data objects of a slave (CiA 301 7.2.2): the
 * communication records 0x1400/0x1800, the mapping records 0x1600/0x1A00
 * with the remap sequence's checks, RPDOs applied at once or at the next
 * SYNC, TPDOs on every n-th SYNC or on their event timer, and the RPDO's
 * event timer as a receive deadline (CiA 301 4.2: a drive that gets no
 * set-point in time says so with EMCY 0x8250 rather than hold the last).
 *
 * The checks are those an EPOS4 makes, so a master that configures the
 * simulator would configure the real drive: a valid PDO's COB-ID cannot
 * change (invalidate first), the mapping can only be edited while the PDO
 * is invalid and its count is 0, entries must exist, be mappable in that
 * direction and have their object's size, and the whole fits 64 bits. */
#include "prs_co_slave.h"

#include <math.h>
#include <string.h>

void prs_slave_pdo_default(prs_slave_pdo *p, int k, int tx, uint8_t id, const uint32_t *map, int nmap) {
  memset(p, 0, sizeof *p);
  p->nsub = 5;
  p->cob = (tx ? prs_cob_tpdo(k + 1, id) : prs_cob_rpdo(k + 1, id)) | (k ? PRS_CO_COB_INVALID : 0);
  p->trans = 1;
  for (int i = 0; i < nmap && i < 8; i++) p->map[i] = map[i];
  p->nmap = (uint8_t)nmap;
  p->deadline = INFINITY;
}

int prs_slave_pdo_valid(const prs_slave_pdo *p) { return !(p->cob & PRS_CO_COB_INVALID); }

uint32_t prs_slave_pdo_check(const prs_slave_pdo *p, const prs_od *od, int tx, int comm, uint8_t sub, uint32_t v) {
  if (comm) {
    if (sub == 1) {
      if (v & 0x20000000u) return PRS_SDO_AB_VALUE; /* 29-bit identifiers not supported */
      int now_valid = !(v & PRS_CO_COB_INVALID);
      if (prs_slave_pdo_valid(p) && now_valid && (v & 0x7FF) != (p->cob & 0x7FF)) return PRS_SDO_AB_VALUE;
      if (now_valid && ((v & 0x7FF) < prs_cob_tpdo(1, 1) || (v & 0x7FF) > prs_cob_rpdo(4, 127))) return PRS_SDO_AB_VALUE;
      return 0;
    }
    if (sub == 2) return (v > 240 && v < 254) ? PRS_SDO_AB_VALUE : 0;
    return 0;
  }
  if (prs_slave_pdo_valid(p)) return PRS_SDO_AB_ACCESS; /* PDO valid: invalidate it first (remap sequence) */
  if (sub == 0) {
    if (v > 8) return PRS_SDO_AB_VALUE_HIGH;
    int bits = 0;
    for (uint32_t i = 0; i < v; i++) {
      if (!p->map[i]) return PRS_SDO_AB_NO_MAP;
      bits += (int)(p->map[i] & 0xFF);
    }
    return bits > 64 ? PRS_SDO_AB_MAP_LEN : 0;
  }
  if (p->nmap) return PRS_SDO_AB_ACCESS; /* entries only while the count is 0 */
  if (v == 0) return 0;
  int ix;
  const prs_od_entry *m = prs_od_find(od, (uint16_t)(v >> 16), (uint8_t)(v >> 8), &ix);
  if (!m) return ix ? PRS_SDO_AB_NO_SUB : PRS_SDO_AB_NO_OBJECT;
  if (!(m->access & PRS_OD_MAP) || (v & 0xFF) != (uint32_t)m->size * 8 || !(m->access & (tx ? PRS_OD_R : PRS_OD_W)))
    return PRS_SDO_AB_NO_MAP;
  return 0;
}

int prs_tpdo_build(const prs_slave_pdo *p, const prs_od *od, prs_can_frame *f) {
  *f = (prs_can_frame){0};
  f->id = p->cob & 0x7FF;
  int pos = 0;
  for (int i = 0; i < p->nmap; i++) {
    uint8_t buf[8];
    size_t len = 0;
    uint32_t m = p->map[i];
    if (prs_od_read(od, (uint16_t)(m >> 16), (uint8_t)(m >> 8), buf, sizeof buf, &len) || pos + (int)len > 8) return 0;
    memcpy(f->data + pos, buf, len);
    pos += (int)len;
  }
  f->len = (uint8_t)pos;
  return 1;
}

int prs_tpdo_sync_due(prs_slave_pdo *p) {
  if (!prs_slave_pdo_valid(p) || p->trans == 0 || p->trans > 240) return 0;
  if (++p->count < p->trans) return 0;
  p->count = 0;
  return 1;
}

static int has_timer(const prs_slave_pdo *p) { return prs_slave_pdo_valid(p) && p->trans >= 254 && p->event; }

int prs_tpdo_timer_due(prs_slave_pdo *p, double now) {
  if (!has_timer(p) || now < p->next_t - 1e-9) return 0;
  p->next_t = now + p->event * 1e-3;
  return 1;
}

double prs_tpdo_timer_next(const prs_slave_pdo *p) { return has_timer(p) ? p->next_t : INFINITY; }

void prs_tpdo_timer_arm(prs_slave_pdo *p, double now) { p->next_t = now + p->event * 1e-3; }

int prs_rpdo_rx(prs_slave_pdo *p, const prs_can_frame *f) {
  if (!prs_slave_pdo_valid(p) || f->id != (p->cob & 0x7FF)) return 0;
  if (p->trans <= 240) {
    p->pending = *f;
    p->has_pending = 1;
    return 1;
  }
  return 2;
}

int prs_rpdo_apply(const prs_slave_pdo *p, prs_od *od, const prs_can_frame *f) {
  int pos = 0, need = 0;
  for (int i = 0; i < p->nmap; i++) need += (int)(p->map[i] & 0xFF) / 8;
  if (f->len < need) return -1;
  for (int i = 0; i < p->nmap; i++) {
    uint32_t m = p->map[i];
    const prs_od_entry *en = prs_od_find(od, (uint16_t)(m >> 16), (uint8_t)(m >> 8), NULL);
    int len = (int)(m & 0xFF) / 8;
    if (en) prs_od_write_internal(od, en, f->data + pos, (size_t)len);
    pos += len;
  }
  return 0;
}

void prs_rpdo_deadline_rx(prs_slave_pdo *p, double now) { p->deadline = p->event ? now + p->event * 1e-3 : INFINITY; }

int prs_rpdo_deadline_check(prs_slave_pdo *p, double now) {
  if (!p->event || !prs_slave_pdo_valid(p) || now <= p->deadline + 1e-9) return 0;
  p->deadline = INFINITY; /* once per lapse: the next reception rearms */
  return 1;
}

void prs_rpdo_deadline_stop(prs_slave_pdo *p) { p->deadline = INFINITY; }

double prs_rpdo_deadline_next(const prs_slave_pdo *p) {
  return p->event && prs_slave_pdo_valid(p) && isfinite(p->deadline) ? p->deadline + 2e-6 : INFINITY;
}
