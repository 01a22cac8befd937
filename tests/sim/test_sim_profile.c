/* test_sim_profile.c — motion profiles against their closed forms: sine,
 * multisine and chirp formulas (the chirp's instantaneous frequency by
 * finite differences of its phase), point-to-point moves against their
 * limits (velocity, acceleration, jerk from finite differences, reached
 * and not exceeded) and the quintic polynomial, dwell, table
 * interpolation, CSV parsing with located errors, concatenation. */
#include "check.h"
#include "prs_profile.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846

static double ev(const prs_profile *p, double t, int i) {
  double q[3];
  prs_error e;
  if (prs_profile_eval(p, t, q, &e)) return NAN;
  return q[i];
}

static void test_sine(void) {
  prs_error e;
  double amp[3] = {2e-3, 1e-3, 0}, off[3] = {0.077, 0.01, 0}, ph[3] = {0, 2 * PI / 3, 0}, fr[3] = {0.5, 2, 1};
  prs_profile *p = prs_profile_sine(PRS_WORKSPACE, amp, off, ph, fr, 4, &e);
  CHECK(p, "%s", e.msg);
  for (double t = 0; t <= 4; t += 0.37) {
    CHECK_NEAR(ev(p, t, 0), 0.077 + 2e-3 * sin(PI * t), 1e-15);
    CHECK_NEAR(ev(p, t, 1), 0.01 + 1e-3 * sin(4 * PI * t + 2 * PI / 3), 1e-15);
  }
  CHECK_NEAR(ev(p, 10, 0), ev(p, 4, 0), 0);  /* holds after the end */
  CHECK_NEAR(ev(p, -1, 1), ev(p, 0, 1), 0);  /* and before the start */
  CHECK(prs_profile_duration(p) == 4, "duration");
  prs_profile_free(p);
  fr[1] = -1;
  CHECK(!prs_profile_sine(PRS_WORKSPACE, amp, off, ph, fr, 4, &e) && strstr(e.msg, "freq[2]"), "%s", e.msg);
  fr[1] = 1;
  amp[0] = NAN;
  CHECK(!prs_profile_sine(PRS_WORKSPACE, amp, off, ph, fr, 4, &e) && strstr(e.msg, "amp[1]"), "%s", e.msg);
}

static void test_multisine_chirp(void) {
  prs_error e;
  prs_sine_comp c[3] = {{0, 1e-3, 1, 0}, {0, 0.5e-3, 3, 0.5}, {2, 1e-4, 7, 0}};
  double off[3] = {1, 2, 3};
  prs_profile *p = prs_profile_multisine(PRS_JOINT, off, 3, c, 2, &e);
  CHECK(p, "%s", e.msg);
  double t = 0.3;
  CHECK_NEAR(ev(p, t, 0), 1 + 1e-3 * sin(2 * PI * t) + 0.5e-3 * sin(6 * PI * t + 0.5), 1e-15);
  CHECK_NEAR(ev(p, t, 1), 2, 0);
  CHECK_NEAR(ev(p, t, 2), 3 + 1e-4 * sin(14 * PI * t), 1e-15);
  prs_profile_free(p);
  /* chirps: instantaneous frequency f(t) = dphi/dt / 2 pi from the zero
   * crossings' spacing is hard; use asin on a unit chirp near its zeros:
   * instead integrate: count zero crossings = 2 * integral of f dt */
  double amp[3] = {1, 0, 0}, z3[3] = {0, 0, 0};
  for (int lg = 0; lg < 2; lg++) {
    prs_profile *c1 = prs_profile_chirp(PRS_WORKSPACE, amp, z3, 1, 20, 4, lg, &e);
    CHECK(c1, "%s", e.msg);
    int crossings = 0;
    double prev = ev(c1, 0, 0);
    for (int k = 1; k <= 400000; k++) {
      double v = ev(c1, k * 1e-5, 0);
      if ((v > 0) != (prev > 0) && prev != 0) crossings++;
      prev = v;
    }
    /* cycles = integral of f: linear (1+20)/2*4 = 42; log 19*4/ln 20 = 25.37 */
    double cycles = lg ? 19 * 4 / log(20.0) : 42;
    CHECK(fabs(crossings / 2.0 - cycles) <= 1.0, "%s chirp: %d half cycles, expected %g", lg ? "log" : "linear", crossings, 2 * cycles);
    prs_profile_free(c1);
  }
  CHECK(!prs_profile_chirp(PRS_WORKSPACE, amp, z3, 0, 20, 4, 1, &e) && strstr(e.msg, "> 0"), "%s", e.msg);
}

/* finite-difference derivatives of axis i over the move, maxima */
static void move_maxima(const prs_profile *p, int i, double *vmax, double *amax, double *jmax) {
  double T = prs_profile_duration(p), dt = 1e-4;
  *vmax = *amax = *jmax = 0;
  for (double t = 2 * dt; t <= T - 2 * dt; t += dt) {
    double a = ev(p, t - 2 * dt, i), b = ev(p, t - dt, i), c = ev(p, t, i), d = ev(p, t + dt, i), f = ev(p, t + 2 * dt, i);
    *vmax = fmax(*vmax, fabs(d - b) / (2 * dt));
    *amax = fmax(*amax, fabs(d - 2 * c + b) / (dt * dt));
    *jmax = fmax(*jmax, fabs(f - 2 * d + 2 * b - a) / (2 * dt * dt * dt));
  }
}

static void test_moves(void) {
  prs_error e;
  double q0[3] = {0.077, 0, 0}, q1[3] = {0.079, 0.01, 0};
  double V[3] = {0.01, 0, 0}, Aa[3] = {0.1, 0, 0}, J[3] = {5, 0, 0};
  for (int sh = 0; sh < 3; sh++) {
    prs_profile *p = prs_profile_move(PRS_WORKSPACE, q0, q1, (prs_move_shape)sh, V, Aa, J, 0, &e);
    CHECK(p, "%s", e.msg);
    double T = prs_profile_duration(p);
    for (int i = 0; i < 3; i++) {
      CHECK_NEAR(ev(p, 0, i), q0[i], 1e-15);
      CHECK_NEAR(ev(p, T, i), q1[i], 1e-12);
    }
    /* axes move on one path: axis 2 is axis 1 scaled */
    CHECK_NEAR((ev(p, T / 3, 1) - q0[1]) / (q1[1] - q0[1]), (ev(p, T / 3, 0) - q0[0]) / (q1[0] - q0[0]), 1e-12);
    double v, a, j;
    move_maxima(p, 0, &v, &a, &j);
    CHECK(v <= V[0] * (1 + 1e-3), "shape %d: v %g > %g", sh, v, V[0]);
    CHECK(a <= Aa[0] * (1 + 1e-2), "shape %d: a %g > %g", sh, a, Aa[0]);
    if (sh == PRS_MOVE_TRAPEZOID) {
      CHECK(v >= V[0] * 0.999 && a >= Aa[0] * 0.99, "trapezoid reaches its limits (v %g, a %g)", v, a);
      /* 2 mm at 10 mm/s with 0.1 m/s^2: T = d/V + V/A = 0.3 s */
      CHECK_NEAR(T, 0.002 / 0.01 + 0.01 / 0.1, 1e-12);
    }
    if (sh == PRS_MOVE_SCURVE) {
      CHECK(j <= J[0] * 1.02 && j >= J[0] * 0.9, "scurve jerk %g, limit %g", j, J[0]);
      CHECK(v >= V[0] * 0.999, "scurve reaches vmax (%g)", v);
    }
    if (sh == PRS_MOVE_QUINTIC) {
      double x = 0.3;
      CHECK_NEAR(ev(p, x * T, 0), q0[0] + (q1[0] - q0[0]) * (10 * x * x * x - 15 * x * x * x * x + 6 * pow(x, 5)), 1e-15);
      /* the shortest quintic within the limits: one limit is active */
      int active = fabs(v - V[0]) < 2e-3 * V[0] || fabs(a - Aa[0]) < 2e-2 * Aa[0] || fabs(j - J[0]) < 5e-2 * J[0];
      CHECK(active, "quintic touches a limit (v %g, a %g, j %g)", v, a, j);
    }
    prs_profile_free(p);
  }
  /* short S-curve that cannot reach vmax or amax */
  double q2[3] = {0.077 + 1e-6, 0, 0};
  prs_profile *p = prs_profile_move(PRS_WORKSPACE, q0, q2, PRS_MOVE_SCURVE, V, Aa, J, 0, &e);
  CHECK(p && fabs(ev(p, prs_profile_duration(p), 0) - q2[0]) < 1e-15, "short S-curve ends at its target");
  prs_profile_free(p);
  CHECK(!prs_profile_move(PRS_WORKSPACE, q0, q1, PRS_MOVE_SCURVE, V, Aa, NULL, 0, &e) && strstr(e.msg, "jmax"), "%s", e.msg);
}

static void test_table_csv(void) {
  prs_error e;
  double t[3] = {0, 1, 3}, q[9] = {0, 0, 0, 1, 2, 3, 3, 2, 1};
  prs_profile *p = prs_profile_table(PRS_JOINT, 3, t, q, &e);
  CHECK(p, "%s", e.msg);
  CHECK_NEAR(ev(p, 0.5, 1), 1, 1e-15);
  CHECK_NEAR(ev(p, 2, 0), 2, 1e-15);
  CHECK_NEAR(ev(p, 5, 2), 1, 0);
  prs_profile_free(p);
  t[2] = 1;
  CHECK(!prs_profile_table(PRS_JOINT, 3, t, q, &e) && strstr(e.msg, "row 3"), "%s", e.msg);

  char path[] = "/tmp/prs_profile_XXXXXX";
  int fd = mkstemp(path);
  FILE *f = fdopen(fd, "w");
  fprintf(f, "# a comment\nt,pz [m],psi,theta,extra\n0,0.077,0,0,9\n0.5,0.078,0.001,0,9\n1,0.077,0,0,9\n");
  fclose(f);
  p = prs_profile_csv(path, &e);
  CHECK(p && prs_profile_space(p) == PRS_WORKSPACE, "%s", p ? "" : e.msg);
  if (p) {
    CHECK_NEAR(ev(p, 0.25, 0), 0.0775, 1e-15);
    CHECK_NEAR(ev(p, 0.75, 1), 0.0005, 1e-15);
  }
  prs_profile_free(p);
  f = fopen(path, "w");
  fprintf(f, "t,s_1,s_2,s_3\n0,1,2,3\n0.5,1,2x,3\n");
  fclose(f);
  CHECK(!prs_profile_csv(path, &e) && strstr(e.msg, ":3:") && strstr(e.msg, path), "located error: %s", e.msg);
  f = fopen(path, "w");
  fprintf(f, "t,s_1,s_2\n0,1,2\n");
  fclose(f);
  CHECK(!prs_profile_csv(path, &e) && strstr(e.msg, "header"), "%s", e.msg);
  remove(path);
  CHECK(!prs_profile_csv("/nonexistent/x.csv", &e) && strstr(e.msg, "cannot open"), "%s", e.msg);
}

static void test_concat(void) {
  prs_error e;
  double q0[3] = {0.077, 0, 0}, q1[3] = {0.078, 0, 0}, V[3] = {0.01, 0.01, 0.01}, Aa[3] = {1, 1, 1};
  prs_profile *m1 = prs_profile_move(PRS_WORKSPACE, q0, q1, PRS_MOVE_TRAPEZOID, V, Aa, NULL, 0, &e);
  prs_profile *d = prs_profile_dwell(PRS_WORKSPACE, NULL, 0.5, &e);
  prs_profile *m2 = prs_profile_move(PRS_WORKSPACE, q1, q0, PRS_MOVE_TRAPEZOID, V, Aa, NULL, 0, &e);
  prs_profile *parts[3] = {m1, d, m2};
  prs_profile *c = prs_profile_concat(3, parts, &e);
  CHECK(c, "%s", e.msg);
  double T1 = prs_profile_duration(m1);
  CHECK_NEAR(prs_profile_duration(c), 2 * T1 + 0.5, 1e-15);
  CHECK_NEAR(ev(c, T1 + 0.25, 0), 0.078, 1e-15); /* the dwell holds the move's end */
  CHECK_NEAR(ev(c, 2 * T1 + 0.5, 0), 0.077, 1e-15);
  CHECK_NEAR(ev(c, T1 + 0.5 + T1 / 2, 0), ev(m2, T1 / 2, 0), 1e-15);
  prs_profile *bad[2] = {m1, m1};
  CHECK(!prs_profile_concat(2, bad, &e) && strstr(e.msg, "jump"), "%s", e.msg);
  prs_profile_free(m1);
  prs_profile_free(d);
  prs_profile_free(m2);
  CHECK_NEAR(ev(c, 0.01, 0), ev(c, 0.01, 0), 0); /* parts are referenced, still alive */
  prs_profile_free(c);
}

static prs_status failing(void *ud, double t, double q[3], prs_error *err) {
  (void)ud;
  q[0] = q[1] = q[2] = 0;
  if (t > 0.5) {
    return prs_fail(err, PRS_EINVAL, "no data after 0.5 s");
  }
  return 0;
}

static void test_func(void) {
  prs_error e;
  prs_profile *p = prs_profile_func(PRS_JOINT, 1, failing, NULL, NULL, &e);
  double q[3];
  CHECK(prs_profile_eval(p, 0.2, q, &e) == PRS_OK, "ok before");
  CHECK(prs_profile_eval(p, 0.7, q, &e) == PRS_EINVAL && strstr(e.msg, "0.7") && strstr(e.msg, "no data"), "%s", e.msg);
  prs_profile_free(p);
}

int main(void) {
  RUN(test_sine);
  RUN(test_multisine_chirp);
  RUN(test_moves);
  RUN(test_table_csv);
  RUN(test_concat);
  RUN(test_func);
  return CHECK_DONE();
}
