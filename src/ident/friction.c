/* friction.c — the friction curve of each axis from constant-velocity
 * moves: on the samples where the motor accelerates by less than
 * accel_tol, the torque left after the manipulator's static and velocity
 * forces (prs_inverse_dynamics at sdd = 0, through the regressor with the
 * model's parameters) is the friction (+ offset), fitted per axis by GSL's
 * linear least squares:
 *     tau_f = fc sign(w) + c w + tau0                  (Coulomb + viscous)
 *     tau_f += fs exp(-(w/vs)^2) sign(w)               (Stribeck, vs fixed
 *                                                       by a scan of 12 values)
 * The velocities come from the same zero-phase differentiation as dynamic.c
 * (smoothing, central differences). */
#include "prs_ident.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_multifit.h>
#include <gsl/gsl_filter.h>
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

prs_status prs_ident_friction(const prs_model *m, const prs_ident_cfg *c, const prs_ident_data *d, double accel_tol,
                              int stribeck, prs_ident_friction_result *r, prs_error *err) {
  memset(r, 0, sizeof *r);
  r->stribeck = stribeck;
  size_t n = d->n;
  if (n < 64) return prs_fail(err, PRS_EINVAL, "%zu samples: at least 64 are needed", n);
  double dt = (d->t[n - 1] - d->t[0]) / (double)(n - 1);
  size_t K = 15, half = K / 2 + 1;
  double *buf = malloc(6 * n * sizeof(double));
  gsl_filter_gaussian_workspace *gw = gsl_filter_gaussian_alloc(K);
  if (!buf || !gw) {
    free(buf), gsl_filter_gaussian_free(gw);
    return prs_fail(err, PRS_ENOMEM, "out of memory for %zu samples", n);
  }
  double *sm[3], *w = buf + 3 * n, *tf = buf + 4 * n, *acc = buf + 5 * n;
  for (int i = 0; i < 3; i++) {
    sm[i] = buf + i * n;
    gsl_vector_const_view xv = gsl_vector_const_view_array(d->th[i], n);
    gsl_vector_view yv = gsl_vector_view_array(sm[i], n);
    gsl_filter_gaussian(GSL_FILTER_END_PADVALUE, 2.5, 0, &xv.vector, &yv.vector, gw);
  }
  gsl_filter_gaussian_free(gw);
  prs_status rc = PRS_OK;
  prs_state st;
  memset(&st, 0, sizeof st);
  for (int i = 0; i < 3 && !rc; i++) {
    double amax = 0;
    for (size_t k = half; k + half < n; k++) {
      acc[k] = (sm[i][k + 1] - 2 * sm[i][k] + sm[i][k - 1]) / (dt * dt);
      amax = fmax(amax, fabs(acc[k]));
    }
    double tol = accel_tol > 0 ? accel_tol : 0.02 * amax;
    size_t u = 0;
    int seg = 0, in = 0;
    for (size_t k = half; k + half < n; k++) {
      double wk = (sm[i][k + 1] - sm[i][k - 1]) / (2 * dt);
      int ok = fabs(acc[k]) <= tol && fabs(wk) > 1e-3;
      if (ok && !in) seg++;
      in = ok;
      if (!ok) continue;
      double s[3], sd[3], z[3] = {0, 0, 0};
      for (int a = 0; a < 3; a++) {
        s[a] = sm[a][k] / c->iR[a];
        sd[a] = (sm[a][k + 1] - sm[a][k - 1]) / (2 * dt) / c->iR[a];
      }
      if ((rc = prs_state_update(m, &st, s, sd, NULL, err))) {
        prs_error_wrap(err, "sample %zu: ", k + 1);
        break;
      }
      double F[3];
      prs_inverse_dynamics(m, &st, z, NULL, F, NULL);
      w[u] = wk;
      tf[u] = d->tau[i][k] - F[i] / c->iR[i];
      u++;
    }
    if (rc) break;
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
      for (int q = 0; q < 12; q++) {
        double vs = wmax * pow(10, -2 + 2.0 * q / 11);
        if (fit(w, tf, u, vs, 4, x, sdv, &chi) == 0 && chi < best) {
          best = chi;
          r->fc[i] = x[0], r->c[i] = x[1], r->fs[i] = x[3], r->vs[i] = vs, r->sd_fc[i] = sdv[0], r->sd_c[i] = sdv[1];
        }
      }
      if (!isfinite(best)) {
        rc = prs_fail(err, PRS_ESINGULAR, "axis %d: the Stribeck fit failed", i + 1);
        break;
      }
    }
  }
  free(buf);
  return rc;
}
