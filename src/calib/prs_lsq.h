/* prs_lsq.h — weighted nonlinear least squares with an identifiability
 * analysis: the estimation engine under kinematic calibration (and any other
 * fit of a model to measurements).
 *
 * A problem is n_par parameters theta and n_res residuals r(theta), already
 * divided by each measurement's standard deviation, so that at the truth r
 * is a vector of unit-variance noise. The engine:
 *
 *   1. scales the parameters (theta = theta0 + diag(scale) u), so that one
 *      unit of u is a typical error of that parameter;
 *   2. takes the SVD of the scaled Jacobian at theta0 and splits u into the
 *      combinations the measurements determine (singular values above
 *      rank_tol * sigma_max) and those they cannot (the null space): the
 *      latter are reported, with the parameters they mix, and held at their
 *      nominal value — only identifiable combinations are estimated;
 *   3. runs Levenberg-Marquardt (GSL's gsl_multifit_nlinear, trust region
 *      with LM steps with geodesic acceleration, plain LM steps if those
 *      stall, More scaling, QR solver) over the identifiable coordinates z
 *      (u = V_r z), until a Gauss-Newton step would gain nothing
 *      statistically (dec_tol) or GSL's own tests pass;
 *   4. returns the covariance of theta from (J_z^T J_z)^-1 mapped back,
 *      standard deviations, correlations, the residual norms before and
 *      after, and the covariance of z itself (the identifiable
 *      combinations are the natural unit for an honesty check: with the
 *      noise model right, (z_hat - z_true)/sigma_z is standard normal).
 *
 * The Jacobian is the caller's (analytic) or, when jacobian is NULL,
 * central differences of the residuals with step fd_step * scale_j.
 * Nothing here knows about manipulators. */
#ifndef PRS_LSQ_H
#define PRS_LSQ_H

#include <stddef.h>

#include "prs_error.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
  int n_par, n_res;
  /* r = residual(theta): n_res values, each divided by its sigma. Return
   * PRS_OK or a status with err filled (the fit stops with it). */
  prs_status (*residual)(void *ctx, const double *theta, double *r, prs_error *err);
  /* J = dr/dtheta, n_res x n_par row-major; NULL: central differences. */
  prs_status (*jacobian)(void *ctx, const double *theta, double *J, prs_error *err);
  void *ctx;
  const double *scale;       /* n_par typical sizes (> 0); NULL: all 1 */
  const char *const *names;  /* n_par names for the report; NULL: "p1".. */
} prs_lsq_problem;

typedef struct {
  double rank_tol;  /* relative singular-value threshold (default 1e-7) */
  double fd_step;   /* central-difference step, in units of scale (1e-4) */
  int max_iter;     /* LM iterations (default 100) */
  double xtol, gtol, ftol; /* GSL's stopping tests (1e-10, 1e-10, 1e-12) */
  double dec_tol;   /* converged when a Gauss-Newton step would lower the cost
                       (0.5 |r|^2, r in sigmas) by less than this (1e-12:
                       within 1.4e-6 standard deviations of the minimum, so
                       that printed estimates do not depend on the path) */
  int (*cancel)(void *ud); /* nonzero: stop with PRS_EINTR (polled per iteration) */
  void *cancel_ud;
} prs_lsq_opts;

void prs_lsq_opts_default(prs_lsq_opts *o);

#define PRS_LSQ_MAX_PAR 128
#define PRS_LSQ_MAX_RES 200000

typedef struct {
  int n_par, rank;
  double cond;          /* sigma_max / sigma_min over the identifiable part */
  double sv[PRS_LSQ_MAX_PAR];   /* singular values of the scaled Jacobian at theta0, descending */
  double theta[PRS_LSQ_MAX_PAR];/* estimate */
  double std[PRS_LSQ_MAX_PAR];  /* standard deviation of each parameter (0 if only in the null space) */
  double *cov;   /* n_par x n_par covariance of theta (malloc'd) */
  double *null;  /* (n_par - rank) x n_par unit vectors (scaled units) of the unidentifiable combinations */
  double *vr;    /* rank x n_par: the identifiable directions V_r^T (scaled units) */
  double *zcov;  /* rank x rank covariance of z */
  double z[PRS_LSQ_MAX_PAR];    /* estimate of the identifiable coordinates */
  double cost0, cost; /* 0.5 |r|^2 at theta0 and at the estimate */
  int iters;
  int converged;
} prs_lsq_result;

/* Fit from theta0. res is filled (free with prs_lsq_result_free, also on
 * failure). Errors: PRS_EINVAL (sizes, scales), PRS_ENOMEM, PRS_ENOCONV
 * (GSL gave up: the message says why), PRS_EINTR, or the residual's own. */
prs_status prs_lsq_solve(const prs_lsq_problem *p, const double *theta0, const prs_lsq_opts *o, prs_lsq_result *res,
                         prs_error *err);
void prs_lsq_result_free(prs_lsq_result *res);

/* The scaled Jacobian Js = J diag(scale) at theta (n_res x n_par), the
 * caller's or by central differences (as prs_lsq_solve uses it). */
prs_status prs_lsq_jacobian(const prs_lsq_problem *p, const double *theta, const prs_lsq_opts *o, double *Js,
                            prs_error *err);

/* In words: each unidentifiable combination as "a and b cannot be told
 * apart (+0.71 a -0.71 b)", listing the parameters with |component| >=
 * 0.1, one line each, into buf (always NUL-terminated). Several
 * combinations are described in a sparse basis of the null space (Gauss-
 * Jordan: each is 1 on a parameter the others do not hold), not the SVD's
 * arbitrary rotation of it; res->null stays orthonormal. Returns the
 * number of combinations. */
int prs_lsq_describe_null(const prs_lsq_problem *p, const prs_lsq_result *res, char *buf, size_t cap);

/* Singular values of an m x n matrix (row-major), descending, into sv
 * (min(m, n) values). For observability indices. */
prs_status prs_lsq_svd(const double *A, int m, int n, double *sv, prs_error *err);

/* ---- experiment design -------------------------------------------------
 * Choose nsel of ncand candidate configurations so that the stacked scaled
 * Jacobian of the chosen ones is as informative as possible. The index is
 * D-optimality on the identifiable subspace: the geometric mean of the
 * singular values of the stacked Jacobian projected on V_r (the directions
 * the whole candidate set can identify; directions no candidate sees are
 * unidentifiable by construction and left out, else every determinant is
 * 0). Greedy selection, then exchange passes (Fedorov) while any swap
 * improves log det. blocks: ncand blocks of rows x npar (row-major, scaled
 * units). sel gets nsel distinct candidate indices; *index the index reached
 * (its geometric mean of singular values), *smin the smallest. */
typedef struct {
  double rank_tol;  /* as prs_lsq_opts (default 1e-7) */
  int max_passes;   /* exchange passes (default 4) */
  int (*cancel)(void *ud);
  void *cancel_ud;
  /* beside cancel: steps done of the most there can be (the greedy picks,
   * then nsel per exchange pass; the passes stop early when no swap
   * improves). NULL = never. */
  void (*progress)(void *ud, double done, double total);
  void *progress_ud;
} prs_design_opts;
void prs_design_opts_default(prs_design_opts *o);
prs_status prs_design_select(const double *blocks, int ncand, int rows, int npar, int nsel, const prs_design_opts *o,
                             int *sel, double *index, double *smin, int *rank, prs_error *err);
/* The index of a given selection (same definition), for comparisons with
 * random selections. */
prs_status prs_design_index(const double *blocks, int ncand, int rows, int npar, const int *sel, int nsel,
                            double rank_tol, double *index, double *smin, int *rank, prs_error *err);

#ifdef __cplusplus
}
#endif
#endif
