/* test_shortcuts.c — the hot path's shortcuts (issue 14 item 4) against
 * what they replace, each computed here the long way:
 *  - prs_atan2_small (small.h) is libm's atan2 to 2 ulp, signs of zero
 *    included, and is atan2 itself outside its range; rows.h's lane-wise
 *    row_atan2_small gives its bits in every lane;
 *  - J_beta from E's closed-form solve is E^-1 R_i0^T (J_R - [l]x J_l) by
 *    the adjugate (the definition, jacobians.c), and beta_dot = J_beta sd;
 *  - J_q from W's closed-form solve is W^-1 R^T J_R (41), JRb = R^T J_R;
 *  - prs_mass is symmetric to the bit; prs_bias is the inverse dynamics at
 *    sdd = 0 to the bit;
 *  - the state update's two copies (rows.h: AVX and SSE2) and the
 *    dynamics' give the same bits, full and light updates, both models;
 *  - the parts a light update leaves out stay NaN over a sequence of
 *    updates (the update skips rewriting NaNs it wrote before), after a
 *    full update and after one without rates (zeros) included.
 * Finite differences of every Jacobian are in test_jacobians.c. */
#include "../check.h"
#include "fixtures.h"
#include "rows.h"
#include "small.h"

#include <string.h>

static double ulps(double a, double b) {
  if (a == b) return 0;
  double u = nextafter(fabs(b), INFINITY) - fabs(b);
  return fabs(a - b) / u;
}

static void test_atan2_small(void) {
  double worst = 0;
  for (int k = 0; k < 200000; k++) {
    double x = urand(0.5, 2), y = urand(-0.125, 0.125) * x * (k % 3 ? 1 : urand(0, 1e-3));
    worst = fmax(worst, ulps(prs_atan2_small(y, x), atan2(y, x)));
  }
  CHECK(worst <= 2, "prs_atan2_small is %.2f ulp from atan2", worst);
  printf("  prs_atan2_small vs atan2 over |y/x| <= 1/8: %.2f ulp at worst\n", worst);
  CHECK(signbit(prs_atan2_small(-0.0, 1)) && !signbit(prs_atan2_small(0.0, 1)), "signed zeros");
  const double xs[][2] = {{1, 1}, {-0.01, -1}, {0.5, 0}, {1, -1}, {0.2, 1}, {NAN, 1}, {1, INFINITY}};
  for (size_t k = 0; k < sizeof xs / sizeof xs[0]; k++) {
    double a = prs_atan2_small(xs[k][0], xs[k][1]), b = atan2(xs[k][0], xs[k][1]);
    CHECK(a == b || (isnan(a) && isnan(b)), "outside the range: atan2(%g, %g) = %.17g, not %.17g", xs[k][0], xs[k][1],
          a, b);
  }
}

/* rows.h's lane-wise series: the bits of prs_atan2_small in every lane,
 * rows all in range, rows with a lane out of it (the lane-by-lane path),
 * and the special values */
static void test_atan2_rows(void) {
  const double sp[][2] = {{-0.0, 1}, {0.0, 1}, {NAN, 1}, {1, INFINITY}, {0.5, 0}, {-0.01, -1}, {0.2, 1}, {1e-300, 1}};
  int bad = 0;
  for (int k = 0; k < 40000; k++) {
    prs_row y, x;
    for (int l = 0; l < 4; l++) {
      x[l] = urand(0.5, 2);
      y[l] = urand(-0.125, 0.125) * x[l] * (k % 5 ? 1 : urand(0, 1e-3));
      if (k % 7 == 0 && l == k % 4) y[l] = 0.3 * x[l]; /* out of the series' range */
      if (k % 11 == 0 && l == (k / 11) % 4) {
        const double *v = sp[(k / 11) % (sizeof sp / sizeof sp[0])];
        y[l] = v[0], x[l] = v[1];
      }
    }
    prs_row r = row_atan2_small(y, x);
    for (int l = 0; l < 4; l++) {
      double a = prs_atan2_small(y[l], x[l]);
      bad += !(memcmp(&a, &r[l], sizeof a) == 0 || (isnan(a) && isnan(r[l])));
    }
  }
  CHECK(bad == 0, "row_atan2_small differs from prs_atan2_small in %d lanes of 160000", bad);
}

/* the closed forms against the definitions, on one model */
static void closed_forms_on(const prs_model *m, const char *what) {
  double wb = 0, wq = 0, wd = 0, big_b = 0, big_q = 0;
  int asym = 0, hbits = 0;
  for (int k = 0; k < 500; k++) {
    double s[3], sd[3] = {urand(-0.05, 0.05), urand(-0.05, 0.05), urand(-0.05, 0.05)};
    random_s(m, s);
    prs_state st = state_at(m, s, sd);
    double JR[3][3];
    for (int r = 0; r < 3; r++)
      for (int j = 0; j < 3; j++) JR[r][j] = st.Jplat[3 + r][j];
    for (int i = 0; i < 3; i++) {
      /* J_l = (dB/ds - s0 e_i^T) / L, dB/ds = J_T - [PB]x J_R */
      double Jl[3][3], X[3][3], Ri0[3][3], Y[3][3], E[3][3], Ei[3][3] = {{0}}, Jb[3][3];
      for (int j = 0; j < 3; j++) {
        double c[3] = {JR[0][j], JR[1][j], JR[2][j]}, x[3];
        v3_cross(st.PB[i], c, x);
        for (int r = 0; r < 3; r++) Jl[r][j] = (st.Jplat[r][j] - x[r] - (j == i ? m->s0[i][r] : 0)) / m->Lb[i];
      }
      for (int j = 0; j < 3; j++) {
        double c[3] = {Jl[0][j], Jl[1][j], Jl[2][j]}, x[3];
        v3_cross(st.l[i], c, x);
        for (int r = 0; r < 3; r++) X[r][j] = JR[r][j] - x[r];
      }
      for (int r = 0; r < 3; r++) Ri0[r][0] = m->m0[i][r], Ri0[r][1] = st.n0[i][r], Ri0[r][2] = st.l[i][r];
      m3_tmul((const double(*)[3])Ri0, (const double(*)[3])X, Y);
      double bm = st.beta[i][0], bn = st.beta[i][1];
      double Ed[3][3] = {{1, 0, sin(bn)}, {0, cos(bm), -sin(bm) * cos(bn)}, {0, sin(bm), cos(bm) * cos(bn)}};
      memcpy(E, Ed, sizeof E);
      CHECK(m3_inv((const double(*)[3])E, Ei), "E invertible");
      m3_mul((const double(*)[3])Ei, (const double(*)[3])Y, Jb);
      for (int r = 0; r < 3; r++) {
        double bd = 0;
        for (int j = 0; j < 3; j++) {
          wb = fmax(wb, fabs(Jb[r][j] - st.Jbeta[i][r][j]));
          big_b = fmax(big_b, fabs(Jb[r][j]));
          bd += st.Jbeta[i][r][j] * sd[j];
        }
        wd = fmax(wd, fabs(bd - st.betad[i][r]));
      }
    }
    double cps = cos(st.pose.psi), sps = sin(st.pose.psi), cph = cos(st.pose.phi), sph = sin(st.pose.phi);
    double W[3][3] = {{cph, sph * cps, 0}, {-sph, cph * cps, 0}, {0, -sps, 1}}, Wi[3][3] = {{0}}, RtJR[3][3], Jq[3][3];
    CHECK(m3_inv((const double(*)[3])W, Wi), "W invertible");
    m3_tmul((const double(*)[3])st.R, (const double(*)[3])JR, RtJR);
    m3_mul((const double(*)[3])Wi, (const double(*)[3])RtJR, Jq);
    for (int r = 0; r < 3; r++)
      for (int j = 0; j < 3; j++) {
        wq = fmax(wq, fmax(fabs(Jq[r][j] - st.Jq[r][j]), fabs(RtJR[r][j] - st.JRb[r][j])));
        big_q = fmax(big_q, fabs(Jq[r][j]));
      }
    double M[3][3], h1[3], h2[3];
    static const double zero[3] = {0, 0, 0};
    prs_bias(m, &st, h1);
    prs_inverse_dynamics(m, &st, zero, NULL, h2, NULL);
    hbits += memcmp(h1, h2, sizeof h1) != 0;
    prs_mass(m, &st, M);
    asym += M[0][1] != M[1][0] || M[0][2] != M[2][0] || M[1][2] != M[2][1];
  }
  CHECK(wb <= 1e-12 * big_b, "%s: J_beta is %.3g from its definition (largest %.3g)", what, wb, big_b);
  CHECK(wd <= 1e-12 * big_b, "%s: beta_dot is %.3g from J_beta sd", what, wd);
  CHECK(wq <= 1e-12 * big_q, "%s: J_q or JRb is %.3g from its definition (largest %.3g)", what, wq, big_q);
  CHECK(asym == 0, "%s: %d mass matrices not symmetric to the bit", what, asym);
  CHECK(hbits == 0, "%s: prs_bias differs from the inverse dynamics at sdd = 0 in %d states", what, hbits);
  printf("  %s: J_beta %.2g, J_q %.2g from their definitions (largest %.3g, %.3g)\n", what, wb, wq, big_b, big_q);
}

static int all_nan(const prs_state *st) {
  int nan = 1;
  for (int q = 0; q < 18; q++) nan &= isnan((&st->dJplat[0][0])[q]);
  for (int q = 0; q < 9; q++) nan &= isnan((&st->dJalpha[0][0])[q]);
  for (int q = 0; q < 36; q++) nan &= isnan((&st->dJbar[0][0][0])[q]);
  for (int q = 0; q < 27; q++) nan &= isnan((&st->dJbeta[0][0][0])[q]);
  for (int q = 0; q < 9; q++) nan &= isnan((&st->dJq[0][0])[q]);
  return nan;
}

static void test_nan_parts(void) {
  prs_model m = default_model();
  prs_state st;
  memset(&st, 0, sizeof st);
  prs_error e;
  double s[3], sd[3] = {0.01, -0.02, 0.005};
  random_s(&m, s);
  /* full, light, light, no rates, light, full, light */
  const int seq[] = {1, 0, 0, 2, 0, 1, 0};
  for (size_t k = 0; k < sizeof seq / sizeof seq[0]; k++) {
    s[0] += 1e-5;
    prs_status rc = seq[k] == 1 ? prs_state_update(&m, &st, s, sd, NULL, &e)
                    : seq[k] == 2 ? prs_state_update(&m, &st, s, NULL, NULL, &e)
                                  : prs_state_update_parts(&m, &st, s, sd, NULL, PRS_STATE_DYNAMICS, &e);
    CHECK(rc == PRS_OK, "update %zu: %s", k, e.msg);
    if (seq[k] == 0) CHECK(all_nan(&st) && st.parts == 0, "update %zu (light): the parts left out are NaN", k);
    if (seq[k] == 1) CHECK(!isnan(st.dJbeta[1][2][0]) && !isnan(st.dJq[2][1]), "update %zu (full): computed", k);
    if (seq[k] == 2) CHECK(st.dJplat[0][0] == 0 && st.dJq[1][1] == 0, "update %zu (no rates): zero", k);
  }
}

/* both copies of the hot path, over random states: every bit of the state
 * and of the dynamics read from it */
static void copies_on(const prs_model *m, const char *what) {
  int diff = 0, was = prs_rows_no_avx;
  for (int k = 0; k < 1000; k++) {
    double s[3], sd[3] = {urand(-0.05, 0.05), urand(-0.05, 0.05), urand(-0.05, 0.05)};
    random_s(m, s);
    unsigned parts = k % 2 ? PRS_STATE_ALL : PRS_STATE_DYNAMICS;
    prs_state st[2];
    double M[2][3][3], h[2][3], F[2][3];
    const double sdd[3] = {urand(-1, 1), urand(-1, 1), urand(-1, 1)};
    for (int c = 0; c < 2; c++) {
      prs_error e;
      memset(&st[c], 0, sizeof st[c]);
      prs_rows_no_avx = c;
      CHECK(prs_state_update_parts(m, &st[c], s, sd, NULL, parts, &e) == PRS_OK, "%s: update: %s", what, e.msg);
      prs_mass(m, &st[c], M[c]);
      prs_bias(m, &st[c], h[c]);
      prs_inverse_dynamics(m, &st[c], sdd, NULL, F[c], NULL);
    }
    prs_rows_no_avx = was;
    diff += memcmp(&st[0], &st[1], sizeof st[0]) != 0 || memcmp(M[0], M[1], sizeof M[0]) != 0 ||
            memcmp(h[0], h[1], sizeof h[0]) != 0 || memcmp(F[0], F[1], sizeof F[0]) != 0;
  }
  CHECK(diff == 0, "%s: the AVX and SSE2 copies differ in %d of 1000 states", what, diff);
#if defined(__x86_64__)
  printf("  %s: AVX and SSE2 copies identical over 1000 states%s\n", what,
         __builtin_cpu_supports("avx") ? "" : " (no AVX here: SSE2 twice)");
#endif
}

static void test_copies(void) {
  prs_model m = default_model(), g = perturbed_model();
  copies_on(&m, "Table 1");
  copies_on(&g, "as built");
}

static void test_closed_forms(void) {
  prs_model m = default_model(), g = perturbed_model();
  closed_forms_on(&m, "Table 1");
  closed_forms_on(&g, "as built");
}

int main(void) {
  RUN(test_atan2_small);
  RUN(test_atan2_rows);
  RUN(test_closed_forms);
  RUN(test_copies);
  RUN(test_nan_parts);
  return CHECK_DONE();
}
