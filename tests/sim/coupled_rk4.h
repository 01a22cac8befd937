/* coupled_rk4.h — the truth the coupled plant is checked against (in
 * test_sim_plant.c and test_sim_belt.c): the coupled equations
 * (J2 iR^2 + M(s)) sdd = iR spring - h(s, sd) and (60) for the motor side,
 * integrated by classical RK4 with the motor torques held. Written from the
 * equations, not from the plant under test: of the library it uses only the
 * model's mass matrix and inverse dynamics. One copy, so that both tests
 * compare with the same reference. */
#ifndef PRS_TEST_COUPLED_RK4_H
#define PRS_TEST_COUPLED_RK4_H

#include "prs_sim.h"

/* twelve doubles in a row: rk4_coupled_advance steps them as a vector */
typedef struct {
  double th1[3], w1[3], s[3], sd[3];
} rk4_state;

/* d = dx/dt at x under the motor torques tm; st is scratch */
static inline void rk4_coupled_rhs(const prs_model *m, const prs_actuator_params *a, const rk4_state *x,
                                   const double tm[3], rk4_state *d, prs_state *st) {
  prs_error e;
  prs_state_update(m, st, x->s, x->sd, NULL, &e);
  double Mm[3][3], hv[3], z[3] = {0, 0, 0}, b[3];
  prs_mass(m, st, Mm);
  prs_inverse_dynamics(m, st, z, NULL, hv, NULL);
  for (int i = 0; i < 3; i++) {
    double spring = a[i].kt * (x->th1[i] - a[i].iR * x->s[i]) + a[i].ct * (x->w1[i] - a[i].iR * x->sd[i]);
    d->th1[i] = x->w1[i];
    d->w1[i] = (tm[i] - a[i].c1 * x->w1[i] - spring) / a[i].J1;
    d->s[i] = x->sd[i];
    b[i] = a[i].iR * spring - hv[i];
    Mm[i][i] += a[i].J2 * a[i].iR * a[i].iR;
  }
  for (int c = 0; c < 3; c++) /* Gaussian elimination, 3x3 */
    for (int r = c + 1; r < 3; r++) {
      double f = Mm[r][c] / Mm[c][c];
      for (int k = c; k < 3; k++) Mm[r][k] -= f * Mm[c][k];
      b[r] -= f * b[c];
    }
  for (int r = 2; r >= 0; r--) {
    double v = b[r];
    for (int k = r + 1; k < 3; k++) v -= Mm[r][k] * d->sd[k];
    d->sd[r] = v / Mm[r][r];
  }
}

static inline void rk4_axpy(rk4_state *o, const rk4_state *x, double k, const rk4_state *d) {
  const double *xv = (const double *)x, *dv = (const double *)d;
  double *ov = (double *)o;
  for (int i = 0; i < 12; i++) ov[i] = xv[i] + k * dv[i];
}

/* x advanced by h in n RK4 steps of h / n, the motor torques tm held */
static inline void rk4_coupled_advance(const prs_model *m, const prs_actuator_params *a, rk4_state *x,
                                       const double tm[3], double h, int n, prs_state *st) {
  double hs = h / n;
  for (int j = 0; j < n; j++) {
    rk4_state k1, k2, k3, k4, y;
    rk4_coupled_rhs(m, a, x, tm, &k1, st);
    rk4_axpy(&y, x, hs / 2, &k1);
    rk4_coupled_rhs(m, a, &y, tm, &k2, st);
    rk4_axpy(&y, x, hs / 2, &k2);
    rk4_coupled_rhs(m, a, &y, tm, &k3, st);
    rk4_axpy(&y, x, hs, &k3);
    rk4_coupled_rhs(m, a, &y, tm, &k4, st);
    double *xv = (double *)x, *d1 = (double *)&k1, *d2 = (double *)&k2, *d3 = (double *)&k3, *d4 = (double *)&k4;
    for (int i = 0; i < 12; i++) xv[i] += hs / 6 * (d1[i] + 2 * d2[i] + 2 * d3[i] + d4[i]);
  }
}

#endif
