/* actuator.c — the actuator (60) of one axis: its parameters with their
 * name table, its state space and energy, and its exact zero-order-hold
 * discretisation (prs_zoh, which the plant of Fig. 4 in plant_core.c uses
 * for its 12-state core as well).
 *
 * k_t default (ASSUMED, not in Table 1): the belt's axial stiffness
 * reflected to the motor, k_belt / iR^2 with k_belt = 2e5 N/m, a typical
 * figure for a 10 mm toothed belt of ~0.2 m free length. The paper says the
 * belt is less stiff than the compliant mechanism would need; identify k_t
 * from measured torques before trusting resonances above ~50 Hz.
 */
#include "prs_actuator.h"
#include "prs_linalg.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#define KBELT_ASSUMED 2e5

#define P(field, u_, d_) {.name = #field, .offset = offsetof(prs_actuator_params, field), .unit = u_, .doc = d_}
const prs_param_info prs_actuator_param_table[] = {
    P(J1, "kg m^2", "motor + gearbox inertia, motor side (Table 1)"),
    P(J2, "kg m^2", "transmission inertia, motor side (Table 1)"),
    P(c1, "N m s/rad", "motor viscous friction (Table 1, printed Ns/m)"),
    P(ct, "N m s/rad", "transmission damping (Table 1, printed Ns/m)"),
    P(kt, "N m/rad",
      "transmission stiffness, motor side. ASSUMED (not in Table 1): belt 2e5 N/m reflected, 2e5/iR^2 = 0.1267"),
    P(iR, "rad/m", "motor angle per slider metre: 2 pi 14 / 0.07 (GP-32 14:1, 70 mm/rev belt)"),
    {.name = NULL}};
#undef P

void prs_actuator_params_default(prs_actuator_params *p) {
  p->J1 = 1.423e-4;
  p->J2 = 4.817e-8;
  p->c1 = 0.003;
  p->ct = 1.085e-5;
  p->iR = 2 * M_PI * 14 / 0.07;
  p->kt = KBELT_ASSUMED / (p->iR * p->iR);
}

prs_status prs_actuator_params_validate(const prs_actuator_params *p, prs_error *err) {
  for (const prs_param_info *pi = prs_actuator_param_table; pi->name; pi++) {
    double v = *(const double *)((const char *)p + pi->offset);
    int need_pos = !strcmp(pi->name, "J1") || !strcmp(pi->name, "J2") || !strcmp(pi->name, "kt") ||
                   !strcmp(pi->name, "iR");
    if (!isfinite(v)) return prs_fail(err, PRS_EINVAL, "actuator parameter %s = %g is not finite", pi->name, v);
    if (need_pos && !(v > 0)) return prs_fail(err, PRS_EINVAL, "actuator parameter %s = %g must be > 0 (%s)", pi->name, v, pi->unit);
    if (!need_pos && v < 0) return prs_fail(err, PRS_EINVAL, "actuator parameter %s = %g must be >= 0 (%s)", pi->name, v, pi->unit);
  }
  return PRS_OK;
}

void prs_actuator_deriv(const prs_actuator_params *p, double J2_load, const double x[4], double tau_m, double tau,
                        double xd[4]) {
  double spring = p->kt * (x[PRS_TH1] - x[PRS_TH2]) + p->ct * (x[PRS_W1] - x[PRS_W2]);
  xd[PRS_TH1] = x[PRS_W1];
  xd[PRS_W1] = (tau_m - p->c1 * x[PRS_W1] - spring) / p->J1;
  xd[PRS_TH2] = x[PRS_W2];
  xd[PRS_W2] = (spring - tau) / (p->J2 + J2_load);
}

void prs_actuator_ss(const prs_actuator_params *p, double J2_load, double A[4][4], double B[4][2]) {
  double J2 = p->J2 + J2_load;
  memset(A, 0, 16 * sizeof(double));
  memset(B, 0, 8 * sizeof(double));
  A[0][1] = 1;
  A[1][0] = -p->kt / p->J1;
  A[1][1] = -(p->c1 + p->ct) / p->J1; /* (61) prints (-c1 + ct) */
  A[1][2] = p->kt / p->J1;            /* (61) prints -kt/J1 */
  A[1][3] = p->ct / p->J1;
  A[2][3] = 1;
  A[3][0] = p->kt / J2;
  A[3][1] = p->ct / J2;
  A[3][2] = -p->kt / J2;
  A[3][3] = -p->ct / J2;
  B[1][0] = 1 / p->J1;
  B[3][1] = -1 / J2;
}

double prs_actuator_energy(const prs_actuator_params *p, const double x[4]) {
  double d = x[PRS_TH1] - x[PRS_TH2];
  return 0.5 * (p->J1 * x[PRS_W1] * x[PRS_W1] + p->J2 * x[PRS_W2] * x[PRS_W2] + p->kt * d * d);
}

prs_status prs_zoh(int n, int k, const double *A, const double *B, double h, double *Ad, double *Bd,
                      prs_error *err) {
  enum { NMAX = 24 };
  int N = n + k;
  if (N > NMAX) return prs_fail(err, PRS_EINVAL, "discretisation: %d states + inputs exceeds %d", N, NMAX);
  double Mx[NMAX * NMAX], E[NMAX * NMAX];
  memset(Mx, 0, sizeof Mx);
  for (int i = 0; i < n; i++) {
    for (int j = 0; j < n; j++) Mx[i * N + j] = A[i * n + j] * h;
    for (int j = 0; j < k; j++) Mx[i * N + n + j] = B[i * k + j] * h;
  }
  char msg[160];
  if (prs_la_expm(N, Mx, E, msg, sizeof msg)) return prs_fail(err, PRS_ESINGULAR, "discretisation: %s", msg);
  for (int i = 0; i < n; i++) {
    for (int j = 0; j < n; j++) Ad[i * n + j] = E[i * N + j];
    for (int j = 0; j < k; j++) Bd[i * k + j] = E[i * N + n + j];
  }
  return PRS_OK;
}

prs_status prs_actuator_discretise(prs_actuator_disc *d, const prs_actuator_params *p, double J2_load, double h,
                                   prs_error *err) {
  prs_status rc = prs_actuator_params_validate(p, err);
  if (rc) return rc;
  if (!(h > 0) || !isfinite(h)) return prs_fail(err, PRS_EINVAL, "actuator step h = %g s must be > 0", h);
  if (!(J2_load >= 0) || !isfinite(J2_load))
    return prs_fail(err, PRS_EINVAL, "actuator load inertia %g kg m^2 must be >= 0", J2_load);
  double A[4][4], B[4][2];
  prs_actuator_ss(p, J2_load, A, B);
  d->p = *p;
  d->J2_load = J2_load;
  d->h = h;
  return prs_zoh(4, 2, &A[0][0], &B[0][0], h, &d->Ad[0][0], &d->Bd[0][0], err);
}

void prs_actuator_step(const prs_actuator_disc *d, double x[4], double tau_m, double tau) {
  double y[4];
  for (int i = 0; i < 4; i++)
    y[i] = d->Ad[i][0] * x[0] + d->Ad[i][1] * x[1] + d->Ad[i][2] * x[2] + d->Ad[i][3] * x[3] + d->Bd[i][0] * tau_m +
           d->Bd[i][1] * tau;
  memcpy(x, y, sizeof y);
}

const char *prs_coupling_name(prs_coupling c) { return c == PRS_COUPLED ? "coupled" : "decoupled"; }

prs_status prs_coupling_parse(const char *name, prs_coupling *out, prs_error *err) {
  if (!strcmp(name, "coupled")) *out = PRS_COUPLED;
  else if (!strcmp(name, "decoupled")) *out = PRS_DECOUPLED;
  else return prs_fail(err, PRS_EINVAL, "coupling = '%s': expected 'coupled' or 'decoupled'", name);
  return PRS_OK;
}
