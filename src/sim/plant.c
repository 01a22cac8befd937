/* plant.c — the simulated machine (prs_plant.h): its description with the
 * name tables, the constant plant built once from it, and its step.
 *
 * Why a layer over prs_plant and not new integrators: the linear core of
 * prs_actuator.h is exact (ZOH) for the belt, the actuators and the
 * mechanism's linearised part, and its remainder mechanism already carries
 * whatever is not linear. The effects here are either inputs of that core
 * (a motor torque: friction, saturation, the current lag, the stops) or an
 * external slider force (prs_plant_ws.f_ext: slider friction, the belt's
 * nonlinear part), computed from the state at the start of the step and
 * held over it. The belt's direction dependence is piecewise linear, so it
 * stays exact: one core per pattern of directions, as the drive simulator
 * did before this file. With every effect off the step is the core's step
 * with the same operands, bit for bit (tested). */
#include "prs_plant.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>


#define E(field, lo_, hi_, u_, d_)                                                                                 \
  {.name = #field, .offset = offsetof(prs_plant_effects, field), .unit = u_, .doc = d_, .type = PRS_PT_DOUBLE,     \
   .lo = lo_, .hi = hi_}
#define EF(name_, field, lo_, hi_, u_, d_)                                                                         \
  {.name = name_, .offset = offsetof(prs_plant_effects, field), .unit = u_, .doc = d_, .type = PRS_PT_DOUBLE,      \
   .lo = lo_, .hi = hi_}
const prs_param_info prs_plant_effects_table[] = {
    EF("motor_coulomb", motor.coulomb, 0, 10, "N m", "Coulomb friction at the motor, Fc"),
    EF("motor_stribeck", motor.stribeck, 0, 10, "N m", "breakaway friction at the motor, Fs >= Fc (0 = Fc)"),
    EF("motor_vs", motor.vs, 0, 1e4, "rad/s", "Stribeck velocity at the motor"),
    EF("motor_viscous", motor.viscous, 0, 10, "N m s/rad", "viscous friction at the motor, on top of c1"),
    EF("motor_eps", motor.eps, 1e-6, 1e4, "rad/s", "tanh regularisation velocity at the motor (default 0.05)"),
    EF("slider_coulomb", slider.coulomb, 0, 1e4, "N", "Coulomb friction at the slider, Fc"),
    EF("slider_stribeck", slider.stribeck, 0, 1e4, "N", "breakaway friction at the slider, Fs >= Fc (0 = Fc)"),
    EF("slider_vs", slider.vs, 0, 10, "m/s", "Stribeck velocity at the slider"),
    EF("slider_viscous", slider.viscous, 0, 1e5, "N s/m", "viscous friction at the slider"),
    EF("slider_eps", slider.eps, 1e-9, 10, "m/s", "tanh regularisation velocity at the slider (default 0.005)"),
    E(kt_neg, 0.01, 10, "-", "belt stiffness factor while the slider moves in -s (1 = off)"),
    E(kt_k2, 0, 1e6, "1/rad^2", "belt hardening: kt(d) = kt (1 + kt_k2 d^2), d the deflection at the motor"),
    E(backlash, 0, 0.5, "rad", "gearhead backlash: total dead band at the motor"),
    E(current_bw, 0, 1e5, "Hz", "current loop bandwidth, first-order lag (0 = ideal)"),
    E(tau_max, 0, 100, "N m", "motor torque saturation (0 = none)"),
    E(stroke, 0, 0.05, "m", "hard stops at the plant's s_rest -/+ stroke (0 = none)"),
    E(stop_k, 0, 1e9, "N/m", "hard stop stiffness (default 2e5)"),
    E(stop_c, 0, 1e6, "N s/m", "hard stop damping (default 200)"),
    {.name = NULL}};
#undef E
#undef EF

const prs_param_info prs_plant_desc_table[] = {
    {.name = "encoder_counts", .offset = offsetof(prs_plant_desc, encoder_counts), .unit = "",
     .doc = "encoder increments per motor turn the loops see (0 = ideal)", .type = PRS_PT_DOUBLE, .lo = 0,
     .hi = 4294967296.0},
    {.name = "torque_noise", .offset = offsetof(prs_plant_desc, torque_noise), .unit = "N m",
     .doc = "standard deviation of the reported torque (0 = off)", .type = PRS_PT_DOUBLE, .lo = 0, .hi = 10},
    {.name = NULL}};

void prs_plant_effects_default(prs_plant_effects *fx) {
  memset(fx, 0, sizeof *fx);
  fx->motor.eps = 0.05;
  fx->slider.eps = 0.005;
  fx->kt_neg = 1;
  fx->stop_k = 2e5;
  fx->stop_c = 200;
}

void prs_plant_desc_from_model(prs_plant_desc *d, const prs_model *m, const prs_actuator_params act[3]) {
  memset(d, 0, sizeof *d);
  d->model = *m;
  for (int i = 0; i < 3; i++) {
    if (act) d->act[i] = act[i];
    else prs_actuator_params_default(&d->act[i]);
    prs_plant_effects_default(&d->fx[i]);
  }
  d->seed = 1;
}

static prs_status check_table(const prs_param_info *t, const void *base, const char *what, prs_error *err) {
  for (const prs_param_info *pi = t; pi->name; pi++) {
    double v = prs_param_get(pi, base);
    if (!isfinite(v) || (pi->lo < pi->hi && (v < pi->lo || v > pi->hi)))
      return prs_fail(err, PRS_EINVAL, "%s%s = %g is outside %g..%g %s", what, pi->name, v, pi->lo, pi->hi, pi->unit);
  }
  return PRS_OK;
}

prs_status prs_plant_desc_validate(const prs_plant_desc *d, prs_error *err) {
  prs_status rc = check_table(prs_plant_desc_table, d, "plant ", err);
  for (int i = 0; !rc && i < 3; i++) {
    char what[40];
    snprintf(what, sizeof what, "plant axis %d: ", i + 1);
    if ((rc = prs_actuator_params_validate(&d->act[i], err))) return prs_error_wrap(err, what);
    if ((rc = check_table(prs_plant_effects_table, &d->fx[i], what, err))) return rc;
    const prs_plant_effects *fx = &d->fx[i];
    if (fx->motor.stribeck > 0 && fx->motor.stribeck < fx->motor.coulomb)
      return prs_fail(err, PRS_EINVAL, "%smotor_stribeck = %g N m is below motor_coulomb = %g N m", what,
                      fx->motor.stribeck, fx->motor.coulomb);
    if (fx->slider.stribeck > 0 && fx->slider.stribeck < fx->slider.coulomb)
      return prs_fail(err, PRS_EINVAL, "%sslider_stribeck = %g N is below slider_coulomb = %g N", what,
                      fx->slider.stribeck, fx->slider.coulomb);
  }
  return rc;
}

static int friction_on(const prs_friction *f) { return f->coulomb != 0 || f->stribeck != 0 || f->viscous != 0; }
static int belt_nonlinear(const prs_plant_effects *fx) { return fx->backlash > 0 || fx->kt_k2 != 0; }

int prs_plant_desc_has_effects(const prs_plant_desc *d) {
  for (int i = 0; i < 3; i++) {
    const prs_plant_effects *fx = &d->fx[i];
    if (friction_on(&fx->motor) || friction_on(&fx->slider) || fx->kt_neg != 1 || fx->kt_k2 != 0 ||
        fx->backlash != 0 || fx->current_bw != 0 || fx->tau_max != 0 || fx->stroke != 0)
      return 1;
  }
  return d->encoder_counts != 0 || d->torque_noise != 0;
}

prs_status prs_plant_model_init(prs_plant_model *pm, const prs_plant_desc *d, prs_coupling c, double h,
                                const double s_ref[3], prs_error *err) {
  memset(pm, 0, sizeof *pm);
  prs_status rc = prs_plant_desc_validate(d, err);
  if (rc) return rc;
  pm->d = *d;
  pm->ncores = 1;
  for (int i = 0; i < 3; i++)
    if (d->fx[i].kt_neg != 1) pm->ncores = 8;
  for (int k = 0; k < pm->ncores; k++) {
    prs_actuator_params act[3];
    for (int i = 0; i < 3; i++) {
      act[i] = d->act[i];
      if (k & (1 << i)) act[i].kt *= d->fx[i].kt_neg;
    }
    if ((rc = prs_plant_init(&pm->core[k], &pm->d.model, act, c, h, s_ref, err))) return rc;
  }
  for (int i = 0; i < 3; i++) {
    const prs_plant_effects *fx = &d->fx[i];
    const prs_actuator_params *a = &d->act[i];
    if (fx->current_bw > 0) {
      double wh = 2 * M_PI * fx->current_bw * h;
      pm->lag_a[i] = exp(-wh);
      pm->lag_m[i] = -expm1(-wh) / wh;
    }
    /* no effect in prs_plant_model_step's loop: its torque and slider
     * force are the command and 0, as the loop would compute them */
    pm->plain[i] = !(fx->tau_max > 0) && !(pm->lag_a[i] > 0) && !friction_on(&fx->motor) && !(fx->stroke > 0) &&
                   !belt_nonlinear(fx) && !friction_on(&fx->slider);
    /* friction is explicit: refuse a slope the step cannot carry */
    double jm = a->J1, ms = a->J2 * a->iR * a->iR + pm->core[0].Mref_diag[i];
    double km = h * prs_friction_slope0(&fx->motor) / jm, ks = h * prs_friction_slope0(&fx->slider) / ms;
    if (km > 1)
      return prs_fail(err, PRS_EINVAL,
                      "plant axis %d: motor friction slope (Fs/eps + Fv) = %g N m s/rad is too steep for h = %g s "
                      "(h slope / J1 = %.3g > 1): raise motor_eps (prs.plant{friction = {motor = {eps = ...}}}) or lower h",
                      i + 1, prs_friction_slope0(&fx->motor), h, km);
    if (ks > 1)
      return prs_fail(err, PRS_EINVAL,
                      "plant axis %d: slider friction slope (Fs/eps + Fv) = %g N s/m is too steep for h = %g s "
                      "(h slope / m = %.3g > 1, m = %.3g kg): raise slider_eps or lower h",
                      i + 1, prs_friction_slope0(&fx->slider), h, ks, ms);
  }
  return PRS_OK;
}


prs_status prs_plant_model_reset(const prs_plant_model *pm, prs_plant_ws *w, const double s0[3], double tau0[3],
                                 prs_error *err) {
  prs_status rc = prs_plant_reset(&pm->core[0], w, s0, tau0, err);
  if (rc) return rc;
  int moved = 0;
  for (int i = 0; i < 3; i++) {
    const prs_plant_effects *fx = &pm->d.fx[i];
    w->tau_lag[i] = w->tau_drive[i] = w->tau_m[i];
    if (!belt_nonlinear(fx)) continue;
    /* the belt carries the holding torque through its backlash and its
     * nonlinear stiffness: the motor sits further on */
    const prs_actuator_params *a = &pm->d.act[i];
    double d = prs_plant_belt_deflection(fx, a->kt, w->tau_m[i]);
    w->x[i][PRS_TH1] = w->x[i][PRS_TH2] + d;
    w->f_ext[i] = a->iR * (prs_plant_belt_torque(fx, a->kt, a->ct, d, 0) - a->kt * d);
    moved = 1;
  }
  if (moved && (rc = prs_plant_refresh(&pm->core[0], w, err))) return rc;
  return PRS_OK;
}

void prs_plant_model_settle_step(const prs_plant_model *pm, const double s_cmd[3], const double tau0[3],
                                 double s0[3]) {
  for (int i = 0; i < 3; i++) {
    const prs_actuator_params *a = &pm->d.act[i];
    const prs_plant_effects *fx = &pm->d.fx[i];
    if (!belt_nonlinear(fx)) s0[i] = s_cmd[i] - tau0[i] / (a->kt * a->iR); /* prs_sim_run's expression, kept */
    else s0[i] = s_cmd[i] - prs_plant_belt_deflection(fx, a->kt, tau0[i]) / a->iR;
  }
}

prs_status prs_plant_model_step(const prs_plant_model *pm, prs_plant_ws *w, const double tau_cmd[3],
                                prs_error *err) {
  const prs_plant_desc *d = &pm->d;
  int dirbits = 0;
  for (int i = 0; i < 3; i++)
    if (w->sd[i] < 0) dirbits |= 1 << i;
  const prs_plant *core = &pm->core[pm->ncores > 1 ? dirbits : 0];
  double tau[3];
  for (int i = 0; i < 3; i++) {
    if (pm->plain[i]) {
      tau[i] = w->tau_drive[i] = tau_cmd[i];
      w->f_ext[i] = 0;
      continue;
    }
    const prs_plant_effects *fx = &d->fx[i];
    const prs_actuator_params *a = &core->act[i];
    double tc = tau_cmd[i];
    if (fx->tau_max > 0) tc = tc > fx->tau_max ? fx->tau_max : tc < -fx->tau_max ? -fx->tau_max : tc;
    double td = tc;
    if (pm->lag_a[i] > 0) {
      /* exact over the held step: the mean drives the motor, the end is the
       * next step's start */
      double y = w->tau_lag[i];
      td = tc + (y - tc) * pm->lag_m[i];
      w->tau_lag[i] = tc + (y - tc) * pm->lag_a[i];
    }
    w->tau_drive[i] = td;
    double tm = td, fe = 0;
    if (friction_on(&fx->motor)) tm -= prs_friction_force(&fx->motor, w->x[i][PRS_W1]);
    if (fx->stroke > 0) {
      /* the stops about the plant's own rest position, seen through the motor shaft */
      double sl = w->s[i] - d->model.g.s_rest[i], lim = fx->stroke;
      double over = sl > lim ? sl - lim : sl < -lim ? sl + lim : 0;
      if (over != 0) tm -= (fx->stop_k * over + fx->stop_c * w->sd[i]) / a->iR;
    }
    if (belt_nonlinear(fx)) {
      double dd = w->x[i][PRS_TH1] - w->x[i][PRS_TH2], dw = w->x[i][PRS_W1] - w->x[i][PRS_W2];
      double extra = prs_plant_belt_torque(fx, a->kt, a->ct, dd, dw) - (a->kt * dd + a->ct * dw);
      tm -= extra;
      fe += a->iR * extra;
    }
    if (friction_on(&fx->slider)) fe -= prs_friction_force(&fx->slider, w->sd[i]);
    tau[i] = tm;
    w->f_ext[i] = fe;
  }
  return prs_plant_step(core, w, tau, err);
}

void prs_plant_model_set_every(prs_plant_model *pm, int n) {
  for (int k = 0; k < pm->ncores; k++) prs_plant_set_every(&pm->core[k], n);
}

double prs_plant_model_angle(const prs_plant_model *pm, const prs_plant_ws *w, int i, double counts) {
  double n = counts > 0 ? counts : pm->d.encoder_counts, th = w->x[i][PRS_TH1];
  if (!(n > 0)) return th;
  double q = 2 * M_PI / n;
  return floor(th / q + 0.5) * q;
}
