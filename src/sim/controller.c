/* controller.c — the cascaded loops of Fig. 6, one sample at a time.
 *
 * Each loop is a pure update of a small state struct so that the simulation,
 * the drive simulator and the linearised analysis (freqresp.c) all run the
 * same arithmetic in the same order: position sample first (w_cmd), then
 * velocity sample (integral by backward Euler: integ += e dt, then
 * i = kP e + kI integ), then the held current gives the torque.
 *
 * Defaults beyond Table 1 (documented in the table and help):
 *   T_pos 5 ms (the prototype's PXIe position loop), T_vel 0.5 ms (a 2 kHz
 *   drive velocity loop: our choice, the paper does not give it; set T_vel
 *   from the drive's documentation), i_max 10 A,
 *   kff 0 (the paper's loop has no feed-forward), w_max 0 (no limit).
 */
#include "prs_controller.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#define P(field, u_, d_) {.name = #field, .offset = offsetof(prs_controller_params, field), .unit = u_, .doc = d_}
const prs_param_info prs_controller_param_table[] = {
    P(kV, "1/s", "position loop gain (Table 1: 65)"),
    P(kP, "A s/rad", "velocity loop proportional gain (Table 1: 1)"),
    P(kI, "A/rad", "velocity loop integral gain (Table 1: 8)"),
    P(kT, "N m/A", "motor torque constant (Table 1: 0.0302)"),
    P(i_max, "A", "current limit of the (ideal) current loop (default 10)"),
    P(T_pos, "s", "position loop period (default 5 ms, as the prototype)"),
    P(T_vel, "s", "velocity loop period (default 0.5 ms; 0 = every simulation step)"),
    P(kff, "-", "velocity feed-forward fraction 0..1 (default 0)"),
    P(w_max, "rad/s", "velocity command limit (0 = none)"),
    {.name = NULL}};
#undef P

void prs_controller_params_default(prs_controller_params *c) {
  c->kV = 65;
  c->kP = 1;
  c->kI = 8;
  c->kT = 0.0302;
  c->i_max = 10;
  c->T_pos = 5e-3;
  c->T_vel = 0.5e-3;
  c->kff = 0;
  c->w_max = 0;
}

prs_status prs_controller_params_validate(const prs_controller_params *c, prs_error *err) {
  for (const prs_param_info *pi = prs_controller_param_table; pi->name; pi++) {
    double v = *(const double *)((const char *)c + pi->offset);
    if (!isfinite(v) || v < 0)
      return prs_fail(err, PRS_EINVAL, "controller parameter %s = %g must be finite and >= 0 (%s)", pi->name, v, pi->unit);
  }
  if (!(c->kT > 0)) return prs_fail(err, PRS_EINVAL, "controller parameter kT = %g must be > 0 (N m/A)", c->kT);
  if (!(c->i_max > 0)) return prs_fail(err, PRS_EINVAL, "controller parameter i_max = %g must be > 0 (A)", c->i_max);
  if (!(c->T_pos > 0)) return prs_fail(err, PRS_EINVAL, "controller parameter T_pos = %g must be > 0 (s)", c->T_pos);
  if (c->kff > 1) return prs_fail(err, PRS_EINVAL, "controller parameter kff = %g must be in [0, 1]", c->kff);
  if (c->T_vel > c->T_pos)
    return prs_fail(err, PRS_EINVAL, "T_vel = %g s is slower than the position loop T_pos = %g s", c->T_vel, c->T_pos);
  return PRS_OK;
}

void prs_ctl_reset(const prs_controller_params *c, prs_ctl_state *s, double i0) {
  memset(s, 0, sizeof *s);
  s->integ = c->kI > 0 ? i0 / c->kI : 0;
  s->i_cmd = fmax(-c->i_max, fmin(c->i_max, i0));
}

double prs_ctl_position(const prs_controller_params *c, prs_ctl_state *s, double th_cmd, double w_ff,
                        double th_meas) {
  double w = c->kV * (th_cmd - th_meas) + c->kff * w_ff;
  if (c->w_max > 0) w = fmax(-c->w_max, fmin(c->w_max, w));
  s->w_cmd = w;
  return w;
}

double prs_ctl_velocity(const prs_controller_params *c, prs_ctl_state *s, double w_meas, double dt) {
  double e = s->w_cmd - w_meas;
  double integ = s->integ + e * dt;
  double i = c->kP * e + c->kI * integ;
  s->saturated = 0;
  if (i > c->i_max || i < -c->i_max) {
    double lim = i > 0 ? c->i_max : -c->i_max;
    /* conditional integration: keep the integral only if it pulls the
     * output back from the limit */
    if ((e > 0) == (lim > 0)) integ = s->integ;
    i = lim;
    s->saturated = 1;
  }
  s->integ = integ;
  s->i_cmd = i;
  return i;
}

double prs_ctl_torque(const prs_controller_params *c, const prs_ctl_state *s) { return c->kT * s->i_cmd; }

prs_status prs_ctl_ratio(double T, double h, const char *what, long *n, prs_error *err) {
  if (!(h > 0) || !isfinite(h)) return prs_fail(err, PRS_EINVAL, "%s: step h = %g s must be > 0", what, h);
  if (T == 0) {
    *n = 1;
    return PRS_OK;
  }
  if (!(T > 0) || !isfinite(T)) return prs_fail(err, PRS_EINVAL, "%s = %g s must be >= 0", what, T);
  double r = T / h;
  long k = lround(r);
  if (k < 1 || fabs(r - (double)k) > 1e-9 * r)
    return prs_fail(err, PRS_EINVAL, "%s = %g s is not an integer multiple of the step h = %g s (ratio %.6f)", what, T, h, r);
  *n = k;
  return PRS_OK;
}
