/* prs_linalg.h — the dense linear algebra of prsh, backed by Eigen.
 *
 * The only C++ translation unit of the project (linalg.cpp) implements this
 * extern "C" API; nothing else includes Eigen. These are the operations that
 * are not worth writing by hand: decompositions with rank and conditioning,
 * eigenproblems, the matrix exponential and complex solves. They are used
 * off the hot paths (set-up, modes, discretisation, frequency response), so
 * they may allocate. Matrices are row-major, dense, n x n unless stated.
 * Each returns 0 on success, -1 on failure (with a message when msg != NULL).
 */
#ifndef PRS_LINALG_H
#define PRS_LINALG_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Least squares min |A x - b| for A (m x n), b (m x k) -> x (n x k) by
 * column-pivoting QR. rank and cond (2-norm, from the SVD) may be NULL. */
int prs_la_lstsq(int m, int n, int k, const double *A, const double *b,
                 double *x, int *rank, double *cond, char *msg, size_t msglen);

/* Singular values (descending) of A (m x n); sv has min(m, n) entries. */
int prs_la_svd(int m, int n, const double *A, double *sv, char *msg,
               size_t msglen);

/* Eigenvalues (ascending) of a symmetric 3x3 A (row-major; the upper
 * triangle is read), by Eigen's fixed-size iterative solver: no
 * allocation, accurate to rounding of the largest whatever their spacing.
 * Returns -1 when A is not finite. */
int prs_la_symeig3(const double A[9], double lambda[3]);

/* Generalised symmetric-definite eigenproblem K v = lambda M v (n x n).
 * lambda ascending; V columns (row-major n x n), M-orthonormal. */
int prs_la_gsymeig(int n, const double *K, const double *M, double *lambda,
                   double *V, char *msg, size_t msglen);

/* Solve the general real system A x = b (n x n, k right-hand sides) by LU
 * with full pivoting; fails when A is singular. */
int prs_la_solve(int n, int k, const double *A, const double *b, double *x,
                 char *msg, size_t msglen);

/* Matrix exponential of A (n x n). */
int prs_la_expm(int n, const double *A, double *E, char *msg, size_t msglen);

/* Complex solve A x = b, A n x n and b n x k given as separate real and
 * imaginary parts (row-major). */
int prs_la_csolve(int n, int k, const double *Are, const double *Aim,
                  const double *bre, const double *bim, double *xre,
                  double *xim, char *msg, size_t msglen);

/* Eigenvalues of a general real matrix (n x n): real and imaginary parts. */
int prs_la_eig(int n, const double *A, double *re, double *im, char *msg,
               size_t msglen);

#ifdef __cplusplus
}
#endif
#endif
