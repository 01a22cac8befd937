/* small.h — fixed-size 3-vector, 3x3 and 6x6 algebra for the hot paths.
 *
 * Plain static inline C: the sizes are known at compile time, so the compiler
 * unrolls these completely; calling Eigen through an extern "C" boundary for
 * a 3x3 product would cost more than the product. Private to src/core. */
#ifndef PRS_SMALL_H
#define PRS_SMALL_H

#include <math.h>
#include <string.h>


/* Keeps a cold path (the general geometry's solvers) out of the symmetric
 * fast path's function body, where inlining it would cost the fast path. */
#if defined(__GNUC__)
#define PRS_NOINLINE __attribute__((noinline))
#define PRS_HOT_INLINE static inline __attribute__((always_inline))
#else
#define PRS_NOINLINE
#define PRS_HOT_INLINE static inline
#endif

/* fmax and fmin with their NaN rule (a NaN argument is ignored) but inline:
 * without -ffinite-math-only GCC calls libm for fmax/fmin, ~10 instructions
 * each, and m3_inv's norm alone made nine such calls. */
static inline double prs_fmax(double a, double b) { return (a >= b || b != b) ? a : b; }
static inline double prs_fmin(double a, double b) { return (a <= b || b != b) ? a : b; }
/* fmin(1, fmax(-1, x)) exactly, NaN included (-1) */
static inline double prs_clamp1(double x) { return prs_fmin(1.0, prs_fmax(-1.0, x)); }

/* the series' Horner steps from p = 1/17, for a double or a rows.h row
 * alike: one text, so that the scalar and the lane-wise series stay the
 * same operations (the same bits) */
#define PRS_ATAN_SERIES(p, u)                                                              \
  do {                                                                                     \
    p = p * u - 1.0 / 15;                                                                  \
    p = p * u + 1.0 / 13;                                                                  \
    p = p * u - 1.0 / 11;                                                                  \
    p = p * u + 1.0 / 9;                                                                   \
    p = p * u - 1.0 / 7;                                                                   \
    p = p * u + 1.0 / 5;                                                                   \
    p = p * u - 1.0 / 3;                                                                   \
  } while (0)

/* atan2(y, x) for the small angles of the hot path (the flexures'
 * deflections, phi of (A6): a few degrees), within 2 ulp of libm's: for x >
 * 0 and |y| <= x / 8 the series t - t^3/3 + ... + t^17/17 of t = y / x,
 * whose first term left out is below 2^-58 of the result, so that the
 * result carries the rounding of t and of the last addition only (~20
 * instructions instead of ~130 for the libm call); libm's atan2 elsewhere.
 * Tested against atan2 in tests/core/test_shortcuts.c. */
static inline double prs_atan2_small(double y, double x) {
  if (!(x > 0 && fabs(y) <= 0.125 * x)) return atan2(y, x);
  double t = y / x, u = t * t;
  if (t == 0) return t; /* atan2(-0, x) = -0 */
  double p = 1.0 / 17;
  PRS_ATAN_SERIES(p, u);
  return t + t * u * p;
}

static inline void v3_copy(const double a[3], double o[3]) { o[0] = a[0]; o[1] = a[1]; o[2] = a[2]; }
static inline double v3_dot(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
static inline void v3_cross(const double a[3], const double b[3], double o[3]) {
  double x = a[1] * b[2] - a[2] * b[1], y = a[2] * b[0] - a[0] * b[2], z = a[0] * b[1] - a[1] * b[0];
  o[0] = x; o[1] = y; o[2] = z;
}
static inline void v3_sub(const double a[3], const double b[3], double o[3]) {
  o[0] = a[0] - b[0]; o[1] = a[1] - b[1]; o[2] = a[2] - b[2];
}
static inline void v3_add(const double a[3], const double b[3], double o[3]) {
  o[0] = a[0] + b[0]; o[1] = a[1] + b[1]; o[2] = a[2] + b[2];
}
static inline void v3_scale(const double a[3], double k, double o[3]) { o[0] = a[0] * k; o[1] = a[1] * k; o[2] = a[2] * k; }
static inline void v3_axpy(double k, const double x[3], double y[3]) { y[0] += k * x[0]; y[1] += k * x[1]; y[2] += k * x[2]; }

/* o = A x */
static inline void m3_mulv(const double A[3][3], const double x[3], double o[3]) {
  double r0 = A[0][0] * x[0] + A[0][1] * x[1] + A[0][2] * x[2];
  double r1 = A[1][0] * x[0] + A[1][1] * x[1] + A[1][2] * x[2];
  double r2 = A[2][0] * x[0] + A[2][1] * x[1] + A[2][2] * x[2];
  o[0] = r0; o[1] = r1; o[2] = r2;
}
/* o = A^T x */
static inline void m3_tmulv(const double A[3][3], const double x[3], double o[3]) {
  double r0 = A[0][0] * x[0] + A[1][0] * x[1] + A[2][0] * x[2];
  double r1 = A[0][1] * x[0] + A[1][1] * x[1] + A[2][1] * x[2];
  double r2 = A[0][2] * x[0] + A[1][2] * x[1] + A[2][2] * x[2];
  o[0] = r0; o[1] = r1; o[2] = r2;
}
/* O = A B (O may not alias) */
static inline void m3_mul(const double A[3][3], const double B[3][3], double O[3][3]) {
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) O[i][j] = A[i][0] * B[0][j] + A[i][1] * B[1][j] + A[i][2] * B[2][j];
}
/* O = A^T B */
static inline void m3_tmul(const double A[3][3], const double B[3][3], double O[3][3]) {
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) O[i][j] = A[0][i] * B[0][j] + A[1][i] * B[1][j] + A[2][i] * B[2][j];
}
static inline double m3_det(const double A[3][3]) {
  return A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) - A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0]) +
         A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]);
}
/* Inverse by the adjugate; returns 0 when |det| is below tiny relative to the
 * norm (singular). m3_inv_det also gives det (for a caller's own bound). */
static inline int m3_inv_det(const double A[3][3], double O[3][3], double *det) {
  double d = m3_det(A);
  *det = d;
  /* the largest |entry| (NaNs ignored, as by fmax) by a tree, not a chain
   * of nine dependent maxima: the same value whatever the order */
  double r[3];
  for (int i = 0; i < 3; i++) r[i] = prs_fmax(prs_fmax(fabs(A[i][0]), fabs(A[i][1])), fabs(A[i][2]));
  double nrm = prs_fmax(0.0, prs_fmax(prs_fmax(r[0], r[1]), r[2]));
  if (!(fabs(d) > 1e-300) || !(fabs(d) > 1e-14 * nrm * nrm * nrm)) return 0;
  double id = 1.0 / d;
  O[0][0] = (A[1][1] * A[2][2] - A[1][2] * A[2][1]) * id;
  O[0][1] = (A[0][2] * A[2][1] - A[0][1] * A[2][2]) * id;
  O[0][2] = (A[0][1] * A[1][2] - A[0][2] * A[1][1]) * id;
  O[1][0] = (A[1][2] * A[2][0] - A[1][0] * A[2][2]) * id;
  O[1][1] = (A[0][0] * A[2][2] - A[0][2] * A[2][0]) * id;
  O[1][2] = (A[0][2] * A[1][0] - A[0][0] * A[1][2]) * id;
  O[2][0] = (A[1][0] * A[2][1] - A[1][1] * A[2][0]) * id;
  O[2][1] = (A[0][1] * A[2][0] - A[0][0] * A[2][1]) * id;
  O[2][2] = (A[0][0] * A[1][1] - A[0][1] * A[1][0]) * id;
  return 1;
}
static inline int m3_inv(const double A[3][3], double O[3][3]) {
  double d;
  return m3_inv_det(A, O, &d);
}

/* In-place LU with partial pivoting of a 6x6; returns 0 when singular. */
static inline int m6_lu(double A[6][6], int piv[6]) {
  for (int k = 0; k < 6; k++) {
    int p = k;
    double best = fabs(A[k][k]);
    for (int i = k + 1; i < 6; i++)
      if (fabs(A[i][k]) > best) { best = fabs(A[i][k]); p = i; }
    piv[k] = p;
    if (!(best > 1e-300)) return 0;
    if (p != k)
      for (int j = 0; j < 6; j++) { double t = A[k][j]; A[k][j] = A[p][j]; A[p][j] = t; }
    double inv = 1.0 / A[k][k];
    for (int i = k + 1; i < 6; i++) {
      double f = (A[i][k] *= inv);
      for (int j = k + 1; j < 6; j++) A[i][j] -= f * A[k][j];
    }
  }
  return 1;
}
/* Solve with the factors of m6_lu for 3 right-hand sides, B (6x3) in place. */
static inline void m6_lu_solve3(const double LU[6][6], const int piv[6], double B[6][3]) {
  for (int k = 0; k < 6; k++)
    if (piv[k] != k)
      for (int j = 0; j < 3; j++) { double t = B[k][j]; B[k][j] = B[piv[k]][j]; B[piv[k]][j] = t; }
  for (int i = 1; i < 6; i++)
    for (int k = 0; k < i; k++)
      for (int j = 0; j < 3; j++) B[i][j] -= LU[i][k] * B[k][j];
  for (int i = 5; i >= 0; i--) {
    for (int k = i + 1; k < 6; k++)
      for (int j = 0; j < 3; j++) B[i][j] -= LU[i][k] * B[k][j];
    double inv = 1.0 / LU[i][i];
    for (int j = 0; j < 3; j++) B[i][j] *= inv;
  }
}

/* The same for one right-hand side b (6) in place. */
static inline void m6_lu_solve1(const double LU[6][6], const int piv[6], double b[6]) {
  for (int k = 0; k < 6; k++)
    if (piv[k] != k) { double t = b[k]; b[k] = b[piv[k]]; b[piv[k]] = t; }
  for (int i = 1; i < 6; i++)
    for (int k = 0; k < i; k++) b[i] -= LU[i][k] * b[k];
  for (int i = 5; i >= 0; i--) {
    for (int k = i + 1; k < 6; k++) b[i] -= LU[i][k] * b[k];
    b[i] /= LU[i][i];
  }
}

#endif
