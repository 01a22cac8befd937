/* physics.c — the plant under the drives: the simulated machine of
 * prs_plant.h (the three actuators (60) and the manipulator of the
 * simulation layer coupled through M(s), with the plant's effects:
 * friction, belt law and direction, backlash, current lag, saturation,
 * hard stops at the plant's s_rest -/+ stroke), stepped in fixed steps h,
 * and what the drives measure of it.
 *
 * Not a second copy of the physics: the mechanism, the actuators, the
 * effects and the drive loops are src/sim's, the same code prs.sim steps.
 * This file only samples the drives' loops on the plant's time grid and
 * measures: the encoder in whole increments (the plant's encoder_counts,
 * set by quantise) and noise on the reported torque from a private
 * xorshift generator seeded from the config, so a run is a pure function
 * of its inputs. Axes without a drive are held where they started by a
 * loop of the same gains (something must hold them: the mechanism is
 * coupled). */
#include "dsim.h"

#include <math.h>
#include <stdio.h>

static double urand(prs_dsim *s) {
  uint64_t x = s->rng;
  x ^= x >> 12;
  x ^= x << 25;
  x ^= x >> 27;
  s->rng = x;
  return ((x * 2685821657736338717ull) >> 11) * (1.0 / 9007199254740992.0);
}

double dsim_nrand(prs_dsim *s) {
  if (s->have_spare) {
    s->have_spare = 0;
    return s->noise_spare;
  }
  double u1 = urand(s), u2 = urand(s);
  if (u1 < 1e-300) u1 = 1e-300;
  double r = sqrt(-2 * log(u1));
  s->noise_spare = r * sin(2 * M_PI * u2);
  s->have_spare = 1;
  return r * cos(2 * M_PI * u2);
}

double dsim_meas_th(prs_dsim *s, int i) {
  return prs_plant_model_angle(&s->pm, &s->ws, i, 0);
}

/* The velocity-loop sample of axis i: the encoder as the drive sees it,
 * then the drive's loops (or the hold of an axis without a drive). */
static void velocity_sample(prs_dsim *s, int i, double dt) {
  const prs_controller_params *c = &s->c.ctl;
  double th = dsim_meas_th(s, i);
  double w = s->ws.x[i][PRS_W1];
  if (s->pm.d.encoder_counts > 0) {
    dnode *n = &s->node[i];
    w = (th - n->thq_prev) / dt;
    n->thq_prev = th;
  }
  if (!s->has[i]) { /* no drive on this axis: something holds it where it started */
    prs_ctl_position(c, &s->hold_ctl[i], s->hold_th[i], 0, th);
    prs_ctl_velocity(c, &s->hold_ctl[i], w, dt);
    s->tau[i] = prs_ctl_torque(c, &s->hold_ctl[i]);
    return;
  }
  dsim_drive_loop(s, i, th, w, dt);
}

static void plant_fail(prs_dsim *s, const char *msg) {
  s->dead = 1;
  snprintf(s->err, sizeof s->err, "t = %.4f s: %.200s", s->tphys, msg);
  for (int i = 0; i < 3; i++)
    if (s->has[i] && s->node[i].state != PRS_402_FAULT) dsim_enter_fault(&s->node[i], 0xFF01);
}

void dsim_advance(prs_dsim *s, double t) {
  if (s->dead) return;
  const double h = s->c.h;
  while (s->t0 + (double)(s->k + 1) * h <= t + 1e-12) {
    if (s->k % s->nvel == 0)
      for (int i = 0; i < 3; i++) velocity_sample(s, i, h * (double)s->nvel);
    /* the plant's effects and its step: prs_plant.h, the code prs.sim steps */
    prs_error pe;
    if (prs_plant_model_step(&s->pm, &s->ws, s->tau, &pe)) {
      plant_fail(s, pe.msg);
      return;
    }
    s->k++;
    s->tphys = s->t0 + (double)s->k * h;
    for (int i = 0; i < 3; i++)
      if (s->has[i]) dsim_check_following(s, &s->node[i]);
  }
  for (int i = 0; i < 3; i++)
    if (s->has[i]) dsim_update_actuals(s, &s->node[i], s->pm.d.torque_noise > 0 ? s->pm.d.torque_noise * dsim_nrand(s) : 0);
}

