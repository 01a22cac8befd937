/* log_compare.c — the numerical kernels of prs.compare: fit scores and the
 * delay between two signals by normalised cross-correlation.
 *
 * Why in C: the correlation is O(n * lags) — a 20 s log at 1 kHz over
 * ±1 s of lag is 4e7 multiply-adds, a blink in C and many seconds in Lua.
 * The orchestration (channels, common time base, alignment, the printed
 * table) is in lua/prs/compare.lua where it is easy to read and change.
 *
 * Each lag is normalised by the energies of the samples that overlap at
 * that lag (not by the whole signals), so a large lag with a short overlap
 * is not penalised toward zero and the peak value is a true correlation
 * coefficient in -1..1. A peak alone cannot tell "zero delay" from "no
 * relation": white noise against other noise also has a largest value
 * somewhere. So the result also carries the best rival: the highest other
 * local maximum of the correlation. distinct compares the variance left
 * unexplained at the peak (1 - r^2) with that at the rival; a real delay
 * stands out (distinct near 1), noise and the equal periodic peaks of a
 * pure sine do not (distinct near 0).
 *
 * The search is bounded: its work (samples x lags) is checked against a
 * documented limit before it starts, and a cancel check is polled while it
 * runs, so neither a tiny dt nor a long log can hang the shell. */
#include "prs_log.h"

#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

int prs_fit_score(const double *y, const double *yhat, size_t n, prs_fit *out) {
  if (!out || (n && (!y || !yhat))) return -1;
  double sy = 0;
  size_t m = 0;
  for (size_t i = 0; i < n; i++)
    if (!isnan(y[i]) && !isnan(yhat[i])) {
      sy += y[i];
      m++;
    }
  out->n = m;
  if (!m) {
    out->rms = out->max_abs = out->fit = NAN;
    return 0;
  }
  double mean = sy / (double)m, se = 0, sd = 0, mx = 0;
  for (size_t i = 0; i < n; i++)
    if (!isnan(y[i]) && !isnan(yhat[i])) {
      double e = y[i] - yhat[i], d = y[i] - mean;
      se += e * e;
      sd += d * d;
      if (fabs(e) > mx) mx = fabs(e);
    }
  out->rms = sqrt(se / (double)m);
  out->max_abs = mx;
  out->fit = sd > 0 ? 100.0 * (1.0 - sqrt(se) / sqrt(sd)) : NAN;
  return 0;
}

static double *demean(const double *x, size_t n) {
  double *a = malloc(sizeof(double) * (n ? n : 1));
  if (!a) return NULL;
  double s = 0;
  size_t m = 0;
  for (size_t i = 0; i < n; i++)
    if (isfinite(x[i])) s += x[i], m++;
  double mean = m ? s / (double)m : 0;
  for (size_t i = 0; i < n; i++) a[i] = isfinite(x[i]) ? x[i] - mean : 0;
  return a;
}

/* 0, -1 on bad arguments or out of memory, -2 when cancelled */
static int estimate(const double *x, const double *y, size_t n, double dt, int max_lag, const prs_delay_opts *o,
                    prs_delay *out) {
  if (!out || !x || !y || n < 4 || !(dt > 0) || max_lag < 0) return -1;
  memset(out, 0, sizeof *out);
  /* keep at least half of the samples overlapping at every lag */
  if ((size_t)max_lag > n / 2) max_lag = (int)(n / 2);
  int K = max_lag, nl = 2 * K + 1;
  double *a = demean(x, n), *b = demean(y, n);
  double *pa = malloc(sizeof(double) * (n + 1)), *pb = malloc(sizeof(double) * (n + 1));
  double *r = malloc(sizeof(double) * (size_t)nl);
  int rc = -1;
  if (!a || !b || !pa || !pb || !r) goto done;
  pa[0] = pb[0] = 0;
  for (size_t i = 0; i < n; i++) {
    pa[i + 1] = pa[i] + a[i] * a[i];
    pb[i + 1] = pb[i] + b[i] * b[i];
  }
  /* lag k pairs y[i + k] with x[i]: the peak is where y(t) = x(t - k dt) */
  for (int k = -K; k <= K; k++) {
    if (o && o->cancel && ((k + K) & 63) == 0 && o->cancel(o->cancel_ud)) {
      rc = -2;
      goto done;
    }
    size_t i0 = k < 0 ? (size_t)(-k) : 0, i1 = k > 0 ? n - (size_t)k : n; /* x indices [i0, i1) */
    size_t m = i1 - i0, j0 = (size_t)((ptrdiff_t)i0 + k); /* y indices [j0, j0 + m) */
    const double *ak = a + i0, *bk = b + j0;
    /* four partial sums: without them the compiler must keep one strict
     * chain of additions and the loop runs at the adder's latency */
    double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
    size_t i = 0;
    for (; i + 4 <= m; i += 4) {
      s0 += ak[i] * bk[i];
      s1 += ak[i + 1] * bk[i + 1];
      s2 += ak[i + 2] * bk[i + 2];
      s3 += ak[i + 3] * bk[i + 3];
    }
    for (; i < m; i++) s0 += ak[i] * bk[i];
    double s = (s0 + s1) + (s2 + s3);
    double ea = pa[i1] - pa[i0], eb = pb[j0 + m] - pb[j0];
    r[k + K] = ea > 0 && eb > 0 ? s / sqrt(ea * eb) : 0;
  }
  int p = 0;
  for (int i = 1; i < nl; i++)
    if (r[i] > r[p]) p = i;
  double frac = 0;
  out->at_edge = K > 0 && (p == 0 || p == nl - 1);
  if (p > 0 && p < nl - 1) {
    double rm = r[p - 1], r0 = r[p], rp = r[p + 1], den = rm - 2 * r0 + rp;
    if (den < 0) frac = 0.5 * (rm - rp) / den;
    if (frac > 0.5) frac = 0.5;
    if (frac < -0.5) frac = -0.5;
  }
  /* The best rival: the highest other local maximum (the edges of the
   * window count when r still rises toward them). Every one counts, also
   * those close to the peak: the periodic fine structure of a sampled
   * control signal (a 5 ms staircase in a torque) makes lags 5 ms apart fit
   * almost equally well, and a verdict of "ok" would then be a lie. */
  double second = -1;
  int rival = p;
  for (int i = 0; i < nl; i++) {
    if (i == p) continue;
    int peak = (i == 0 || r[i] >= r[i - 1]) && (i == nl - 1 || r[i] >= r[i + 1]);
    if (peak && r[i] > second) second = r[i], rival = i;
  }
  out->rival_delay = (double)(rival - K) * dt;
  out->lag = p - K;
  out->delay = ((double)(p - K) + frac) * dt;
  out->corr = r[p];
  out->second = second;
  /* distinct = 1 - (unexplained variance at the peak) / (at the best rival):
   * 1 when the rival leaves much more unexplained, 0 when it fits as well */
  /* Unexplained fractions below 1e-8 are rounding, not signal: two lags
   * that both fit to 1e-8 (a clean periodic signal) are equally good. */
  const double floor_u = 1e-8;
  double s2 = second > 0 ? second * second : 0, u1 = 1 - r[p] * r[p], u2 = 1 - s2;
  if (u1 < floor_u) u1 = floor_u;
  if (u2 < floor_u) u2 = floor_u;
  double distinct = r[p] > 0 ? 1 - u1 / u2 : 0;
  if (distinct < 0) distinct = 0;
  if (distinct > 1) distinct = 1;
  out->distinct = distinct;
  out->confidence = (r[p] > 0 ? r[p] : 0) * distinct;
  rc = 0;
done:
  free(a);
  free(b);
  free(pa);
  free(pb);
  free(r);
  return rc;
}

int prs_delay_estimate(const double *x, const double *y, size_t n, double dt, int max_lag, prs_delay *out) {
  return estimate(x, y, n, dt, max_lag, NULL, out);
}

prs_status prs_delay_find(const double *x, const double *y, size_t n, double dt, double max_lag, prs_delay *out,
                          double *max_lag_used, prs_error *err) {
  return prs_delay_find_opts(x, y, n, dt, max_lag, NULL, out, max_lag_used, err);
}

const prs_param_info prs_delay_opts_table[] = {
    PRS_PARAM(prs_delay_opts, max_work, PRS_PT_DOUBLE, 0, 0, "", "multiply-adds allowed (0 = 2e10, about 6 s)"),
    {.name = NULL}};

prs_status prs_delay_find_opts(const double *x, const double *y, size_t n, double dt, double max_lag,
                               const prs_delay_opts *o, prs_delay *out, double *max_lag_used, prs_error *err) {
  if (!(dt > 0) || !isfinite(dt)) return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "dt = %g: a positive sample time in seconds", dt);
  if (n < 4) return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "need at least 4 samples, got %zu", n);
  /* default window: a quarter of the span, at most 1 s */
  if (isnan(max_lag)) max_lag = fmin(1.0, 0.25 * dt * (double)(n - 1));
  if (!(max_lag >= 0) || !isfinite(max_lag))
    return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "max_lag = %g: a non-negative time in seconds", max_lag);
  double kl = floor(max_lag / dt + 0.5);
  if (kl > (double)(n / 2)) kl = (double)(n / 2);
  double max_work = o && o->max_work > 0 ? o->max_work : PRS_DELAY_MAX_WORK;
  if (!(max_work <= 1e300)) return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "max_work = %g must be finite", max_work);
  double work = (double)n * (2 * kl + 1);
  if (!(work <= max_work))
    return prs_error_set(err, PRS_DOM_SIM, PRS_ELIMIT,
                         "a delay search over +-%.6g s at dt = %.6g s on %zu samples is %.3g multiply-adds, more than "
                         "max_work = %.3g (pass a smaller max_lag or a larger dt, or raise the option max_work)",
                         kl * dt, dt, n, work, max_work);
  if (kl > 2147483646.0) kl = 2147483646.0;
  int r = estimate(x, y, n, dt, (int)kl, o, out);
  if (r == -2) return prs_error_set(err, PRS_DOM_SIM, PRS_EINTR, "interrupted");
  if (r) return prs_error_set(err, PRS_DOM_SIM, PRS_ENOMEM, "out of memory");
  if (max_lag_used) *max_lag_used = kl * dt;
  return PRS_OK;
}
