/* test_sim_actuator.c — the actuator model against (60) itself.
 *
 * Truths used: (60) written out in this file (not the library's A, B);
 * an independent fine RK4 integration; the residual of (60) along a
 * trajectory with accelerations from finite differences; conservation of
 * J1 w1^2/2 + J2 w2^2/2 + kt d^2/2 without damping. */
#include "check.h"
#include "prs_actuator.h"

#include <string.h>

static prs_actuator_params P;

/* (60) solved for the accelerations, typed again from the paper */
static void rhs60(const double x[4], double tm, double tau, double xd[4]) {
  double th1 = x[0], w1 = x[1], th2 = x[2], w2 = x[3];
  xd[0] = w1;
  xd[1] = (tm - P.c1 * w1 - P.kt * (th1 - th2) - P.ct * (w1 - w2)) / P.J1;
  xd[2] = w2;
  xd[3] = (-tau - P.kt * (th2 - th1) - P.ct * (w2 - w1)) / P.J2;
}

static void rk4(double x[4], double tm, double tau, double h) {
  double k1[4], k2[4], k3[4], k4[4], y[4];
  rhs60(x, tm, tau, k1);
  for (int i = 0; i < 4; i++) y[i] = x[i] + h / 2 * k1[i];
  rhs60(y, tm, tau, k2);
  for (int i = 0; i < 4; i++) y[i] = x[i] + h / 2 * k2[i];
  rhs60(y, tm, tau, k3);
  for (int i = 0; i < 4; i++) y[i] = x[i] + h * k3[i];
  rhs60(y, tm, tau, k4);
  for (int i = 0; i < 4; i++) x[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
}

static void test_defaults(void) {
  CHECK_NEAR(P.iR, 2 * 3.14159265358979323846 * 14 / 0.07, 1e-9);
  CHECK_NEAR(P.J1, 1.423e-4, 1e-12);
  CHECK_NEAR(P.J2, 4.817e-8, 1e-15);
  /* the assumed kt: 2e5 N/m belt reflected through iR^2 */
  CHECK_NEAR(P.kt * P.iR * P.iR, 2e5, 1e-6);
  int found = 0;
  for (const prs_param_info *pi = prs_actuator_param_table; pi->name; pi++)
    if (!strcmp(pi->name, "kt")) found = strstr(pi->doc, "ASSUMED") != NULL;
  CHECK(found, "kt must be documented as ASSUMED");
  prs_error e;
  prs_actuator_params bad = P;
  bad.J2 = -1;
  CHECK(prs_actuator_params_validate(&bad, &e) == PRS_EINVAL && strstr(e.msg, "J2"), "J2 < 0: %s", e.msg);
  bad = P;
  bad.kt = NAN;
  CHECK(prs_actuator_params_validate(&bad, &e) == PRS_EINVAL && strstr(e.msg, "kt"), "kt NaN: %s", e.msg);
}

/* the state space against (60) at random states and inputs */
static void test_ss_is_60(void) {
  double A[4][4], B[4][2];
  prs_actuator_ss(&P, 0, A, B);
  unsigned s = 12345;
  for (int n = 0; n < 50; n++) {
    double x[4], u[2], xd[4], ref[4];
    for (int i = 0; i < 4; i++) x[i] = ((s = s * 1103515245u + 12345u) >> 8) / 16777216.0 - 0.5;
    for (int i = 0; i < 2; i++) u[i] = 0.1 * (((s = s * 1103515245u + 12345u) >> 8) / 16777216.0 - 0.5);
    rhs60(x, u[0], u[1], ref);
    prs_actuator_deriv(&P, 0, x, u[0], u[1], xd);
    for (int i = 0; i < 4; i++) {
      double ss = A[i][0] * x[0] + A[i][1] * x[1] + A[i][2] * x[2] + A[i][3] * x[3] + B[i][0] * u[0] + B[i][1] * u[1];
      CHECK_NEAR(ss, ref[i], 1e-9 * (1 + fabs(ref[i])));
      CHECK_NEAR(xd[i], ref[i], 1e-9 * (1 + fabs(ref[i])));
    }
  }
}

/* exact ZOH discretisation against a fine RK4 of (60) */
static void test_discretisation(void) {
  prs_actuator_disc d;
  prs_error e;
  double h = 1e-3;
  CHECK(prs_actuator_discretise(&d, &P, 0, h, &e) == PRS_OK, "%s", e.msg);
  double x[4] = {0.1, -2.0, 0.05, 3.0}, y[4];
  memcpy(y, x, sizeof x);
  double tm = 0.02, tau = -0.01;
  for (int k = 0; k < 20; k++) {
    prs_actuator_step(&d, x, tm, tau);
    for (int j = 0; j < 2000; j++) rk4(y, tm, tau, h / 2000);
  }
  for (int i = 0; i < 4; i++) CHECK_NEAR(x[i], y[i], 1e-8 * (1 + fabs(y[i])));
  CHECK(prs_actuator_discretise(&d, &P, 0, -1, &e) == PRS_EINVAL, "negative step accepted");
}

/* residual of (60) along a trajectory driven by a changing torque */
static void test_residual_60(void) {
  prs_actuator_disc d;
  prs_error e;
  double h = 2e-6;
  CHECK(prs_actuator_discretise(&d, &P, 0, h, &e) == PRS_OK, "%s", e.msg);
  double x[4] = {0, 0, 0, 0}, hist[3][4];
  double worst1 = 0, worst2 = 0, scale = 0;
  for (int k = 0; k < 20000; k++) {
    double t = k * h;
    memcpy(hist[k % 3], x, sizeof x);
    if (k >= 2) {
      const double *a = hist[(k - 2) % 3], *b = hist[(k - 1) % 3], *c = hist[k % 3];
      /* the middle sample (k-1), inputs held over [k-2, k-1) and [k-1, k):
       * evaluate them at the middle instant (smooth inputs, h = 2 us) */
      double tmid = (k - 1) * h;
      double tmm = 0.05 * sin(2 * 3.14159265358979 * 50 * (tmid - h / 2)),
             tmp = 0.05 * sin(2 * 3.14159265358979 * 50 * (tmid + h / 2));
      double tam = 0.01 * cos(2 * 3.14159265358979 * 30 * (tmid - h / 2)),
             tap = 0.01 * cos(2 * 3.14159265358979 * 30 * (tmid + h / 2));
      double tmc = (tmm + tmp) / 2, tac = (tam + tap) / 2;
      double dd1 = (c[0] - 2 * b[0] + a[0]) / (h * h), dd2 = (c[2] - 2 * b[2] + a[2]) / (h * h);
      double r1 = P.J1 * dd1 + P.c1 * b[1] + P.kt * (b[0] - b[2]) + P.ct * (b[1] - b[3]) - tmc;
      double r2 = P.J2 * dd2 + P.kt * (b[2] - b[0]) + P.ct * (b[3] - b[1]) + tac;
      worst1 = fmax(worst1, fabs(r1));
      worst2 = fmax(worst2, fabs(r2));
      scale = fmax(scale, fabs(P.kt * (b[0] - b[2])));
    }
    prs_actuator_step(&d, x, 0.05 * sin(2 * 3.14159265358979 * 50 * (t + h / 2)),
                      0.01 * cos(2 * 3.14159265358979 * 30 * (t + h / 2)));
  }
  CHECK(scale > 1e-3, "the spring carried torque (%g N m)", scale);
  /* residuals relative to the torques involved (0.01 .. 0.05 N m) */
  CHECK(worst1 < 1e-4 * 0.05, "(60) motor equation residual %g N m", worst1);
  CHECK(worst2 < 1e-4 * 0.05, "(60) load equation residual %g N m", worst2);
}

static void test_energy_undamped(void) {
  prs_actuator_params q = P;
  q.c1 = q.ct = 0;
  prs_actuator_disc d;
  prs_error e;
  CHECK(prs_actuator_discretise(&d, &q, 0, 1e-4, &e) == PRS_OK, "%s", e.msg);
  double x[4] = {0.01, 0, -0.01, 0};
  double E0 = prs_actuator_energy(&q, x);
  double hand = 0.5 * q.kt * 0.02 * 0.02;
  CHECK_NEAR(E0, hand, 1e-15);
  for (int k = 0; k < 10000; k++) prs_actuator_step(&d, x, 0, 0);
  CHECK_NEAR(prs_actuator_energy(&q, x), E0, 1e-9 * E0);
  /* the momentum J1 w1 + J2 w2 stays zero without external torques */
  CHECK_NEAR(q.J1 * x[1] + q.J2 * x[3], 0, 1e-12);
}

int main(void) {
  prs_actuator_params_default(&P);
  RUN(test_defaults);
  RUN(test_ss_is_60);
  RUN(test_discretisation);
  RUN(test_residual_60);
  RUN(test_energy_undamped);
  return CHECK_DONE();
}
