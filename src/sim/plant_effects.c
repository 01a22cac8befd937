/* plant_effects.c — the laws of the plant's unmodelled effects (their
 * equations and sources are in prs_plant.h): the friction curve and the
 * belt's torque through its backlash and its deflection-dependent
 * stiffness, with the static inverse the equilibrium at reset needs.
 *
 * Pure functions of their arguments, so that a test can hold each law
 * against its formula and the plant's step only composes them. */
#include "prs_plant.h"

#include <math.h>

double prs_friction_force(const prs_friction *f, double v) {
  double fs = f->stribeck > 0 ? f->stribeck : f->coulomb;
  double level = f->coulomb;
  /* the Stribeck term only when it is there: a plain Coulomb law stays the
   * expression the drive simulator always used (bit for bit) */
  if (fs != f->coulomb && f->vs > 0) {
    double r = v / f->vs;
    level += (fs - f->coulomb) * exp(-r * r);
  }
  double out = 0;
  if (level != 0) out = level * tanh(v / f->eps);
  if (f->viscous != 0) out += f->viscous * v;
  return out;
}

double prs_friction_slope0(const prs_friction *f) {
  double fs = f->stribeck > 0 ? f->stribeck : f->coulomb;
  return (fs > 0 ? fs / f->eps : 0) + f->viscous;
}

/* the deflection past the dead band */
static double engaged(double b, double d) {
  double hb = 0.5 * b;
  return d > hb ? d - hb : d < -hb ? d + hb : 0;
}

double prs_plant_belt_torque(const prs_plant_effects *fx, double kt_dir, double ct, double d, double dd) {
  if (fx->backlash > 0 && fabs(d) <= 0.5 * fx->backlash) return 0; /* no contact, no damping */
  double de = fx->backlash > 0 ? engaged(fx->backlash, d) : d;
  return kt_dir * (1 + fx->kt_k2 * de * de) * de + ct * dd;
}

double prs_plant_belt_deflection(const prs_plant_effects *fx, double kt, double tau) {
  double de = tau / kt;
  if (fx->kt_k2 != 0) {
    /* kt (de + k2 de^3) = tau: monotone for k2 > 0; Newton from the linear
     * guess converges in a few steps (k2 < 0 is refused by the table) */
    for (int it = 0; it < 60; it++) {
      double g = kt * (de + fx->kt_k2 * de * de * de) - tau, dg = kt * (1 + 3 * fx->kt_k2 * de * de);
      double step = g / dg;
      de -= step;
      if (fabs(step) <= 1e-15 * (1 + fabs(de))) break;
    }
  }
  if (fx->backlash > 0) de += tau > 0 ? 0.5 * fx->backlash : tau < 0 ? -0.5 * fx->backlash : 0;
  return de;
}
