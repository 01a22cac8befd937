/* test_kcal.c — kinematic calibration against truths it is not given.
 *
 * A "machine" is a model with random as-built errors of realistic size
 * (tests/core/fixtures.h: 0.1-0.5 mm, 0.1-0.5 deg) made with
 * prs_model_init_geometry; its measurements are the core's direct
 * kinematics of that model (not the calibration's own constraint code)
 * plus Gaussian noise of 1 um and 5 urad. The calibration starts from Table
 * 1's model and must: predict held-out poses to the noise level, give
 * honest standard deviations over 20 draws, and report as unidentifiable
 * exactly the combinations constructed to be (encoder offsets against A_i
 * along s_i0; with pz, psi, theta only: the base's x, y translation and the
 * platform's rotation about w; with free frames: 12). */
#include "../check.h"
#include "../core/fixtures.h"
#include "prs_check.h"
#include "prs_kcal.h"

#include <string.h>

static double nrand(void) { return sqrt(-2 * log(urand(1e-300, 1))) * cos(2 * M_PI * urand(0, 1)); }

typedef struct {
  int n;
  double s[200][3], y[200][6];
} dataset;

static const double SIG[6] = {1e-6, 1e-6, 1e-6, 5e-6, 5e-6, 5e-6};

/* n measurements of machine t at random configurations, columns in mask */
static void measure_random(const prs_model *t, int n, const unsigned char mask[6], dataset *d) {
  d->n = n;
  for (int r = 0; r < n; r++) {
    random_s(t, d->s[r]);
    prs_pose q;
    prs_error e;
    if (prs_fk(t, d->s[r], NULL, &q, NULL, &e)) {
      fprintf(stderr, "fk: %s\n", e.msg);
      exit(2);
    }
    double x[6] = {q.px, q.py, q.pz, q.psi, q.theta, q.phi};
    for (int c = 0; c < 6; c++) d->y[r][c] = mask[c] ? x[c] + SIG[c] * nrand() : NAN;
  }
}

static const unsigned char ALL[6] = {1, 1, 1, 1, 1, 1}, PARTIAL[6] = {0, 0, 1, 1, 1, 0};

static prs_model nominal(void) { return default_model(); }

static void test_parameterisation_roundtrip(void) {
  prs_model t = perturbed_model(), m = nominal();
  double th[PRS_KC_NPAR];
  prs_kcal_from_geometry(&t.p, &t.g, th);
  prs_geometry g;
  prs_kcal_to_geometry(&t.p, th, &t.g, 1, &g);
  double worst = 0;
  for (int i = 0; i < 3; i++)
    for (int k = 0; k < 3; k++) {
      worst = fmax(worst, fabs(g.s0[i][k] - t.s0[i][k]));
      worst = fmax(worst, fabs(g.m0[i][k] - t.m0[i][k]));
      worst = fmax(worst, fabs(g.A[i][k] - t.OA[i][k]));
    }
  CHECK(worst < 1e-15, "geometry -> vector -> geometry: %.3g", worst);
  /* the prediction of the truth's vector is the core's FK of the truth */
  double s[3], y[1][6];
  random_s(&t, s);
  prs_pose q;
  prs_error e;
  CHECK(prs_fk(&t, s, NULL, &q, NULL, &e) == PRS_OK, "%s", e.msg);
  CHECK(prs_kcal_predict(&m, th, 1, (const double(*)[3])&s, y, &e) == PRS_OK, "%s", e.msg);
  CHECK_NEAR(y[0][0], q.px, 1e-12);
  CHECK_NEAR(y[0][2], q.pz, 1e-12);
  CHECK_NEAR(y[0][5], q.phi, 1e-12);
  CHECK(prs_kcal_find("s0_2.t1") == 11 + 3 && prs_kcal_find("tool.rz") == PRS_KC_NPAR - 1, "names");
  unsigned char f[PRS_KC_NPAR];
  CHECK(prs_kcal_select("L, PB1.u offset", f, &e) == PRS_OK, "%s", e.msg);
  int n = 0;
  for (int k = 0; k < PRS_KC_NPAR; k++) n += f[k];
  CHECK(n == 7 && f[7] && f[8] && f[PRS_KC_OFFSET + 2], "select: %d", n);
  CHECK(prs_kcal_select("L4", f, &e) == PRS_EINVAL && strstr(e.msg, "'L4'"), "unknown name: %s", e.msg);
}

/* the implicit-function Jacobian against central differences of the
 * predicted measurements, with frames, offsets and scales away from zero */
static void test_jacobian_fd(void) {
  prs_model t = perturbed_model(), m = nominal();
  double th[PRS_KC_NPAR];
  prs_kcal_from_geometry(&t.p, &t.g, th);
  for (int k = PRS_KC_OFFSET; k < PRS_KC_NPAR; k++) th[k] += urand_pm(0.2, 1) * prs_kcal_typical(k);
  unsigned char f[PRS_KC_NPAR];
  memset(f, 1, sizeof f);
  double s[3], J[6 * PRS_KC_NPAR];
  random_s(&t, s);
  int rows = 0;
  prs_error e;
  CHECK(prs_kcal_block(&m, th, f, s, ALL, SIG, J, &rows, &e) == PRS_OK, "%s", e.msg);
  CHECK(rows == 6, "rows %d", rows);
  double worst = 0, big = 0;
  for (int j = 0; j < PRS_KC_NPAR; j++) {
    double h = 1e-3 * prs_kcal_typical(j), tp[PRS_KC_NPAR], yp[1][6], ym[1][6];
    memcpy(tp, th, sizeof tp);
    tp[j] = th[j] + h;
    CHECK(prs_kcal_predict(&m, tp, 1, (const double(*)[3])&s, yp, &e) == PRS_OK, "%s", e.msg);
    tp[j] = th[j] - h;
    CHECK(prs_kcal_predict(&m, tp, 1, (const double(*)[3])&s, ym, &e) == PRS_OK, "%s", e.msg);
    for (int c = 0; c < 6; c++) {
      double fd = (yp[0][c] - ym[0][c]) / (2 * h) * prs_kcal_typical(j) / SIG[c];
      worst = fmax(worst, fabs(fd - J[c * PRS_KC_NPAR + j]));
      big = fmax(big, fabs(fd));
    }
  }
  CHECK(worst < 1e-5 * big, "IFT Jacobian vs central differences: %.3g of %.3g", worst, big);
}

/* one identification of a random machine from n random rows */
static int identify(const prs_model *t, const char *free, const unsigned char mask[6], int n, int folds,
                    dataset *d, prs_kcal_result *r, double truth[PRS_KC_NPAR]) {
  prs_model m = nominal();
  measure_random(t, n, mask, d);
  prs_kcal_opts o;
  prs_kcal_opts_default(&o);
  prs_error e;
  if (prs_kcal_select(free, o.free, &e)) return fprintf(stderr, "%s\n", e.msg), 0;
  o.folds = folds;
  prs_kcal_data dd = {d->n, (const double(*)[3])d->s, (const double(*)[6])d->y};
  prs_kcal_from_geometry(&t->p, &t->g, truth);
  if (prs_kcal_identify(&m, &dd, &o, r, &e)) return fprintf(stderr, "identify: %s\n", e.msg), 0;
  return 1;
}

static void test_synthetic_truth(void) {
  const int N = 20;
  double sum = 0, sum2 = 0;
  int cnt = 0, ok = 1, rank_ok = 1;
  double worst_pred[6] = {0};
  for (int draw = 0; draw < N; draw++) {
    prs_model t = perturbed_model();
    dataset d, h;
    prs_kcal_result r;
    double truth[PRS_KC_NPAR];
    if (!identify(&t, NULL, ALL, 50, draw == 0 ? 5 : 0, &d, &r, truth)) {
      ok = 0;
      prs_kcal_result_free(&r);
      continue;
    }
    rank_ok &= r.lsq.rank == 33 && r.nnull == 0;
    for (int k = 0; k < r.lsq.rank; k++) {
      double zt = 0;
      for (int j = 0; j < r.n_free; j++)
        zt += r.lsq.vr[(size_t)k * r.n_free + j] * (truth[r.idx[j]] - r.theta0[r.idx[j]]) / r.scale[j];
      double en = (r.lsq.z[k] - zt) / sqrt(r.lsq.zcov[(size_t)k * r.lsq.rank + k]);
      sum += en, sum2 += en * en, cnt++;
    }
    /* held-out poses: 30 new measurements of the same machine */
    prs_model m = nominal();
    measure_random(&t, 30, ALL, &h);
    double y[30][6], s2[6] = {0};
    prs_error e;
    CHECK(prs_kcal_predict(&m, r.theta, h.n, (const double(*)[3])h.s, y, &e) == PRS_OK, "%s", e.msg);
    for (int q = 0; q < h.n; q++)
      for (int c = 0; c < 6; c++) s2[c] += pow(y[q][c] - h.y[q][c], 2);
    for (int c = 0; c < 6; c++) worst_pred[c] = fmax(worst_pred[c], sqrt(s2[c] / h.n) / SIG[c]);
    if (getenv("KCAL_VERBOSE")) /* KCAL_VERBOSE=1 test_kcal: one line per draw */
      fprintf(stderr, "draw %d: rank %d, cost %.4g -> %.4g in %d iterations, cond %.3g, held-out pz %.3g sigma\n", draw,
              r.lsq.rank, r.lsq.cost0, r.lsq.cost, r.lsq.iters, r.lsq.cond, sqrt(s2[2] / h.n) / SIG[2]);
    if (draw == 0) {
      /* before: the nominal model is off by the errors (~100 um); after and
       * held out (cross-validation): the noise */
      CHECK(r.rms0[2] > 20e-6, "pz residual before %.3g um", r.rms0[2] * 1e6);
      for (int c = 0; c < 6; c++) {
        CHECK(r.rms[c] < 1.5 * SIG[c], "%s after: %.3g (sigma %.3g)", prs_kcal_cols[c], r.rms[c], SIG[c]);
        CHECK(r.cv_rms[c] < 2 * SIG[c], "%s cross-validated: %.3g (sigma %.3g)", prs_kcal_cols[c], r.cv_rms[c], SIG[c]);
      }
      CHECK(r.folds == 5, "5 folds");
    }
    prs_kcal_result_free(&r);
  }
  CHECK(ok, "every identification succeeded");
  CHECK(rank_ok, "33 of 33 identifiable from full poses, nothing null");
  for (int c = 0; c < 6; c++)
    CHECK(worst_pred[c] < 2, "held-out %s RMS %.2f sigma (worst of %d draws)", prs_kcal_cols[c], worst_pred[c], N);
  double mean = sum / cnt, rms = sqrt(sum2 / cnt);
  fprintf(stderr, "  %d draws: normalised errors of %d identifiable combinations: mean %.3f, RMS %.3f; worst held-out "
                  "RMS %.2f sigma\n", N, cnt, mean, rms, fmax(fmax(worst_pred[0], worst_pred[1]), worst_pred[2]));
  CHECK(fabs(mean) < 3 / sqrt(cnt), "mean normalised error %.3f over %d (|.| < %.3f)", mean, cnt, 3 / sqrt(cnt));
  CHECK(rms > 0.8 && rms < 1.25, "RMS normalised error %.3f over %d", rms, cnt);
}

/* projection of v (full-vector scaled units over the free set) on the
 * reported null space: 1 when v lies in it */
static double in_null(const prs_kcal_result *r, const double *v) {
  double nv = 0, p = 0;
  for (int j = 0; j < r->n_free; j++) nv += v[j] * v[j];
  for (int k = 0; k < r->nnull; k++) {
    double c = 0;
    for (int j = 0; j < r->n_free; j++) c += r->lsq.null[(size_t)k * r->n_free + j] * v[j];
    p += c * c;
  }
  return sqrt(p / nv);
}

static int pos_of(const prs_kcal_result *r, int full) {
  for (int j = 0; j < r->n_free; j++)
    if (r->idx[j] == full) return j;
  return -1;
}

static void test_offsets_null(void) {
  prs_model t = perturbed_model(), m = nominal();
  dataset d;
  prs_kcal_result r;
  double truth[PRS_KC_NPAR];
  CHECK(identify(&t, "geometry offset", ALL, 50, 0, &d, &r, truth), "identified");
  CHECK(r.nnull == 3 && r.lsq.rank == 33, "3 null combinations (offset_i with A_i along s_i0), got %d, rank %d", r.nnull,
        r.lsq.rank);
  for (int i = 0; i < 3; i++) {
    double v[PRS_KC_NPAR] = {0};
    /* s -> s + d, A_i -> A_i - d s_i0: in units of the typical errors */
    v[pos_of(&r, PRS_KC_OFFSET + i)] = 1;
    for (int k = 0; k < 3; k++) v[pos_of(&r, 11 * i + k)] = -m.s0[i][k];
    CHECK(in_null(&r, v) > 1 - 1e-6, "offset%d - A%d along s0 is in the null space: %.9f", i + 1, i + 1, in_null(&r, v));
  }
  CHECK(strstr(r.null_text, "A1.x and offset1 cannot be told apart"),
        "in words: %s", r.null_text);
  prs_kcal_result_free(&r);
}

static void test_partial_data(void) {
  prs_model t = perturbed_model(), m = nominal();
  dataset d;
  prs_kcal_result r;
  double truth[PRS_KC_NPAR];
  CHECK(identify(&t, NULL, PARTIAL, 60, 0, &d, &r, truth), "identified");
  CHECK(r.nnull == 3 && r.lsq.rank == 30, "pz, psi, theta only: 3 null (base x, y; platform about w), got %d", r.nnull);
  double vx[PRS_KC_NPAR] = {0}, vy[PRS_KC_NPAR] = {0}, vw[PRS_KC_NPAR] = {0};
  for (int i = 0; i < 3; i++) {
    vx[11 * i + 0] = 1, vy[11 * i + 1] = 1;
    /* PB_i -> PB_i + a (w x PB_i) */
    vw[11 * i + 8] = -m.PBm[i][1], vw[11 * i + 9] = m.PBm[i][0];
  }
  CHECK(in_null(&r, vx) > 1 - 1e-6, "the base's x translation: %.9f", in_null(&r, vx));
  CHECK(in_null(&r, vy) > 1 - 1e-6, "the base's y translation: %.9f", in_null(&r, vy));
  CHECK(in_null(&r, vw) > 1 - 1e-6, "the platform's rotation about w: %.9f", in_null(&r, vw));
  /* in words, one combination per line (a sparse basis, not the SVD's mix) */
  CHECK(strstr(r.null_text, "A1.x, A2.x and A3.x cannot be told apart") &&
            strstr(r.null_text, "A1.y, A2.y and A3.y cannot be told apart"),
        "in words: %s", r.null_text);
  /* what is measured is still predicted to the noise */
  CHECK(r.rms[2] < 1.5e-6 && r.rms[3] < 7.5e-6, "pz %.3g um, psi %.3g urad after", r.rms[2] * 1e6, r.rms[3] * 1e6);
  CHECK(isnan(r.rms[0]) && r.count[0] == 0, "px not measured");
  prs_kcal_result_free(&r);
}

/* free frames: 12 more null combinations; each reported one really is null
 * (moving along it changes no prediction to first order) */
static void test_free_frames(void) {
  prs_model t = perturbed_model(), m = nominal();
  dataset d;
  prs_kcal_result r;
  double truth[PRS_KC_NPAR];
  CHECK(identify(&t, "geometry frames", ALL, 50, 0, &d, &r, truth), "identified");
  CHECK(r.nnull == 12 && r.lsq.rank == 33, "both frames free: 12 null, rank 33 of 45, got %d null, rank %d", r.nnull,
        r.lsq.rank);
  double y0[50][6], y1[50][6], worst = 0;
  prs_error e;
  CHECK(prs_kcal_predict(&m, r.theta0, d.n, (const double(*)[3])d.s, y0, &e) == PRS_OK, "%s", e.msg);
  for (int k = 0; k < r.nnull; k++) {
    double th[PRS_KC_NPAR];
    memcpy(th, r.theta0, sizeof th);
    for (int j = 0; j < r.n_free; j++) th[r.idx[j]] += 1e-3 * r.scale[j] * r.lsq.null[(size_t)k * r.n_free + j];
    CHECK(prs_kcal_predict(&m, th, d.n, (const double(*)[3])d.s, y1, &e) == PRS_OK, "%s", e.msg);
    for (int q = 0; q < d.n; q++)
      for (int c = 0; c < 6; c++) worst = fmax(worst, fabs(y1[q][c] - y0[q][c]) / SIG[c]);
  }
  /* 1e-3 of a typical error along an identifiable direction moves a
   * prediction by ~0.5 um = 0.5 sigma; along a null one, second order */
  CHECK(worst < 1e-3, "null directions change predictions by %.3g sigma", worst);
  /* with the tool frame fixed (only the instrument free): 6 */
  prs_kcal_result_free(&r);
  CHECK(identify(&t, "geometry world", ALL, 50, 0, &d, &r, truth), "identified");
  CHECK(r.nnull == 6, "instrument frame free: 6 null, got %d", r.nnull);
  prs_kcal_result_free(&r);
}

/* overfitting shows: 10 rows (60 values) for 33 parameters fit the noise
 * (residuals below it) while the held-out rows are predicted far worse */
static void test_cross_validation_shows_overfit(void) {
  prs_model t = perturbed_model();
  dataset d;
  prs_kcal_result r;
  double truth[PRS_KC_NPAR];
  CHECK(identify(&t, NULL, ALL, 10, 5, &d, &r, truth), "identified");
  CHECK(r.rms[2] < SIG[2] && r.cv_rms[2] > 2 * r.rms[2], "10 rows: pz after %.3g um, held out %.3g um", r.rms[2] * 1e6,
        r.cv_rms[2] * 1e6);
  prs_kcal_result_free(&r);
}

static void test_design(void) {
  prs_model m = nominal();
  prs_kcal_design_opts o;
  prs_kcal_design_opts_default(&o);
  prs_kcal_design d;
  prs_error e;
  CHECK(prs_kcal_design_run(&m, 20, &o, &d, &e) == PRS_OK, "%s", e.msg);
  CHECK(d.n == 20 && d.rank == 33, "20 poses, rank %d", d.rank);
  CHECK(d.index > d.random_index && d.smin > d.random_smin, "designed %.4g (smin %.4g) vs random median %.4g (%.4g)",
        d.index, d.smin, d.random_index, d.random_smin);
  prs_limits lim;
  prs_limits_default(&lim);
  int bad = 0;
  for (int q = 0; q < d.n; q++) {
    prs_violation v[4];
    bad += prs_check_joint(&m, &lim, d.s[q], v, 4) != 0;
  }
  CHECK(bad == 0, "%d designed configurations fail m:check", bad);
  prs_kcal_design_free(&d);
  CHECK(prs_kcal_design_run(&m, 500, &o, &d, &e) == PRS_EINVAL, "more than the candidates refused");
}

int main(void) {
  RUN(test_parameterisation_roundtrip);
  RUN(test_jacobian_fd);
  RUN(test_offsets_null);
  RUN(test_partial_data);
  RUN(test_free_frames);
  RUN(test_cross_validation_shows_overfit);
  RUN(test_design);
  RUN(test_synthetic_truth);
  return CHECK_DONE();
}
