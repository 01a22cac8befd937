/* base.c — the base parameters: which combinations of pi the motor torques
 * determine, from Y stacked on random states of the workspace.
 *
 * Why this way. The rank is a property of the model's structure, not of a
 * trajectory, so it is computed once on many random states (seeded), from
 * the regressor with its columns scaled to unit norm (the parameters' units
 * differ by ten orders of magnitude). GSL's QR with column pivoting gives
 * the numerical rank (|R_kk| / |R_00| > tol). Which columns to keep among
 * the equivalent choices is then a matter of reading: they are taken
 * greedily in the order `prefer` below (the actuators' per-axis parameters
 * first), each kept when it raises the rank of the kept set
 * (again by GSL's pivoted QR); the others are solved for in the kept ones
 * by least squares (GSL), which gives the coefficients beta of
 *     base_j = pi[ind_j] + sum_k beta_jk pi[dep_k].
 * The rank found this way must equal the pivoted QR's, or the tolerance is
 * in a gap-less region and the call fails saying so. */
#include "prs_ident.h"

#include <gsl/gsl_blas.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_permutation.h>
#include <gsl/gsl_rng.h>
#include <gsl/gsl_vector.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

prs_status prs_ident_random_state(const prs_model *m, const prs_limits *lim, void *rng, prs_state *st, double sdd[3],
                                  prs_error *err) {
  gsl_rng *r = rng;
  prs_limits dl;
  if (!lim) prs_limits_default(&dl), lim = &dl;
  double half = 0.5 * (lim->s_max - lim->s_min);
  for (int tries = 0; tries < 2000; tries++) {
    double s[3], sd[3];
    double d = half * (tries < 1000 ? 0.8 : 0.3);
    for (int i = 0; i < 3; i++) {
      s[i] = m->g.s_rest[i] + d * (2 * gsl_rng_uniform(r) - 1);
      sd[i] = 0.5 * lim->v_max * (2 * gsl_rng_uniform(r) - 1);
      sdd[i] = 0.5 * lim->a_max * (2 * gsl_rng_uniform(r) - 1);
    }
    prs_violation v[1];
    if (prs_check_joint(m, lim, s, v, 1) != 0) continue;
    prs_error e2;
    if (prs_state_update(m, st, s, sd, &m->home, &e2) == PRS_OK) return PRS_OK;
  }
  return prs_fail(err, PRS_EUNREACHABLE, "no state inside the limits found in 2000 random draws about s_rest "
                  "(stroke %g .. %g mm): the limits exclude the assembly configuration?",
                  lim->s_min * 1e3, lim->s_max * 1e3);
}

/* The order in which columns are kept: the per-axis actuator parameters
 * first (each reaches one motor only, so they are the natural carriers of
 * what is not separable), then the platform, the bars' rotation and the
 * flexures, and last the bars' and sliders' masses, which the decomposition
 * shows enter only together with the others. */
static const int prefer[PRS_IDENT_NP] = {10, 14, 18, 11, 15, 19, 12, 16, 20, 13, 17, 21,
                                         PRS_PI_MPLAT, PRS_PI_IU, PRS_PI_IV, PRS_PI_IW, PRS_PI_IBG,
                                         PRS_PI_KR, PRS_PI_KSF, PRS_PI_KST, PRS_PI_MB, PRS_PI_MI};

/* rank of the columns cols[0..n) of W (rows x NP) by pivoted QR */
static int rank_of(const gsl_matrix *W, const int *cols, int n, double tol, gsl_matrix *A, gsl_vector *tau,
                   gsl_permutation *p, gsl_vector *norm) {
  gsl_matrix_view Av = gsl_matrix_submatrix(A, 0, 0, W->size1, n);
  for (int k = 0; k < n; k++) {
    gsl_vector_const_view c = gsl_matrix_const_column(W, cols[k]);
    gsl_vector_view d = gsl_matrix_column(&Av.matrix, k);
    gsl_vector_memcpy(&d.vector, &c.vector);
  }
  gsl_vector_view tv = gsl_vector_subvector(tau, 0, n), nv = gsl_vector_subvector(norm, 0, n);
  gsl_permutation pp = {.size = n, .data = p->data};
  int sg;
  gsl_linalg_QRPT_decomp(&Av.matrix, &tv.vector, &pp, &sg, &nv.vector);
  double r0 = fabs(gsl_matrix_get(&Av.matrix, 0, 0));
  int rk = 0;
  for (int k = 0; k < n; k++)
    if (fabs(gsl_matrix_get(&Av.matrix, k, k)) > tol * r0) rk++;
  return rk;
}

prs_status prs_ident_base_compute(const prs_model *m, const prs_ident_cfg *c, const prs_limits *lim, int nstates,
                                  unsigned seed, double tol, prs_ident_base *b, prs_error *err) {
  if (nstates < 8) return prs_fail(err, PRS_EINVAL, "nstates = %d: at least 8 random states are needed", nstates);
  if (tol == 0) tol = 1e-8;
  if (!(tol > 0 && tol < 1)) return prs_fail(err, PRS_EINVAL, "tol = %g must be in (0, 1)", tol);
  memset(b, 0, sizeof *b);
  const int NP = PRS_IDENT_NP;
  size_t rows = 3 * (size_t)nstates;
  gsl_matrix *W = gsl_matrix_alloc(rows, NP), *A = gsl_matrix_alloc(rows, NP);
  gsl_vector *tau = gsl_vector_alloc(NP), *norm = gsl_vector_alloc(NP), *x = gsl_vector_alloc(NP),
             *res = gsl_vector_alloc(rows);
  gsl_permutation *perm = gsl_permutation_alloc(NP);
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  prs_status rc = PRS_OK;
  if (!W || !A || !tau || !norm || !x || !res || !perm || !rng) {
    rc = prs_fail(err, PRS_ENOMEM, "out of memory for %d states", nstates);
    goto out;
  }
  gsl_rng_set(rng, seed);
  prs_state st;
  memset(&st, 0, sizeof st);
  for (int k = 0; k < nstates; k++) {
    double sdd[3], Y[3][PRS_IDENT_NP];
    rc = prs_ident_random_state(m, lim, rng, &st, sdd, err);
    if (rc) goto out;
    prs_ident_regressor(m, c, &st, sdd, Y);
    for (int i = 0; i < 3; i++)
      for (int j = 0; j < NP; j++) gsl_matrix_set(W, 3 * k + i, j, Y[i][j]);
  }
  double cn[PRS_IDENT_NP];
  for (int j = 0; j < NP; j++) {
    gsl_vector_view col = gsl_matrix_column(W, j);
    cn[j] = gsl_blas_dnrm2(&col.vector);
    if (cn[j] > 0) gsl_vector_scale(&col.vector, 1.0 / cn[j]);
  }
  int all[PRS_IDENT_NP];
  for (int j = 0; j < NP; j++) all[j] = j;
  int rk = rank_of(W, all, NP, tol, A, tau, perm, norm);
  for (int k = 0; k < NP; k++) b->rdiag[k] = fabs(gsl_matrix_get(A, k, k));
  /* greedy: keep a column when it raises the rank of the kept set */
  int kept[PRS_IDENT_NP], nk = 0;
  for (int q = 0; q < NP; q++) {
    int j = prefer[q];
    if (cn[j] == 0) continue;
    kept[nk] = j;
    if (rank_of(W, kept, nk + 1, tol, A, tau, perm, norm) == nk + 1) nk++;
  }
  if (nk != rk) {
    rc = prs_fail(err, PRS_ESINGULAR,
                  "the rank of the regressor is ambiguous at tol = %g (pivoted QR: %d, greedy: %d): no gap "
                  "in |R_kk|; try another tol",
                  tol, rk, nk);
    goto out;
  }
  for (int i = 1; i < nk; i++) /* the base in the order of pi */
    for (int k = i; k > 0 && kept[k - 1] > kept[k]; k--) {
      int t = kept[k];
      kept[k] = kept[k - 1], kept[k - 1] = t;
    }
  b->nb = nk;
  b->tol = tol;
  b->nstates = nstates;
  memcpy(b->ind, kept, nk * sizeof(int));
  int isk[PRS_IDENT_NP] = {0};
  for (int k = 0; k < nk; k++) isk[kept[k]] = 1;
  for (int j = 0; j < NP; j++)
    if (!isk[j]) b->dep[b->nd++] = j;
  /* beta: each dependent column in the kept ones (scaled), then unscaled */
  gsl_matrix_view Av = gsl_matrix_submatrix(A, 0, 0, rows, nk);
  for (int k = 0; k < nk; k++) {
    gsl_vector_view s = gsl_matrix_column(W, kept[k]), d = gsl_matrix_column(&Av.matrix, k);
    gsl_vector_memcpy(&d.vector, &s.vector);
  }
  gsl_vector_view tv = gsl_vector_subvector(tau, 0, nk), xv = gsl_vector_subvector(x, 0, nk);
  gsl_linalg_QR_decomp(&Av.matrix, &tv.vector);
  for (int q = 0; q < b->nd; q++) {
    int j = b->dep[q];
    if (cn[j] == 0) continue; /* a column that is zero everywhere: no information, beta 0 */
    gsl_vector_view col = gsl_matrix_column(W, j);
    gsl_linalg_QR_lssolve(&Av.matrix, &tv.vector, &col.vector, &xv.vector, res);
    for (int k = 0; k < nk; k++) {
      double v = gsl_vector_get(x, k) * cn[j] / cn[kept[k]];
      b->beta[k][q] = fabs(gsl_vector_get(x, k)) < 1e-9 ? 0.0 : v;
    }
  }
out:
  gsl_matrix_free(W);
  gsl_matrix_free(A);
  gsl_vector_free(tau);
  gsl_vector_free(norm);
  gsl_vector_free(x);
  gsl_vector_free(res);
  gsl_permutation_free(perm);
  gsl_rng_free(rng);
  return rc;
}

void prs_ident_base_params(const prs_ident_base *b, const double pi[PRS_IDENT_NP], double *pib) {
  for (int j = 0; j < b->nb; j++) {
    double v = pi[b->ind[j]];
    for (int k = 0; k < b->nd; k++) v += b->beta[j][k] * pi[b->dep[k]];
    pib[j] = v;
  }
}

void prs_ident_base_regressor(const prs_ident_base *b, const double Y[3][PRS_IDENT_NP], double *Yb) {
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < b->nb; j++) Yb[i * b->nb + j] = Y[i][b->ind[j]];
}

/* p/q with q <= 12 within 1e-6 relative, else 0 */
static int as_fraction(double v, int *p, int *q) {
  if (!(v < 100)) return 0;
  for (int d = 1; d <= 12; d++) {
    double n = round(v * d);
    if (n != 0 && fabs(n / d - v) <= 1e-6 * fabs(v)) {
      *p = (int)n, *q = d;
      return 1;
    }
  }
  return 0;
}

const char *prs_ident_base_describe(const prs_ident_base *b, int j, char *buf, size_t n) {
  size_t o = (size_t)snprintf(buf, n, "%s", prs_ident_param_names[b->ind[j]]);
  for (int k = 0; k < b->nd && o < n; k++) {
    double v = b->beta[j][k];
    if (v == 0) continue;
    const char *name = prs_ident_param_names[b->dep[k]];
    int p, q;
    const char *sg = v < 0 ? "-" : "+";
    double a = fabs(v);
    if (as_fraction(a, &p, &q)) {
      if (q == 1 && p == 1) o += (size_t)snprintf(buf + o, n - o, " %s %s", sg, name);
      else if (q == 1) o += (size_t)snprintf(buf + o, n - o, " %s %d %s", sg, p, name);
      else if (p == 1) o += (size_t)snprintf(buf + o, n - o, " %s %s/%d", sg, name, q);
      else o += (size_t)snprintf(buf + o, n - o, " %s %d/%d %s", sg, p, q, name);
    } else {
      o += (size_t)snprintf(buf + o, n - o, " %s %.4g %s", sg, a, name);
    }
  }
  return buf;
}

const char *prs_ident_base_unit(const prs_ident_base *b, int j) { return prs_ident_param_units[b->ind[j]]; }
