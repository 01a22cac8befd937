/* lsq.c — the least-squares engine of prs_lsq.h over GSL.
 *
 * GSL does the hard parts (SVD, Levenberg-Marquardt with a trust region);
 * this file only sets up the reparameterisation theta = theta0 + S V_r z
 * that keeps the fit inside the identifiable subspace, and maps the
 * covariance back. GSL's default error handler aborts the process, so it is
 * switched off before any GSL call: errors come back as status codes. */
#include "prs_lsq.h"

#include <gsl/gsl_blas.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_multifit_nlinear.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void prs_lsq_opts_default(prs_lsq_opts *o) {
  memset(o, 0, sizeof *o);
  o->rank_tol = 1e-7;
  o->fd_step = 1e-4;
  o->max_iter = 100;
  o->xtol = 1e-10;
  o->gtol = 1e-10;
  o->ftol = 1e-12;
  o->dec_tol = 1e-12;
}

void prs_lsq_result_free(prs_lsq_result *res) {
  if (!res) return;
  free(res->cov);
  free(res->null);
  free(res->vr);
  free(res->zcov);
  res->cov = res->null = res->vr = res->zcov = NULL;
}

static double scale_of(const prs_lsq_problem *p, int j) { return p->scale ? p->scale[j] : 1.0; }

prs_status prs_lsq_jacobian(const prs_lsq_problem *p, const double *theta, const prs_lsq_opts *o, double *Js,
                            prs_error *err) {
  int n = p->n_par, m = p->n_res;
  prs_status rc;
  if (p->jacobian) {
    if ((rc = p->jacobian(p->ctx, theta, Js, err))) return rc;
    for (int i = 0; i < m; i++)
      for (int j = 0; j < n; j++) Js[(size_t)i * n + j] *= scale_of(p, j);
  } else {
    double *th = malloc(sizeof(double) * (size_t)n), *rp = malloc(sizeof(double) * (size_t)m),
           *rm = malloc(sizeof(double) * (size_t)m);
    if (!th || !rp || !rm) {
      free(th), free(rp), free(rm);
      return prs_error_set(err, PRS_DOM_SIM, PRS_ENOMEM, "out of memory for a %d x %d Jacobian", m, n);
    }
    memcpy(th, theta, sizeof(double) * (size_t)n);
    rc = PRS_OK;
    for (int j = 0; j < n && !rc; j++) {
      double h = o->fd_step * scale_of(p, j);
      th[j] = theta[j] + h;
      if ((rc = p->residual(p->ctx, th, rp, err))) break;
      th[j] = theta[j] - h;
      if ((rc = p->residual(p->ctx, th, rm, err))) break;
      th[j] = theta[j];
      for (int i = 0; i < m; i++) Js[(size_t)i * n + j] = (rp[i] - rm[i]) / (2 * h) * scale_of(p, j);
    }
    free(th), free(rp), free(rm);
    if (rc) return rc;
  }
  for (size_t k = 0; k < (size_t)m * n; k++)
    if (!isfinite(Js[k]))
      return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "the Jacobian has a non-finite entry (residual %zu, parameter %s)",
                           k / n + 1, p->names ? p->names[k % n] : "?");
  return PRS_OK;
}

prs_status prs_lsq_svd(const double *A, int m, int n, double *sv, prs_error *err) {
  gsl_set_error_handler_off();
  int rows = m >= n ? m : n;
  gsl_matrix *U = gsl_matrix_calloc((size_t)rows, (size_t)n);
  gsl_matrix *V = gsl_matrix_alloc((size_t)n, (size_t)n);
  gsl_vector *S = gsl_vector_alloc((size_t)n), *work = gsl_vector_alloc((size_t)n);
  if (!U || !V || !S || !work) {
    if (U) gsl_matrix_free(U);
    if (V) gsl_matrix_free(V);
    if (S) gsl_vector_free(S);
    if (work) gsl_vector_free(work);
    return prs_error_set(err, PRS_DOM_SIM, PRS_ENOMEM, "out of memory for a %d x %d SVD", m, n);
  }
  for (int i = 0; i < m; i++)
    for (int j = 0; j < n; j++) gsl_matrix_set(U, (size_t)i, (size_t)j, A[(size_t)i * n + j]);
  int g = gsl_linalg_SV_decomp(U, V, S, work);
  int k = m < n ? m : n;
  for (int i = 0; i < k; i++) sv[i] = gsl_vector_get(S, (size_t)i);
  gsl_matrix_free(U), gsl_matrix_free(V), gsl_vector_free(S), gsl_vector_free(work);
  if (g) return prs_error_set(err, PRS_DOM_SIM, PRS_ENOCONV, "SVD failed: %s", gsl_strerror(g));
  return PRS_OK;
}

/* ---- the fit over z ------------------------------------------------------ */

typedef struct {
  const prs_lsq_problem *p;
  const prs_lsq_opts *o;
  const double *theta0;
  const double *vr; /* r x n: rows are identifiable directions (scaled units) */
  int r;
  double *theta; /* n: workspace */
  double *Js;    /* m x n: workspace */
  prs_status rc;
  prs_error err;
} zctx;

static void theta_of(zctx *c, const double *z) {
  int n = c->p->n_par;
  for (int j = 0; j < n; j++) {
    double u = 0;
    for (int k = 0; k < c->r; k++) u += c->vr[(size_t)k * n + j] * z[k];
    c->theta[j] = c->theta0[j] + scale_of(c->p, j) * u;
  }
}

static int f_z(const gsl_vector *x, void *ud, gsl_vector *f) {
  zctx *c = ud;
  double z[PRS_LSQ_MAX_PAR];
  for (int k = 0; k < c->r; k++) z[k] = gsl_vector_get(x, (size_t)k);
  theta_of(c, z);
  prs_status rc = c->p->residual(c->p->ctx, c->theta, f->data, &c->err);
  if (rc) {
    c->rc = rc;
    return GSL_EBADFUNC;
  }
  for (int i = 0; i < c->p->n_res; i++)
    if (!isfinite(f->data[i])) {
      c->rc = prs_error_set(&c->err, PRS_DOM_SIM, PRS_EINVAL, "residual %d is not finite at the current estimate", i + 1);
      return GSL_EBADFUNC;
    }
  return GSL_SUCCESS;
}

static int df_z(const gsl_vector *x, void *ud, gsl_matrix *J) {
  zctx *c = ud;
  int n = c->p->n_par, m = c->p->n_res;
  double z[PRS_LSQ_MAX_PAR];
  for (int k = 0; k < c->r; k++) z[k] = gsl_vector_get(x, (size_t)k);
  theta_of(c, z);
  prs_status rc = prs_lsq_jacobian(c->p, c->theta, c->o, c->Js, &c->err);
  if (rc) {
    c->rc = rc;
    return GSL_EBADFUNC;
  }
  for (int i = 0; i < m; i++)
    for (int k = 0; k < c->r; k++) {
      double s = 0;
      for (int j = 0; j < n; j++) s += c->Js[(size_t)i * n + j] * c->vr[(size_t)k * n + j];
      gsl_matrix_set(J, (size_t)i, (size_t)k, s);
    }
  return GSL_SUCCESS;
}

static double half_sq(const double *r, int m) {
  double s = 0;
  for (int i = 0; i < m; i++) s += r[i] * r[i];
  return 0.5 * s;
}

/* The decrease of the cost a full Gauss-Newton step would still give,
 * 0.5 g^T (J^T J)^-1 g with g = J^T r, at the workspace's position. The
 * residuals are in units of their sigmas, so this is a statistical measure:
 * a decrease of d means the estimate is sqrt(2 d) standard deviations (in
 * the metric of the covariance) from the local minimum. Rounding makes
 * GSL's step and gradient tests unreachable along weakly identified
 * directions; this test is not. INFINITY when J^T J is not positive
 * definite. */
static double gn_decrease(gsl_multifit_nlinear_workspace *w, int r) {
  gsl_matrix *J = gsl_multifit_nlinear_jac(w);
  gsl_vector *f = gsl_multifit_nlinear_residual(w);
  gsl_matrix *A = gsl_matrix_alloc((size_t)r, (size_t)r);
  gsl_vector *gv = gsl_vector_alloc((size_t)r), *x = gsl_vector_alloc((size_t)r);
  double dec = INFINITY;
  if (A && gv && x) {
    gsl_blas_dgemm(CblasTrans, CblasNoTrans, 1.0, J, J, 0.0, A);
    gsl_blas_dgemv(CblasTrans, 1.0, J, f, 0.0, gv);
    if (!gsl_linalg_cholesky_decomp1(A) && !gsl_linalg_cholesky_solve(A, gv, x)) {
      double d;
      gsl_blas_ddot(gv, x, &d);
      dec = 0.5 * d;
    }
  }
  if (A) gsl_matrix_free(A);
  if (gv) gsl_vector_free(gv);
  if (x) gsl_vector_free(x);
  return dec;
}

prs_status prs_lsq_solve(const prs_lsq_problem *p, const double *theta0, const prs_lsq_opts *o_in, prs_lsq_result *res,
                         prs_error *err) {
  memset(res, 0, sizeof *res);
  prs_lsq_opts od;
  if (!o_in) prs_lsq_opts_default(&od);
  const prs_lsq_opts *o = o_in ? o_in : &od;
  int n = p->n_par, m = p->n_res;
  if (n < 1 || n > PRS_LSQ_MAX_PAR)
    return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "%d parameters (1..%d)", n, PRS_LSQ_MAX_PAR);
  if (m < 1 || m > PRS_LSQ_MAX_RES)
    return prs_error_set(err, PRS_DOM_SIM, PRS_ELIMIT, "%d residuals (1..%d)", m, PRS_LSQ_MAX_RES);
  for (int j = 0; j < n; j++) {
    if (!isfinite(theta0[j]))
      return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "initial %s = %g is not finite", p->names ? p->names[j] : "value",
                           theta0[j]);
    if (!(scale_of(p, j) > 0) || !isfinite(scale_of(p, j)))
      return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "scale of %s = %g must be > 0", p->names ? p->names[j] : "?",
                           scale_of(p, j));
  }
  if (!(o->rank_tol > 0 && o->rank_tol < 1) || !(o->fd_step > 0) || o->max_iter < 1 || o->max_iter > 100000)
    return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "bad options: rank_tol %g (0..1), fd_step %g (> 0), max_iter %d (1..100000)",
                         o->rank_tol, o->fd_step, o->max_iter);
  gsl_set_error_handler_off();
  res->n_par = n;
  memcpy(res->theta, theta0, sizeof(double) * (size_t)n);

  prs_status rc = PRS_OK;
  double *Js = malloc(sizeof(double) * (size_t)m * n), *r0 = malloc(sizeof(double) * (size_t)m);
  double *theta = malloc(sizeof(double) * (size_t)n);
  int rows = m >= n ? m : n;
  gsl_matrix *U = gsl_matrix_calloc((size_t)rows, (size_t)n), *V = gsl_matrix_alloc((size_t)n, (size_t)n);
  gsl_vector *S = gsl_vector_alloc((size_t)n), *work = gsl_vector_alloc((size_t)n);
  res->cov = calloc((size_t)n * n, sizeof(double));
  res->vr = calloc((size_t)n * n, sizeof(double));
  res->null = calloc((size_t)n * n, sizeof(double));
  res->zcov = calloc((size_t)n * n, sizeof(double));
  gsl_multifit_nlinear_workspace *w = NULL;
  if (!Js || !r0 || !theta || !U || !V || !S || !work || !res->cov || !res->vr || !res->null || !res->zcov) {
    rc = prs_error_set(err, PRS_DOM_SIM, PRS_ENOMEM, "out of memory for %d residuals x %d parameters", m, n);
    goto out;
  }
  if ((rc = p->residual(p->ctx, theta0, r0, err))) goto out;
  res->cost0 = half_sq(r0, m);
  if (!isfinite(res->cost0)) {
    rc = prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "the residuals at the initial values are not finite");
    goto out;
  }
  if ((rc = prs_lsq_jacobian(p, theta0, o, Js, err))) goto out;
  for (int i = 0; i < m; i++)
    for (int j = 0; j < n; j++) gsl_matrix_set(U, (size_t)i, (size_t)j, Js[(size_t)i * n + j]);
  int g = gsl_linalg_SV_decomp(U, V, S, work);
  if (g) {
    rc = prs_error_set(err, PRS_DOM_SIM, PRS_ENOCONV, "SVD of the identification Jacobian failed: %s", gsl_strerror(g));
    goto out;
  }
  double smax = gsl_vector_get(S, 0);
  int r = 0;
  for (int j = 0; j < n; j++) {
    res->sv[j] = gsl_vector_get(S, (size_t)j);
    if (smax > 0 && res->sv[j] > o->rank_tol * smax) r++;
  }
  res->rank = r;
  res->cond = r ? smax / res->sv[r - 1] : INFINITY;
  for (int k = 0; k < n; k++)
    for (int j = 0; j < n; j++) {
      double v = gsl_matrix_get(V, (size_t)j, (size_t)k);
      if (k < r) res->vr[(size_t)k * n + j] = v;
      else res->null[(size_t)(k - r) * n + j] = v;
    }
  /* sign convention: the largest component of each direction positive, so
   * reports and tests do not depend on the SVD's arbitrary signs */
  for (int k = 0; k < n; k++) {
    double *d = k < r ? res->vr + (size_t)k * n : res->null + (size_t)(k - r) * n;
    int jm = 0;
    for (int j = 1; j < n; j++)
      if (fabs(d[j]) > fabs(d[jm])) jm = j;
    if (d[jm] < 0)
      for (int j = 0; j < n; j++) d[j] = -d[j];
  }
  if (r == 0) {
    res->cost = res->cost0;
    res->converged = 1;
    goto out;
  }

  zctx c = {.p = p, .o = o, .theta0 = theta0, .vr = res->vr, .r = r, .theta = theta, .Js = Js};
  gsl_multifit_nlinear_fdf fdf = {.f = f_z, .df = df_z, .fvv = NULL, .n = (size_t)m, .p = (size_t)r, .params = &c};
  gsl_multifit_nlinear_parameters par = gsl_multifit_nlinear_default_parameters();
  /* geodesic acceleration first (fvv by GSL's finite differences, one
   * residual per iteration): with weakly identifiable directions the plain
   * LM step crawls along a curved valley (pz-only kinematic data: 326
   * iterations, with acceleration 24, same minimum). Its step test can
   * refuse every step far from the minimum (GSL_ENOPROG); then the fit goes
   * on from there with plain LM steps. */
  par.trs = gsl_multifit_nlinear_trs_lmaccel;
  par.scale = gsl_multifit_nlinear_scale_more;
  par.solver = gsl_multifit_nlinear_solver_qr;
  gsl_vector *zs = gsl_vector_calloc((size_t)r);
  if (!zs) {
    rc = prs_error_set(err, PRS_DOM_SIM, PRS_ENOMEM, "out of memory for the Levenberg-Marquardt workspace");
    goto out;
  }
  /* Start from the Gauss-Newton step of the linearised problem, -S^-1 U^T
   * r0 (the SVD is at hand), when it lowers the cost: the trust region
   * starts small (0.3 in GSL's scaled norm) and would take ~20 iterations
   * to grow to a step the nearly linear problem takes at once. */
  {
    double z1[PRS_LSQ_MAX_PAR], *r1 = malloc(sizeof(double) * (size_t)m);
    for (int k = 0; k < r && r1; k++) {
      double ur = 0;
      for (int i = 0; i < m; i++) ur += gsl_matrix_get(U, (size_t)i, (size_t)k) * r0[i];
      z1[k] = -ur / res->sv[k];
    }
    prs_error e1;
    if (r1) {
      theta_of(&c, z1);
      int ok = p->residual(p->ctx, theta, r1, &e1) == PRS_OK;
      double c1 = ok ? half_sq(r1, m) : INFINITY;
      if (isfinite(c1) && c1 < res->cost0)
        for (int k = 0; k < r; k++) gsl_vector_set(zs, (size_t)k, z1[k]);
    }
    free(r1);
  }
  int info = 0, plain = 0;
  double dec = INFINITY;
  res->iters = 0;
  for (;;) {
    w = gsl_multifit_nlinear_alloc(gsl_multifit_nlinear_trust, &par, (size_t)m, (size_t)r);
    if (!w) {
      gsl_vector_free(zs);
      rc = prs_error_set(err, PRS_DOM_SIM, PRS_ENOMEM, "out of memory for the Levenberg-Marquardt workspace");
      goto out;
    }
    g = gsl_multifit_nlinear_init(zs, &fdf, w);
    if (g) {
      gsl_vector_free(zs);
      rc = c.rc ? c.rc : prs_error_set(err, PRS_DOM_SIM, PRS_ENOCONV, "Levenberg-Marquardt start: %s", gsl_strerror(g));
      if (c.rc && err) *err = c.err;
      goto out;
    }
    int stalled = 0;
    for (; res->iters < o->max_iter; res->iters++) {
      if (o->cancel && o->cancel(o->cancel_ud)) {
        gsl_vector_free(zs);
        rc = prs_error_set(err, PRS_DOM_SIM, PRS_EINTR, "interrupted after %d iterations", res->iters);
        goto out;
      }
      g = gsl_multifit_nlinear_iterate(w);
      if (c.rc) {
        gsl_vector_free(zs);
        rc = c.rc;
        if (err) *err = c.err;
        goto out;
      }
      if (g && g != GSL_ENOPROG) {
        gsl_vector_free(zs);
        rc = prs_error_set(err, PRS_DOM_SIM, PRS_ENOCONV, "Levenberg-Marquardt iteration %d: %s", res->iters + 1,
                           gsl_strerror(g));
        goto out;
      }
      dec = gn_decrease(w, r);
      /* stopped: a Gauss-Newton step gains nothing; GSL's tests pass; or no
       * step is accepted although one would gain < 1e6 dec_tol (1.4e-3
       * standard deviations: the minimum within rounding) */
      if (dec < o->dec_tol || (!g && gsl_multifit_nlinear_test(o->xtol, o->gtol, o->ftol, &info, w) == GSL_SUCCESS) ||
          (g == GSL_ENOPROG && dec < 1e6 * o->dec_tol)) {
        res->converged = 1;
        res->iters++;
        break;
      }
      if (g == GSL_ENOPROG) {
        stalled = 1;
        res->iters++;
        break;
      }
    }
    if (res->converged || !stalled || plain) break;
    /* the accelerated steps stalled away from the minimum: plain LM from here */
    gsl_vector_memcpy(zs, gsl_multifit_nlinear_position(w));
    gsl_multifit_nlinear_free(w);
    w = NULL;
    par.trs = gsl_multifit_nlinear_trs_lm;
    plain = 1;
  }
  gsl_vector_free(zs);
  if (!res->converged) {
    rc = prs_error_set(err, PRS_DOM_SIM, PRS_ENOCONV,
                       "Levenberg-Marquardt did not converge in %d iterations (cost %.6g, a Gauss-Newton step would "
                       "lower it by %.3g more)",
                       res->iters, 0.5 * pow(gsl_blas_dnrm2(gsl_multifit_nlinear_residual(w)), 2), dec);
    goto out;
  }
  {
    gsl_vector *zx = gsl_multifit_nlinear_position(w);
    for (int k = 0; k < r; k++) res->z[k] = gsl_vector_get(zx, (size_t)k);
    theta_of(&c, res->z);
    memcpy(res->theta, theta, sizeof(double) * (size_t)n);
    res->cost = 0.5 * pow(gsl_blas_dnrm2(gsl_multifit_nlinear_residual(w)), 2);
    gsl_matrix *Jz = gsl_multifit_nlinear_jac(w);
    gsl_matrix *C = gsl_matrix_alloc((size_t)r, (size_t)r);
    if (!C) {
      rc = prs_error_set(err, PRS_DOM_SIM, PRS_ENOMEM, "out of memory for the covariance");
      goto out;
    }
    g = gsl_multifit_nlinear_covar(Jz, 0.0, C);
    if (g) {
      gsl_matrix_free(C);
      rc = prs_error_set(err, PRS_DOM_SIM, PRS_ESINGULAR, "covariance: %s", gsl_strerror(g));
      goto out;
    }
    for (int a = 0; a < r; a++)
      for (int b = 0; b < r; b++) res->zcov[(size_t)a * r + b] = gsl_matrix_get(C, (size_t)a, (size_t)b);
    /* cov(theta) = S V_r C V_r^T S */
    for (int i = 0; i < n; i++)
      for (int j = 0; j < n; j++) {
        double s = 0;
        for (int a = 0; a < r; a++)
          for (int b = 0; b < r; b++)
            s += res->vr[(size_t)a * n + i] * gsl_matrix_get(C, (size_t)a, (size_t)b) * res->vr[(size_t)b * n + j];
        res->cov[(size_t)i * n + j] = s * scale_of(p, i) * scale_of(p, j);
      }
    for (int j = 0; j < n; j++) res->std[j] = sqrt(fmax(0, res->cov[(size_t)j * n + j]));
    gsl_matrix_free(C);
  }
out:
  if (w) gsl_multifit_nlinear_free(w);
  free(Js), free(r0), free(theta);
  if (U) gsl_matrix_free(U);
  if (V) gsl_matrix_free(V);
  if (S) gsl_vector_free(S);
  if (work) gsl_vector_free(work);
  return rc;
}

/* The null space's SVD basis is any rotation of it: with several
 * combinations each vector mixes them all. For words, a sparse basis of the
 * same space is clearer: Gauss-Jordan elimination with full pivoting (each
 * vector is 1 on its own pivot parameter and 0 on the others' pivots), so
 * that combinations with disjoint parameters come out separately. Each is
 * then normalised, largest component positive. */
static void sparse_basis(const double *null, int k, int n, double *B) {
  memcpy(B, null, sizeof(double) * (size_t)k * n);
  char *used = calloc((size_t)n, 1);
  if (!used) return;
  for (int r = 0; r < k; r++) {
    int pr = r, pc = -1;
    double best = 0;
    for (int i = r; i < k; i++)
      for (int j = 0; j < n; j++)
        if (!used[j] && fabs(B[(size_t)i * n + j]) > best) best = fabs(B[(size_t)i * n + j]), pr = i, pc = j;
    if (pc < 0 || best < 1e-12) break;
    used[pc] = 1;
    for (int j = 0; j < n; j++) {
      double t = B[(size_t)r * n + j];
      B[(size_t)r * n + j] = B[(size_t)pr * n + j], B[(size_t)pr * n + j] = t;
    }
    double pv = B[(size_t)r * n + pc];
    for (int j = 0; j < n; j++) B[(size_t)r * n + j] /= pv;
    for (int i = 0; i < k; i++) {
      if (i == r) continue;
      double f = B[(size_t)i * n + pc];
      for (int j = 0; j < n; j++) B[(size_t)i * n + j] -= f * B[(size_t)r * n + j];
    }
  }
  free(used);
  /* a stable order: by the first parameter each holds (an insertion sort
   * of k rows; the SVD's order follows rounding) */
  double *row = malloc(sizeof(double) * (size_t)n);
  for (int r = 1; r < k && row; r++) {
    memcpy(row, B + (size_t)r * n, sizeof(double) * (size_t)n);
    int f = 0, q = r;
    while (f < n && fabs(row[f]) < 1e-9) f++;
    for (; q > 0; q--) {
      const double *prev = B + (size_t)(q - 1) * n;
      int g = 0;
      while (g < n && fabs(prev[g]) < 1e-9) g++;
      if (g <= f) break;
      memcpy(B + (size_t)q * n, prev, sizeof(double) * (size_t)n);
    }
    memcpy(B + (size_t)q * n, row, sizeof(double) * (size_t)n);
  }
  free(row);
  for (int r = 0; r < k; r++) {
    double *d = B + (size_t)r * n, nn = 0;
    int jm = 0;
    for (int j = 0; j < n; j++) {
      nn += d[j] * d[j];
      if (fabs(d[j]) > fabs(d[jm])) jm = j;
    }
    double f = (d[jm] < 0 ? -1 : 1) / sqrt(nn);
    for (int j = 0; j < n; j++) d[j] = fabs(d[j] * f) < 1e-12 ? 0 : d[j] * f;
  }
}

int prs_lsq_describe_null(const prs_lsq_problem *p, const prs_lsq_result *res, char *buf, size_t cap) {
  int n = res->n_par, k = n - res->rank;
  size_t len = 0;
  if (cap) buf[0] = 0;
  double *B = k > 0 && res->null ? malloc(sizeof(double) * (size_t)k * n) : NULL;
  if (B) sparse_basis(res->null, k, n, B);
  for (int c = 0; c < k && res->null; c++) {
    const double *d = (B ? B : res->null) + (size_t)c * n;
    char names[512] = "", comb[512] = "";
    size_t nl = 0, cl = 0;
    int cnt = 0, total = 0;
    for (int j = 0; j < n; j++)
      if (fabs(d[j]) >= 0.1) total++;
    for (int j = 0; j < n; j++) {
      if (fabs(d[j]) < 0.1) continue;
      char def[16];
      snprintf(def, sizeof def, "p%d", j + 1);
      const char *nm = p->names ? p->names[j] : def;
      cnt++;
      const char *sep = cnt == 1 ? "" : cnt == total ? " and " : ", ";
      if (nl < sizeof names) nl += (size_t)snprintf(names + nl, sizeof names - nl, "%s%s", sep, nm);
      if (cl < sizeof comb) cl += (size_t)snprintf(comb + cl, sizeof comb - cl, "%s%+.2f %s", cnt == 1 ? "" : " ", d[j], nm);
    }
    const char *verb = total == 1 ? "does not change any measured value" : "cannot be told apart";
    if (len < cap)
      len += (size_t)snprintf(buf + len, cap - len, "%s %s (%s)\n", names, verb, comb);
  }
  free(B);
  return k;
}
