/* rig_enable.c — bringing the drives up and down: enable (identity, fault
 * reset, PDO mapping, the model's limits written to the drives, mode, hold
 * where it stands, operation enabled, then the loop), disable, and homing.
 * All of it is SDO on the main thread while the loop is not running (the
 * ownership rule of rig_internal.h). Every CAN error keeps its code and is
 * told once with its axis: "axis 1 (node 1) does not answer: SDO read ...". */
#include "rig_internal.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static prs_status sdo_u(prs_rig *r, int ax, uint16_t idx, uint8_t sub, int size, uint32_t v, prs_error *err) {
  prs_can_err ce;
  if (prs_co_sdo_write_uint(r->co, (uint8_t)r->cfg.nodes[ax], idx, sub, size, v, &ce))
    return rig_fail_axis(r, err, ax, &ce, NULL);
  return PRS_OK;
}

static int32_t counts_of(const prs_rig *r, int ax, double rad) {
  int32_t c = 0;
  prs_402_pos_from_si(&r->units[ax], rad, &c, NULL);
  return c;
}

/* RPDO1 controlword + target; TPDO1 statusword + position; TPDO2 velocity + torque */
static prs_status map_pdos(prs_rig *r, int ax, prs_error *err) {
  const prs_rig_cfg *c = &r->cfg;
  uint8_t node = (uint8_t)c->nodes[ax];
  prs_can_err ce;
  prs_pdo_map rp = {.cob = PRS_CO_RPDO(1) + node, .trans = 1, .n = 2};
  rp.e[0] = (prs_pdo_entry){0x6040, 0, 16, 0};
  rp.e[1] = c->mode == PRS_RIG_CSV   ? (prs_pdo_entry){0x60FF, 0, 32, 1}
            : c->mode == PRS_RIG_CSP ? (prs_pdo_entry){0x607A, 0, 32, 1}
                                     : (prs_pdo_entry){0x6071, 0, 16, 1};
  prs_pdo_map t1 = {.cob = PRS_CO_TPDO(1) + node, .trans = 1, .n = 2};
  t1.e[0] = (prs_pdo_entry){0x6041, 0, 16, 0};
  t1.e[1] = (prs_pdo_entry){0x6064, 0, 32, 1};
  prs_pdo_map t2 = {.cob = PRS_CO_TPDO(2) + node, .trans = 1, .n = 2};
  t2.e[0] = (prs_pdo_entry){0x606C, 0, 32, 1};
  t2.e[1] = (prs_pdo_entry){0x6077, 0, 16, 1};
  if (prs_co_pdo_configure(r->co, node, 0, 1, &rp, &ce) || prs_co_pdo_configure(r->co, node, 1, 1, &t1, &ce) ||
      prs_co_pdo_configure(r->co, node, 1, 2, &t2, &ce))
    return rig_fail_axis(r, err, ax, &ce, " PDO mapping");
  r->rpdo[ax] = rp;
  r->tpdo1[ax] = t1;
  r->tpdo2[ax] = t2;
  r->slot1[ax] = prs_co_tpdo_watch(r->co, t1.cob, &ce);
  if (r->slot1[ax] >= 0) r->slot2[ax] = prs_co_tpdo_watch(r->co, t2.cob, &ce);
  if (r->slot1[ax] < 0 || r->slot2[ax] < 0) return rig_fail_axis(r, err, ax, &ce, NULL);
  return PRS_OK;
}

/* Everything one axis needs before operation enabled. */
static prs_status configure_axis(prs_rig *r, int ax, prs_error *err) {
  const prs_rig_cfg *c = &r->cfg;
  uint8_t node = (uint8_t)c->nodes[ax];
  prs_can_err ce;
  prs_status rc;
  /* identity: device name 0x1008 */
  uint8_t name[64] = {0};
  size_t len = 0;
  if (prs_co_sdo_read(r->co, node, 0x1008, 0, name, sizeof name - 1, &len, &ce))
    return rig_fail_axis(r, err, ax, &ce, " does not answer");
  snprintf(r->ident[ax], sizeof r->ident[ax], "%.*s", (int)len, (const char *)name);
  /* a fault left over from before: clear it, or refuse */
  prs_402_state s;
  if (prs_402_read_state(&r->drv[ax], &s, &ce) || (s == PRS_402_FAULT && prs_402_fault_reset(&r->drv[ax], &ce)))
    return rig_fail_axis(r, err, ax, &ce, NULL);
  if ((rc = map_pdos(r, ax, err))) return rc;
  /* the drive's own limits from the model's: software position limits and
   * following-error window */
  int32_t lo = counts_of(r, ax, c->limits.s_min * r->iR), hi = counts_of(r, ax, c->limits.s_max * r->iR);
  if (lo > hi) {
    int32_t tmp = lo;
    lo = hi;
    hi = tmp;
  }
  double cpr = c->units[ax].counts_per_rev;
  if ((rc = sdo_u(r, ax, 0x607D, 1, 4, (uint32_t)lo, err)) || (rc = sdo_u(r, ax, 0x607D, 2, 4, (uint32_t)hi, err)) ||
      (rc = sdo_u(r, ax, 0x6065, 0, 4, (uint32_t)ceil(c->fe_window / (2 * M_PI) * cpr), err)) ||
      (rc = sdo_u(r, ax, 0x1017, 0, 2, c->hb_ms, err)))
    return rc;
  int mode = c->mode == PRS_RIG_CSV ? PRS_402_CSV : c->mode == PRS_RIG_CSP ? PRS_402_CSP : PRS_402_CST;
  if (prs_402_set_mode(&r->drv[ax], mode, &ce)) return rig_fail_axis(r, err, ax, &ce, NULL);
  /* hold where it stands */
  uint32_t pos;
  if (prs_co_sdo_read_uint(r->co, node, 0x6064, 0, 4, &pos, &ce)) return rig_fail_axis(r, err, ax, &ce, NULL);
  r->hold_s[ax] = prs_402_pos_to_si(&r->units[ax], (int32_t)pos) / r->iR;
  if (c->mode == PRS_RIG_CSP && (rc = sdo_u(r, ax, 0x607A, 0, 4, pos, err))) return rc;
  if (c->mode == PRS_RIG_CSV && (rc = sdo_u(r, ax, 0x60FF, 0, 4, 0, err))) return rc;
  if (c->mode == PRS_RIG_CST && (rc = sdo_u(r, ax, 0x6071, 0, 2, 0, err))) return rc;
  prs_ctl_reset(&c->ctl, &r->ctl[ax], 0);
  return PRS_OK;
}

prs_status prs_rig_enable(prs_rig *r, prs_error *err) {
  if (r->enabled) return PRS_OK;
  rig_rt_join(r);
  atomic_store(&r->fault, FAULT_NONE);
  r->fault_msg[0] = 0;
  const prs_rig_cfg *c = &r->cfg;
  prs_can_err ce;
  prs_status rc;
  for (int ax = 0; ax < 3; ax++) prs_co_nmt(r->co, (uint8_t)c->nodes[ax], PRS_NMT_PREOP, &ce);
  prs_co_sleep(r->co, 0.01, &ce);
  for (int ax = 0; ax < 3; ax++)
    if ((rc = configure_axis(r, ax, err))) return rc;
  for (int ax = 0; ax < 3; ax++) {
    prs_co_nmt(r->co, (uint8_t)c->nodes[ax], PRS_NMT_START, &ce);
    prs_co_heartbeat_watch(r->co, (uint8_t)c->nodes[ax], c->hb_timeout, &ce);
  }
  prs_co_sleep(r->co, 0.01, &ce);
  for (int ax = 0; ax < 3; ax++)
    if (prs_402_to(&r->drv[ax], PRS_402_OPERATION_ENABLED, &ce)) {
      for (int j = 0; j <= ax; j++) prs_402_to(&r->drv[j], PRS_402_SWITCH_ON_DISABLED, NULL);
      return rig_fail_axis(r, err, ax, &ce, NULL);
    }
  /* the first snapshot, read by SDO, until the loop publishes its own */
  prs_rig_sample first;
  memset(&first, 0, sizeof first);
  for (int ax = 0; ax < 3; ax++) {
    prs_402_state s;
    prs_402_read_state(&r->drv[ax], &s, &ce);
    first.status[ax] = r->drv[ax].statusword;
    first.motor[ax] = first.motor_cmd[ax] = r->hold_s[ax] * r->iR;
    first.s_cmd[ax] = r->hold_s[ax];
    first.q_cmd[ax] = NAN;
  }
  rig_publish(r, &first);
  r->have_latest = 1;
  r->enabled = 1;
  rc = rig_rt_start(r, err);
  if (rc) {
    r->enabled = 0;
    for (int ax = 0; ax < 3; ax++) prs_402_to(&r->drv[ax], PRS_402_SWITCH_ON_DISABLED, NULL);
  }
  return rc;
}

prs_status prs_rig_disable(prs_rig *r, prs_error *err) {
  rig_rt_join(r);
  prs_can_err ce;
  int bad = 0;
  prs_error first = {0};
  for (int ax = 0; ax < 3; ax++) {
    prs_402_state s = PRS_402_UNKNOWN;
    if (prs_402_read_state(&r->drv[ax], &s, &ce) == 0 && s == PRS_402_OPERATION_ENABLED)
      prs_402_write_cw(&r->drv[ax], PRS_402_CW_QUICK_STOP, &ce);
    if (s != PRS_402_FAULT && prs_402_to(&r->drv[ax], PRS_402_SWITCH_ON_DISABLED, &ce) && !bad) {
      bad = 1;
      rig_fail_axis(r, &first, ax, &ce, NULL);
    }
    prs_co_heartbeat_watch(r->co, (uint8_t)r->cfg.nodes[ax], 0, &ce);
  }
  r->enabled = 0;
  if (bad) {
    if (err) *err = first;
    return first.code;
  }
  return PRS_OK;
}

/* Homing zeroes each drive's position where the homing method says (37:
 * where it stands); by the rig's convention (prs_rig.h) that zero is the
 * model's home, so afterwards the rig's pose is m:home(). */
prs_status prs_rig_home(prs_rig *r, const prs_402_homing *h, prs_error *err) {
  int was = r->enabled;
  if (was) {
    rig_rt_join(r);
    r->enabled = 0;
  }
  prs_can_err ce;
  for (int ax = 0; ax < 3; ax++)
    if (prs_402_home(&r->drv[ax], h, &ce)) {
      prs_error e2;
      prs_status rc = rig_fail_axis(r, &e2, ax, &ce, NULL);
      prs_rig_disable(r, NULL);
      if (err) *err = e2;
      return rc;
    }
  for (int ax = 0; ax < 3; ax++) prs_402_to(&r->drv[ax], PRS_402_SWITCH_ON_DISABLED, NULL);
  return was ? prs_rig_enable(r, err) : PRS_OK;
}
