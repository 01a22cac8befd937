/* test_kinematics.c — parameters, IK, FK and passive coordinates against
 * independent truths: the home values stated in DESIGN.md (pz = L sin a0 =
 * 77.227 mm, s = a - b - L cos a0 = 0.300 mm), the loop-closure equations
 * (A15) evaluated directly, the planarity conditions (A5), round trips over
 * 10,000 random poses, and the error paths. */
#include "../check.h"
#include "fixtures.h"

#include <string.h>

static void test_home(void) {
  prs_model m = default_model();
  CHECK_NEAR(m.pz_home, 77.227e-3, 0.5e-6);
  CHECK_NEAR(m.s_home, 0.300e-3, 0.5e-6);
  double s[3];
  CHECK(prs_ik(&m, m.pz_home, 0, 0, s, NULL) == PRS_OK, "ik at home");
  for (int i = 0; i < 3; i++) CHECK_NEAR(s[i], m.s_home, 1e-15);
  prs_state st = state_at(&m, s, NULL);
  for (int i = 0; i < 3; i++) {
    CHECK_NEAR(st.alpha[i], 45 * DEG, 1e-12);
    for (int k = 0; k < 3; k++) CHECK_NEAR(st.beta[i][k], 0, 1e-12);
  }
}

static void test_parasitic_planarity(void) {
  /* (A5): with (A6), every B_i lies in its actuator's vertical plane */
  prs_model m = default_model();
  for (int n = 0; n < 1000; n++) {
    prs_pose q = {0, 0, m.pz_home, urand(-5, 5) * DEG, urand(-5, 5) * DEG, 0};
    prs_pose_complete(&m, &q);
    double R[3][3];
    prs_rotation(q.psi, q.theta, q.phi, R);
    for (int i = 0; i < 3; i++) {
      double B[3];
      for (int k = 0; k < 3; k++)
        B[k] = (k == 0 ? q.px : k == 1 ? q.py : q.pz) + R[k][0] * m.PBm[i][0] + R[k][1] * m.PBm[i][1];
      double dev = B[0] * m.m0[i][0] + B[1] * m.m0[i][1];
      CHECK_NEAR(dev, 0, 1e-16);
    }
  }
  /* phi is second order: psi = theta = 1 deg gives phi = atan(s^2 / 2c) */
  double phi, px, py;
  prs_parasitic(&m, 1 * DEG, 1 * DEG, &phi, &px, &py);
  CHECK_NEAR(phi, atan(sin(DEG) * sin(DEG) / (2 * cos(DEG))), 1e-17);
}

/* |OB_i - OC_i| = L, (A15), evaluated independently of the solver */
static double loop_error(const prs_model *m, const prs_pose *q, const double s[3]) {
  double R[3][3], worst = 0;
  prs_rotation(q->psi, q->theta, q->phi, R);
  for (int i = 0; i < 3; i++) {
    double d2 = 0;
    for (int k = 0; k < 3; k++) {
      double B = (k == 0 ? q->px : k == 1 ? q->py : q->pz) + R[k][0] * m->PBm[i][0] + R[k][1] * m->PBm[i][1];
      double C = m->OA[i][k] + s[i] * m->s0[i][k];
      d2 += (B - C) * (B - C);
    }
    worst = fmax(worst, fabs(sqrt(d2) - m->p.L));
  }
  return worst;
}

static void test_roundtrip(void) {
  prs_model m = default_model();
  double worst_q = 0, worst_s = 0, worst_loop = 0;
  int maxit = 0, fails = 0;
  for (int n = 0; n < 10000; n++) {
    double pz = m.pz_home + urand(-3, 3) * MM, psi = urand(-2, 2) * DEG, th = urand(-2, 2) * DEG;
    double s[3], s2[3];
    prs_pose q;
    int it;
    if (prs_ik(&m, pz, psi, th, s, NULL) || prs_fk(&m, s, NULL, &q, &it, NULL)) {
      fails++;
      continue;
    }
    worst_q = fmax(worst_q, fmax(fabs(q.pz - pz), fmax(fabs(q.psi - psi), fabs(q.theta - th))));
    worst_loop = fmax(worst_loop, loop_error(&m, &q, s));
    if (it > maxit) maxit = it;
    /* IK o FK from the solved pose */
    if (prs_ik(&m, q.pz, q.psi, q.theta, s2, NULL)) {
      fails++;
      continue;
    }
    for (int i = 0; i < 3; i++) worst_s = fmax(worst_s, fabs(s2[i] - s[i]));
  }
  CHECK(fails == 0, "%d of 10000 round trips failed", fails);
  CHECK(worst_q <= 1e-12, "FK(IK(q)) - q up to %.3g", worst_q);
  CHECK(worst_s <= 1e-12, "IK(FK(s)) - s up to %.3g m", worst_s);
  CHECK(worst_loop <= 1e-13, "loop closure error %.3g m", worst_loop);
  CHECK(maxit <= 8, "FK from home needed %d Newton steps", maxit);
  fprintf(stderr, "  round trip: |dq| <= %.2g, |ds| <= %.2g m, loop <= %.2g m, <= %d Newton steps\n", worst_q,
          worst_s, worst_loop, maxit);
}

static void test_fk_guess(void) {
  prs_model m = default_model();
  double s[3];
  prs_ik(&m, m.pz_home + 2 * MM, 1.5 * DEG, -1 * DEG, s, NULL);
  prs_pose g = {0, 0, m.pz_home + 2 * MM, 1.5 * DEG, -1 * DEG, 0}, q;
  int it;
  CHECK(prs_fk(&m, s, &g, &q, &it, NULL) == PRS_OK, "fk with exact guess");
  CHECK(it <= 2, "exact guess took %d steps", it);
  prs_error e;
  prs_pose bad = {0, 0, NAN, 0, 0, 0};
  CHECK(prs_fk(&m, s, &bad, &q, NULL, &e) == PRS_EINVAL && strstr(e.msg, "guess"), "NaN guess: %s", e.msg);
}

static void test_errors(void) {
  prs_model m = default_model();
  double s[3];
  prs_error e;
  /* beyond the workspace edge: the bars cannot reach this high */
  CHECK(prs_ik(&m, m.p.L + 1 * MM, 0, 0, s, &e) == PRS_EUNREACHABLE, "too high");
  CHECK(strstr(e.msg, "actuator 1") != NULL, "message names the actuator: %s", e.msg);
  /* a tilt about X lifts B_2 and lowers B_3: at pz near L only actuator 2 fails */
  CHECK(prs_ik(&m, m.p.L - 0.5 * MM, 3 * DEG, 0, s, &e) == PRS_EUNREACHABLE, "tilt at the edge");
  CHECK(strstr(e.msg, "actuator 2") != NULL, "names actuator 2: %s", e.msg);
  CHECK(prs_ik(&m, NAN, 0, 0, s, &e) == PRS_EINVAL && strstr(e.msg, "finite"), "NaN pose: %s", e.msg);
  prs_pose q;
  double far[3] = {60 * MM, -60 * MM, 0};
  prs_status rc = prs_fk(&m, far, NULL, &q, NULL, &e);
  CHECK(rc == PRS_ENOCONV || rc == PRS_ESINGULAR, "impossible s gives an error, rc = %d", (int)rc);
  /* says what failed and for which input, without naming its own function
   * (the binding adds "m:fk: " once) */
  CHECK(strstr(e.msg, "(60, -60, 0) mm") && strncmp(e.msg, "fk", 2) != 0, "message: %s", e.msg);
  double nan_s[3] = {0, NAN, 0};
  CHECK(prs_fk(&m, nan_s, NULL, &q, NULL, &e) == PRS_EINVAL && strstr(e.msg, "s[2]"), "NaN s: %s", e.msg);
}

static void test_params(void) {
  prs_params p;
  prs_model m;
  prs_error e;
  prs_params_default(&p);
  p.L = -0.1;
  CHECK(prs_model_init(&m, &p, &e) == PRS_EINVAL && strstr(e.msg, "L"), "negative L: %s", e.msg);
  prs_params_default(&p);
  p.Mplat = 0;
  CHECK(prs_model_init(&m, &p, &e) == PRS_EINVAL && strstr(e.msg, "Mplat"), "zero mass: %s", e.msg);
  prs_params_default(&p);
  p.kr = NAN;
  CHECK(prs_model_init(&m, &p, &e) == PRS_EINVAL && strstr(e.msg, "kr"), "NaN kr: %s", e.msg);
  prs_params_default(&p);
  p.L = 0.5; /* home would put the slider far outside the base */
  CHECK(prs_model_init(&m, &p, &e) == PRS_EINVAL && strstr(e.msg, "home"), "unreachable home: %s", e.msg);
  prs_params_default(&p);
  p.alpha0 = 100 * DEG;
  CHECK(prs_model_init(&m, &p, &e) == PRS_EINVAL && strstr(e.msg, "alpha0"), "alpha0: %s", e.msg);
  prs_elastic el;
  CHECK(prs_elastic_parse("papr", &el, &e) == PRS_EINVAL && strstr(e.msg, "papr"), "elastic: %s", e.msg);
  /* a non-default geometry still has beta = 0 and alpha = alpha0 at home */
  prs_params_default(&p);
  p.alpha0 = 50 * DEG;
  p.L = 0.1;
  CHECK(prs_model_init(&m, &p, &e) == PRS_OK, "alpha0 = 50 deg: %s", e.msg);
  double s[3] = {m.s_home, m.s_home, m.s_home};
  prs_state st = state_at(&m, s, NULL);
  CHECK_NEAR(st.pose.pz, m.pz_home, 1e-14);
  CHECK_NEAR(st.alpha[0], 50 * DEG, 1e-12);
  CHECK_NEAR(st.beta[2][1], 0, 1e-12);
}

int main(void) {
  RUN(test_home);
  RUN(test_parasitic_planarity);
  RUN(test_roundtrip);
  RUN(test_fk_guess);
  RUN(test_errors);
  RUN(test_params);
  return CHECK_DONE();
}
