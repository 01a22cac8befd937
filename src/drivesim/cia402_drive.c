/* cia402_drive.c — the drive side of CiA 402: the state machine driven by
 * the controlword (0x6040), the statusword (0x6041), the modes of operation
 * with the delayed confirmation in 0x6061, the set-points of each mode fed
 * to the drive's loops (prs_controller.h: position P, velocity PI, current
 * limit), homing, quick stop, and the following-error watch.
 *
 * What is modelled, and what not (so nobody mistakes it for the EPOS4):
 * fault reaction is immediate (torque off, FAULT) instead of a ramp; quick
 * stop commands zero velocity at once; CSP holds each target until the
 * next SYNC (no interpolation); PP moves at the profile velocity without
 * its acceleration ramp; only the homing methods 35/37 (current position)
 * and -1..-4 (current threshold against a hard stop) exist. The state
 * names and transitions are those of prs_cia402.h, the master's.
 *
 * The drive's own protection (issue 11):
 *  - 0x6007 abort connection option code, applied on a communication
 *    error (host heartbeat lost, RPDO deadline) and when an NMT command
 *    takes the node out of operational while operation is enabled (a
 *    stopped or pre-operational node ignores RPDOs, so without it the last
 *    set-point would hold): 0 none, 1 fault (EMCY, fault state), 2 disable
 *    voltage (switch on disabled, the motor coasts), 3 quick stop (then as
 *    0x605A says). Values 2 and 3 act only on a powered drive, as the
 *    controlword commands of the same name do. A real EPOS4 treats a
 *    heartbeat error as an error that ends in fault after its reaction
 *    (and needs a fault reset); here 3 ends where a quick stop command
 *    ends, 1 in fault.
 *  - 0x607D software position limits (counts, 0x6064's scale), in the
 *    modes with a position reference: a CSP or PP target outside is
 *    clamped to the limit, as CiA 402 says for the position demand; in
 *    CSV, PV and CST, where the drive has no position to clamp, motion
 *    that crosses a limit outward is quick-stopped. Either raises EMCY
 *    0x8612 once per excursion (a warning: no fault, 0x603F untouched)
 *    and sets statusword bit 11 (internal limit active) while it holds.
 *    Homing ignores the limits (the zero is not known yet). */
#include "dsim.h"

#include <math.h>
#include <string.h>

double dsim_cnt2rad(const dnode *n) { return 2 * M_PI / n->sim->c.counts_per_rev; }
#define cnt2rad dsim_cnt2rad

static int32_t clamp_i32(double x) { return x > 2147483647.0 ? 2147483647 : x < -2147483648.0 ? (-2147483647 - 1) : (int32_t)lround(x); }
static int16_t clamp_i16(double x) { return x > 32767 ? 32767 : x < -32768 ? -32768 : (int16_t)lround(x); }

/* A limit in motor radians. At their power-on values (the whole INT32
 * range) the limits never act; min > max is refused on write. */
static double lim_rad(const dnode *n, int k) { return n->zero_th1 + n->sw_lim[k] * cnt2rad(n); }

static void limit_reached(dnode *n) {
  n->lim_active = 1;
  if (n->lim_reported) return;
  n->lim_reported = 1;
  prs_can_frame f;
  prs_emcy_raise(&n->emcy, DSIM_EMCY_SW_LIMIT, &f);
  dsim_send(n, &f);
}

static void limit_clear(dnode *n) { n->lim_active = n->lim_reported = 0; }

/* A position demand (rad) inside the limits; the limit reached, if not. */
static double clamp_demand(dnode *n, double th) {
  double lo = lim_rad(n, 0), hi = lim_rad(n, 1);
  if (th > hi) {
    limit_reached(n);
    return hi;
  }
  if (th < lo) {
    limit_reached(n);
    return lo;
  }
  limit_clear(n);
  return th;
}

void dsim_enter_fault(dnode *n, uint16_t code) {
  prs_can_frame f;
  n->err_code = code;
  n->state = PRS_402_FAULT;
  n->hm_phase = n->hm_phase == 1 || n->hm_phase == 2 ? 4 : n->hm_phase;
  prs_emcy_raise(&n->emcy, code, &f);
  dsim_send(n, &f);
}

static void enable_operation(dnode *n) {
  prs_dsim *s = n->sim;
  n->state = PRS_402_OPERATION_ENABLED;
  prs_ctl_reset(&s->c.ctl, &n->ctl, 0);
  n->th_demand = s->ws.x[n->axis][PRS_TH1];
  n->target_pos = clamp_i32((n->th_demand - n->zero_th1) / cnt2rad(n)); /* CSP starts where it stands */
  n->pp_goal = n->th_demand;
  n->fe_since = -1;
  n->fe_flag = 0;
  limit_clear(n);
}

void dsim_abort_connection(dnode *n, uint16_t code) {
  prs_402_state st = n->state;
  switch (n->abort_opt) {
  case 1:
    if (st != PRS_402_FAULT) dsim_enter_fault(n, code);
    break;
  case 2:
    if (st == PRS_402_READY || st == PRS_402_SWITCHED_ON || st == PRS_402_OPERATION_ENABLED || st == PRS_402_QUICK_STOP)
      n->state = PRS_402_SWITCH_ON_DISABLED;
    break;
  case 3:
    if (st == PRS_402_OPERATION_ENABLED) n->state = PRS_402_QUICK_STOP;
    else if (st == PRS_402_READY || st == PRS_402_SWITCHED_ON) n->state = PRS_402_SWITCH_ON_DISABLED;
    break;
  default: break;
  }
  dsim_update_sw(n);
}

void dsim_cw_changed(dnode *n) {
  uint16_t cw = n->cw, prev = n->cw_prev;
  n->cw_prev = cw;
  prs_402_state st = n->state;
  if (st == PRS_402_FAULT) {
    if ((cw & 0x80) && !(prev & 0x80) && !n->stuck) {
      n->state = PRS_402_SWITCH_ON_DISABLED;
      n->err_code = 0;
      n->fe_flag = 0;
      prs_can_frame f;
      prs_emcy_reset(&n->emcy, &f); /* EMCY 0x0000: error reset */
      dsim_send(n, &f);
    }
    return;
  }
  if (st == PRS_402_FAULT_REACTION || st == PRS_402_NOT_READY) return;
  if (!(cw & 0x02)) { /* disable voltage */
    if (st != PRS_402_SWITCH_ON_DISABLED) n->state = PRS_402_SWITCH_ON_DISABLED;
  } else if ((cw & 0x06) == 0x02) { /* quick stop */
    if (st == PRS_402_OPERATION_ENABLED) n->state = PRS_402_QUICK_STOP;
    else if (st == PRS_402_READY || st == PRS_402_SWITCHED_ON) n->state = PRS_402_SWITCH_ON_DISABLED;
  } else if ((cw & 0x87) == 0x06) { /* shutdown */
    if (st == PRS_402_SWITCH_ON_DISABLED || st == PRS_402_SWITCHED_ON || st == PRS_402_OPERATION_ENABLED) n->state = PRS_402_READY;
  } else if ((cw & 0x8F) == 0x07) { /* switch on / disable operation */
    if (st == PRS_402_READY || st == PRS_402_OPERATION_ENABLED) n->state = PRS_402_SWITCHED_ON;
  } else if ((cw & 0x8F) == 0x0F) { /* enable operation */
    if (st == PRS_402_SWITCHED_ON || st == PRS_402_READY) enable_operation(n);
    else if (st == PRS_402_QUICK_STOP && n->qs_option >= 5) enable_operation(n);
  }
  if (n->state == PRS_402_OPERATION_ENABLED && st == PRS_402_OPERATION_ENABLED) {
    int rise4 = (cw & 0x10) && !(prev & 0x10);
    if (n->mode_disp == PRS_402_HM) {
      if (rise4) {
        n->hm_t0 = n->sim->tphys;
        n->ctl.w_cmd = 0;
        if (n->hm_method == 35 || n->hm_method == 37) {
          n->zero_th1 = n->sim->ws.x[n->axis][PRS_TH1];
          n->th_demand = n->zero_th1;
          n->hm_phase = 3;
        } else
          n->hm_phase = 1;
      } else if (!(cw & 0x10) && (n->hm_phase == 1 || n->hm_phase == 2)) {
        n->hm_phase = 0; /* interrupted */
        n->th_demand = n->sim->ws.x[n->axis][PRS_TH1];
      }
    } else if (n->mode_disp == PRS_402_PP && rise4)
      n->pp_goal = clamp_demand(n, n->zero_th1 + n->target_pos * cnt2rad(n));
  }
}

void dsim_update_sw(dnode *n) {
  static const uint16_t base[] = {0x0000, 0x0040, 0x0031, 0x0033, 0x0037, 0x0017, 0x001F, 0x0008, 0x0008};
  uint16_t sw = base[n->state] | 0x0200 | (n->lim_active ? 0x0800 : 0); /* remote, internal limit active */
  prs_dsim *s = n->sim;
  double w1 = s->ws.x[n->axis][PRS_W1], th1 = s->ws.x[n->axis][PRS_TH1];
  double r = cnt2rad(n);
  if (n->state == PRS_402_OPERATION_ENABLED) {
    switch (n->mode_disp) {
    case PRS_402_HM:
      if (n->hm_phase == 3) sw |= 0x1400;
      else if (n->hm_phase == 4) sw |= 0x2000 | (fabs(w1) < 0.5 ? 0x0400 : 0);
      else if (n->hm_phase == 0) sw |= 0x0400; /* not started or interrupted */
      break;
    case PRS_402_CSP:
      sw |= 0x1000;
      if (n->fe_flag) sw |= 0x2000;
      if (fabs(n->th_demand - th1) < 20 * r) sw |= 0x0400;
      break;
    case PRS_402_CSV:
      sw |= 0x1000;
      if (fabs(n->target_vel * r - w1) < 50 * r) sw |= 0x0400;
      break;
    case PRS_402_CST: sw |= 0x1000; break;
    case PRS_402_PP:
      if (n->fe_flag) sw |= 0x2000;
      if (n->th_demand == n->pp_goal && fabs(n->pp_goal - th1) < 20 * r) sw |= 0x0400;
      break;
    default: break;
    }
  } else if (n->state == PRS_402_QUICK_STOP && fabs(w1) < 0.5)
    sw |= 0x0400;
  n->sw = sw;
}

void dsim_mode_written(dnode *n) {
  n->mode_pending = 1;
  n->mode_t = n->sim->tphys + 1e-3; /* the drive confirms in 0x6061 a moment later */
}

void dsim_target_pos_written(dnode *n) {
  if (n->state == PRS_402_OPERATION_ENABLED && n->mode_disp == PRS_402_CSP)
    n->th_demand = clamp_demand(n, n->zero_th1 + n->target_pos * cnt2rad(n));
}

/* CSV, PV, CST: no position demand to clamp, so motion across a limit
 * outward quick-stops the axis (th, w: the encoder as the loops see it). */
void dsim_check_limits(prs_dsim *s, dnode *n, double th, double w) {
  (void)s;
  if (n->state != PRS_402_OPERATION_ENABLED) return;
  int m = n->mode_disp;
  if (m != PRS_402_CSV && m != PRS_402_PV && m != PRS_402_CST) return;
  if ((th > lim_rad(n, 1) && w > 0) || (th < lim_rad(n, 0) && w < 0)) {
    n->state = PRS_402_QUICK_STOP;
    n->lim_reported = 0; /* a new excursion: say it */
    limit_reached(n);
  } else if (th <= lim_rad(n, 1) && th >= lim_rad(n, 0))
    n->lim_active = n->lim_reported = 0;
}

/* One velocity-loop sample of axis i with the encoder reading th, w: the
 * mode's set-point through the drive's loops into s->tau[i]. */
void dsim_drive_loop(prs_dsim *s, int i, double th, double w, double dt) {
  const prs_controller_params *c = &s->c.ctl;
  dnode *n = &s->node[i];
  double r = cnt2rad(n);
  dsim_check_limits(s, n, th, w);
  switch (n->state) {
  case PRS_402_OPERATION_ENABLED:
    switch (n->mode_disp) {
    case PRS_402_CSV:
    case PRS_402_PV: n->ctl.w_cmd = n->target_vel * r; break;
    case PRS_402_CST: {
      double tq = n->target_torque * 1e-3 * n->rated_torque * 1e-3;
      double lim = n->max_torque * 1e-3 * n->rated_torque * 1e-3;
      if (tq > lim) tq = lim;
      if (tq < -lim) tq = -lim;
      double ic = tq / c->kT;
      if (ic > c->i_max) ic = c->i_max;
      if (ic < -c->i_max) ic = -c->i_max;
      n->ctl.i_cmd = ic;
      n->ctl.integ = 0;
      s->tau[i] = prs_ctl_torque(c, &n->ctl);
      return;
    }
    case PRS_402_PP: {
      double step = n->prof_vel * r * dt;
      double d = n->pp_goal - n->th_demand;
      n->th_demand += fabs(d) <= step ? d : (d > 0 ? step : -step);
      prs_ctl_position(c, &n->ctl, n->th_demand, 0, th);
      break;
    }
    case PRS_402_HM:
      if (n->hm_phase == 1) {
        int dir = (n->hm_method == -1 || n->hm_method == -3) ? 1 : -1;
        double target = dir * (double)n->hm_speed[0] * r, acc = (n->hm_acc ? (double)n->hm_acc : 1e5) * r * dt;
        double dw = target - n->ctl.w_cmd;
        n->ctl.w_cmd += fabs(dw) <= acc ? dw : (dw > 0 ? acc : -acc); /* homing acceleration 0x609A */
        /* the stop is found when the motor stalls with the current at the threshold,
         * not on the current peak of the start */
        if (fabs(n->ctl.i_cmd) >= n->cur_threshold * 1e-3 && fabs(w) < 0.3 * fabs(target)) {
          n->hm_goal = th - dir * (double)n->home_offset * r;
          n->th_demand = th;
          n->hm_phase = 2;
        } else if (s->tphys - n->hm_t0 > 4 * s->c.stroke * s->c.act.iR / fmax((double)n->hm_speed[0] * r, 1e-3) + 1.0) {
          n->hm_phase = 4; /* no stop found: homing error */
          n->th_demand = th;
        }
      } else if (n->hm_phase == 2) {
        double step = (double)n->hm_speed[1] * r * dt, d = n->hm_goal - n->th_demand;
        n->th_demand += fabs(d) <= step ? d : (d > 0 ? step : -step);
        prs_ctl_position(c, &n->ctl, n->th_demand, 0, th);
        if (n->th_demand == n->hm_goal && fabs(n->hm_goal - th) < 2 * r && fabs(w) < 0.2) {
          n->zero_th1 = n->hm_goal;
          n->hm_phase = 3;
        }
      } else
        prs_ctl_position(c, &n->ctl, n->th_demand, 0, th);
      break;
    case PRS_402_CSP: prs_ctl_position(c, &n->ctl, n->th_demand, 0, th); break;
    default: n->ctl.w_cmd = 0; break;
    }
    break;
  case PRS_402_QUICK_STOP:
    n->ctl.w_cmd = 0;
    if (fabs(w) < 0.5 && n->qs_option < 5) {
      n->state = PRS_402_SWITCH_ON_DISABLED; /* option 1/2: ramp, then switch on disabled */
      n->ctl.i_cmd = 0;
      s->tau[i] = 0;
      return;
    }
    break;
  default: /* power stage off */
    n->ctl.i_cmd = 0;
    n->ctl.integ = 0;
    s->tau[i] = 0;
    return;
  }
  prs_ctl_velocity(c, &n->ctl, w, dt);
  s->tau[i] = prs_ctl_torque(c, &n->ctl);
}

void dsim_check_following(prs_dsim *s, dnode *n) {
  if (n->state != PRS_402_OPERATION_ENABLED) return;
  int m = n->mode_disp;
  if (m != PRS_402_CSP && m != PRS_402_PP && !(m == PRS_402_HM && n->hm_phase >= 2)) return;
  double err = (n->th_demand - s->ws.x[n->axis][PRS_TH1]) / cnt2rad(n);
  n->fe_act = clamp_i32(err);
  if (n->fe_window == 0xFFFFFFFFu || fabs(err) <= n->fe_window) {
    n->fe_since = -1;
    return;
  }
  if (n->fe_since < 0) n->fe_since = s->tphys;
  if (s->tphys - n->fe_since >= n->fe_timeout * 1e-3) {
    n->fe_flag = 1;
    dsim_enter_fault(n, 0x8611);
  }
}

/* The actual values the drive reports (0x6064, 0x606C, 0x6077, ...), the
 * pending mode confirmation and the statusword, from the plant's state. */
void dsim_update_actuals(prs_dsim *s, dnode *n, double torque_noise) {
  int i = n->axis;
  double r = cnt2rad(n);
  n->pos_act = clamp_i32((s->ws.x[i][PRS_TH1] - n->zero_th1) / r);
  n->pos_demand = clamp_i32((n->th_demand - n->zero_th1) / r);
  n->vel_act = clamp_i32(s->ws.x[i][PRS_W1] / r);
  double tq = s->tau[i] + torque_noise;
  n->torque_act = clamp_i16(tq / (n->rated_torque * 1e-3) * 1e3);
  double cur = s->tau[i] / s->c.ctl.kT;
  n->current_act = clamp_i16(cur / (n->rated_current * 1e-3) * 1e3);
  n->current_avg_ma = clamp_i32(cur * 1e3);
  if (n->mode_pending && s->tphys >= n->mode_t) {
    n->mode_disp = n->mode;
    n->mode_pending = 0;
    if (n->mode_disp != PRS_402_HM && (n->hm_phase == 1 || n->hm_phase == 2)) n->hm_phase = 0;
    n->th_demand = s->ws.x[i][PRS_TH1];
    n->pp_goal = n->th_demand;
    if (n->mode_disp == PRS_402_CSP) n->target_pos = n->pos_act;
  }
  dsim_update_sw(n);
}

