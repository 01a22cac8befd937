/* cia402.c — CiA 402 state machine, modes, homing, quick stop, units.
 *
 * The transition table is the standard's graph (CiA 402 / IEC 61800-7-201
 * transitions 2..16), taken one edge at a time: the device must confirm
 * each state in its statusword before the next controlword goes out, so a
 * drive that refuses (no DC link, a fault) is reported where it stopped.
 * Going down skips levels the way the standard allows (disable voltage from
 * anywhere, shutdown from switched on or operation enabled). */
#include "prs_cia402.h"

#include <math.h>
#include <stdio.h>
#include <stddef.h>
#include <string.h>

static const char *const names[] = {"not_ready",         "switch_on_disabled", "ready_to_switch_on", "switched_on",
                                    "operation_enabled", "quick_stop_active",  "fault_reaction_active", "fault",
                                    "unknown"};

prs_402_state prs_402_decode(uint16_t sw) {
  switch (sw & 0x4F) {
  case 0x00: return PRS_402_NOT_READY;
  case 0x40: return PRS_402_SWITCH_ON_DISABLED;
  case 0x0F: return PRS_402_FAULT_REACTION;
  case 0x08: return PRS_402_FAULT;
  default: break;
  }
  switch (sw & 0x6F) {
  case 0x21: return PRS_402_READY;
  case 0x23: return PRS_402_SWITCHED_ON;
  case 0x27: return PRS_402_OPERATION_ENABLED;
  case 0x07: return PRS_402_QUICK_STOP;
  default: return PRS_402_UNKNOWN;
  }
}

const char *prs_402_state_name(prs_402_state s) { return (unsigned)s <= PRS_402_UNKNOWN ? names[s] : "unknown"; }

int prs_402_state_parse(const char *n, prs_402_state *out) {
  for (int i = 0; i <= PRS_402_UNKNOWN; i++)
    if (!strcmp(n, names[i])) {
      *out = (prs_402_state)i;
      return 0;
    }
  return -1;
}

static int level(prs_402_state s) {
  switch (s) {
  case PRS_402_SWITCH_ON_DISABLED: return 0;
  case PRS_402_READY: return 1;
  case PRS_402_SWITCHED_ON: return 2;
  case PRS_402_OPERATION_ENABLED: return 3;
  default: return -1;
  }
}

int prs_402_next(prs_402_state cur, prs_402_state target, uint16_t *cw, prs_402_state *next) {
  if (cur == target) return 0;
  if (target == PRS_402_NOT_READY || target == PRS_402_FAULT_REACTION || target == PRS_402_FAULT || target == PRS_402_UNKNOWN ||
      (unsigned)target > PRS_402_UNKNOWN)
    return -2;
  if (cur == PRS_402_NOT_READY || cur == PRS_402_FAULT_REACTION) return -1;
  if (cur == PRS_402_UNKNOWN || (unsigned)cur > PRS_402_UNKNOWN) return -2;
  if (cur == PRS_402_FAULT) { /* 15 */
    *cw = PRS_402_CW_FAULT_RESET;
    *next = PRS_402_SWITCH_ON_DISABLED;
    return 1;
  }
  if (cur == PRS_402_QUICK_STOP) {
    if (target == PRS_402_OPERATION_ENABLED) { /* 16 */
      *cw = PRS_402_CW_ENABLE_OPERATION;
      *next = PRS_402_OPERATION_ENABLED;
    } else { /* 12 */
      *cw = PRS_402_CW_DISABLE_VOLTAGE;
      *next = PRS_402_SWITCH_ON_DISABLED;
    }
    return 1;
  }
  if (target == PRS_402_QUICK_STOP) {
    if (cur == PRS_402_OPERATION_ENABLED) { /* 11 */
      *cw = PRS_402_CW_QUICK_STOP;
      *next = PRS_402_QUICK_STOP;
      return 1;
    }
    target = PRS_402_OPERATION_ENABLED; /* quick stop is only entered from operation enabled */
  }
  int lc = level(cur), lt = level(target);
  if (lt > lc) {
    static const uint16_t up_cw[3] = {PRS_402_CW_SHUTDOWN, PRS_402_CW_SWITCH_ON, PRS_402_CW_ENABLE_OPERATION}; /* 2, 3, 4 */
    static const prs_402_state up_st[3] = {PRS_402_READY, PRS_402_SWITCHED_ON, PRS_402_OPERATION_ENABLED};
    *cw = up_cw[lc];
    *next = up_st[lc];
    return 1;
  }
  switch (target) {
  case PRS_402_SWITCH_ON_DISABLED: *cw = PRS_402_CW_DISABLE_VOLTAGE; break; /* 7, 9, 10 */
  case PRS_402_READY: *cw = PRS_402_CW_SHUTDOWN; break;                      /* 6, 8 */
  default: *cw = PRS_402_CW_SWITCH_ON; break;                                /* 5 */
  }
  *next = target;
  return 1;
}

static const struct {
  int mode;
  const char *name;
} modes[] = {{PRS_402_PP, "pp"},   {PRS_402_VL, "vl"},   {PRS_402_PV, "pv"},   {PRS_402_PT, "pt"},  {PRS_402_HM, "hm"},
             {PRS_402_IP, "ip"},   {PRS_402_CSP, "csp"}, {PRS_402_CSV, "csv"}, {PRS_402_CST, "cst"}, {PRS_402_HM, "homing"}};

const char *prs_402_mode_name(int mode) {
  for (size_t i = 0; i < sizeof modes / sizeof modes[0]; i++)
    if (modes[i].mode == mode) return modes[i].name;
  return mode == 0 ? "none" : "other";
}

int prs_402_mode_parse(const char *n) {
  for (size_t i = 0; i < sizeof modes / sizeof modes[0]; i++)
    if (!strcmp(modes[i].name, n)) return modes[i].mode;
  return -128;
}

/* ---- units ------------------------------------------------------------ */
void prs_402_units_default(prs_402_units *u) {
  u->counts_per_rev = 4096;
  u->vel_per_unit = 0;
  u->rated_torque = 0.177; /* RE-40 nominal torque, N m at the motor (read 0x6076 on a real drive) */
  u->sign = 1;
  u->offset = 0;
}

static double sgn(const prs_402_units *u) { return u->sign < 0 ? -1.0 : 1.0; }

double prs_402_pos_to_si(const prs_402_units *u, int32_t c) { return sgn(u) * (double)c * 2 * M_PI / u->counts_per_rev + u->offset; }

static int to_i32(double x, int32_t *out, const char *what, double si, const char *unit, prs_can_err *e) {
  if (!isfinite(x)) return prs_can_fail(e, PRS_CAN_EINVAL, "%s %g %s is not a finite number", what, si, unit);
  double r = nearbyint(x);
  if (r < -2147483648.0 || r > 2147483647.0)
    return prs_can_fail(e, PRS_CAN_EINVAL, "%s %g %s is %.0f drive units, outside INT32", what, si, unit, r);
  *out = (int32_t)r;
  return 0;
}

int prs_402_pos_from_si(const prs_402_units *u, double rad, int32_t *c, prs_can_err *e) {
  return to_i32(sgn(u) * (rad - u->offset) * u->counts_per_rev / (2 * M_PI), c, "position", rad, "rad", e);
}

static double vscale(const prs_402_units *u) { return u->vel_per_unit > 0 ? u->vel_per_unit : 2 * M_PI / u->counts_per_rev; }

double prs_402_vel_to_si(const prs_402_units *u, int32_t v) { return sgn(u) * (double)v * vscale(u); }

int prs_402_vel_from_si(const prs_402_units *u, double w, int32_t *v, prs_can_err *e) {
  return to_i32(sgn(u) * w / vscale(u), v, "velocity", w, "rad/s", e);
}

double prs_402_torque_to_si(const prs_402_units *u, int16_t pm) { return sgn(u) * (double)pm * 1e-3 * u->rated_torque; }

int prs_402_torque_from_si(const prs_402_units *u, double nm, int16_t *pm, prs_can_err *e) {
  if (!(u->rated_torque > 0)) return prs_can_fail(e, PRS_CAN_EINVAL, "torque conversion: rated torque %g N m must be > 0", u->rated_torque);
  int32_t v = 0;
  if (to_i32(sgn(u) * nm / u->rated_torque * 1e3, &v, "torque", nm, "N m", e)) return PRS_CAN_EINVAL;
  if (v < -32768 || v > 32767)
    return prs_can_fail(e, PRS_CAN_EINVAL, "torque %g N m is %d per mille of the rated %g N m, outside INT16", nm, (int)v, u->rated_torque);
  *pm = (int16_t)v;
  return 0;
}

/* ---- the drive -------------------------------------------------------- */
void prs_402_drive_init(prs_402_drive *d, prs_co_master *m, uint8_t node) {
  memset(d, 0, sizeof *d);
  d->m = m;
  d->node = node;
  d->step_timeout = 0.5;
  d->poll = 0.002;
}

int prs_402_read_state(prs_402_drive *d, prs_402_state *s, prs_can_err *e) {
  uint32_t v;
  int r = prs_co_sdo_read_uint(d->m, d->node, 0x6041, 0, 2, &v, e);
  if (r) return r;
  d->statusword = (uint16_t)v;
  if (s) *s = prs_402_decode(d->statusword);
  return 0;
}

int prs_402_write_cw(prs_402_drive *d, uint16_t cw, prs_can_err *e) {
  int r = prs_co_sdo_write_uint(d->m, d->node, 0x6040, 0, 2, cw, e);
  if (!r) d->controlword = cw;
  return r;
}

/* "error code 0x8611 (following error)" from 0x603F, else the last EMCY */
static void fault_text(prs_402_drive *d, char *buf, size_t cap) {
  uint32_t code;
  if (!prs_co_sdo_read_uint(d->m, d->node, 0x603F, 0, 2, &code, NULL)) {
    snprintf(buf, cap, "error code 0x%04X (%s)", (unsigned)code, prs_emcy_text((uint16_t)code));
    return;
  }
  const prs_emcy *em = prs_co_emcy_get(d->m, d->node, 0);
  if (em) snprintf(buf, cap, "last EMCY 0x%04X (%s)", em->code, prs_emcy_text(em->code));
  else snprintf(buf, cap, "no error code available");
}

/* Poll the statusword until pred(state) or timeout. */
static int wait_state(prs_402_drive *d, prs_402_state want, prs_402_state alt, double timeout, prs_402_state *got,
                      prs_can_err *e) {
  double end = prs_co_now(d->m) + timeout;
  for (;;) {
    prs_402_state s;
    int r = prs_402_read_state(d, &s, e);
    if (r) return r;
    *got = s;
    if (s == want || s == alt) return 0;
    if (prs_co_now(d->m) >= end) return PRS_CAN_ETIMEOUT;
    if ((r = prs_co_sleep(d->m, d->poll, e))) return r;
  }
}

int prs_402_fault_reset(prs_402_drive *d, prs_can_err *e) {
  prs_402_state s;
  int r = prs_402_read_state(d, &s, e);
  if (r) return r;
  if (!(d->statusword & 0x0008)) return 0; /* no fault */
  char ft[160];
  if (s == PRS_402_FAULT_REACTION) {
    r = wait_state(d, PRS_402_FAULT, PRS_402_FAULT, d->step_timeout, &s, e);
    if (r == PRS_CAN_ETIMEOUT) {
      fault_text(d, ft, sizeof ft);
      return prs_can_fail(e, PRS_CAN_ETIMEOUT, "node %u: fault reaction did not end within %.0f ms (statusword 0x%04X); %s", d->node,
                          d->step_timeout * 1e3, d->statusword, ft);
    }
    if (r) return r;
  }
  /* bit 7 must rise: low first, then high */
  if ((r = prs_402_write_cw(d, d->controlword & 0x7F & ~0x80, e))) return r;
  if ((r = prs_402_write_cw(d, PRS_402_CW_FAULT_RESET, e))) return r;
  double end = prs_co_now(d->m) + d->step_timeout;
  for (;;) {
    if ((r = prs_402_read_state(d, &s, e))) return r;
    if (!(d->statusword & 0x0008)) break;
    if (prs_co_now(d->m) >= end) {
      fault_text(d, ft, sizeof ft);
      prs_402_write_cw(d, PRS_402_CW_DISABLE_VOLTAGE, NULL);
      return prs_can_fail(e, PRS_CAN_ESTATE, "node %u: fault reset did not clear the fault within %.0f ms (statusword 0x%04X); %s", d->node,
                          d->step_timeout * 1e3, d->statusword, ft);
    }
    if ((r = prs_co_sleep(d->m, d->poll, e))) return r;
  }
  return prs_402_write_cw(d, PRS_402_CW_DISABLE_VOLTAGE, e); /* bit 7 low again: ready for the next edge */
}

int prs_402_to(prs_402_drive *d, prs_402_state target, prs_can_err *e) {
  char ft[160];
  for (int steps = 0; steps < 16; steps++) {
    prs_402_state s, next;
    uint16_t cw;
    int r = prs_402_read_state(d, &s, e);
    if (r) return r;
    int k = prs_402_next(s, target, &cw, &next);
    if (k == 0) return 0;
    if (k == -2) {
      if (s == PRS_402_UNKNOWN)
        return prs_can_fail(e, PRS_CAN_EPROTO, "node %u: statusword 0x%04X matches no CiA 402 state", d->node, d->statusword);
      return prs_can_fail(e, PRS_CAN_EINVAL, "node %u: state %s cannot be commanded (from %s)", d->node, prs_402_state_name(target),
                          prs_402_state_name(s));
    }
    if (k == -1) { /* the drive moves on its own: wait for it to leave */
      prs_402_state got;
      r = wait_state(d, s == PRS_402_NOT_READY ? PRS_402_SWITCH_ON_DISABLED : PRS_402_FAULT,
                     s == PRS_402_NOT_READY ? PRS_402_FAULT : PRS_402_FAULT, d->step_timeout, &got, e);
      if (r == PRS_CAN_ETIMEOUT)
        return prs_can_fail(e, PRS_CAN_ETIMEOUT, "node %u: drive stays in %s (statusword 0x%04X) for %.0f ms", d->node, prs_402_state_name(s),
                            d->statusword, d->step_timeout * 1e3);
      if (r) return r;
      continue;
    }
    if (s == PRS_402_FAULT) {
      if ((r = prs_402_fault_reset(d, e))) return r;
      continue;
    }
    /* keep the mode-specific and halt bits clear: a state change must not start a motion */
    if ((r = prs_402_write_cw(d, cw, e))) return r;
    prs_402_state got;
    r = wait_state(d, next, next, d->step_timeout, &got, e);
    if (r == PRS_CAN_ETIMEOUT) {
      if (got == PRS_402_FAULT || got == PRS_402_FAULT_REACTION) fault_text(d, ft, sizeof ft);
      else ft[0] = 0;
      return prs_can_fail(e, PRS_CAN_ETIMEOUT,
                          "node %u: controlword 0x%04X (toward %s) from %s: statusword 0x%04X (%s), not %s, after %.0f ms%s%s", d->node, cw,
                          prs_402_state_name(target), prs_402_state_name(s), d->statusword, prs_402_state_name(got), prs_402_state_name(next),
                          d->step_timeout * 1e3, ft[0] ? "; " : "", ft);
    }
    if (r) return r;
  }
  return prs_can_fail(e, PRS_CAN_ESTATE, "node %u: %s not reached after 16 transitions (statusword 0x%04X)", d->node,
                      prs_402_state_name(target), d->statusword);
}

int prs_402_get_mode(prs_402_drive *d, int *mode, prs_can_err *e) {
  uint32_t v;
  int r = prs_co_sdo_read_uint(d->m, d->node, 0x6061, 0, 1, &v, e);
  if (!r) *mode = (int8_t)(uint8_t)v;
  return r;
}

int prs_402_set_mode(prs_402_drive *d, int mode, prs_can_err *e) {
  if (mode < -128 || mode > 127) return prs_can_fail(e, PRS_CAN_EINVAL, "node %u: mode %d is not an INT8", d->node, mode);
  int cur;
  int r = prs_402_get_mode(d, &cur, e);
  if (r) return r;
  if (cur == mode) return 0;
  if ((r = prs_co_sdo_write_uint(d->m, d->node, 0x6060, 0, 1, (uint8_t)(int8_t)mode, e))) return r;
  double end = prs_co_now(d->m) + d->step_timeout;
  for (;;) {
    if ((r = prs_402_get_mode(d, &cur, e))) return r;
    if (cur == mode) return 0;
    if (prs_co_now(d->m) >= end)
      return prs_can_fail(e, PRS_CAN_ETIMEOUT, "node %u: mode %s (%d) not confirmed: 0x6061 shows %s (%d) after %.0f ms", d->node,
                          prs_402_mode_name(mode), mode, prs_402_mode_name(cur), cur, d->step_timeout * 1e3);
    if ((r = prs_co_sleep(d->m, d->poll, e))) return r;
  }
}

#define P(st, field, name_, ty, lo_, hi_, u_, d_) \
  {.name = name_, .offset = offsetof(st, field), .unit = u_, .doc = d_, .type = ty, .lo = lo_, .hi = hi_}
const prs_param_info prs_402_units_table[] = {
    P(prs_402_units, counts_per_rev, "counts_per_rev", PRS_PT_DOUBLE, 1, 1e12, "counts/rev", "encoder increments per motor revolution"),
    P(prs_402_units, rated_torque, "rated_torque", PRS_PT_DOUBLE, 1e-9, 1e9, "N m", "rated torque (0x6076 / 1000): torque objects are per mille of it"),
    P(prs_402_units, sign, "sign", PRS_PT_INT, -1, 1, "", "+1 or -1: drive direction against the model's"),
    P(prs_402_units, offset, "offset", PRS_PT_DOUBLE, 0, 0, "rad", "model angle at drive position 0"),
    P(prs_402_units, vel_per_unit, "vel_per_unit", PRS_PT_DOUBLE, 0, 1e9, "rad/s", "rad/s per velocity unit (0 = increments/s)"),
    {.name = NULL}};
const prs_param_info prs_402_drive_table[] = {
    P(prs_402_drive, step_timeout, "timeout", PRS_PT_DOUBLE, 1e-3, 60, "s", "time allowed per state transition or mode change"),
    {.name = NULL}};
#undef P

#define H(field, ty, lo_, hi_, u_, d_) \
  {.name = #field, .offset = offsetof(prs_402_homing, field), .unit = u_, .doc = d_, .type = ty, .lo = lo_, .hi = hi_}
const prs_param_info prs_402_homing_table[] = {
    H(method, PRS_PT_INT, -128, 127, "", "0x6098 homing method (37: on the current position; -1..-4: EPOS4 current threshold)"),
    H(speed_switch, PRS_PT_I32, 1, 2147483647.0, "velocity units", "0x6099:01 speed while searching the switch"),
    H(speed_zero, PRS_PT_I32, 1, 2147483647.0, "velocity units", "0x6099:02 speed while searching the zero"),
    H(acceleration, PRS_PT_U32, 0, 4294967295.0, "acceleration units", "0x609A homing acceleration (0 = leave the drive's)"),
    H(offset, PRS_PT_I32, -2147483648.0, 2147483647.0, "increments", "0x607C home offset"),
    {.name = "current_threshold", .offset = offsetof(prs_402_homing, current_threshold_ma), .unit = "mA",
     .doc = "0x30B2 current threshold for methods -1..-4 (0 = leave)", .type = PRS_PT_U16, .lo = 0, .hi = 65535},
    H(timeout, PRS_PT_DOUBLE, 0.01, 3600, "s", "time allowed for the whole homing"),
    {.name = NULL}};
#undef H

void prs_402_homing_default(prs_402_homing *h) {
  memset(h, 0, sizeof *h);
  h->method = 37;
  h->speed_switch = 2000;
  h->speed_zero = 500;
  h->timeout = 20;
}

int prs_402_home(prs_402_drive *d, const prs_402_homing *h, prs_can_err *e) {
  int r;
  if (h->method < -128 || h->method > 127) return prs_can_fail(e, PRS_CAN_EINVAL, "node %u: homing method %d is not an INT8", d->node, h->method);
  if ((r = prs_402_set_mode(d, PRS_402_HM, e))) return r;
  if ((r = prs_co_sdo_write_uint(d->m, d->node, 0x6098, 0, 1, (uint8_t)(int8_t)h->method, e))) return r;
  if (h->speed_switch && (r = prs_co_sdo_write_uint(d->m, d->node, 0x6099, 1, 4, (uint32_t)h->speed_switch, e))) return r;
  if (h->speed_zero && (r = prs_co_sdo_write_uint(d->m, d->node, 0x6099, 2, 4, (uint32_t)h->speed_zero, e))) return r;
  if (h->acceleration && (r = prs_co_sdo_write_uint(d->m, d->node, 0x609A, 0, 4, h->acceleration, e))) return r;
  if ((r = prs_co_sdo_write_uint(d->m, d->node, 0x607C, 0, 4, (uint32_t)h->offset, e))) return r;
  if (h->method < 0 && h->current_threshold_ma && (r = prs_co_sdo_write_uint(d->m, d->node, 0x30B2, 0, 4, h->current_threshold_ma, e)))
    return r;
  if ((r = prs_402_to(d, PRS_402_OPERATION_ENABLED, e))) return r;
  if ((r = prs_402_write_cw(d, PRS_402_CW_ENABLE_OPERATION, e))) return r;
  if ((r = prs_402_write_cw(d, PRS_402_CW_ENABLE_OPERATION | 0x10, e))) return r; /* bit 4 rising: start */
  double timeout = h->timeout > 0 ? h->timeout : 20;
  double t0 = prs_co_now(d->m), end = t0 + timeout;
  for (;;) {
    prs_402_state s;
    if ((r = prs_402_read_state(d, &s, e))) return r;
    uint16_t hs = d->statusword & 0x3400;
    if (d->statusword & 0x2000) {
      prs_402_write_cw(d, PRS_402_CW_ENABLE_OPERATION, NULL);
      return prs_can_fail(e, PRS_CAN_ESTATE, "node %u: homing method %d failed: homing error (statusword 0x%04X%s) after %.2f s", d->node,
                          h->method, d->statusword, (hs & 0x0400) ? ", motor still moving" : "", prs_co_now(d->m) - t0);
    }
    if (s == PRS_402_FAULT || s == PRS_402_FAULT_REACTION) {
      char ft[160];
      fault_text(d, ft, sizeof ft);
      return prs_can_fail(e, PRS_CAN_ESTATE, "node %u: drive faulted during homing (statusword 0x%04X); %s", d->node, d->statusword, ft);
    }
    if (hs == 0x1400) break;
    if (prs_co_now(d->m) >= end) {
      prs_402_write_cw(d, PRS_402_CW_ENABLE_OPERATION, NULL);
      return prs_can_fail(e, PRS_CAN_ETIMEOUT, "node %u: homing method %d not attained within %.1f s (statusword 0x%04X: %s)", d->node,
                          h->method, timeout, d->statusword, hs == 0x0400 ? "interrupted or not started" : hs == 0x1000 ? "attained, target not reached" : "in progress");
    }
    if ((r = prs_co_sleep(d->m, 0.01, e))) {
      prs_402_write_cw(d, PRS_402_CW_ENABLE_OPERATION, NULL); /* bit 4 low: the drive stops homing */
      if (!e) return r;
      return prs_error_wrap(e, "node %u: homing stopped: ", d->node);
    }
  }
  return prs_402_write_cw(d, PRS_402_CW_ENABLE_OPERATION, e);
}

int prs_402_quick_stop(prs_402_drive *d, prs_can_err *e) {
  prs_402_state s;
  int r = prs_402_read_state(d, &s, e);
  if (r) return r;
  if (s == PRS_402_QUICK_STOP || s == PRS_402_SWITCH_ON_DISABLED) return 0;
  if (s != PRS_402_OPERATION_ENABLED)
    return prs_can_fail(e, PRS_CAN_ESTATE, "node %u: quick stop from %s: the drive is not enabled (nothing to stop)", d->node, prs_402_state_name(s));
  if ((r = prs_402_write_cw(d, PRS_402_CW_QUICK_STOP, e))) return r;
  prs_402_state got;
  r = wait_state(d, PRS_402_QUICK_STOP, PRS_402_SWITCH_ON_DISABLED, d->step_timeout, &got, e);
  if (r == PRS_CAN_ETIMEOUT)
    return prs_can_fail(e, PRS_CAN_ETIMEOUT, "node %u: quick stop not confirmed: statusword 0x%04X (%s) after %.0f ms", d->node, d->statusword,
                        prs_402_state_name(got), d->step_timeout * 1e3);
  return r;
}
