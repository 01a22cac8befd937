/* dynamic.c — the dynamic parameters from a log: motion differentiated
 * without phase lag, the base regressor stacked on it, weighted least
 * squares, covariance.
 *
 * Differentiation, and why. The regressor needs s, sd, sdd at the instant of
 * the torque sample: a causal filter's delay would show up as a bias of the
 * inertias (a lag is a phase, i.e. an apparent damping). Two zero-phase
 * routes:
 *  - periodic excitation (period > 0, the excitation of excitation.c): the
 *    whole periods are averaged sample by sample (noise / sqrt(periods),
 *    start transients dropped by skip), the averaged period is transformed
 *    (GSL's mixed-radix real FFT, any length), kept up to the excitation's
 *    harmonics and differentiated exactly in the frequency domain (i w,
 *    -w^2). For a Fourier-series excitation in slider coordinates this is
 *    exact: the motion has nothing above its last harmonic. The torque is
 *    averaged but NOT truncated: it is a nonlinear function of the motion
 *    and has every harmonic;
 *  - otherwise: GSL's Gaussian filter (gsl_filter_gaussian, a symmetric
 *    kernel, so zero phase), of -3 dB frequency fcut, applied alike to the motor
 *    angles and to the torques so that both see the same filter; the
 *    smoothed angles are differentiated by central differences (symmetric,
 *    so still zero phase; relative error (w h)^2/6, 4e-5 at 2.5 Hz and 1 kHz).
 *    GSL's own derivative orders are not used: their kernels are not scaled
 *    as derivatives (order 2 of t^2/2 gives -1.56, not 1; GSL 2.7). The ends
 *    (half a window) are dropped. The torque is used raw: filtering it as
 *    well ("parallel filtering") biases the nonlinear terms (the Coulomb
 *    step above all: 7 of 20 base parameters moved by more than 4 sigma in
 *    the test), while raw it keeps white noise, so the covariance is honest
 *    without decimation. Why not forward-backward Butterworth: no
 *    Debian library designs one for C (GSL has none; liquid-dsp does not
 *    filtfilt), and a Gaussian has no overshoot and gives the derivatives
 *    from the same kernel.
 * Weighted least squares (GSL gsl_multifit_wlinear) with one weight per
 * axis 1/sigma_i^2: sigma_i given, or the residual standard deviation of an
 * unweighted first pass; the covariance (X^T W X)^-1 is then the
 * parameters' covariance when the noise is white and the model complete. */
#include "prs_ident.h"
#include "prs_linalg.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_fft_halfcomplex.h>
#include <gsl/gsl_fft_real.h>
#include <gsl/gsl_filter.h>
#include <gsl/gsl_multifit.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>


#define X(field, ty, lo, hi, u, d) PRS_PARAM(prs_ident_opts, field, ty, lo, hi, u, d)
const prs_param_info prs_ident_opts_table[] = {
    X(period, PRS_PT_DOUBLE, 0, 0, "s", "> 0: periodic excitation, whole periods averaged; 0: Gaussian filtering"),
    X(harmonics, PRS_PT_INT, -2147483647.0, 2147483647.0, "", "periodic: harmonics of 1/period kept (0 = from the spectrum)"),
    X(fcut, PRS_PT_DOUBLE, 0, 0, "Hz", "non-periodic: the filter's -3 dB frequency"),
    X(skip, PRS_PT_DOUBLE, 0, 0, "s", "dropped at the start"),
    X(decimate, PRS_PT_INT, -2147483647.0, 2147483647.0, "", "non-periodic: every k-th sample is a row (0 = 1)"),
    {.name = NULL}};
#undef X

void prs_ident_opts_default(prs_ident_opts *o) {
  memset(o, 0, sizeof *o);
  o->fcut = 20;
}

void prs_ident_data_free(prs_ident_data *d) {
  free(d->own);
  d->own = NULL;
}

prs_status prs_ident_data_from_log(const prs_log *log, double kT, prs_ident_data *d, prs_error *err) {
  memset(d, 0, sizeof *d);
  size_t n = prs_log_rows(log);
  int ct = prs_log_find(log, "t");
  if (ct < 0) return prs_fail(err, PRS_EINVAL, "the log has no column t");
  char name[32];
  int cols[7] = {ct};
  for (int i = 0; i < 3; i++) {
    snprintf(name, sizeof name, "motor_%d", i + 1);
    if ((cols[1 + i] = prs_log_find(log, name)) < 0)
      return prs_fail(err, PRS_EINVAL, "the log has no column %s (the measured motor angle, rad)", name);
    snprintf(name, sizeof name, "torque_%d", i + 1);
    cols[4 + i] = prs_log_find(log, name);
    if (cols[4 + i] < 0) {
      snprintf(name, sizeof name, "current_%d", i + 1);
      if (prs_log_find(log, name) >= 0 && !(kT > 0))
        return prs_fail(err, PRS_EINVAL, "the log has %s but no torque_%d: give kT (N m/A) to use the currents", name,
                        i + 1);
      if (prs_log_find(log, name) < 0)
        return prs_fail(err, PRS_EINVAL, "the log has neither torque_%d nor current_%d (the output to fit)", i + 1,
                        i + 1);
      cols[4 + i] = -1 - prs_log_find(log, name); /* current: scaled by the caller through kT */
    }
  }
  if (n < 16) return prs_fail(err, PRS_EINVAL, "the log has %zu rows: at least 16 are needed", n);
  d->n = n;
  d->t = prs_log_col(log, ct);
  for (int i = 0; i < 3; i++) {
    d->th[i] = prs_log_col(log, cols[1 + i]);
    d->tau[i] = cols[4 + i] >= 0 ? prs_log_col(log, cols[4 + i]) : NULL;
  }
  for (int c = 0; c < 7; c++) {
    int cc = cols[c] >= 0 ? cols[c] : -1 - cols[c];
    const double *v = prs_log_col(log, cc);
    for (size_t k = 0; k < n; k++)
      if (!isfinite(v[k]))
        return prs_fail(err, PRS_EINVAL, "column %s is not finite at row %zu (t = %g s): %g", prs_log_name(log, cc),
                        k + 1, d->t[k], v[k]);
  }
  for (size_t k = 1; k < n; k++)
    if (!(d->t[k] > d->t[k - 1]))
      return prs_fail(err, PRS_EINVAL, "t is not increasing at row %zu (t = %.9g s after %.9g s)", k + 1, d->t[k],
                      d->t[k - 1]);
  for (int i = 0; i < 3; i++)
    if (!d->tau[i]) {
      if (!d->own && !(d->own = malloc(3 * n * sizeof(double))))
        return prs_fail(err, PRS_ENOMEM, "out of memory for %zu rows", n);
      double *o = d->own + (size_t)i * n;
      const double *cur = prs_log_col(log, -1 - cols[4 + i]);
      for (size_t k = 0; k < n; k++) o[k] = kT * cur[k];
      d->tau[i] = o;
    }
  return PRS_OK;
}

/* the prepared rows: motion (slider) and the torque they explain */
typedef struct {
  size_t rows;
  double *s[3], *sd[3], *sdd[3], *tau[3];
  int periods, harmonics, periodic;
  double gain2; /* variance of a row's torque noise per unit variance of a sample's */
  double *buf;
} prep;

static void prep_free(prep *p) { free(p->buf); }

static prs_status check_data(const prs_ident_data *d, double *dt, prs_error *err) {
  *dt = 0;
  if (d->n < 16) return prs_fail(err, PRS_EINVAL, "%zu samples: at least 16 are needed", d->n);
  for (int i = 0; i < 3; i++)
    if (!d->th[i] || !d->tau[i]) return prs_fail(err, PRS_EINVAL, "axis %d has no motor angle or torque", i + 1);
  double span = d->t[d->n - 1] - d->t[0];
  *dt = span / (double)(d->n - 1);
  for (size_t k = 1; k < d->n; k++) {
    double h = d->t[k] - d->t[k - 1];
    if (!(h > 0))
      return prs_fail(err, PRS_EINVAL, "t is not increasing at sample %zu (t = %.9g s after %.9g s)", k + 1, d->t[k],
                      d->t[k - 1]);
    if (fabs(h - *dt) > 0.01 * *dt)
      return prs_fail(err, PRS_EINVAL,
                      "the samples are not uniform: step %.6g s at sample %zu (t = %.6g s) against the mean %.6g s "
                      "(resample the log first: log:resample)",
                      h, k + 1, d->t[k], *dt);
  }
  return PRS_OK;
}

/* X (n) -> Fourier-truncated to K harmonics and differentiated order 0..2 */
static void spectral(const double *x, size_t n, int K, double period, double *y0, double *y1, double *y2,
                     gsl_fft_real_wavetable *rw, gsl_fft_halfcomplex_wavetable *hw, gsl_fft_real_workspace *ws,
                     double *tmp) {
  double *out[3] = {y0, y1, y2};
  memcpy(tmp, x, n * sizeof *tmp);
  gsl_fft_real_transform(tmp, 1, n, rw, ws);
  for (int ord = 0; ord < 3; ord++) {
    double *y = out[ord];
    memset(y, 0, n * sizeof *y);
    if (ord == 0) y[0] = tmp[0];
    for (size_t k = 1; k <= (size_t)K && 2 * k - 1 < n; k++) {
      double re = tmp[2 * k - 1], im = 2 * k < n ? tmp[2 * k] : 0, w = 2 * M_PI * (double)k / period;
      double a, b; /* (re + i im) (i w)^ord */
      if (ord == 0) a = re, b = im;
      else if (ord == 1) a = -w * im, b = w * re;
      else a = -w * w * re, b = -w * w * im;
      y[2 * k - 1] = a;
      if (2 * k < n) y[2 * k] = b;
    }
    gsl_fft_halfcomplex_inverse(y, 1, n, hw, ws);
  }
}

/* the highest harmonic clearly above the noise floor of the upper half */
static int auto_harmonics(const double *hc, size_t n) {
  size_t nk = (n - 1) / 2;
  if (nk < 8) return (int)nk;
  double *a = malloc(nk * sizeof *a);
  if (!a) return (int)nk / 4;
  for (size_t k = 1; k <= nk; k++) a[k - 1] = hypot(hc[2 * k - 1], 2 * k < n ? hc[2 * k] : 0);
  /* floor: median of the upper half (partial selection by sort; nk small) */
  size_t h = nk / 2, m = nk - h;
  double *u = malloc(m * sizeof *u);
  int K = 1;
  if (u) {
    memcpy(u, a + h, m * sizeof *u);
    for (size_t i = 1; i < m; i++) /* insertion sort: a few thousand at most once per log */
      for (size_t j = i; j > 0 && u[j - 1] > u[j]; j--) {
        double t = u[j];
        u[j] = u[j - 1], u[j - 1] = t;
      }
    double floor_ = u[m / 2], top = 0;
    for (size_t k = 0; k < nk; k++) top = fmax(top, a[k]);
    double thr = fmax(30 * floor_, 1e-12 * top);
    for (size_t k = 1; k <= h; k++)
      if (a[k - 1] > thr) K = (int)k;
    free(u);
  }
  free(a);
  return K;
}

static prs_status prepare(const prs_ident_cfg *c, const prs_ident_data *d, const prs_ident_opts *o, prep *p,
                          prs_error *err) {
  memset(p, 0, sizeof *p);
  double dt = 0;
  prs_status rc = check_data(d, &dt, err);
  if (rc) return rc;
  size_t k0 = 0;
  while (k0 < d->n && d->t[k0] - d->t[0] < o->skip - 1e-9 * dt) k0++;
  size_t avail = d->n - k0;
  if (o->period > 0) {
    double np = o->period / dt;
    size_t Np = (size_t)llround(np);
    if (fabs(np - (double)Np) > 1e-3 * np / (double)(Np ? Np : 1) + 1e-6)
      return prs_fail(err, PRS_EINVAL, "period %.9g s is not a whole number of samples (%.6g samples of %.6g s)",
                      o->period, np, dt);
    if (Np < 16) return prs_fail(err, PRS_EINVAL, "period %g s is only %zu samples", o->period, Np);
    int P = (int)(avail / Np);
    if (P < 1)
      return prs_fail(err, PRS_EINVAL, "the log holds %.6g s after skip = %g s: less than one period (%g s)",
                      (double)avail * dt, o->skip, o->period);
    p->periodic = 1;
    p->periods = P;
    p->gain2 = 1.0 / P;
    p->rows = Np;
    p->buf = malloc(13 * Np * sizeof(double));
    if (!p->buf) return prs_fail(err, PRS_ENOMEM, "out of memory for %zu samples", Np);
    double *avg = p->buf + 12 * Np;
    for (int i = 0; i < 3; i++) {
      p->s[i] = p->buf + (4 * i) * Np;
      p->sd[i] = p->buf + (4 * i + 1) * Np;
      p->sdd[i] = p->buf + (4 * i + 2) * Np;
      p->tau[i] = p->buf + (4 * i + 3) * Np;
    }
    gsl_fft_real_wavetable *rw = gsl_fft_real_wavetable_alloc(Np);
    gsl_fft_halfcomplex_wavetable *hw = gsl_fft_halfcomplex_wavetable_alloc(Np);
    gsl_fft_real_workspace *ws = gsl_fft_real_workspace_alloc(Np);
    double *tmp = malloc(Np * sizeof *tmp);
    if (!rw || !hw || !ws || !tmp) {
      gsl_fft_real_wavetable_free(rw), gsl_fft_halfcomplex_wavetable_free(hw), gsl_fft_real_workspace_free(ws);
      free(tmp), prep_free(p);
      return prs_fail(err, PRS_ENOMEM, "out of memory for the FFT of %zu samples", Np);
    }
    int K = o->harmonics;
    if (K <= 0) {
      for (int i = 0; i < 3; i++) {
        for (size_t k = 0; k < Np; k++) {
          double v = 0;
          for (int q = 0; q < P; q++) v += d->th[i][k0 + (size_t)q * Np + k];
          tmp[k] = v / P;
        }
        gsl_fft_real_transform(tmp, 1, Np, rw, ws);
        int Ki = auto_harmonics(tmp, Np);
        if (Ki > K) K = Ki;
      }
    }
    if ((size_t)K > (Np - 1) / 2) K = (int)((Np - 1) / 2);
    p->harmonics = K;
    for (int i = 0; i < 3; i++) {
      for (size_t k = 0; k < Np; k++) {
        double v = 0, u = 0;
        for (int q = 0; q < P; q++) v += d->th[i][k0 + (size_t)q * Np + k], u += d->tau[i][k0 + (size_t)q * Np + k];
        avg[k] = v / P / c->iR[i];
        p->tau[i][k] = u / P;
      }
      spectral(avg, Np, K, o->period, p->s[i], p->sd[i], p->sdd[i], rw, hw, ws, tmp);
    }
    gsl_fft_real_wavetable_free(rw), gsl_fft_halfcomplex_wavetable_free(hw), gsl_fft_real_workspace_free(ws);
    free(tmp);
    return PRS_OK;
  }
  /* zero-phase Gaussian filter */
  if (!(o->fcut > 0) || !(o->fcut < 0.5 / dt))
    return prs_fail(err, PRS_EINVAL, "fcut = %g Hz must be in (0, %g) (half the sampling rate)", o->fcut, 0.5 / dt);
  double sig = 0.1325 / (o->fcut * dt); /* samples: exp(-(2 pi f sigma)^2 / 2) = 1/sqrt2 at fcut */
  const double alpha = 3;
  size_t K = 2 * (size_t)ceil(alpha * sig) + 1, half = K / 2 + 1;
  if (avail < K + 18)
    return prs_fail(err, PRS_EINVAL, "%zu samples after skip are too few for a %zu-sample filter window (fcut %g Hz)",
                    avail, K, o->fcut);
  int dec = o->decimate > 0 ? o->decimate : 1;
  size_t use = avail - 2 * half, rows = (use + (size_t)dec - 1) / (size_t)dec;
  p->rows = rows;
  p->gain2 = 1; /* the torque is used raw */
  p->buf = malloc((12 * rows + 2 * avail) * sizeof(double));
  gsl_filter_gaussian_workspace *gw = gsl_filter_gaussian_alloc(K);
  if (!p->buf || !gw) {
    gsl_filter_gaussian_free(gw), prep_free(p);
    return prs_fail(err, PRS_ENOMEM, "out of memory for %zu samples", avail);
  }
  double *x = p->buf + 12 * rows, *y = x + avail;
  
  gsl_vector_view xv = gsl_vector_view_array(x, avail), yv = gsl_vector_view_array(y, avail);
  double a = (double)(K - 1) / (2 * sig);
  for (int i = 0; i < 3; i++) {
    double *dst[4];
    for (int q = 0; q < 4; q++) dst[q] = p->buf + (4 * i + q) * rows;
    p->s[i] = dst[0], p->sd[i] = dst[1], p->sdd[i] = dst[2], p->tau[i] = dst[3];
    memcpy(x, d->th[i] + k0, avail * sizeof *x);
    gsl_filter_gaussian(GSL_FILTER_END_PADVALUE, a, 0, &xv.vector, &yv.vector, gw);
    double sc = 1 / c->iR[i];
    for (size_t r = 0; r < rows; r++) {
      size_t k = half + r * (size_t)dec;
      dst[0][r] = y[k] * sc;
      dst[1][r] = (y[k + 1] - y[k - 1]) / (2 * dt) * sc;
      dst[2][r] = (y[k + 1] - 2 * y[k] + y[k - 1]) / (dt * dt) * sc;
      dst[3][r] = d->tau[i][k0 + k]; /* raw: white noise, honest covariance */
    }
  }
  gsl_filter_gaussian_free(gw);
  return PRS_OK;
}

/* rows x nb base regressor, axis-major blocks (axis i rows at i*rows) */
static prs_status stack(const prs_model *m, const prs_ident_cfg *c, const prs_ident_base *b, const prep *p, double *X,
                        prs_error *err) {
  prs_state st;
  memset(&st, 0, sizeof st);
  const prs_pose *guess = &m->home;
  int nb = b->nb;
  for (size_t r = 0; r < p->rows; r++) {
    double s[3] = {p->s[0][r], p->s[1][r], p->s[2][r]}, sd[3] = {p->sd[0][r], p->sd[1][r], p->sd[2][r]},
           sdd[3] = {p->sdd[0][r], p->sdd[1][r], p->sdd[2][r]};
    prs_status rc = prs_state_update(m, &st, s, sd, guess, err);
    if (rc) return prs_error_wrap(err, "row %zu: ", r + 1), rc;
    guess = NULL;
    double Y[3][PRS_IDENT_NP], Yb[3 * PRS_IDENT_NP];
    prs_ident_regressor(m, c, &st, sdd, Y);
    prs_ident_base_regressor(b, Y, Yb);
    for (int i = 0; i < 3; i++) memcpy(X + ((size_t)i * p->rows + r) * nb, Yb + i * nb, nb * sizeof(double));
  }
  return PRS_OK;
}

prs_status prs_ident_dynamic(const prs_model *m, const prs_ident_cfg *c, const prs_ident_base *b,
                             const prs_ident_data *d, const prs_ident_opts *o, prs_ident_result *res,
                             prs_error *err) {
  memset(res, 0, sizeof *res);
  prep p;
  prs_status rc = prepare(c, d, o, &p, err);
  if (rc) return rc;
  int nb = b->nb;
  size_t R = p.rows, N = 3 * R;
  if (N < (size_t)(2 * nb)) {
    prep_free(&p);
    return prs_fail(err, PRS_EINVAL, "%zu regressor rows for %d base parameters: too few samples", N, nb);
  }
  gsl_matrix *X = gsl_matrix_alloc(N, nb), *cov = gsl_matrix_alloc(nb, nb);
  gsl_vector *y = gsl_vector_alloc(N), *w = gsl_vector_alloc(N), *x = gsl_vector_alloc(nb), *r = gsl_vector_alloc(N);
  gsl_multifit_linear_workspace *ws = gsl_multifit_linear_alloc(N, nb);
  if (!X || !cov || !y || !w || !x || !r || !ws) {
    rc = prs_fail(err, PRS_ENOMEM, "out of memory for a %zu x %d regressor", N, nb);
    goto out;
  }
  rc = stack(m, c, b, &p, X->data, err);
  if (rc) goto out;
  for (int i = 0; i < 3; i++)
    for (size_t k = 0; k < R; k++) gsl_vector_set(y, i * R + k, p.tau[i][k]);
  double sig[3];
  int given = o->sigma[0] > 0 && o->sigma[1] > 0 && o->sigma[2] > 0;
  gsl_error_handler_t *old = gsl_set_error_handler_off();
  double chisq;
  for (int pass = given ? 1 : 0; pass < 2; pass++) {
    for (int i = 0; i < 3; i++) {
      double wi = pass == 0 ? 1.0 : 1.0 / ((given ? o->sigma[i] * o->sigma[i] * p.gain2 : sig[i] * sig[i]));
      if (pass == 1 && !(wi > 0 && isfinite(wi))) wi = 1; /* a perfect fit: any weight */
      for (size_t k = 0; k < R; k++) gsl_vector_set(w, i * R + k, wi);
    }
    int st = gsl_multifit_wlinear(X, w, y, x, cov, &chisq, ws);
    if (st) {
      gsl_set_error_handler(old);
      rc = prs_fail(err, PRS_ESINGULAR, "weighted least squares failed: %s", gsl_strerror(st));
      goto out;
    }
    gsl_multifit_linear_residuals(X, y, x, r);
    for (int i = 0; i < 3; i++) {
      double ss = 0;
      for (size_t k = 0; k < R; k++) ss += gsl_vector_get(r, i * R + k) * gsl_vector_get(r, i * R + k);
      sig[i] = sqrt(ss / ((double)R - nb / 3.0));
    }
  }
  gsl_set_error_handler(old);
  res->nb = nb;
  res->rows = R;
  res->periods = p.periods;
  res->harmonics = p.harmonics;
  res->periodic = p.periodic;
  for (int j = 0; j < nb; j++) {
    res->pib[j] = gsl_vector_get(x, j);
    res->sd[j] = sqrt(gsl_matrix_get(cov, j, j));
    for (int k = 0; k < nb; k++) res->cov[j * nb + k] = gsl_matrix_get(cov, j, k);
    int alone = 1;
    for (int q = 0; q < b->nd; q++) alone &= b->beta[j][q] == 0;
    res->physical[j] = alone;
  }
  for (int i = 0; i < 3; i++) {
    res->sigma[i] = given ? o->sigma[i] * sqrt(p.gain2) : sig[i];
    res->sigma_raw[i] = res->sigma[i] / sqrt(p.gain2);
    double *pred = malloc(R * sizeof *pred);
    if (!pred) {
      rc = prs_fail(err, PRS_ENOMEM, "out of memory");
      goto out;
    }
    for (size_t k = 0; k < R; k++) pred[k] = p.tau[i][k] - gsl_vector_get(r, i * R + k);
    prs_fit f;
    prs_fit_score(p.tau[i], pred, R, &f);
    res->fit[i] = f.fit;
    free(pred);
  }
  /* condition number of the weighted, column-scaled normal matrix: sqrt of its eigenvalue ratio */
  {
    double A[PRS_IDENT_NP * PRS_IDENT_NP], sv[PRS_IDENT_NP], dg[PRS_IDENT_NP];
    for (int j = 0; j < nb; j++) dg[j] = sqrt(gsl_matrix_get(cov, j, j));
    /* (X^T W X)^-1 scaled to a correlation-like matrix: same cond as the scaled X^T W X */
    for (int j = 0; j < nb; j++)
      for (int k = 0; k < nb; k++) A[j * nb + k] = gsl_matrix_get(cov, j, k) / (dg[j] * dg[k]);
    char msg[96];
    if (prs_la_svd(nb, nb, A, sv, msg, sizeof msg) == 0 && sv[nb - 1] > 0) res->cond = sqrt(sv[0] / sv[nb - 1]);
    else res->cond = INFINITY;
  }
out:
  gsl_matrix_free(X), gsl_matrix_free(cov);
  gsl_vector_free(y), gsl_vector_free(w), gsl_vector_free(x), gsl_vector_free(r);
  gsl_multifit_linear_free(ws);
  prep_free(&p);
  return rc;
}

prs_status prs_ident_predict(const prs_model *m, const prs_ident_cfg *c, const prs_ident_base *b, const double *pib,
                             const prs_ident_data *d, const prs_ident_opts *o, double *tau_pred[3],
                             double *tau_used[3], size_t *rows, prs_error *err) {
  prep p;
  prs_status rc = prepare(c, d, o, &p, err);
  if (rc) return rc;
  int nb = b->nb;
  double *X = malloc(3 * p.rows * nb * sizeof *X);
  if (!X) {
    prep_free(&p);
    return prs_fail(err, PRS_ENOMEM, "out of memory");
  }
  rc = stack(m, c, b, &p, X, err);
  if (!rc) {
    for (int i = 0; i < 3; i++)
      for (size_t k = 0; k < p.rows; k++) {
        double v = 0;
        const double *row = X + (i * p.rows + k) * nb;
        for (int j = 0; j < nb; j++) v += row[j] * pib[j];
        tau_pred[i][k] = v;
        tau_used[i][k] = p.tau[i][k];
      }
    *rows = p.rows;
  }
  free(X);
  prep_free(&p);
  return rc;
}
