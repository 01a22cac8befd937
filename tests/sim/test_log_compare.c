/* test_log_compare.c — the comparison kernels against truths known by
 * construction: a multi-sine delayed analytically by a known time (the
 * estimate must land within a tenth of a sample, also when the delay is not
 * a whole number of samples), identical signals (fit exactly 100, delay
 * exactly 0), a scaled signal (fit = 100 (1 - 0.1) analytically),
 * independent noise (no correlation: low confidence, whatever lag wins) and a
 * pure sine seen over more than a period (truly ambiguous). */
#include "../check.h"
#include "prs_log.h"

#include <stdint.h>
#include <stdlib.h>

static double multisine(double t) {
  /* incommensurate frequencies: no lag inside the window repeats the signal */
  return sin(2 * M_PI * 1.3 * t) + 0.6 * sin(2 * M_PI * 2.9 * t + 0.4) + 0.3 * sin(2 * M_PI * 7.1 * t + 1.1) +
         0.2 * sin(2 * M_PI * 11.7 * t + 2.0);
}

static uint64_t rng = 88172645463325252u;
static double uniform(void) {
  rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
  return (double)(rng >> 11) / 9007199254740992.0 - 0.5;
}

static void delayed(double dt, double delay, size_t n, double **x, double **y) {
  *x = malloc(sizeof(double) * n);
  *y = malloc(sizeof(double) * n);
  for (size_t i = 0; i < n; i++) {
    double t = (double)i * dt;
    (*x)[i] = multisine(t);
    (*y)[i] = 0.8 * multisine(t - delay) + 0.05; /* scale and offset must not matter */
  }
}

static void check_delay(double dt, double delay) {
  double *x, *y;
  size_t n = (size_t)(4.0 / dt);
  delayed(dt, delay, n, &x, &y);
  prs_delay d;
  CHECK(prs_delay_estimate(x, y, n, dt, (int)(0.2 / dt), &d) == 0, "estimate");
  CHECK(fabs(d.delay - delay) <= 0.1 * dt, "dt %g: delay %.6f ms, inserted %.6f ms (error %.3f samples)", dt,
        d.delay * 1e3, delay * 1e3, (d.delay - delay) / dt);
  CHECK(d.corr > 0.99 && d.distinct > 0.9 && d.confidence > 0.9 && !d.at_edge, "corr %g distinct %g confidence %g",
        d.corr, d.distinct, d.confidence);
  free(x);
  free(y);
}

static void test_known_delay(void) {
  check_delay(1e-3, 0.037);    /* 37 samples */
  check_delay(5e-3, 0.037);    /* 7.4 samples: needs the sub-sample peak */
  check_delay(2e-3, -0.0123);  /* meas ahead of sim */
  check_delay(1e-3, 0.0004);   /* less than a sample */
}

static void test_identical(void) {
  size_t n = 3000;
  double *x = malloc(sizeof(double) * n);
  for (size_t i = 0; i < n; i++) x[i] = multisine((double)i * 1e-3);
  prs_delay d;
  prs_delay_estimate(x, x, n, 1e-3, 300, &d);
  CHECK(d.delay == 0 && d.lag == 0, "identical signals: delay %.17g", d.delay);
  CHECK(fabs(d.corr - 1) < 1e-12 && d.confidence > 0.99, "corr %.17g confidence %g", d.corr, d.confidence);
  prs_fit f;
  prs_fit_score(x, x, n, &f);
  CHECK(f.fit == 100 && f.rms == 0 && f.max_abs == 0 && f.n == n, "fit %.17g rms %g", f.fit, f.rms);
  free(x);
}

static void test_fit_analytic(void) {
  /* y = sin over whole periods (mean 0, peaks on samples), yhat = 0.9 y:
   * |y - yhat| = 0.1 |y| */
  size_t n = 1200;
  double *y = malloc(sizeof(double) * n), *yh = malloc(sizeof(double) * n);
  for (size_t i = 0; i < n; i++) {
    y[i] = sin(2 * M_PI * 4 * (double)i / (double)n);
    yh[i] = 0.9 * y[i];
  }
  prs_fit f;
  prs_fit_score(y, yh, n, &f);
  CHECK_NEAR(f.fit, 90.0, 1e-9);
  CHECK_NEAR(f.rms, 0.1 / sqrt(2.0), 1e-12);
  CHECK_NEAR(f.max_abs, 0.1, 1e-12);
  /* NaN pairs are skipped, not propagated */
  y[10] = NAN;
  yh[20] = NAN;
  prs_fit_score(y, yh, n, &f);
  CHECK(f.n == n - 2 && isfinite(f.fit), "n %zu fit %g", f.n, f.fit);
  /* a constant reference has no fit */
  for (size_t i = 0; i < n; i++) y[i] = 2, yh[i] = 2.5;
  prs_fit_score(y, yh, n, &f);
  CHECK(isnan(f.fit) && f.rms == 0.5, "constant y: fit %g rms %g", f.fit, f.rms);
  free(y);
  free(yh);
}

static void test_unrelated_noise(void) {
  size_t n = 4000;
  double *x = malloc(sizeof(double) * n), *y = malloc(sizeof(double) * n);
  double worst = 0;
  for (int trial = 0; trial < 20; trial++) {
    for (size_t i = 0; i < n; i++) x[i] = uniform(), y[i] = uniform();
    prs_delay d;
    prs_delay_estimate(x, y, n, 1e-3, 200, &d);
    if (d.confidence > worst) worst = d.confidence;
    CHECK(d.corr < 0.15, "trial %d: unrelated noise correlates %g", trial, d.corr);
  }
  CHECK(worst < 0.05, "unrelated noise: confidence up to %g", worst);
  /* the same noise, delayed by 25 samples, is found exactly and confidently */
  for (size_t i = 0; i < n; i++) x[i] = uniform();
  for (size_t i = 0; i < n; i++) y[i] = i >= 25 ? x[i - 25] : 0;
  prs_delay d;
  prs_delay_estimate(x, y, n, 1e-3, 200, &d);
  CHECK(d.lag == 25 && fabs(d.delay - 0.025) < 1e-4 && d.confidence > 0.9, "delayed noise: lag %d delay %g conf %g",
        d.lag, d.delay, d.confidence);
  free(x);
  free(y);
}

static void test_ambiguous_and_edge(void) {
  size_t n = 4000;
  double *x = malloc(sizeof(double) * n), *y = malloc(sizeof(double) * n);
  /* a 10 Hz sine seen over +-250 ms: lags 100 ms apart fit equally well */
  for (size_t i = 0; i < n; i++) {
    double t = (double)i * 1e-3;
    x[i] = sin(2 * M_PI * 10 * t);
    y[i] = sin(2 * M_PI * 10 * (t - 0.02));
  }
  prs_delay d;
  prs_delay_estimate(x, y, n, 1e-3, 250, &d);
  CHECK(d.distinct < 0.2, "pure sine: distinct %g should say ambiguous", d.distinct);
  /* a delay beyond the window: the peak sits on its edge */
  double *a, *b;
  delayed(1e-3, 0.15, n, &a, &b);
  prs_delay_estimate(a, b, n, 1e-3, 100, &d);
  CHECK(d.at_edge, "delay 150 ms in a 100 ms window not flagged (lag %d)", d.lag);
  CHECK(prs_delay_estimate(x, y, 3, 1e-3, 1, &d) == -1, "3 samples accepted");
  free(a);
  free(b);
  free(x);
  free(y);
}

/* A slow sine with small noise: a broad peak, still found to a fraction of
 * a sample and trusted. The same sine with a 5 ms sawtooth ripple (the
 * staircase of a 5 ms position loop) has rival lags 5 ms apart: whatever
 * lag wins, a wrong one must not be reported as trustworthy. */
static void test_slow_and_ripple(void) {
  size_t n = 2000;
  double dt = 2e-3, delay = 0.0123;
  double *x = malloc(sizeof(double) * n), *y = malloc(sizeof(double) * n);
  for (size_t i = 0; i < n; i++) {
    double t = (double)i * dt;
    x[i] = 2.5 * sin(M_PI * t) + 0.01 * uniform();
    y[i] = 2.4 * sin(M_PI * (t - delay)) + 0.01 * uniform();
  }
  prs_delay d;
  prs_delay_estimate(x, y, n, dt, 500, &d);
  CHECK(fabs(d.delay - delay) < 0.25 * dt && d.confidence > 0.9, "slow sine: delay %.4f ms conf %g distinct %g",
        d.delay * 1e3, d.confidence, d.distinct);
  for (size_t i = 0; i < n; i++) {
    double t = (double)i * dt, u = t - delay;
    x[i] = sin(M_PI * t) + 0.2 * (fmod(t, 0.005) / 0.005 - 0.5);
    y[i] = sin(M_PI * u) + 0.2 * (fmod(u + 1, 0.005) / 0.005 - 0.5);
  }
  prs_delay_estimate(x, y, n, dt, 500, &d);
  int right = fabs(d.delay - delay) < 0.5 * dt;
  CHECK(right || d.distinct < 0.2, "ripple: delay %.4f ms reported with distinct %g (rival at %.4f ms)", d.delay * 1e3,
        d.distinct, d.rival_delay * 1e3);
  free(x);
  free(y);
}

int main(void) {
  RUN(test_known_delay);
  RUN(test_identical);
  RUN(test_fit_analytic);
  RUN(test_unrelated_noise);
  RUN(test_ambiguous_and_edge);
  RUN(test_slow_and_ripple);
  return CHECK_DONE();
}
