/* test_jacobians.c — every Jacobian and every time derivative against
 * central finite differences of the kinematics.
 *
 * The truths are the position-level outputs alone: the FK pose, the
 * rotation matrix (angular velocity from dR R^T), the bar centres
 * OG_i = (OC_i + OB_i)/2, alpha (A18), beta (A26) and (psi, theta, phi).
 * Derivatives: dJ along sd equals (J(s + h sd) - J(s - h sd)) / 2h.
 * Each test runs on Table 1's model and on as-built models with random
 * errors of realistic size (issue 12: 0.1-0.5 mm, 0.1-0.5 deg).
 * The lighter state update of a simulation step (prs_state_update_parts)
 * is bit-identical to the full one in what it computes and in the
 * dynamics, and its dJ sd vectors equal the matrices times sd. */
#include "../check.h"
#include "fixtures.h"

#include <string.h>

/* position-level quantities, flattened: P(3) angvel-proxy via R(9) OG(9)
 * alpha(3) beta(9) angles(3) */
typedef struct {
  double P[3], R[3][3], OG[3][3], alpha[3], beta[3][3], ang[3];
} pos_t;

static pos_t position(const prs_model *m, const double s[3]) {
  prs_state st = state_at(m, s, NULL);
  pos_t o;
  o.P[0] = st.pose.px;
  o.P[1] = st.pose.py;
  o.P[2] = st.pose.pz;
  memcpy(o.R, st.R, sizeof o.R);
  for (int i = 0; i < 3; i++) {
    for (int k = 0; k < 3; k++) o.OG[i][k] = 0.5 * (st.B[i][k] + m->OA[i][k] + s[i] * m->s0[i][k]);
    o.alpha[i] = st.alpha[i];
    for (int k = 0; k < 3; k++) o.beta[i][k] = st.beta[i][k];
  }
  o.ang[0] = st.pose.psi;
  o.ang[1] = st.pose.theta;
  o.ang[2] = st.pose.phi;
  return o;
}

static double rel_err(const double *a, const double *b, int n) {
  double num = 0, den = 0;
  for (int i = 0; i < n; i++) {
    num = fmax(num, fabs(a[i] - b[i]));
    den = fmax(den, fabs(b[i]));
  }
  return num / fmax(den, 1e-300);
}

static void jacobians_fd(prs_model m) {
  const double h = 1e-7;
  double worst = 0;
  for (int n = 0; n < 50; n++) {
    double s[3];
    random_s(&m, s);
    prs_state st = state_at(&m, s, NULL);
    double Jplat[6][3], Jal[3][3], Jbar[3][4][3], Jbeta[3][3][3], Jq[3][3];
    for (int k = 0; k < 3; k++) {
      double sp[3] = {s[0], s[1], s[2]}, sm[3] = {s[0], s[1], s[2]};
      sp[k] += h;
      sm[k] -= h;
      pos_t a = position(&m, sp), b = position(&m, sm);
      for (int r = 0; r < 3; r++) Jplat[r][k] = (a.P[r] - b.P[r]) / (2 * h);
      /* w = vee(dR R^T) */
      double dR[3][3], W[3][3];
      for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) dR[r][c] = (a.R[r][c] - b.R[r][c]) / (2 * h);
      for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) W[r][c] = dR[r][0] * st.R[c][0] + dR[r][1] * st.R[c][1] + dR[r][2] * st.R[c][2];
      Jplat[3][k] = W[2][1];
      Jplat[4][k] = W[0][2];
      Jplat[5][k] = W[1][0];
      CHECK(fabs(W[2][1] + W[1][2]) < 1e-6, "dR R^T is skew");
      for (int i = 0; i < 3; i++) {
        Jal[i][k] = (a.alpha[i] - b.alpha[i]) / (2 * h);
        for (int r = 0; r < 3; r++) Jbar[i][r][k] = (a.OG[i][r] - b.OG[i][r]) / (2 * h);
        Jbar[i][3][k] = Jal[i][k];
        for (int r = 0; r < 3; r++) Jbeta[i][r][k] = (a.beta[i][r] - b.beta[i][r]) / (2 * h);
        Jq[i][k] = (a.ang[i] - b.ang[i]) / (2 * h);
      }
    }
    double e;
    e = rel_err(&st.Jplat[0][0], &Jplat[0][0], 18);
    CHECK(e < 1e-6, "Jplat rel err %.3g", e);
    worst = fmax(worst, e);
    e = rel_err(&st.Jalpha[0][0], &Jal[0][0], 9);
    CHECK(e < 1e-6, "Jalpha rel err %.3g", e);
    worst = fmax(worst, e);
    e = rel_err(&st.Jbar[0][0][0], &Jbar[0][0][0], 36);
    CHECK(e < 1e-6, "Jbar rel err %.3g", e);
    worst = fmax(worst, e);
    e = rel_err(&st.Jbeta[0][0][0], &Jbeta[0][0][0], 27);
    CHECK(e < 1e-6, "Jbeta rel err %.3g", e);
    worst = fmax(worst, e);
    e = rel_err(&st.Jq[0][0], &Jq[0][0], 9);
    CHECK(e < 1e-6, "Jq rel err %.3g", e);
    worst = fmax(worst, e);
  }
  fprintf(stderr, "  Jacobians vs finite differences (%s): worst relative error %.2g\n",
          m.symmetric ? "Table 1" : "with errors", worst);
}

static void derivatives_fd(prs_model m) {
  const double h = 1e-7;
  double worst = 0;
  for (int n = 0; n < 50; n++) {
    double s[3], sd[3] = {urand(-1, 1) * 0.05, urand(-1, 1) * 0.05, urand(-1, 1) * 0.05};
    random_s(&m, s);
    prs_state st = state_at(&m, s, sd);
    double sp[3], sm[3];
    for (int k = 0; k < 3; k++) {
      sp[k] = s[k] + h * sd[k];
      sm[k] = s[k] - h * sd[k];
    }
    prs_state a = state_at(&m, sp, NULL), b = state_at(&m, sm, NULL);
#define DFD(field, n_)                                                                 \
  do {                                                                                 \
    double fd[n_];                                                                     \
    const double *pa = (const double *)a.field, *pb = (const double *)b.field;         \
    for (int q = 0; q < n_; q++) fd[q] = (pa[q] - pb[q]) / (2 * h);                    \
    double e = rel_err((const double *)st.d##field, fd, n_);                           \
    CHECK(e < 1e-5, "d" #field " rel err %.3g", e);                                    \
    worst = fmax(worst, e);                                                            \
  } while (0)
    DFD(Jplat, 18);
    DFD(Jalpha, 9);
    DFD(Jbar, 36);
    DFD(Jbeta, 27);
    DFD(Jq, 9);
#undef DFD
    /* rates agree with J sd */
    for (int i = 0; i < 3; i++) {
      double ad = 0;
      for (int j = 0; j < 3; j++) ad += st.Jalpha[i][j] * sd[j];
      CHECK_NEAR(st.alphad[i], ad, 1e-15);
    }
  }
  fprintf(stderr, "  Jacobian derivatives vs finite differences (%s): worst relative error %.2g\n",
          m.symmetric ? "Table 1" : "with errors", worst);
}

/* the paper's J_P / J_S construction (4, 8, 9) is what Jplat solves:
 * check the platform constraint equations (3) and (7) directly */
static void constraints(prs_model m) {
  for (int n = 0; n < 20; n++) {
    double s[3], sd[3] = {urand(-1, 1), urand(-1, 1), urand(-1, 1)};
    random_s(&m, s);
    prs_state st = state_at(&m, s, sd);
    for (int i = 0; i < 3; i++) {
      double c1[3], c2[3];
      double *PB = st.PB[i], *l = st.l[i];
      c1[0] = PB[1] * l[2] - PB[2] * l[1];
      c1[1] = PB[2] * l[0] - PB[0] * l[2];
      c1[2] = PB[0] * l[1] - PB[1] * l[0];
      const double *mm = m.m0[i];
      c2[0] = PB[1] * mm[2] - PB[2] * mm[1];
      c2[1] = PB[2] * mm[0] - PB[0] * mm[2];
      c2[2] = PB[0] * mm[1] - PB[1] * mm[0];
      double lhs3 = 0, rhs3 = 0, lhs7 = 0;
      for (int k = 0; k < 3; k++) {
        lhs3 += l[k] * st.vp[k] + c1[k] * st.wp[k];
        lhs7 += mm[k] * st.vp[k] + c2[k] * st.wp[k];
        rhs3 += m.s0[i][k] * l[k];
      }
      CHECK_NEAR(lhs3, rhs3 * sd[i], 1e-14);
      CHECK_NEAR(lhs7, m.ms[i] * sd[i], 1e-14); /* (7): 0 when m_i0 is perpendicular to s_i0 */
    }
  }
}

/* prs_state_update_parts(PRS_STATE_DYNAMICS), the plant's lighter update:
 * every field it computes is bit-identical to the full update's, the parts
 * it skips are NaN, and the dynamics read from it are bit-identical: on
 * fresh states and along a warm-started sequence (each state continuing
 * from its own previous pose, as a simulation does). */
static void state_parts(const prs_model *m) {
  prs_state full = {0}, light = {0};
  prs_error e;
  for (int k = 0; k < 200; k++) {
    double s[3], sd[3], sdd[3];
    random_s(m, s);
    for (int j = 0; j < 3; j++) {
      sd[j] = urand(-0.05, 0.05);
      sdd[j] = urand(-5, 5);
    }
    if (k % 2) { /* fresh: no warm start */
      memset(&full, 0, sizeof full);
      memset(&light, 0, sizeof light);
    }
    CHECK(!prs_state_update(m, &full, s, sd, NULL, &e), "full: %s", e.msg);
    CHECK(!prs_state_update_parts(m, &light, s, sd, NULL, PRS_STATE_DYNAMICS, &e), "light: %s", e.msg);
    CHECK(full.parts == PRS_STATE_ALL && light.parts == PRS_STATE_DYNAMICS, "parts %u %u", full.parts, light.parts);
    if (full.parts != PRS_STATE_ALL) break;
    int nan = 1;
    for (int q = 0; q < 18; q++) nan &= isnan((&light.dJplat[0][0])[q]);
    for (int q = 0; q < 9; q++) nan &= isnan((&light.dJalpha[0][0])[q]);
    for (int q = 0; q < 36; q++) nan &= isnan((&light.dJbar[0][0][0])[q]);
    for (int q = 0; q < 27; q++) nan &= isnan((&light.dJbeta[0][0][0])[q]);
    for (int q = 0; q < 9; q++) nan &= isnan((&light.dJq[0][0])[q]);
    CHECK(nan, "the parts not computed are NaN");
    prs_state t = light;
    memcpy(t.dJplat, full.dJplat, sizeof t.dJplat);
    memcpy(t.dJalpha, full.dJalpha, sizeof t.dJalpha);
    memcpy(t.dJbar, full.dJbar, sizeof t.dJbar);
    memcpy(t.dJbeta, full.dJbeta, sizeof t.dJbeta);
    memcpy(t.dJq, full.dJq, sizeof t.dJq);
    t.parts = full.parts;
    /* the vectors the dynamics read are the matrices times sd */
    double worst = 0, big = 0;
    for (int r = 0; r < 6; r++) {
      double v = full.dJplat[r][0] * sd[0] + full.dJplat[r][1] * sd[1] + full.dJplat[r][2] * sd[2];
      worst = fmax(worst, fabs(v - full.aplat[r]));
      big = fmax(big, fabs(v));
    }
    for (int i = 0; i < 3; i++)
      for (int r = 0; r < 4; r++) {
        double v = full.dJbar[i][r][0] * sd[0] + full.dJbar[i][r][1] * sd[1] + full.dJbar[i][r][2] * sd[2];
        worst = fmax(worst, fabs(v - full.abar[i][r]));
        big = fmax(big, fabs(v));
      }
    CHECK(worst <= 1e-12 * big, "state %d: aplat, abar differ from dJ sd by %.3g of %.3g", k, worst, big);
    CHECK(!memcmp(&t, &full, sizeof t), "state %d: a computed field differs from the full update's", k);
    if (memcmp(&t, &full, sizeof t)) break; /* one report, not 200 */
    prs_wrench w = {{urand(-5, 5), urand(-5, 5), urand(-5, 5)}, {urand(-0.05, 0.05), urand(-0.05, 0.05), 0.01}};
    double F1[3], F2[3], M1[3][3], M2[3][3], T1, V1, T2, V2, a1[3], a2[3];
    prs_inverse_dynamics(m, &full, sdd, &w, F1, NULL);
    prs_inverse_dynamics(m, &light, sdd, &w, F2, NULL);
    prs_mass(m, &full, M1);
    prs_mass(m, &light, M2);
    prs_energy(m, &full, &T1, &V1);
    prs_energy(m, &light, &T2, &V2);
    CHECK(!prs_forward_dynamics(m, &full, F1, &w, a1, &e) && !prs_forward_dynamics(m, &light, F1, &w, a2, &e), "%s",
          e.msg);
    CHECK(!memcmp(F1, F2, sizeof F1) && !memcmp(M1, M2, sizeof M1) && T1 == T2 && V1 == V2 && !memcmp(a1, a2, sizeof a1),
          "state %d: the dynamics differ", k);
  }
  /* without sd every derivative is zero, as with the full update */
  double s[3];
  random_s(m, s);
  CHECK(!prs_state_update_parts(m, &light, s, NULL, NULL, PRS_STATE_DYNAMICS, &e), "%s", e.msg);
  CHECK(light.dJbeta[1][2][0] == 0 && light.dJq[2][1] == 0 && light.dJplat[4][1] == 0 && light.aplat[2] == 0 &&
            light.abar[1][3] == 0 && !light.rates,
        "no rates: zeros");
  /* a huge sd fails where aplat and abar overflow (quadratic in sd:
   * ~1e154 m/s), where the full update's forces would not be finite */
  double big[3] = {1e160, -1e160, 1e160};
  CHECK(prs_state_update_parts(m, &light, s, big, NULL, PRS_STATE_DYNAMICS, &e) == PRS_EINVAL &&
            strstr(e.msg, "too large"),
        "overflow of the derivatives: %s", e.msg);
  CHECK(!prs_state_update(m, &full, s, big, NULL, &e), "%s", e.msg);
  double F[3], z[3] = {0, 0, 0};
  prs_inverse_dynamics(m, &full, z, NULL, F, NULL);
  CHECK(prs_id_check(&full, z, NULL, F, &e) == PRS_EINVAL, "the full update's forces overflow there");
}

static void test_state_parts(void) {
  prs_model m = default_model();
  state_parts(&m);
  for (int k = 0; k < 3; k++) {
    m = perturbed_model();
    state_parts(&m);
  }
  m = general_model(PRS_ELASTIC_ENERGY);
  state_parts(&m);
}

static void test_jacobians_fd(void) {
  jacobians_fd(default_model());
  for (int k = 0; k < 3; k++) jacobians_fd(perturbed_model());
}
static void test_derivatives_fd(void) {
  derivatives_fd(default_model());
  for (int k = 0; k < 3; k++) derivatives_fd(perturbed_model());
}
static void test_constraints(void) {
  constraints(default_model());
  for (int k = 0; k < 3; k++) {
    prs_model m = perturbed_model();
    CHECK(fabs(m.ms[0]) + fabs(m.ms[1]) + fabs(m.ms[2]) > 1e-4, "the errors tilt the axes");
    constraints(m);
  }
}

int main(void) {
  RUN(test_jacobians_fd);
  RUN(test_derivatives_fd);
  RUN(test_constraints);
  RUN(test_state_parts);
  return CHECK_DONE();
}
