/* test_lsq.c — the least-squares engine against truths it is not given.
 *
 * A model with hidden parameters: y(t) = a exp(-b t) + (c + d) t + e sin(t),
 * where c and d enter only as their sum (unidentifiable by construction).
 * Measurements are drawn from known true values with Gaussian noise of a
 * known sigma; the engine must recover the identifiable combinations with
 * honest standard deviations over many seeded draws, report exactly the
 * constructed null combination (c and d), and leave it at its nominal. */
#include "../check.h"
#include "prs_lsq.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define NT 60
typedef struct {
  double t[NT], y[NT], sigma;
  int analytic;
} data;

static double model(const double *th, double t) { return th[0] * exp(-th[1] * t) + (th[2] + th[3]) * t + th[4] * sin(t); }

static prs_status resid(void *ctx, const double *th, double *r, prs_error *err) {
  (void)err;
  data *d = ctx;
  for (int k = 0; k < NT; k++) r[k] = (model(th, d->t[k]) - d->y[k]) / d->sigma;
  return PRS_OK;
}

static prs_status jac(void *ctx, const double *th, double *J, prs_error *err) {
  (void)err;
  data *d = ctx;
  for (int k = 0; k < NT; k++) {
    double t = d->t[k], *row = J + (size_t)k * 5;
    row[0] = exp(-th[1] * t) / d->sigma;
    row[1] = -th[0] * t * exp(-th[1] * t) / d->sigma;
    row[2] = row[3] = t / d->sigma;
    row[4] = sin(t) / d->sigma;
  }
  return PRS_OK;
}

static uint64_t rng = 88172645463325252ull;
static double urand(void) {
  rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
  return ((rng >> 11) + 0.5) / 9007199254740992.0;
}
static double nrand(void) { return sqrt(-2 * log(urand())) * cos(2 * M_PI * urand()); }

static const char *const names[] = {"a", "b", "c", "d", "e"};
static const double scale[] = {0.1, 0.05, 0.01, 0.01, 0.01};
static const double theta0[] = {1.0, 0.5, 0.2, 0.1, 0.05};

static void draw(data *d, double *truth) {
  for (int j = 0; j < 5; j++) truth[j] = theta0[j] + 2 * scale[j] * (urand() - 0.5);
  d->sigma = 1e-3;
  for (int k = 0; k < NT; k++) {
    d->t[k] = 0.1 * k;
    d->y[k] = model(truth, d->t[k]) + d->sigma * nrand();
  }
}

static void test_fd_jacobian_matches_analytic(void) {
  data d;
  double truth[5];
  draw(&d, truth);
  prs_lsq_problem pa = {5, NT, resid, jac, &d, scale, names}, pf = pa;
  pf.jacobian = NULL;
  prs_lsq_opts o;
  prs_lsq_opts_default(&o);
  double Ja[NT * 5], Jf[NT * 5];
  prs_error e;
  CHECK(prs_lsq_jacobian(&pa, theta0, &o, Ja, &e) == PRS_OK, "%s", e.msg);
  CHECK(prs_lsq_jacobian(&pf, theta0, &o, Jf, &e) == PRS_OK, "%s", e.msg);
  double worst = 0;
  for (int k = 0; k < NT * 5; k++) worst = fmax(worst, fabs(Ja[k] - Jf[k]) / (1 + fabs(Ja[k])));
  CHECK(worst < 1e-7, "central differences vs analytic: %.3g", worst);
}

/* Over N seeded draws: rank 4, the null direction is (c - d)/sqrt2, the
 * normalised errors of z are standard normal. */
static void test_honest_sigmas(int analytic) {
  const int N = 40;
  double sum = 0, sum2 = 0;
  int cnt = 0, rank_ok = 1, null_ok = 1, fixed_ok = 1, conv = 1;
  for (int s = 0; s < N; s++) {
    data d;
    double truth[5];
    draw(&d, truth);
    prs_lsq_problem p = {5, NT, resid, analytic ? jac : NULL, &d, scale, names};
    prs_lsq_result r;
    prs_error e;
    prs_status rc = prs_lsq_solve(&p, theta0, NULL, &r, &e);
    if (rc) {
      conv = 0;
      fprintf(stderr, "draw %d: %s\n", s, e.msg);
      prs_lsq_result_free(&r);
      continue;
    }
    rank_ok &= r.rank == 4;
    /* the null vector in scaled units: c and d with opposite signs, equal size */
    const double *nv = r.null;
    null_ok &= fabs(fabs(nv[2]) - M_SQRT1_2) < 1e-6 && fabs(nv[2] + nv[3]) < 1e-6 && fabs(nv[0]) < 1e-6 &&
               fabs(nv[1]) < 1e-6 && fabs(nv[4]) < 1e-6;
    /* nothing moved along the null direction */
    double along = 0;
    for (int j = 0; j < 5; j++) along += nv[j] * (r.theta[j] - theta0[j]) / scale[j];
    fixed_ok &= fabs(along) < 1e-9;
    for (int k = 0; k < r.rank; k++) {
      double zt = 0;
      for (int j = 0; j < 5; j++) zt += r.vr[(size_t)k * 5 + j] * (truth[j] - theta0[j]) / scale[j];
      double en = (r.z[k] - zt) / sqrt(r.zcov[(size_t)k * r.rank + k]);
      sum += en, sum2 += en * en, cnt++;
    }
    if (s == 0) {
      char buf[512];
      int k = prs_lsq_describe_null(&p, &r, buf, sizeof buf);
      CHECK(k == 1 && strstr(buf, "c and d cannot be told apart"), "null description: %d '%s'", k, buf);
    }
    prs_lsq_result_free(&r);
  }
  CHECK(conv, "every fit converged");
  CHECK(rank_ok, "rank 4 of 5 every time");
  CHECK(null_ok, "the null direction is c - d");
  CHECK(fixed_ok, "the unidentifiable combination stays at its nominal");
  double mean = sum / cnt, rms = sqrt(sum2 / cnt);
  CHECK(fabs(mean) < 3 / sqrt(cnt), "mean normalised error %.3f over %d (|.| < %.3f)", mean, cnt, 3 / sqrt(cnt));
  CHECK(rms > 0.8 && rms < 1.25, "RMS normalised error %.3f over %d", rms, cnt);
}
static void test_honest_sigmas_analytic(void) { test_honest_sigmas(1); }
static void test_honest_sigmas_fd(void) { test_honest_sigmas(0); }

static prs_status bad_resid(void *ctx, const double *th, double *r, prs_error *err) {
  (void)ctx;
  if (th[0] > 1.05) return prs_error_set(err, PRS_DOM_SIM, PRS_EUNREACHABLE, "pose 3 unreachable");
  for (int k = 0; k < NT; k++) r[k] = th[0] - 2;
  return PRS_OK;
}

static void test_errors(void) {
  data d;
  double truth[5];
  draw(&d, truth);
  prs_lsq_result r;
  prs_error e;
  prs_lsq_problem p = {0, NT, resid, NULL, &d, scale, names};
  CHECK(prs_lsq_solve(&p, theta0, NULL, &r, &e) == PRS_EINVAL, "0 parameters refused");
  prs_lsq_result_free(&r);
  double bad[5] = {1, NAN, 0, 0, 0};
  p.n_par = 5;
  CHECK(prs_lsq_solve(&p, bad, NULL, &r, &e) == PRS_EINVAL && strstr(e.msg, "initial b"), "NaN start: %s", e.msg);
  prs_lsq_result_free(&r);
  /* the residual's own failure comes back with its code */
  prs_lsq_problem q = {1, NT, bad_resid, NULL, NULL, NULL, NULL};
  double one = 1.0;
  prs_status rc = prs_lsq_solve(&q, &one, NULL, &r, &e);
  CHECK(rc == PRS_EUNREACHABLE && strstr(e.msg, "pose 3"), "residual error kept: %d %s", rc, e.msg);
  prs_lsq_result_free(&r);
}

/* D-optimal design for y = t0 + t1 x + t2 x^2 (+ a copy of t1: a null
 * direction no candidate can see) on x in [-1, 1]: the known optimum of 3
 * points is {-1, 0, 1}; 6 points are 2 x {-1, 0, 1}. */
static void test_design_quadratic(void) {
  enum { NC = 41, NP = 4 };
  double B[NC * NP];
  for (int c = 0; c < NC; c++) {
    double x = -1 + 2.0 * c / (NC - 1);
    B[c * NP + 0] = 1, B[c * NP + 1] = x, B[c * NP + 2] = x * x, B[c * NP + 3] = x;
  }
  int sel[6], rank = 0;
  double idx, smin;
  prs_error e;
  CHECK(prs_design_select(B, NC, 1, NP, 3, NULL, sel, &idx, &smin, &rank, &e) == PRS_OK, "%s", e.msg);
  CHECK(rank == 3, "rank %d (the copied column is one null direction)", rank);
  int got[3] = {0, 0, 0};
  for (int q = 0; q < 3; q++) {
    if (sel[q] == 0) got[0] = 1;
    if (sel[q] == NC / 2) got[1] = 1;
    if (sel[q] == NC - 1) got[2] = 1;
  }
  CHECK(got[0] && got[1] && got[2], "picked %d %d %d, want 0 %d %d", sel[0], sel[1], sel[2], NC / 2, NC - 1);
  /* the design beats random selections of the same size */
  int worse = 0;
  for (int k = 0; k < 50; k++) {
    int rs[3];
    rs[0] = (int)(urand() * NC), rs[1] = (rs[0] + 1 + (int)(urand() * (NC - 1))) % NC;
    do rs[2] = (int)(urand() * NC);
    while (rs[2] == rs[0] || rs[2] == rs[1]);
    double ri, rsm;
    CHECK(prs_design_index(B, NC, 1, NP, rs, 3, 1e-7, &ri, &rsm, NULL, &e) == PRS_OK, "%s", e.msg);
    worse += ri <= idx * (1 + 1e-12);
  }
  CHECK(worse == 50, "the design's index %.4g beats %d of 50 random selections", idx, worse);
  CHECK(prs_design_select(B, NC, 1, NP, NC + 1, NULL, sel, &idx, &smin, &rank, &e) == PRS_EINVAL, "too many picks refused");
}

int main(void) {
  RUN(test_design_quadratic);
  RUN(test_fd_jacobian_matches_analytic);
  RUN(test_honest_sigmas_analytic);
  RUN(test_honest_sigmas_fd);
  RUN(test_errors);
  return CHECK_DONE();
}
