/* rig_enable.c — bringing the drives up and down: enable (identity, fault
 * reset, PDO mapping, the drives' own protection, the model's limits
 * written to the drives, mode, hold where it stands — refused outside the
 * stroke —, operation enabled, then the loop), disable, homing, and the
 * read-back of the protection objects (rig:check_drives).
 *
 * The protection (prs_rig.h): 0x1016:01 heartbeat consumer of the host,
 * 0x1029:01 = 0 communication error -> pre-operational, 0x6007 abort
 * connection option, 0x1400:05 RPDO deadline. Each is written, then read
 * back and compared; a drive that refuses one (an SDO abort) is named with
 * the protection it then lacks. A drive that does not answer at all is an
 * error as before.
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

static const char *stop_option_text(int v) {
  switch (v) {
  case 0: return "no action";
  case 1: return "fault";
  case 2: return "disable voltage";
  case 3: return "quick stop";
  default: return "manufacturer-specific";
  }
}

/* Write then read back one protection object. Returns 1 ok, 0 read back
 * different (*got), -1 refused by the drive (abort; *why names it), or a
 * CAN error code < -1 (the drive did not answer: err filled). */
static int protect_obj(prs_rig *r, int ax, uint16_t idx, uint8_t sub, int size, uint32_t v, uint32_t *got,
                       const char **why, prs_error *err) {
  prs_can_err ce;
  uint8_t node = (uint8_t)r->cfg.nodes[ax];
  *got = 0;
  if (prs_co_sdo_write_uint(r->co, node, idx, sub, size, v, &ce) ||
      prs_co_sdo_read_uint(r->co, node, idx, sub, size, got, &ce)) {
    if (ce.code == PRS_EABORT) {
      *why = prs_sdo_abort_text(ce.detail);
      return -1;
    }
    rig_fail_axis(r, err, ax, &ce, NULL);
    return -2;
  }
  uint32_t mask = size == 4 ? 0xFFFFFFFFu : size == 2 ? 0xFFFFu : 0xFFu;
  return (*got & mask) == (v & mask) ? 1 : 0;
}

/* protect_obj, and a refusal told in miss ("; " between the pieces) as
 * "<what> (<obj> refused: <the abort>): <lacks>", what the drive then lacks */
static int protect(prs_rig *r, int ax, uint16_t idx, uint8_t sub, int size, uint32_t v, uint32_t *got, rig_str *miss,
                   const char *obj, const char *what, const char *lacks, prs_error *err) {
  const char *why = "";
  int rc = protect_obj(r, ax, idx, sub, size, v, got, &why, err);
  if (rc == -1) rig_str_printf(miss, "%s%s (%s refused: %s): %s", miss->n ? "; " : "", what, obj, why, lacks);
  return rc;
}

/* The drive's own protection for when the host or the link goes. Missing
 * pieces are described in r->prot[ax].missing. */
static prs_status configure_protection(prs_rig *r, int ax, prs_error *err) {
  const prs_rig_cfg *c = &r->cfg;
  prs_rig_protection *p = &r->prot[ax];
  memset(p, 0, sizeof *p);
  p->comm_error = p->abort_option = p->rpdo_ms = -1;
  p->qs_option = -1000;
  rig_str miss = {0};
  uint32_t got;
  int rc;
  uint32_t entry = (uint32_t)c->host_node << 16 | c->drive_hb_timeout_ms;
  if ((rc = protect(r, ax, 0x1016, 1, 4, entry, &got, &miss, "0x1016", "no heartbeat consumer",
                    "the drive does not stop by itself when prsh dies or the link is lost", err)) < -1)
    goto fail;
  p->hb_ok = rc;
  p->hb_entry = got;
  p->hb_node = (int)(got >> 16 & 0x7F);
  p->hb_ms = (int)(got & 0xFFFF);
  if (rc == 0)
    rig_str_printf(&miss, "%s0x1016:01 reads 0x%08X after writing 0x%08X: the host's heartbeat is not watched as set",
                   miss.n ? "; " : "", (unsigned)got, (unsigned)entry);
  if ((rc = protect(r, ax, 0x1029, 1, 1, 0, &got, &miss, "0x1029", "no communication error behaviour",
                    "after a communication error the drive stays operational", err)) < -1)
    goto fail;
  p->comm_ok = rc;
  p->comm_error = rc < 0 ? -1 : (int)got;
  if (rc == 0)
    rig_str_printf(&miss, "%s0x1029:01 reads %u, not 0 (pre-operational)", miss.n ? "; " : "", (unsigned)got);
  if ((rc = protect(r, ax, 0x6007, 0, 2, (uint32_t)(uint16_t)c->stop_option, &got, &miss, "0x6007",
                    "no abort connection option", "what the drive does on a lost connection is its firmware's default",
                    err)) < -1)
    goto fail;
  p->abort_ok = rc;
  p->abort_option = rc < 0 ? -1 : (int16_t)got;
  if (rc == 0)
    rig_str_printf(&miss, "%s0x6007 reads %d, not %d (%s)", miss.n ? "; " : "", (int16_t)got, c->stop_option,
                   stop_option_text(c->stop_option));
  p->rpdo_ok = 1;
  p->rpdo_ms = 0;
  if (c->rpdo_timeout_ms) {
    /* optional in CiA 301: a drive without it is warned about, never refused */
    if ((rc = protect(r, ax, 0x1400, 5, 2, c->rpdo_timeout_ms, &got, &miss, "0x1400:05", "no RPDO deadline",
                      "a drive that still hears the host's heartbeat but no setpoints holds its last command",
                      err)) < -1)
      goto fail;
    p->rpdo_ok = rc;
    p->rpdo_ms = rc < 0 ? -1 : (int)got;
    if (rc == 0)
      rig_str_printf(&miss, "%s0x1400:05 reads %u ms, not %u", miss.n ? "; " : "", (unsigned)got, c->rpdo_timeout_ms);
  }
  snprintf(p->missing, sizeof p->missing, "%s", miss.n ? miss.s : "");
  if (miss.n) {
    int only_rpdo = p->hb_ok == 1 && p->comm_ok == 1 && p->abort_ok == 1;
    rig_str_printf(&r->warn, "%saxis %d (node %d): %s", r->warn.n ? "\n" : "", ax + 1, c->nodes[ax], miss.s);
    if (!only_rpdo && !c->accept_unprotected) {
      prs_fail(err, PRS_ESTATE,
               "axis %d (node %d) is not protected: %s; refused (accept_unprotected = true enables it anyway)",
               ax + 1, c->nodes[ax], miss.s);
      free(miss.s);
      return PRS_ESTATE;
    }
  }
  free(miss.s);
  return PRS_OK;
fail:
  free(miss.s);
  return err ? err->code : PRS_EIO;
}

void rig_describe_protection(const prs_rig *r, int ax, rig_str *b) {
  const prs_rig_protection *p = &r->prot[ax];
  int n = 0;
  if (p->hb_ok == 1 && p->abort_ok == 1) {
    rig_str_printf(b, "its heartbeat consumer (0x1016: %s within %d ms of the host's last heartbeat)",
                   stop_option_text(p->abort_option), p->hb_ms);
    n++;
  } else if (p->hb_ok == 1) {
    rig_str_printf(b, "its heartbeat consumer (0x1016, %d ms; reaction 0x6007 not set)", p->hb_ms);
    n++;
  }
  if (p->rpdo_ok == 1 && p->rpdo_ms > 0) {
    rig_str_printf(b, "%sits RPDO deadline (0x1400:05: %d ms without a setpoint)", n ? " and " : "", p->rpdo_ms);
    n++;
  }
  if (!n) rig_str_printf(b, "no watchdog prsh could configure (%s): only the drive's own limits", p->missing[0] ? p->missing : "none set");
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
  if ((rc = configure_protection(r, ax, err))) return rc;
  /* where it stands: hold there; outside the stroke only to recover */
  uint32_t pos;
  if (prs_co_sdo_read_uint(r->co, node, 0x6064, 0, 4, &pos, &ce)) return rig_fail_axis(r, err, ax, &ce, NULL);
  r->hold_s[ax] = prs_402_pos_to_si(&r->units[ax], (int32_t)pos) / r->iR;
  if (!r->recovering && (r->hold_s[ax] < c->limits.s_min || r->hold_s[ax] > c->limits.s_max))
    return prs_fail(err, PRS_ESTATE,
                    "axis %d (node %d) stands at s = %.4f mm, outside its stroke [%.4f, %.4f] mm: refused; "
                    "rig:recover() moves it back slowly",
                    ax + 1, c->nodes[ax], r->hold_s[ax] * 1e3, c->limits.s_min * 1e3, c->limits.s_max * 1e3);
  /* the drive's own limits from the model's: software position limits and
   * following-error window. Recovering, the limit on the side the axis is
   * out widens to just beyond where it stands (a few counts): the drive
   * still refuses any motion further out. */
  int32_t lo = counts_of(r, ax, c->limits.s_min * r->iR), hi = counts_of(r, ax, c->limits.s_max * r->iR);
  if (lo > hi) {
    int32_t tmp = lo;
    lo = hi;
    hi = tmp;
  }
  if (r->recovering) {
    int32_t p = (int32_t)pos, slack = 16;
    if (p > hi) hi = p + slack;
    if (p < lo) lo = p - slack;
  }
  double cpr = c->units[ax].counts_per_rev;
  if ((rc = sdo_u(r, ax, 0x607D, 1, 4, (uint32_t)lo, err)) || (rc = sdo_u(r, ax, 0x607D, 2, 4, (uint32_t)hi, err)) ||
      (rc = sdo_u(r, ax, 0x6065, 0, 4, (uint32_t)ceil(c->fe_window / (2 * M_PI) * cpr), err)) ||
      (rc = sdo_u(r, ax, 0x1017, 0, 2, c->hb_ms, err)))
    return rc;
  int mode = c->mode == PRS_RIG_CSV ? PRS_402_CSV : c->mode == PRS_RIG_CSP ? PRS_402_CSP : PRS_402_CST;
  if (prs_402_set_mode(&r->drv[ax], mode, &ce)) return rig_fail_axis(r, err, ax, &ce, NULL);
  if (c->mode == PRS_RIG_CSP && (rc = sdo_u(r, ax, 0x607A, 0, 4, pos, err))) return rc;
  if (c->mode == PRS_RIG_CSV && (rc = sdo_u(r, ax, 0x60FF, 0, 4, 0, err))) return rc;
  if (c->mode == PRS_RIG_CST && (rc = sdo_u(r, ax, 0x6071, 0, 2, 0, err))) return rc;
  prs_ctl_reset(&c->ctl, &r->ctl[ax], 0);
  return PRS_OK;
}

/* The host heartbeat, from the first enable to close (prs_rig.h). */
static prs_status start_heartbeat(prs_rig *r, prs_error *err) {
  if (r->hb_started) return PRS_OK;
  const prs_rig_cfg *c = &r->cfg;
  double period = c->host_hb_ms * 1e-3;
  if (r->bus.hb_start) {
    if (r->bus.hb_start(r->bus.priv, c->host_node, period, err)) return err ? err->code : PRS_EIO;
  } else if (!(r->hb = rig_hb_thread_start(c->bus, c->host_node, period, c->rt_priority, err))) {
    return err ? err->code : PRS_EIO;
  }
  r->hb_started = 1;
  return PRS_OK;
}

/* After NMT start: every drive reports operational in its heartbeat, so
 * that a later report of any other state is a real change (a stop
 * condition, rig.c). */
static prs_status wait_operational(prs_rig *r, prs_error *err) {
  const prs_rig_cfg *c = &r->cfg;
  prs_can_err ce;
  double end = prs_co_now(r->co) + 3 * c->hb_ms * 1e-3 + c->hb_timeout;
  for (;;) {
    int ok = 0;
    for (int ax = 0; ax < 3; ax++) ok += prs_co_node_state(r->co, (uint8_t)c->nodes[ax], NULL) == PRS_NMT_S_OPERATIONAL;
    if (ok == 3) return PRS_OK;
    if (prs_co_now(r->co) >= end) break;
    if (prs_co_sleep(r->co, 2e-3, &ce)) { /* interrupted (Ctrl-C) or the bus failed */
      if (err) *err = ce;
      return ce.code ? ce.code : PRS_EIO;
    }
  }
  for (int ax = 0; ax < 3; ax++) {
    int st = prs_co_node_state(r->co, (uint8_t)c->nodes[ax], NULL);
    if (st != PRS_NMT_S_OPERATIONAL)
      return prs_fail(err, PRS_ETIMEOUT, "axis %d (node %d) does not report NMT operational after start (heartbeat: %s)",
                      ax + 1, c->nodes[ax], prs_nmt_state_name(st));
  }
  return PRS_OK;
}

prs_status prs_rig_enable(prs_rig *r, prs_error *err) {
  if (r->enabled) return PRS_OK;
  rig_rt_join(r);
  rig_settle(r);
  atomic_store(&r->fault, FAULT_NONE);
  r->fault_msg[0] = 0;
  r->fault_kind = PRS_RIG_STOP_NONE;
  free(r->stop_msg);
  r->stop_msg = NULL;
  r->stop_kind = PRS_RIG_STOP_NONE;
  r->warn.n = 0;
  if (r->warn.s) r->warn.s[0] = 0;
  r->link_down = 0;
  const prs_rig_cfg *c = &r->cfg;
  prs_can_err ce;
  prs_status rc;
  if ((rc = start_heartbeat(r, err))) return rc;
  for (int ax = 0; ax < 3; ax++) prs_co_nmt(r->co, (uint8_t)c->nodes[ax], PRS_NMT_PREOP, &ce);
  prs_co_sleep(r->co, 0.01, &ce);
  for (int ax = 0; ax < 3; ax++)
    if ((rc = configure_axis(r, ax, err))) return rc;
  for (int ax = 0; ax < 3; ax++) {
    prs_co_nmt(r->co, (uint8_t)c->nodes[ax], PRS_NMT_START, &ce);
    prs_co_heartbeat_watch(r->co, (uint8_t)c->nodes[ax], c->hb_timeout, &ce);
  }
  prs_co_sleep(r->co, 0.01, &ce);
  if ((rc = wait_operational(r, err))) return rc;
  /* the loop will produce SYNC: from now on a SYNC from another sender is a
   * second master (h-fsmaster's FOREIGN event), also before our first one */
  prs_co_own_cob(r->co, PRS_CO_SYNC, 1);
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
  rig_settle(r);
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
    /* a disabled drive gets no setpoints: its RPDO deadline would only
     * raise EMCYs (enable sets it again) */
    if (r->cfg.rpdo_timeout_ms && r->prot[ax].rpdo_ok == 1 && !bad)
      prs_co_sdo_write_uint(r->co, (uint8_t)r->cfg.nodes[ax], 0x1400, 5, 2, 0, &ce);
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
  rig_settle(r);
  prs_can_err ce;
  /* homing gets no RPDOs: the deadline would stop it */
  for (int ax = 0; ax < 3; ax++)
    if (r->prot[ax].rpdo_ok == 1 && r->prot[ax].rpdo_ms > 0)
      prs_co_sdo_write_uint(r->co, (uint8_t)r->cfg.nodes[ax], 0x1400, 5, 2, 0, &ce);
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

/* ---- rig:check_drives --------------------------------------------------- */

static void read_protection(prs_rig *r, int ax, prs_rig_protection *p) {
  const prs_rig_cfg *c = &r->cfg;
  uint8_t node = (uint8_t)c->nodes[ax];
  prs_can_err ce;
  uint32_t v;
  memset(p, 0, sizeof *p);
  p->comm_error = p->abort_option = p->rpdo_ms = p->producer_ms = -1;
  p->qs_option = -1000;
  rig_str miss = {0};
  /* the consumer entry for the host: any sub of 0x1016 */
  uint32_t n16 = 0;
  p->hb_ok = -1;
  if (prs_co_sdo_read_uint(r->co, node, 0x1016, 0, 1, &n16, &ce) == 0) {
    p->hb_ok = 0;
    for (uint32_t k = 1; k <= n16 && k <= 127; k++)
      if (prs_co_sdo_read_uint(r->co, node, 0x1016, (uint8_t)k, 4, &v, &ce) == 0 && (int)(v >> 16 & 0x7F) == c->host_node &&
          (v & 0xFFFF)) {
        p->hb_entry = v;
        p->hb_node = c->host_node;
        p->hb_ms = (int)(v & 0xFFFF);
        p->hb_ok = 1;
        break;
      }
  }
  if (p->hb_ok < 0) rig_str_printf(&miss, "no heartbeat consumer 0x1016");
  else if (!p->hb_ok) rig_str_printf(&miss, "0x1016 does not watch the host (node %d)", c->host_node);
  p->comm_ok = -1;
  if (prs_co_sdo_read_uint(r->co, node, 0x1029, 1, 1, &v, &ce) == 0) {
    p->comm_error = (int)v;
    p->comm_ok = v == 0;
  }
  if (p->comm_ok < 0) rig_str_printf(&miss, "%sno 0x1029", miss.n ? "; " : "");
  else if (!p->comm_ok) rig_str_printf(&miss, "%s0x1029:01 = %d, not 0 (pre-operational)", miss.n ? "; " : "", p->comm_error);
  p->abort_ok = -1;
  if (prs_co_sdo_read_uint(r->co, node, 0x6007, 0, 2, &v, &ce) == 0) {
    p->abort_option = (int16_t)v;
    p->abort_ok = p->abort_option == c->stop_option;
  }
  if (p->abort_ok < 0) rig_str_printf(&miss, "%sno 0x6007", miss.n ? "; " : "");
  else if (!p->abort_ok)
    rig_str_printf(&miss, "%s0x6007 = %d (%s), not %d", miss.n ? "; " : "", p->abort_option,
                   stop_option_text(p->abort_option), c->stop_option);
  p->rpdo_ok = -1;
  if (prs_co_sdo_read_uint(r->co, node, 0x1400, 5, 2, &v, &ce) == 0) {
    p->rpdo_ms = (int)v;
    p->rpdo_ok = !c->rpdo_timeout_ms || (int)v == c->rpdo_timeout_ms || (!r->enabled && v == 0);
  }
  if (p->rpdo_ok < 0 && c->rpdo_timeout_ms) rig_str_printf(&miss, "%sno RPDO deadline 0x1400:05", miss.n ? "; " : "");
  if (prs_co_sdo_read_uint(r->co, node, 0x1017, 0, 2, &v, &ce) == 0) p->producer_ms = (int)v;
  if (prs_co_sdo_read_uint(r->co, node, 0x605A, 0, 2, &v, &ce) == 0) p->qs_option = (int16_t)v;
  uint32_t lo = 0, hi = 0;
  if (prs_co_sdo_read_uint(r->co, node, 0x607D, 1, 4, &lo, &ce) == 0 &&
      prs_co_sdo_read_uint(r->co, node, 0x607D, 2, 4, &hi, &ce) == 0) {
    p->lim_min = (int32_t)lo;
    p->lim_max = (int32_t)hi;
    p->lim_ok = p->lim_min < p->lim_max;
  }
  snprintf(p->missing, sizeof p->missing, "%s", miss.n ? miss.s : "");
  free(miss.s);
}

prs_status prs_rig_check_drives(prs_rig *r, prs_rig_protection out[3], int *live, prs_error *err) {
  if (r->th_running && atomic_load(&r->loop_alive)) {
    /* the loop owns the master: what enable read back */
    memcpy(out, r->prot, 3 * sizeof *out);
    if (live) *live = 0;
    return PRS_OK;
  }
  rig_rt_join(r);
  rig_settle(r);
  for (int ax = 0; ax < 3; ax++) {
    prs_can_err ce;
    uint32_t v;
    /* a drive that does not answer is an error, not a missing object */
    if (prs_co_sdo_read_uint(r->co, (uint8_t)r->cfg.nodes[ax], 0x1000, 0, 4, &v, &ce))
      return rig_fail_axis(r, err, ax, &ce, " does not answer");
    read_protection(r, ax, &out[ax]);
  }
  if (live) *live = 1;
  return PRS_OK;
}
