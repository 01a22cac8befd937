/* drive_od.c — the object dictionary of one simulated drive: its power-on
 * values (EPOS4-like: the objects prsh and a CiA 402 master use), the
 * table that binds each index:sub to a field of the node or of one of its
 * CiA 301 service objects, and the write hook that validates a value before
 * the SDO server stores it and tells the services after.
 *
 * Validation answers with the abort codes an EPOS4 gives for the same
 * write, so that a script which configures the simulator configures the
 * real drive (only the homing methods and quick stop options the
 * simulator implements are accepted).
 *
 * The protection objects (issue 11): 0x1016 heartbeat consumer, 0x1029:1
 * error behaviour, 0x6007 abort connection option code, the RPDO event
 * timers 0x1400..0x1403:5 as receive deadlines, and 0x607D software
 * position limits; what each does is in drivesim.c and cia402_drive.c. */
#include "dsim.h"

#include <stddef.h>
#include <stdio.h>
#include <string.h>

void dsim_node_defaults(dnode *n, int comm_only) {
  prs_dsim *s = n->sim;
  n->device_type = 0x00020192u; /* CiA 402, servo drive */
  snprintf(n->name, sizeof n->name, "prsh drivesim axis %d", n->axis + 1);
  snprintf(n->hw, sizeof n->hw, "sim");
  snprintf(n->swv, sizeof n->swv, "prsh %s", prs_version());
  n->nmt.id = n->id;
  n->nmt.hb_ms = s->c.heartbeat_ms;
  n->sync_cob = PRS_CO_SYNC;
  n->emcy_cob = prs_cob_emcy(n->id);
  n->cycle_us = 0;
  n->id_n = 4;
  n->nmt.err_n = 1;
  n->nmt.err_comm = PRS_ERRBEH_PREOP; /* CiA 301's default: PDOs stop, SDO still works for recovery */
  prs_hb_consumer_init(&n->hbc);
  n->vendor = 0x000000FBu; /* maxon's CiA vendor id is 0xFB; the product code below says it is simulated */
  n->product = 0x5053494Du; /* "MISP" */
  n->revision = 0x00010000u;
  n->serial = 1000u + n->id;
  /* PDO k: controlword plus the set-point (receive) or the actual value
   * (transmit) of mode k: -, position, velocity, torque */
  static const uint32_t rmap[4][2] = {{0x60400010u, 0}, {0x60400010u, 0x607A0020u}, {0x60400010u, 0x60FF0020u}, {0x60400010u, 0x60710010u}};
  static const uint32_t tmap[4][2] = {{0x60410010u, 0}, {0x60410010u, 0x60640020u}, {0x60410010u, 0x606C0020u}, {0x60410010u, 0x60770010u}};
  for (int k = 0; k < PRS_SLAVE_PDOS; k++) {
    prs_slave_pdo_default(&n->rpdo[k], k, 0, n->id, rmap[k], rmap[k][1] ? 2 : 1);
    prs_slave_pdo_default(&n->tpdo[k], k, 1, n->id, tmap[k], tmap[k][1] ? 2 : 1);
  }
  if (comm_only) return;
  prs_emcy_producer_init(&n->emcy, n->id);
  n->cw = n->cw_prev = 0;
  n->mode = n->mode_disp = 0;
  n->mode_pending = 0;
  n->target_pos = n->target_vel = 0;
  n->target_torque = 0;
  n->max_torque = 3000;
  n->rated_torque = s->c.rated_torque;
  n->rated_current = s->c.rated_current;
  n->fe_window = 2000;
  n->fe_timeout = 0;
  n->lim_n = 2;
  n->sw_lim[0] = -2147483647 - 1;
  n->sw_lim[1] = 2147483647;
  n->hs_n = 2;
  n->hm_method = 37;
  n->hm_speed[0] = 2000;
  n->hm_speed[1] = 1000;
  n->hm_acc = 100000;
  n->cur_threshold = 1500;
  n->home_offset = 0;
  n->prof_vel = 4000;
  n->prof_acc = 100000;
  n->qs_option = 2;
  n->abort_opt = 3; /* quick stop: EPOS4's default as far as known (not confirmed from maxon's manual) */
  n->ip_n = 2;
  n->ip_period = 5;
  n->ip_exp = -3;
  n->err_code = 0;
  n->avg_n = 1;
  n->state = PRS_402_SWITCH_ON_DISABLED;
  n->zero_th1 = 0;
  n->hm_phase = 0;
  n->fe_flag = 0;
  n->lim_active = n->lim_reported = 0;
}

/* Which PDO record an index is: 1 communication, 2 mapping, 0 none. */
static int pdo_of(dnode *n, uint16_t index, prs_slave_pdo **p, int *tx) {
  int k = index & 0x1FF;
  if (index >= 0x1400 && index <= 0x1403) { *p = &n->rpdo[k]; *tx = 0; return 1; }
  if (index >= 0x1600 && index <= 0x1603) { *p = &n->rpdo[k]; *tx = 0; return 2; }
  if (index >= 0x1800 && index <= 0x1803) { *p = &n->tpdo[k]; *tx = 1; return 1; }
  if (index >= 0x1A00 && index <= 0x1A03) { *p = &n->tpdo[k]; *tx = 1; return 2; }
  return 0;
}

static uint32_t u32of(const uint8_t *d, size_t len) {
  uint32_t v = 0;
  for (size_t i = len; i-- > 0;) v = v << 8 | d[i];
  return v;
}

static uint32_t check_value(const dnode *n, const prs_od_entry *en, uint32_t v) {
  switch (en->index) {
  case 0x1016: return prs_hb_consumer_check_entry(&n->hbc, en->sub, v);
  case 0x1029: return v > PRS_ERRBEH_STOPPED ? PRS_SDO_AB_VALUE : 0;
  case 0x6007: return (int16_t)v < 0 || (int16_t)v > 3 ? PRS_SDO_AB_VALUE : 0; /* negative: manufacturer-specific, none simulated */
  case 0x607D:
    if (en->sub == 1 && (int32_t)v > n->sw_lim[1]) return PRS_SDO_AB_MAX_LT_MIN;
    if (en->sub == 2 && (int32_t)v < n->sw_lim[0]) return PRS_SDO_AB_MAX_LT_MIN;
    return 0;
  case 0x6060:
    switch ((int8_t)v) {
    case PRS_402_PP: case PRS_402_PV: case PRS_402_HM: case PRS_402_CSP: case PRS_402_CSV: case PRS_402_CST: return 0;
    default: return PRS_SDO_AB_VALUE;
    }
  case 0x6098:
    switch ((int8_t)v) {
    case 35: case 37: case -1: case -2: case -3: case -4: return 0;
    default: return PRS_SDO_AB_VALUE; /* switch-based methods need switches the simulator does not have */
    }
  case 0x605A:
    switch ((int16_t)v) {
    case 0: case 1: case 2: case 5: case 6: return 0;
    default: return PRS_SDO_AB_VALUE;
    }
  case 0x1003: return v ? PRS_SDO_AB_VALUE : 0; /* only 0 (clear the history) may be written */
  case 0x6076: case 0x6075: return v ? 0 : PRS_SDO_AB_VALUE_LOW;
  default: return 0;
  }
}

static uint32_t hook(void *ctx, const prs_od_entry *en, const uint8_t *d, size_t len, int stored) {
  dnode *n = ctx;
  uint32_t v = u32of(d, len);
  prs_slave_pdo *p;
  int tx;
  int kind = pdo_of(n, en->index, &p, &tx);
  if (!stored) return kind ? prs_slave_pdo_check(p, &n->od, tx, kind == 1, en->sub, v) : check_value(n, en, v);
  double now = n->sim->tphys;
  if (en->index == 0x6040) dsim_cw_changed(n);
  else if (en->index == 0x6060) dsim_mode_written(n);
  else if (en->index == 0x1017) prs_nmt_slave_hb_set(&n->nmt, now);
  else if (en->index == 0x1016) prs_hb_consumer_written(&n->hbc, en->sub);
  else if (en->index == 0x1003) memset(n->emcy.field, 0, sizeof n->emcy.field);
  else if (en->index == 0x607A || en->index == 0x607D) dsim_target_pos_written(n);
  else if (kind == 1 && tx && en->sub == 5) prs_tpdo_timer_arm(p, now);
  else if (kind == 1 && !tx && (en->sub == 5 || en->sub == 1)) prs_rpdo_deadline_stop(p); /* monitoring resumes with the next RPDO */
  return 0;
}

#define E(i, s, ty, ac, p) do { if (k >= DSIM_NENT) goto overflow; en[k].index = (i); en[k].sub = (s); en[k].type = (ty); en[k].access = (ac); en[k].ptr = (p); en[k].size = 0; k++; } while (0)
#define ES(i, s, cap, p) do { if (k >= DSIM_NENT) goto overflow; en[k].index = (i); en[k].sub = (s); en[k].type = PRS_OD_STR; en[k].access = PRS_OD_R; en[k].ptr = (p); en[k].size = (cap); k++; } while (0)

int dsim_build_od(dnode *n, prs_can_err *e) {
  prs_od_entry *en = n->ent;
  int k = 0;
  const int R = PRS_OD_R, RW = PRS_OD_RW, RM = PRS_OD_R | PRS_OD_MAP, RWM = PRS_OD_RW | PRS_OD_MAP;
  E(0x1000, 0, PRS_OD_U32, R, &n->device_type);
  E(0x1001, 0, PRS_OD_U8, RM, &n->emcy.reg);
  E(0x1003, 0, PRS_OD_U8, RW, &n->emcy.n);
  for (int i = 0; i < 8; i++) E(0x1003, (uint8_t)(i + 1), PRS_OD_U32, R, &n->emcy.field[i]);
  E(0x1005, 0, PRS_OD_U32, R, &n->sync_cob);
  E(0x1006, 0, PRS_OD_U32, RW, &n->cycle_us);
  ES(0x1008, 0, sizeof n->name, n->name);
  ES(0x1009, 0, sizeof n->hw, n->hw);
  ES(0x100A, 0, sizeof n->swv, n->swv);
  E(0x1014, 0, PRS_OD_U32, R, &n->emcy_cob);
  E(0x1016, 0, PRS_OD_U8, R, &n->hbc.n);
  for (int i = 0; i < PRS_HBC_MAX; i++) E(0x1016, (uint8_t)(i + 1), PRS_OD_U32, RW, &n->hbc.entry[i]);
  E(0x1017, 0, PRS_OD_U16, RW, &n->nmt.hb_ms);
  E(0x1029, 0, PRS_OD_U8, R, &n->nmt.err_n);
  E(0x1029, 1, PRS_OD_U8, RW, &n->nmt.err_comm);
  E(0x1018, 0, PRS_OD_U8, R, &n->id_n);
  E(0x1018, 1, PRS_OD_U32, R, &n->vendor);
  E(0x1018, 2, PRS_OD_U32, R, &n->product);
  E(0x1018, 3, PRS_OD_U32, R, &n->revision);
  E(0x1018, 4, PRS_OD_U32, R, &n->serial);
  for (int j = 0; j < PRS_SLAVE_PDOS; j++) {
    prs_slave_pdo *r = &n->rpdo[j], *t = &n->tpdo[j];
    E(0x1400 + j, 0, PRS_OD_U8, R, &r->nsub);
    E(0x1400 + j, 1, PRS_OD_U32, RW, &r->cob);
    E(0x1400 + j, 2, PRS_OD_U8, RW, &r->trans);
    E(0x1400 + j, 3, PRS_OD_U16, RW, &r->inhibit);
    E(0x1400 + j, 5, PRS_OD_U16, RW, &r->event);
    E(0x1600 + j, 0, PRS_OD_U8, RW, &r->nmap);
    for (int i = 0; i < 8; i++) E(0x1600 + j, (uint8_t)(i + 1), PRS_OD_U32, RW, &r->map[i]);
    E(0x1800 + j, 0, PRS_OD_U8, R, &t->nsub);
    E(0x1800 + j, 1, PRS_OD_U32, RW, &t->cob);
    E(0x1800 + j, 2, PRS_OD_U8, RW, &t->trans);
    E(0x1800 + j, 3, PRS_OD_U16, RW, &t->inhibit);
    E(0x1800 + j, 5, PRS_OD_U16, RW, &t->event);
    E(0x1A00 + j, 0, PRS_OD_U8, RW, &t->nmap);
    for (int i = 0; i < 8; i++) E(0x1A00 + j, (uint8_t)(i + 1), PRS_OD_U32, RW, &t->map[i]);
  }
  E(0x30B2, 0, PRS_OD_U32, RW, &n->cur_threshold);
  E(0x30D1, 0, PRS_OD_U8, R, &n->avg_n);
  E(0x30D1, 1, PRS_OD_I32, RM, &n->current_avg_ma);
  E(0x30D2, 0, PRS_OD_U8, R, &n->avg_n);
  E(0x30D2, 1, PRS_OD_I16, RM, &n->torque_act);
  E(0x6007, 0, PRS_OD_I16, RW, &n->abort_opt);
  E(0x603F, 0, PRS_OD_U16, RM, &n->err_code);
  E(0x6040, 0, PRS_OD_U16, RWM, &n->cw);
  E(0x6041, 0, PRS_OD_U16, RM, &n->sw);
  E(0x605A, 0, PRS_OD_I16, RW, &n->qs_option);
  E(0x6060, 0, PRS_OD_I8, RWM, &n->mode);
  E(0x6061, 0, PRS_OD_I8, RM, &n->mode_disp);
  E(0x6062, 0, PRS_OD_I32, RM, &n->pos_demand);
  E(0x6064, 0, PRS_OD_I32, RM, &n->pos_act);
  E(0x6065, 0, PRS_OD_U32, RW, &n->fe_window);
  E(0x6066, 0, PRS_OD_U16, RW, &n->fe_timeout);
  E(0x606C, 0, PRS_OD_I32, RM, &n->vel_act);
  E(0x6071, 0, PRS_OD_I16, RWM, &n->target_torque);
  E(0x6072, 0, PRS_OD_U16, RW, &n->max_torque);
  E(0x6075, 0, PRS_OD_U32, RW, &n->rated_current);
  E(0x6076, 0, PRS_OD_U32, RW, &n->rated_torque);
  E(0x6077, 0, PRS_OD_I16, RM, &n->torque_act);
  E(0x6078, 0, PRS_OD_I16, RM, &n->current_act);
  E(0x607A, 0, PRS_OD_I32, RWM, &n->target_pos);
  E(0x607C, 0, PRS_OD_I32, RW, &n->home_offset);
  E(0x607D, 0, PRS_OD_U8, R, &n->lim_n);
  E(0x607D, 1, PRS_OD_I32, RW, &n->sw_lim[0]);
  E(0x607D, 2, PRS_OD_I32, RW, &n->sw_lim[1]);
  E(0x6081, 0, PRS_OD_U32, RW, &n->prof_vel);
  E(0x6083, 0, PRS_OD_U32, RW, &n->prof_acc);
  E(0x6098, 0, PRS_OD_I8, RW, &n->hm_method);
  E(0x6099, 0, PRS_OD_U8, R, &n->hs_n);
  E(0x6099, 1, PRS_OD_U32, RW, &n->hm_speed[0]);
  E(0x6099, 2, PRS_OD_U32, RW, &n->hm_speed[1]);
  E(0x609A, 0, PRS_OD_U32, RW, &n->hm_acc);
  E(0x60C2, 0, PRS_OD_U8, R, &n->ip_n);
  E(0x60C2, 1, PRS_OD_U8, RW, &n->ip_period);
  E(0x60C2, 2, PRS_OD_I8, RW, &n->ip_exp);
  E(0x60F4, 0, PRS_OD_I32, RM, &n->fe_act);
  E(0x60FF, 0, PRS_OD_I32, RWM, &n->target_vel);
  return prs_od_init(&n->od, en, k, hook, n, e);
overflow:
  return prs_can_fail(e, PRS_CAN_EINVAL, "object dictionary overflow (more than %d entries)", DSIM_NENT);
}
#undef E
#undef ES
