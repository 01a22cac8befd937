/* friction.c — the friction curve of each axis from constant-velocity
 * moves: on the samples where the motor accelerates by less than
 * accel_tol, the torque left after the manipulator's static and velocity
 * forces (prs_inverse_dynamics at sdd = 0, through the regressor with the
 * model's parameters) is the friction (+ offset), fitted per axis by GSL's
 * linear least squares:
 *     tau_f = fc sign(w) + c w + tau0                  (Coulomb + viscous)
 *     tau_f += fs exp(-(w/vs)^2) sign(w)               (Stribeck, vs by a
 *                                                       scan, then Brent)
 * The velocities are central differences over +-10 ms (see below). */
#include "prs_ident.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_min.h>
#include <gsl/gsl_multifit.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static int fit(const double *w, const double *tf, size_t n, double vs, int nc, double *x, double *sd, double *chi) {
  gsl_matrix *X = gsl_matrix_alloc(n, nc), *cov = gsl_matrix_alloc(nc, nc);
  gsl_vector *y = gsl_vector_alloc(n), *b = gsl_vector_alloc(nc);
  gsl_multifit_linear_workspace *ws = gsl_multifit_linear_alloc(n, nc);
  int rc = -1;
  if (X && cov && y && b && ws) {
    for (size_t k = 0; k < n; k++) {
      double sg = w[k] > 0 ? 1 : -1;
      gsl_matrix_set(X, k, 0, sg);
      gsl_matrix_set(X, k, 1, w[k]);
      gsl_matrix_set(X, k, 2, 1);
      if (nc > 3) gsl_matrix_set(X, k, 3, sg * exp(-(w[k] / vs) * (w[k] / vs)));
      gsl_vector_set(y, k, tf[k]);
    }
    if (gsl_multifit_linear(X, y, b, cov, chi, ws) == 0) {
      /* GSL's cov is already scaled by the residual variance */
      for (int j = 0; j < nc; j++) x[j] = gsl_vector_get(b, j), sd[j] = sqrt(gsl_matrix_get(cov, j, j));
      rc = 0;
    }
  }
  gsl_matrix_free(X), gsl_matrix_free(cov), gsl_vector_free(y), gsl_vector_free(b), gsl_multifit_linear_free(ws);
  return rc;
}

enum { NGRID = 12 };

typedef struct {
  const double *w, *tf;
  size_t n;
} stribeck_fn;

/* chi^2 of the Stribeck fit at vs = exp(lv) */
static double stribeck_chi(double lv, void *ud) {
  const stribeck_fn *f = ud;
  double x[4], sd[4], chi;
  return fit(f->w, f->tf, f->n, exp(lv), 4, x, sd, &chi) ? INFINITY : chi;
}

/* the vs of least chi^2 in exp(lo..hi), from the grid's best exp(mid) */
static double refine_vs(stribeck_fn *f, double lo, double mid, double hi, double chi_mid) {
  gsl_function F = {stribeck_chi, f};
  double flo = stribeck_chi(lo, f), fhi = stribeck_chi(hi, f);
  /* Brent needs f(mid) below both ends; at the grid's edge it is not */
  if (!(chi_mid < flo && chi_mid < fhi)) return exp(mid);
  gsl_min_fminimizer *s = gsl_min_fminimizer_alloc(gsl_min_fminimizer_brent);
  if (!s) return exp(mid);
  gsl_error_handler_t *old = gsl_set_error_handler_off();
  double best = mid;
  if (gsl_min_fminimizer_set_with_values(s, &F, mid, chi_mid, lo, flo, hi, fhi) == GSL_SUCCESS) {
    for (int it = 0; it < 60; it++) {
      if (gsl_min_fminimizer_iterate(s) != GSL_SUCCESS) break;
      best = gsl_min_fminimizer_x_minimum(s);
      if (gsl_min_test_interval(gsl_min_fminimizer_x_lower(s), gsl_min_fminimizer_x_upper(s), 1e-6, 0) == GSL_SUCCESS)
        break;
    }
  }
  gsl_set_error_handler(old);
  gsl_min_fminimizer_free(s);
  return exp(best);
}

prs_status prs_ident_friction(const prs_model *m, const prs_ident_cfg *c, const prs_ident_data *d, double accel_tol,
                              int stribeck, prs_ident_friction_result *r, prs_error *err) {
  memset(r, 0, sizeof *r);
  r->stribeck = stribeck;
  size_t n = d->n;
  if (n < 64) return prs_fail(err, PRS_EINVAL, "%zu samples: at least 64 are needed", n);
  double dt = (d->t[n - 1] - d->t[0]) / (double)(n - 1);
  /* Velocity and acceleration as central differences over +-W samples
   * (W = 10 ms): an encoder's quantisation q makes a one-sample second
   * difference q / dt^2 (~1500 rad/s^2 at 0.5 ms), which drowned the ramps
   * and let accelerating samples in; over 10 ms it is 2e-3 of that. A
   * sample is on a plateau when |a| <= tol there and everywhere within
   * +-2W, so that no difference straddles a ramp. */
  double Wd = floor(0.01 / dt + 0.5);
  if (!(Wd * 8 + 8 <= (double)n))
    return prs_fail(err, PRS_EINVAL,
                    "%zu samples at dt = %g s: at least %.6g are needed (the plateaus are judged over +-20 ms)", n, dt,
                    fmax(Wd, 1) * 8 + 8);
  size_t W = Wd < 1 ? 1 : (size_t)Wd;
  double *buf = malloc(9 * n * sizeof(double));
  size_t *bad = malloc((n + 1) * sizeof *bad);
  unsigned char *good = malloc(3 * n);
  if (!buf || !bad || !good) {
    free(buf), free(bad), free(good);
    return prs_fail(err, PRS_ENOMEM, "out of memory for %zu samples", n);
  }
  double *v[3], *F[3], *acc = buf + 3 * n, *w = buf + 7 * n, *tf = buf + 8 * n;
  for (int i = 0; i < 3; i++) {
    v[i] = buf + i * n;
    F[i] = buf + (4 + i) * n;
    for (size_t k = 0; k < n; k++)
      v[i][k] = k >= W && k + W < n ? (d->th[i][k + W] - d->th[i][k - W]) / (2 * W * dt) : NAN;
  }
  prs_status rc = PRS_OK;
  size_t lo = 2 * W, hi = n - 2 * W; /* where v and a are defined */
  /* the plateau samples of each axis */
  for (int i = 0; i < 3; i++) {
    unsigned char *g = good + (size_t)i * n;
    double amax = 0;
    for (size_t k = lo; k < hi; k++) {
      acc[k] = (v[i][k + W] - v[i][k - W]) / (2 * W * dt);
      amax = fmax(amax, fabs(acc[k]));
    }
    double tol = accel_tol > 0 ? accel_tol : 0.02 * amax, vmax = 0;
    for (size_t k = lo; k < hi; k++) vmax = fmax(vmax, fabs(v[i][k]));
    /* a hold between moves creeps at mrad/s inside the Coulomb band, where
     * sign(w) is not the law (regularisation, stiction): only velocities
     * above 5 % of the fastest plateau's are friction at constant velocity */
    double vmin = fmax(1e-3, 0.05 * vmax);
    bad[0] = 0; /* bad[k]: samples before k above tol (or undefined) */
    for (size_t k = 0; k < n; k++) bad[k + 1] = bad[k] + !(k >= lo && k < hi && fabs(acc[k]) <= tol);
    memset(g, 0, n);
    for (size_t k = lo + 2 * W; k + 2 * W < hi; k++) g[k] = bad[k + 2 * W + 1] == bad[k - 2 * W] && fabs(v[i][k]) > vmin;
  }
  /* the model's static and velocity forces, once per sample any axis uses */
  prs_state st;
  memset(&st, 0, sizeof st);
  for (size_t k = lo; k < hi && !rc; k++) {
    if (!(good[k] | good[n + k] | good[2 * n + k])) continue;
    double s[3], sd[3], z[3] = {0, 0, 0}, f[3];
    for (int a = 0; a < 3; a++) {
      s[a] = d->th[a][k] / c->iR[a];
      sd[a] = v[a][k] / c->iR[a];
    }
    if ((rc = prs_state_update(m, &st, s, sd, NULL, err))) {
      prs_error_wrap(err, "sample %zu: ", k + 1);
      break;
    }
    prs_inverse_dynamics(m, &st, z, NULL, f, NULL);
    for (int a = 0; a < 3; a++) F[a][k] = f[a];
  }
  for (int i = 0; i < 3 && !rc; i++) {
    const unsigned char *g = good + (size_t)i * n;
    size_t u = 0;
    int seg = 0, in = 0;
    for (size_t k = lo; k < hi; k++) {
      if (g[k] && !in) seg++;
      in = g[k];
      if (!g[k]) continue;
      w[u] = v[i][k];
      tf[u] = d->tau[i][k] - F[i][k] / c->iR[i];
      u++;
    }
    r->plateaus[i] = seg;
    int pos = 0, neg = 0;
    for (size_t k = 0; k < u; k++) pos += w[k] > 0, neg += w[k] < 0;
    if (u < 8 || !pos || !neg) {
      rc = prs_fail(err, PRS_EINVAL,
                    "axis %d: %zu constant-velocity samples (%d positive, %d negative): moves at constant velocity in "
                    "both directions are needed",
                    i + 1, u, pos, neg);
      break;
    }
    double x[4], sdv[4], chi, best = INFINITY;
    if (!stribeck) {
      if (fit(w, tf, u, 1, 3, x, sdv, &chi)) {
        rc = prs_fail(err, PRS_ESINGULAR, "axis %d: the friction fit failed", i + 1);
        break;
      }
      r->fc[i] = x[0], r->c[i] = x[1], r->sd_fc[i] = sdv[0], r->sd_c[i] = sdv[1];
    } else {
      double wmax = 0;
      for (size_t k = 0; k < u; k++) wmax = fmax(wmax, fabs(w[k]));
      /* chi^2 is linear least squares for a fixed vs: scan log(vs) on a
       * grid, then refine it between the best point's neighbours with
       * GSL's Brent minimiser (the grid's step, a factor 1.5, left fc 14 %
       * off on a simulated machine) */
      int qb = -1;
      for (int q = 0; q < NGRID; q++) {
        double vs = wmax * pow(10, -2 + 2.0 * q / (NGRID - 1));
        if (fit(w, tf, u, vs, 4, x, sdv, &chi) == 0 && chi < best) best = chi, qb = q;
      }
      if (qb >= 0) {
        double lv = log(wmax) + log(10) * (-2 + 2.0 * qb / (NGRID - 1)), step = log(10) * 2.0 / (NGRID - 1);
        stribeck_fn sf = {w, tf, u};
        double v_best = refine_vs(&sf, lv - step, lv, lv + step, best);
        if (fit(w, tf, u, v_best, 4, x, sdv, &chi) == 0) {
          best = chi;
          r->fc[i] = x[0], r->c[i] = x[1], r->fs[i] = x[3], r->vs[i] = v_best, r->sd_fc[i] = sdv[0], r->sd_c[i] = sdv[1];
        } else best = INFINITY;
      }
      if (!isfinite(best)) {
        rc = prs_fail(err, PRS_ESINGULAR, "axis %d: the Stribeck fit failed", i + 1);
        break;
      }
    }
  }
  free(buf);
  free(bad);
  free(good);
  return rc;
}
