/* test_sim_check.c — each limit refuses a pose or profile beyond it, with
 * the right kind, axis, time and limit, and accepts one just inside. The
 * values beyond the limits come from the model's own passive coordinates
 * at a chosen pose (the truth: m:passive), with the limit set between. */
#include "check.h"
#include "prs_check.h"
#include "prs_linalg.h"

#include <string.h>

#define DEG (3.14159265358979323846 / 180)

static prs_model M;

static int has(const prs_violation *v, int n, prs_limit_kind k, int axis) {
  for (int i = 0; i < n; i++)
    if (v[i].kind == k && (axis < 0 || v[i].axis == axis)) return i + 1;
  return 0;
}

static void test_home_ok(void) {
  prs_limits l;
  prs_limits_default(&l);
  prs_violation v[16];
  CHECK(prs_check_pose(&M, &l, M.pz_home, 0, 0, v, 16) == 0, "home is fine: %s", v[0].msg);
  /* the design envelope passes with the defaults */
  for (int a = -1; a <= 1; a++)
    for (int b = -1; b <= 1; b++)
      for (int c = -1; c <= 1; c++) {
        int n = prs_check_pose(&M, &l, M.pz_home + 2e-3 * a, 1 * DEG * b, 1 * DEG * c, v, 16);
        CHECK(n == 0, "envelope corner (%d, %d, %d) refused: %s", a, b, c, n ? v[0].msg : "");
      }
}

static void test_each_limit(void) {
  prs_limits l;
  prs_violation v[16];
  int n;
  prs_state st;
  memset(&st, 0, sizeof st);
  prs_error e;
  double s[3];

  /* stroke: pz + 2 mm moves every slider by about -2 mm */
  prs_limits_default(&l);
  prs_ik(&M, M.pz_home + 2e-3, 0, 0, s, &e);
  l.s_min = s[0] + 1e-4;
  n = prs_check_pose(&M, &l, M.pz_home + 2e-3, 0, 0, v, 16);
  CHECK(n == 3 && has(v, n, PRS_LIM_STROKE, 1) && has(v, n, PRS_LIM_STROKE, 3) && strstr(v[0].msg, "stroke"), "stroke: %d %s", n, v[0].msg);
  CHECK_NEAR(v[0].limit, l.s_min, 0);
  l.s_min = s[0] - 1e-4;
  CHECK(prs_check_pose(&M, &l, M.pz_home + 2e-3, 0, 0, v, 16) == 0, "just inside the stroke");

  /* revolute: alpha deflection at a tilted pose, limit between */
  prs_limits_default(&l);
  prs_ik(&M, M.pz_home, 1 * DEG, 0, s, &e);
  prs_state_update(&M, &st, s, NULL, NULL, &e);
  double da = 0;
  int ia = 0;
  for (int i = 0; i < 3; i++)
    if (fabs(st.alpha[i] - M.p.alpha0) > da) da = fabs(st.alpha[i] - M.p.alpha0), ia = i + 1;
  l.alpha_max = da * 0.99;
  n = prs_check_pose(&M, &l, M.pz_home, 1 * DEG, 0, v, 16);
  int k = has(v, n, PRS_LIM_REVOLUTE, ia);
  CHECK(k && strstr(v[k - 1].msg, "revolute"), "revolute %d refused: %d", ia, n);
  l.alpha_max = da * 1.01;
  CHECK(!has(v, prs_check_pose(&M, &l, M.pz_home, 1 * DEG, 0, v, 16), PRS_LIM_REVOLUTE, -1), "just inside revolute");

  /* spherical bending and torsion at a combined tilt */
  prs_limits_default(&l);
  prs_ik(&M, M.pz_home, 1 * DEG, 1 * DEG, s, &e);
  prs_state_update(&M, &st, s, NULL, NULL, &e);
  double bb = 0, bt = 0;
  for (int i = 0; i < 3; i++) {
    bb = fmax(bb, fmax(fabs(st.beta[i][0]), fabs(st.beta[i][1])));
    bt = fmax(bt, fabs(st.beta[i][2]));
  }
  CHECK(bb > 0 && bt > 0, "the pose bends and twists (%g, %g)", bb, bt);
  l.beta_bend_max = bb * 0.99;
  l.beta_tors_max = bt * 0.99;
  n = prs_check_pose(&M, &l, M.pz_home, 1 * DEG, 1 * DEG, v, 16);
  CHECK(has(v, n, PRS_LIM_SPH_BEND, -1) && has(v, n, PRS_LIM_SPH_TORSION, -1), "spherical refused: %d", n);
  CHECK(!has(v, n, PRS_LIM_REVOLUTE, -1) && !has(v, n, PRS_LIM_STROKE, -1), "only the spherical limits");
  l.beta_bend_max = bb * 1.01;
  l.beta_tors_max = bt * 1.01;
  CHECK(prs_check_pose(&M, &l, M.pz_home, 1 * DEG, 1 * DEG, v, 16) == 0, "just inside spherical");

  /* singularity: the limit below the home condition number */
  prs_limits_default(&l);
  l.cond_max = 1.01;
  n = prs_check_pose(&M, &l, M.pz_home, 0, 0, v, 16);
  CHECK(n == 1 && v[0].kind == PRS_LIM_SINGULAR && v[0].value > 1.01 && v[0].value < l.cond_max * 50, "cond: %s", v[0].msg);
  fprintf(stderr, "  cond(J_plat) at home = %.4g\n", v[0].value);
  /* the reported condition number against an SVD (Eigen) at several poses */
  static const double poses[4][3] = {{0, 0, 0}, {2e-3, 1 * DEG, 0}, {-2e-3, -1 * DEG, 1 * DEG}, {0, 3 * DEG, -3 * DEG}};
  for (int k = 0; k < 4; k++) {
    prs_ik(&M, M.pz_home + poses[k][0], poses[k][1], poses[k][2], s, &e);
    prs_state_update(&M, &st, s, NULL, NULL, &e);
    double J[18], sv[3];
    for (int r = 0; r < 6; r++)
      for (int c = 0; c < 3; c++) J[3 * r + c] = st.Jplat[r][c] * (r >= 3 ? M.p.b : 1.0);
    prs_la_svd(6, 3, J, sv, NULL, 0);
    prs_limits l2;
    prs_limits_default(&l2);
    l2.cond_max = 1.0;
    l2.alpha_max = l2.beta_bend_max = l2.beta_tors_max = 1;
    int n2 = prs_check_joint(&M, &l2, s, v, 16);
    int j = has(v, n2, PRS_LIM_SINGULAR, -1);
    CHECK(j && fabs(v[j - 1].value - sv[0] / sv[2]) < 1e-9 * sv[0] / sv[2], "pose %d: cond %g vs SVD %g", k,
          j ? v[j - 1].value : 0, sv[0] / sv[2]);
  }

  /* reach: far above the workspace */
  prs_limits_default(&l);
  n = prs_check_pose(&M, &l, 0.2, 0, 0, v, 16);
  CHECK(n == 1 && v[0].kind == PRS_LIM_REACH && strstr(v[0].msg, "not reachable"), "reach: %s", v[0].msg);
  double bad[3] = {0, NAN, 0};
  n = prs_check_joint(&M, &l, bad, v, 16);
  CHECK(n == 1 && v[0].kind == PRS_LIM_REACH && strstr(v[0].msg, "actuator 2"), "NaN s: %s", v[0].msg);
}

static void test_profile_limits(void) {
  prs_limits l;
  prs_limits_default(&l);
  prs_error e;
  prs_violation v[32];
  /* a linear ramp in pz crossing the stroke at a known time */
  double t[2] = {0, 1}, q[6] = {M.pz_home, 0, 0, M.pz_home + 3e-3, 0, 0}, s[3];
  prs_profile *p = prs_profile_table(PRS_WORKSPACE, 2, t, q, &e);
  /* s_1 when pz = home + 1.5 mm, i.e. at t = 0.5 s (s grows with pz) */
  prs_ik(&M, M.pz_home + 1.5e-3, 0, 0, s, &e);
  l.s_max = s[0];
  l.a_max = 1e3; /* the ramp starts from rest: keep acceleration out of this test */
  int n = prs_check_profile(&M, &l, p, 1e-3, v, 32);
  int k = has(v, n, PRS_LIM_STROKE, 1);
  CHECK(k && fabs(v[k - 1].t - 0.5) <= 1.5e-3 && strstr(v[k - 1].msg, "t = 0.50"), "stroke at t = 0.5 s: %s", k ? v[k - 1].msg : "none");
  CHECK(k && fabs(v[k - 1].t_worst - 1.0) < 1e-9, "worst at the end");
  /* velocity: pz at 3 mm/s moves the sliders at (s(1) - s(0)) / 1 s on
   * average (~3.2 mm/s), limit 2 mm/s */
  double sa[3], sb[3];
  prs_ik(&M, M.pz_home, 0, 0, sa, &e);
  prs_ik(&M, M.pz_home + 3e-3, 0, 0, sb, &e);
  double vavg = sb[1] - sa[1];
  prs_limits_default(&l);
  l.v_max = 2e-3;
  l.a_max = 1e3;
  n = prs_check_profile(&M, &l, p, 1e-3, v, 32);
  k = has(v, n, PRS_LIM_VELOCITY, 2);
  CHECK(k && strstr(v[k - 1].msg, "speed") && fabs(v[k - 1].value) > vavg && fabs(v[k - 1].value) < 1.1 * vavg, "velocity: %s", k ? v[k - 1].msg : "none");
  l.v_max = 1.2 * vavg;
  CHECK(!has(v, prs_check_profile(&M, &l, p, 1e-3, v, 32), PRS_LIM_VELOCITY, -1), "3 mm/s within 4 mm/s");
  prs_profile_free(p);
  /* acceleration: a sine of 1 mm at 20 Hz has 15.8 m/s^2 peak */
  double amp[3] = {1e-3, 0, 0}, off[3] = {M.pz_home, 0, 0}, ph[3] = {0, 0, 0}, fr[3] = {20, 20, 20};
  ph[0] = 3.14159265358979323846 / 2; /* cosine: starts at rest... in position, not velocity */
  p = prs_profile_sine(PRS_WORKSPACE, amp, off, ph, fr, 0.2, &e);
  prs_limits_default(&l);
  l.a_max = 10;
  n = prs_check_profile(&M, &l, p, 1e-4, v, 32);
  k = has(v, n, PRS_LIM_ACCEL, 1);
  CHECK(k && strstr(v[k - 1].msg, "acceleration"), "acceleration refused: %s", k ? v[k - 1].msg : "none");
  CHECK(k && fabs(v[k - 1].value) > 10 && fabs(v[k - 1].value) < 20, "peak acceleration %g", k ? v[k - 1].value : 0);
  l.a_max = 30;
  CHECK(prs_check_profile(&M, &l, p, 1e-4, v, 32) == 0, "within 30 m/s^2: %s", v[0].msg);
  prs_profile_free(p);
}

int main(void) {
  prs_params pp;
  prs_params_default(&pp);
  prs_error e;
  prs_model_init(&M, &pp, &e);
  RUN(test_home_ok);
  RUN(test_each_limit);
  RUN(test_profile_limits);
  return CHECK_DONE();
}
