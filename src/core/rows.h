/* rows.h — a Jacobian's row as one vector: the three columns (one per
 * slider) of a row in the lanes of a 4-double vector, for the hot path.
 *
 * Why. Every Jacobian here is n x 3 and nearly everything done to one is
 * the same operation on its three columns: a cross product of a column, a
 * column scaled and summed. Written column by column that is three scalar
 * sequences (GCC left the 3-loops scalar, -mavx2 or not); written row by
 * row it is one sequence of vector operations, each lane doing exactly the
 * scalar code's operations in the scalar code's order. No FMA is enabled
 * (not even under the AVX target below: "avx" does not imply "fma", and
 * -std=c11 keeps -ffp-contract=off), so every lane rounds as the column's
 * scalar code did: the results are the same bits, which the tests check.
 *
 * Lane 3 of a Jacobian's row is padding, kept zero by the loads and
 * read by nothing (a row of four angles, row_atan2_small, uses it).
 *
 * Where the CPU has AVX a row is one 256-bit register, otherwise two SSE2
 * halves (GCC lowers the generic vector). A hot function is written once as
 * a PRS_HOT_INLINE body and instantiated twice with PRS_ROWS_DISPATCH, the
 * AVX copy chosen at run time; both copies compute the same bits. Private
 * to src/core; GCC and Clang (vector extensions). */
#ifndef PRS_ROWS_H
#define PRS_ROWS_H

#include "small.h"

#include <string.h>

#if !defined(__GNUC__)
#error "rows.h needs the GCC/Clang vector extensions"
#endif

/* the helpers below are inlined: no vector crosses a call, so the ABI
 * note GCC gives for a 32-byte vector without AVX does not apply */
#pragma GCC diagnostic ignored "-Wpsabi"

typedef double prs_row __attribute__((vector_size(32)));

/* always inlined: a row passed to a call goes through memory without AVX */
#define PRS_ROW_INLINE static inline __attribute__((always_inline))

/* (p0, p1, p2, 0) from three doubles anywhere in memory */
typedef double prs_half __attribute__((vector_size(16)));
PRS_ROW_INLINE prs_row row_load(const double *p) {
  /* as two halves: {p0, p1, p2, 0} in one initialiser made GCC build the
   * upper half on the stack without AVX (a store-forwarding stall per row) */
  prs_half lo, hi = {p[2], 0.0};
  memcpy(&lo, p, sizeof lo);
  return __builtin_shufflevector(lo, hi, 0, 1, 2, 3);
}
/* the three lanes to p[0..2] (p[3] untouched) */
PRS_ROW_INLINE void row_store(double *p, prs_row r) {
  p[0] = r[0];
  p[1] = r[1];
  p[2] = r[2];
}
typedef long long prs_rowi __attribute__((vector_size(32)));
/* x in lane j, +0 elsewhere, by a mask: r[j] = x on a vector made GCC
 * store the lane and load the row back (a stall of the store forwarding,
 * 14 % of a state update) */
PRS_ROW_INLINE prs_row row_unit(int j, double x) {
  static const prs_rowi mask[3] = {{-1, 0, 0, 0}, {0, -1, 0, 0}, {0, 0, -1, 0}};
  prs_row v = {x, x, x, x};
  return (prs_row)((prs_rowi)v & mask[j]);
}
/* prs_atan2_small (small.h) lane by lane: where every lane is in the
 * series' range, the series on the row (the scalar operations, the same
 * bits), else small.h's function lane by lane (libm where it is not) */
PRS_ROW_INLINE prs_row row_atan2_small(prs_row y, prs_row x) {
  const prs_rowi absmask = {0x7fffffffffffffffLL, 0x7fffffffffffffffLL, 0x7fffffffffffffffLL, 0x7fffffffffffffffLL};
  prs_row ay = (prs_row)((prs_rowi)y & absmask);
  prs_rowi ok = (prs_rowi)(x > 0) & (prs_rowi)(ay <= 0.125 * x);
  if (!(ok[0] & ok[1] & ok[2] & ok[3])) {
    prs_row r;
    for (int k = 0; k < 4; k++) r[k] = prs_atan2_small(y[k], x[k]);
    return r;
  }
  prs_row t = y / x, u = t * t;
  prs_row p = {1.0 / 17, 1.0 / 17, 1.0 / 17, 1.0 / 17};
  PRS_ATAN_SERIES(p, u);
  prs_row r = t + t * u * p;
  prs_rowi zero = (prs_rowi)(t == 0); /* atan2(-0, x) = -0: t itself */
  return (prs_row)(((prs_rowi)t & zero) | ((prs_rowi)r & ~zero));
}

/* the scalar code's dot of a row with x: r0 x0 + r1 x1 + r2 x2, in order */
PRS_ROW_INLINE double row_dot(prs_row r, const double x[3]) { return r[0] * x[0] + r[1] * x[1] + r[2] * x[2]; }

/* O = [a]x B by rows, B's columns crossed with a (cross_mat's operations) */
PRS_ROW_INLINE void rows_cross(const double a[3], const prs_row B[3], prs_row O[3]) {
  prs_row x = a[1] * B[2] - a[2] * B[1], y = a[2] * B[0] - a[0] * B[2], z = a[0] * B[1] - a[1] * B[0];
  O[0] = x;
  O[1] = y;
  O[2] = z;
}
/* o = a0 B0 + a1 B1 + a2 B2: row i of A B for A's row a (m3_mul's order) */
PRS_ROW_INLINE prs_row rows_comb(const double a[3], const prs_row B[3]) { return a[0] * B[0] + a[1] * B[1] + a[2] * B[2]; }

/* Set nonzero, the AVX copies are not used: tests compare the two copies'
 * bits, and start-up sets it under valgrind, which does not decode all of
 * AVX, or as PRS_NO_AVX says (defined in jacobians.c) */
extern int prs_rows_no_avx;

/* Instantiates a function twice, as name_avx (target "avx") and
 * name_sse2, each the statement stmt calling a PRS_HOT_INLINE body (so the
 * body is compiled once per target), and defines name_use_avx(), the
 * run-time choice (a load and a bit test of what the CPU has, as libgcc
 * detected it at start-up). In stmt, prs_wide is the constant 1 in the AVX
 * copy and 0 in the other: a body given it chooses at compile time between
 * a row form and the scalar form where the row form lowers badly without
 * AVX (GCC builds a 4-lane vector from scalars on the stack there), both
 * the same bits. Usage:
 *   PRS_HOT_INLINE int body(const T *a, int wide) { ... }
 *   PRS_ROWS_DISPATCH(int, f, (const T *a), return body(a, prs_wide);)
 * then call f_avx or f_sse2 as f_use_avx() says. */
#if defined(__x86_64__) || defined(__i386__)
#define PRS_ROWS_AVX_TARGET __attribute__((target("avx")))
#define PRS_ROWS_AVX_WIDE 1
#define PRS_ROWS_AVX_HERE() (!prs_rows_no_avx && __builtin_cpu_supports("avx"))
#else /* no AVX target: both copies are the generic one */
#define PRS_ROWS_AVX_TARGET
#define PRS_ROWS_AVX_WIDE 0
#define PRS_ROWS_AVX_HERE() 0
#endif
#define PRS_ROWS_DISPATCH(ret, name, params, stmt)   \
  PRS_ROWS_AVX_TARGET static ret name##_avx params { \
    const int prs_wide = PRS_ROWS_AVX_WIDE;          \
    stmt                                             \
  }                                                  \
  static ret name##_sse2 params {                    \
    const int prs_wide = 0;                          \
    stmt                                             \
  }                                                  \
  static inline int name##_use_avx(void) { return PRS_ROWS_AVX_HERE(); }

#endif
