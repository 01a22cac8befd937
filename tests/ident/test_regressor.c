/* test_regressor.c — the regressor against the core's inverse dynamics (an
 * independent path: prs_inverse_dynamics of a model built with the
 * parameters, plus the rigid actuator written from (60) here), and the base
 * parameters against an SVD (Eigen, prs_la_svd) that knows nothing of the
 * pivoted QR. */
#include "../check.h"
#include "prs_ident.h"
#include "prs_linalg.h"

#include <gsl/gsl_rng.h>
#include <stdlib.h>
#include <string.h>

static double urand(gsl_rng *r, double lo, double hi) { return lo + (hi - lo) * gsl_rng_uniform(r); }

/* a random, physically plausible parameter vector: every entry scaled by
 * 0.5 .. 1.5 of the nominal, friction and offsets of a plausible size */
static void random_pi(gsl_rng *r, const double nom[PRS_IDENT_NP], double pi[PRS_IDENT_NP]) {
  for (int j = 0; j < PRS_IDENT_NP; j++) pi[j] = nom[j] * urand(r, 0.5, 1.5);
  for (int i = 0; i < 3; i++) {
    pi[PRS_PI_FC + 4 * i] = urand(r, 0.001, 0.02);
    pi[PRS_PI_TAU0 + 4 * i] = urand(r, -0.01, 0.01);
  }
}

static void test_y_pi_equals_inverse_dynamics(void) {
  prs_error e;
  gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(r, 7);
  for (int elastic = 0; elastic < 2; elastic++) {
    prs_params p;
    prs_params_default(&p);
    p.elastic = elastic ? PRS_ELASTIC_PAPER : PRS_ELASTIC_ENERGY;
    prs_model m0;
    CHECK(prs_model_init(&m0, &p, &e) == PRS_OK, "%s", e.msg);
    prs_ident_cfg c;
    prs_ident_cfg_default(&c, NULL);
    c.iR[1] *= 1.1; /* per-axis ratios really are per axis */
    double nom[PRS_IDENT_NP];
    prs_ident_params_of(&m0, NULL, nom);
    double worst = 0;
    for (int draw = 0; draw < 40; draw++) {
      double pi[PRS_IDENT_NP];
      random_pi(r, nom, pi);
      prs_params q = p;
      prs_ident_params_apply(pi, &q);
      prs_model m;
      CHECK(prs_model_init(&m, &q, &e) == PRS_OK, "%s", e.msg);
      prs_state st, stm;
      double sdd[3];
      memset(&st, 0, sizeof st);
      memset(&stm, 0, sizeof stm);
      /* the state from the nominal model (kinematics only), the forces from m */
      CHECK(prs_ident_random_state(&m0, NULL, r, &st, sdd, &e) == PRS_OK, "%s", e.msg);
      CHECK(prs_state_update(&m, &stm, st.s, st.sd, NULL, &e) == PRS_OK, "%s", e.msg);
      double F[3], Y[3][PRS_IDENT_NP];
      prs_inverse_dynamics(&m, &stm, sdd, NULL, F, NULL);
      prs_ident_regressor(&m0, &c, &st, sdd, Y);
      for (int i = 0; i < 3; i++) {
        const double *a = pi + PRS_IDENT_NM + 4 * i;
        double w = c.iR[i] * st.sd[i];
        double truth = F[i] / c.iR[i] + a[0] * c.iR[i] * sdd[i] + a[1] * w + a[2] * tanh(w / c.w_coulomb) + a[3];
        double y = 0, mag = 0;
        for (int j = 0; j < PRS_IDENT_NP; j++) y += Y[i][j] * pi[j], mag += fabs(Y[i][j] * pi[j]);
        double rel = fabs(y - truth) / mag;
        if (rel > worst) worst = rel;
        CHECK(rel < 1e-10, "elastic %d draw %d axis %d: Y pi = %.17g, inverse dynamics %.17g (rel %.3g)", elastic, draw,
              i + 1, y, truth, rel);
      }
    }
    fprintf(stderr, "  elastic=%s: worst relative |Y pi - tau| = %.3g\n", prs_elastic_name(p.elastic), worst);
  }
  gsl_rng_free(r);
}

/* the regressor's manipulator part alone equals the inverse dynamics term by
 * term families: zero acceleration and velocity leave only static columns */
static void test_static_columns(void) {
  prs_error e;
  prs_params p;
  prs_params_default(&p);
  prs_model m;
  CHECK(prs_model_init(&m, &p, &e) == PRS_OK, "%s", e.msg);
  prs_state st;
  memset(&st, 0, sizeof st);
  double s[3] = {m.g.s_rest[0] + 1e-3, m.g.s_rest[1] - 5e-4, m.g.s_rest[2]}, z[3] = {0, 0, 0};
  CHECK(prs_state_update(&m, &st, s, z, NULL, &e) == PRS_OK, "%s", e.msg);
  double Y[3][PRS_IDENT_NM];
  prs_ident_regressor_m(&m, &st, z, Y);
  prs_id_terms t;
  double F[3];
  prs_inverse_dynamics(&m, &st, z, NULL, F, &t);
  for (int j = 0; j < 3; j++) {
    CHECK_NEAR(Y[j][PRS_PI_KR] * p.kr, t.revolute[j], 1e-12 * (1 + fabs(t.revolute[j])));
    CHECK_NEAR(Y[j][PRS_PI_KSF] * p.ksf + Y[j][PRS_PI_KST] * p.kst, t.spherical[j], 1e-12 * (1 + fabs(t.spherical[j])));
    CHECK_NEAR(Y[j][PRS_PI_MPLAT] * p.Mplat + Y[j][PRS_PI_MB] * p.Mb, t.gravity[j], 1e-12 * (1 + fabs(t.gravity[j])));
    CHECK_NEAR(Y[j][PRS_PI_MI], 0, 0);
    CHECK_NEAR(Y[j][PRS_PI_IU], 0, 0);
  }
}

static void test_base_rank_against_svd(void) {
  prs_error e;
  prs_params p;
  prs_params_default(&p);
  prs_model m;
  CHECK(prs_model_init(&m, &p, &e) == PRS_OK, "%s", e.msg);
  prs_ident_cfg c;
  prs_ident_cfg_default(&c, NULL);
  prs_ident_base b;
  CHECK(prs_ident_base_compute(&m, &c, NULL, 200, 1, 0, &b, &e) == PRS_OK, "%s", e.msg);
  /* an independent stack (other seed), columns scaled, SVD by Eigen */
  enum { N = 150 };
  static double W[3 * N * PRS_IDENT_NP];
  gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(r, 99);
  prs_state st;
  memset(&st, 0, sizeof st);
  for (int k = 0; k < N; k++) {
    double sdd[3], Y[3][PRS_IDENT_NP];
    CHECK(prs_ident_random_state(&m, NULL, r, &st, sdd, &e) == PRS_OK, "%s", e.msg);
    prs_ident_regressor(&m, &c, &st, sdd, Y);
    for (int i = 0; i < 3; i++) memcpy(&W[(3 * k + i) * PRS_IDENT_NP], Y[i], sizeof Y[i]);
  }
  for (int j = 0; j < PRS_IDENT_NP; j++) {
    double n = 0;
    for (int k = 0; k < 3 * N; k++) n += W[k * PRS_IDENT_NP + j] * W[k * PRS_IDENT_NP + j];
    n = sqrt(n);
    for (int k = 0; k < 3 * N; k++) W[k * PRS_IDENT_NP + j] /= n;
  }
  double sv[PRS_IDENT_NP];
  char msg[128];
  CHECK(prs_la_svd(3 * N, PRS_IDENT_NP, W, sv, msg, sizeof msg) == 0, "%s", msg);
  int rank = 0;
  for (int j = 0; j < PRS_IDENT_NP; j++) rank += sv[j] > 1e-8 * sv[0];
  fprintf(stderr, "  base: %d of %d (SVD rank %d; sv gap %.3g / %.3g)\n", b.nb, PRS_IDENT_NP, rank,
          rank > 0 ? sv[rank - 1] / sv[0] : 0, rank < PRS_IDENT_NP ? sv[rank] / sv[0] : 0);
  CHECK(b.nb == rank, "base parameters %d, SVD rank %d", b.nb, rank);
  /* a clear gap: the rank does not hinge on the tolerance */
  CHECK(rank == PRS_IDENT_NP || sv[rank] < 1e-12 * sv[0], "no gap below the rank: sv[%d]/sv0 = %.3g", rank,
        sv[rank] / sv[0]);
  CHECK(sv[rank - 1] > 1e-6 * sv[0], "smallest kept singular value %.3g", sv[rank - 1] / sv[0]);
  /* Y_b pi_b = Y pi on fresh states, for random pi */
  double nom[PRS_IDENT_NP];
  prs_ident_params_of(&m, NULL, nom);
  for (int k = 0; k < 20; k++) {
    double pi[PRS_IDENT_NP], pib[PRS_IDENT_NP], sdd[3], Y[3][PRS_IDENT_NP], Yb[3 * PRS_IDENT_NP];
    random_pi(r, nom, pi);
    prs_ident_base_params(&b, pi, pib);
    CHECK(prs_ident_random_state(&m, NULL, r, &st, sdd, &e) == PRS_OK, "%s", e.msg);
    prs_ident_regressor(&m, &c, &st, sdd, Y);
    prs_ident_base_regressor(&b, Y, Yb);
    for (int i = 0; i < 3; i++) {
      double y = 0, yb = 0, mag = 0;
      for (int j = 0; j < PRS_IDENT_NP; j++) y += Y[i][j] * pi[j], mag += fabs(Y[i][j] * pi[j]);
      for (int j = 0; j < b.nb; j++) yb += Yb[i * b.nb + j] * pib[j];
      CHECK(fabs(y - yb) < 1e-9 * mag, "state %d axis %d: Y pi = %.12g, Yb pib = %.12g", k, i + 1, y, yb);
    }
  }
  for (int j = 0; j < b.nb; j++) {
    char buf[256];
    fprintf(stderr, "  base %2d: %s [%s]\n", j + 1, prs_ident_base_describe(&b, j, buf, sizeof buf),
            prs_ident_base_unit(&b, j));
  }
  gsl_rng_free(r);
}

int main(void) {
  RUN(test_y_pi_equals_inverse_dynamics);
  RUN(test_static_columns);
  RUN(test_base_rank_against_svd);
  return CHECK_DONE();
}
