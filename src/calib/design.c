/* design.c — D-optimal choice of calibration configurations
 * (prs_design_select in prs_lsq.h).
 *
 * Why D-optimality: it maximises the determinant of the information matrix,
 * i.e. minimises the volume of the confidence ellipsoid of the identifiable
 * parameters, and it is invariant to how those parameters are scaled among
 * themselves; the smallest singular value (E-optimality) is reported beside
 * it. The search is the classical one: greedy construction, then Fedorov
 * exchanges, with rank-k updates by the matrix determinant lemma
 * det(A + B^T B) = det(A) det(I + B A^-1 B^T), so a trial costs O(r^2 rows)
 * rather than a fresh factorisation. */
#include "prs_lsq.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

void prs_design_opts_default(prs_design_opts *o) {
  memset(o, 0, sizeof *o);
  o->rank_tol = 1e-7;
  o->max_passes = 4;
}

/* V_r of the stack of all candidates: r x npar rows into vr. */
static prs_status subspace(const double *blocks, int ncand, int rows, int npar, double tol, double *vr, int *rank,
                           prs_error *err) {
  /* the SVD of the tall stack equals the eigen-decomposition of its Gram
   * matrix; the stack can be ~10^4 rows, the Gram matrix is npar^2 */
  gsl_matrix *G = gsl_matrix_calloc((size_t)npar, (size_t)npar), *V = gsl_matrix_alloc((size_t)npar, (size_t)npar);
  gsl_vector *S = gsl_vector_alloc((size_t)npar), *w = gsl_vector_alloc((size_t)npar);
  if (!G || !V || !S || !w) {
    if (G) gsl_matrix_free(G);
    if (V) gsl_matrix_free(V);
    if (S) gsl_vector_free(S);
    if (w) gsl_vector_free(w);
    return prs_error_set(err, PRS_DOM_SIM, PRS_ENOMEM, "out of memory for the design");
  }
  for (size_t k = 0; k < (size_t)ncand * rows; k++) {
    const double *row = blocks + k * npar;
    for (int i = 0; i < npar; i++)
      for (int j = 0; j < npar; j++) G->data[(size_t)i * npar + j] += row[i] * row[j];
  }
  int g = gsl_linalg_SV_decomp(G, V, S, w); /* G symmetric PSD: its SVD is its eigen-decomposition */
  prs_status rc = PRS_OK;
  if (g) rc = prs_error_set(err, PRS_DOM_SIM, PRS_ENOCONV, "design: SVD failed: %s", gsl_strerror(g));
  int r = 0;
  double smax = sqrt(fmax(0, gsl_vector_get(S, 0)));
  for (int j = 0; j < npar && !rc; j++)
    if (smax > 0 && sqrt(fmax(0, gsl_vector_get(S, (size_t)j))) > tol * smax) {
      for (int i = 0; i < npar; i++) vr[(size_t)r * npar + i] = gsl_matrix_get(V, (size_t)i, (size_t)j);
      r++;
    }
  *rank = r;
  gsl_matrix_free(G), gsl_matrix_free(V), gsl_vector_free(S), gsl_vector_free(w);
  return rc;
}

/* blocks projected: P_c = B_c V_r^T, rows x r each */
static void project(const double *blocks, int ncand, int rows, int npar, const double *vr, int r, double *P) {
  for (size_t k = 0; k < (size_t)ncand * rows; k++)
    for (int a = 0; a < r; a++) {
      double s = 0;
      for (int j = 0; j < npar; j++) s += blocks[k * npar + j] * vr[(size_t)a * npar + j];
      P[k * r + a] = s;
    }
}

/* A = ridge I + sum of P_c^T P_c over sel; returns log det and A^-1 in Ai
 * (r x r), or -INFINITY when A is not positive definite. */
static double logdet_inv(const double *P, int rows, int r, const int *sel, int nsel, int skip, double ridge, double *Ai) {
  gsl_matrix *A = gsl_matrix_calloc((size_t)r, (size_t)r);
  if (!A) return NAN;
  for (int i = 0; i < r; i++) gsl_matrix_set(A, (size_t)i, (size_t)i, ridge);
  for (int q = 0; q < nsel; q++) {
    if (q == skip) continue;
    const double *B = P + (size_t)sel[q] * rows * r;
    for (int k = 0; k < rows; k++)
      for (int i = 0; i < r; i++)
        for (int j = 0; j < r; j++) A->data[(size_t)i * r + j] += B[k * r + i] * B[k * r + j];
  }
  double ld = -INFINITY;
  if (gsl_linalg_cholesky_decomp1(A) == 0) {
    ld = 0;
    for (int i = 0; i < r; i++) ld += 2 * log(gsl_matrix_get(A, (size_t)i, (size_t)i));
    if (Ai) {
      gsl_linalg_cholesky_invert(A);
      memcpy(Ai, A->data, sizeof(double) * (size_t)r * r);
    }
  }
  gsl_matrix_free(A);
  return ld;
}

/* log det(I + B Ai B^T) for one block B (rows x r), rows <= 16 */
static double gain(const double *B, int rows, int r, const double *Ai, double *tmp) {
  double M[16 * 16];
  for (int k = 0; k < rows; k++)
    for (int a = 0; a < r; a++) {
      double s = 0;
      for (int b = 0; b < r; b++) s += Ai[(size_t)a * r + b] * B[k * r + b];
      tmp[k * r + a] = s; /* (Ai B^T) column k */
    }
  for (int k = 0; k < rows; k++)
    for (int l = 0; l < rows; l++) {
      double s = k == l;
      for (int a = 0; a < r; a++) s += B[k * r + a] * tmp[l * r + a];
      M[k * rows + l] = s;
    }
  gsl_matrix_view mv = gsl_matrix_view_array(M, (size_t)rows, (size_t)rows);
  if (gsl_linalg_cholesky_decomp1(&mv.matrix)) return -INFINITY;
  double ld = 0;
  for (int k = 0; k < rows; k++) ld += 2 * log(M[k * rows + k]);
  return ld;
}

static prs_status check_args(int ncand, int rows, int npar, int nsel, prs_error *err) {
  if (npar < 1 || npar > PRS_LSQ_MAX_PAR)
    return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "design: %d parameters (1..%d)", npar, PRS_LSQ_MAX_PAR);
  if (rows < 1 || rows > 16) return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "design: %d rows per configuration (1..16)", rows);
  if (ncand < 1 || ncand > 1000000)
    return prs_error_set(err, PRS_DOM_SIM, PRS_ELIMIT, "design: %d candidates (1..1000000)", ncand);
  if (nsel < 1 || nsel > ncand)
    return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "design: cannot choose %d of %d candidates", nsel, ncand);
  return PRS_OK;
}

static void sv_of(const double *P, int rows, int r, const int *sel, int nsel, double *index, double *smin) {
  double *S = malloc(sizeof(double) * (size_t)nsel * rows * r), sv[PRS_LSQ_MAX_PAR];
  *index = *smin = 0;
  if (!S) return;
  for (int q = 0; q < nsel; q++) memcpy(S + (size_t)q * rows * r, P + (size_t)sel[q] * rows * r, sizeof(double) * (size_t)rows * r);
  if (prs_lsq_svd(S, nsel * rows, r, sv, NULL) == PRS_OK) {
    int k = nsel * rows < r ? nsel * rows : r;
    double lg = 0;
    for (int i = 0; i < r; i++) lg += i < k && sv[i] > 0 ? log(sv[i]) : -INFINITY;
    *index = exp(lg / r);
    *smin = k < r ? 0 : sv[r - 1];
  }
  free(S);
}

prs_status prs_design_index(const double *blocks, int ncand, int rows, int npar, const int *sel, int nsel,
                            double rank_tol, double *index, double *smin, int *rank, prs_error *err) {
  prs_status rc = check_args(ncand, rows, npar, nsel, err);
  if (rc) return rc;
  for (int q = 0; q < nsel; q++)
    if (sel[q] < 0 || sel[q] >= ncand) return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "design: selection %d out of range", sel[q]);
  double *vr = malloc(sizeof(double) * (size_t)npar * npar), *P = NULL;
  int r = 0;
  if (!vr) return prs_error_set(err, PRS_DOM_SIM, PRS_ENOMEM, "out of memory for the design");
  if ((rc = subspace(blocks, ncand, rows, npar, rank_tol, vr, &r, err))) goto out;
  P = malloc(sizeof(double) * (size_t)ncand * rows * (r ? r : 1));
  if (!P) {
    rc = prs_error_set(err, PRS_DOM_SIM, PRS_ENOMEM, "out of memory for the design");
    goto out;
  }
  project(blocks, ncand, rows, npar, vr, r, P);
  sv_of(P, rows, r, sel, nsel, index, smin);
  if (rank) *rank = r;
out:
  free(vr), free(P);
  return rc;
}

prs_status prs_design_select(const double *blocks, int ncand, int rows, int npar, int nsel, const prs_design_opts *o_in,
                             int *sel, double *index, double *smin, int *rank, prs_error *err) {
  prs_design_opts od;
  if (!o_in) prs_design_opts_default(&od);
  const prs_design_opts *o = o_in ? o_in : &od;
  prs_status rc = check_args(ncand, rows, npar, nsel, err);
  if (rc) return rc;
  gsl_set_error_handler_off();
  int r = 0;
  double *vr = malloc(sizeof(double) * (size_t)npar * npar), *P = NULL, *Ai = NULL, *tmp = NULL;
  char *used = calloc((size_t)ncand, 1);
  if (!vr || !used) {
    rc = prs_error_set(err, PRS_DOM_SIM, PRS_ENOMEM, "out of memory for the design");
    goto out;
  }
  if ((rc = subspace(blocks, ncand, rows, npar, o->rank_tol, vr, &r, err))) goto out;
  if (r == 0) {
    rc = prs_error_set(err, PRS_DOM_SIM, PRS_ESINGULAR, "design: no candidate sees any parameter (all Jacobians are 0)");
    goto out;
  }
  P = malloc(sizeof(double) * (size_t)ncand * rows * r);
  Ai = malloc(sizeof(double) * (size_t)r * r);
  tmp = malloc(sizeof(double) * (size_t)rows * r);
  if (!P || !Ai || !tmp) {
    rc = prs_error_set(err, PRS_DOM_SIM, PRS_ENOMEM, "out of memory for the design");
    goto out;
  }
  project(blocks, ncand, rows, npar, vr, r, P);
  /* a small ridge keeps the greedy start defined before r/rows picks; it is
   * 1e-9 of the mean information per candidate */
  double tr = 0;
  for (size_t k = 0; k < (size_t)ncand * rows * r; k++) tr += P[k] * P[k];
  double ridge = 1e-9 * tr / ncand / r + 1e-300;
  /* greedy */
  for (int q = 0; q < nsel; q++) {
    if (o->cancel && o->cancel(o->cancel_ud)) {
      rc = prs_error_set(err, PRS_DOM_SIM, PRS_EINTR, "design interrupted after %d of %d picks", q, nsel);
      goto out;
    }
    if (o->progress) o->progress(o->progress_ud, q, (double)nsel * (1 + o->max_passes));
    logdet_inv(P, rows, r, sel, q, -1, ridge, Ai);
    int best = -1;
    double bg = -INFINITY;
    for (int c = 0; c < ncand; c++) {
      if (used[c]) continue;
      double gv = gain(P + (size_t)c * rows * r, rows, r, Ai, tmp);
      if (gv > bg) bg = gv, best = c;
    }
    if (best < 0) best = 0;
    while (used[best]) best++;
    sel[q] = best;
    used[best] = 1;
  }
  /* exchange: remove one, add the best other, keep if log det rises */
  for (int pass = 0; pass < o->max_passes; pass++) {
    int improved = 0;
    for (int q = 0; q < nsel; q++) {
      if (o->cancel && o->cancel(o->cancel_ud)) {
        rc = prs_error_set(err, PRS_DOM_SIM, PRS_EINTR, "design interrupted in exchange pass %d", pass + 1);
        goto out;
      }
      if (o->progress) o->progress(o->progress_ud, (double)nsel * (1 + pass) + q, (double)nsel * (1 + o->max_passes));
      double ld_without = logdet_inv(P, rows, r, sel, nsel, q, ridge, Ai);
      double g_cur = gain(P + (size_t)sel[q] * rows * r, rows, r, Ai, tmp);
      int best = -1;
      double bg = g_cur * (1 + 1e-12) + 1e-12;
      for (int c = 0; c < ncand; c++) {
        if (used[c]) continue;
        double gv = gain(P + (size_t)c * rows * r, rows, r, Ai, tmp);
        if (gv > bg) bg = gv, best = c;
      }
      (void)ld_without;
      if (best >= 0) {
        used[sel[q]] = 0;
        sel[q] = best;
        used[best] = 1;
        improved = 1;
      }
    }
    if (!improved) break;
  }
  sv_of(P, rows, r, sel, nsel, index, smin);
  if (rank) *rank = r;
out:
  free(vr), free(P), free(Ai), free(tmp), free(used);
  return rc;
}
