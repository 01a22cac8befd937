/* jacobians.c — one configuration of the 3PRS: pose, passive coordinates
 * (A18-A26), the Jacobians of Section 3.1 and their time derivatives.
 *
 * Everything is computed once into a prs_state and read many times by the
 * dynamics. J_plat follows the paper: J_P pdot = J_S sdot (4, 8, 9), solved
 * by J_P's 3x3 blocks (jp_factor); its derivative reuses the same factors,
 * J_P dJplat = dJ_S - dJ_P Jplat, so no second derivative of the parasitic
 * motions is needed.
 * The other Jacobians are built from J_plat by exact chain rules:
 *   dB_i/ds   = J_plat,T - [PB_i]x J_plat,R
 *   dl_i0/ds  = (dB_i/ds - s_i0 e_i^T) / L
 *   J_alpha,i = -s_i0^T dl_i0/ds / sin(alpha_i)              from (A18)
 *   w_bar,i   = l_i0 x dl_i0/dt                              (bar in its plane)
 *   J_beta,j  = E_j^-1 R_j0^T (J_plat,R - J_wbar,j)          from (A24-A26)
 *   J_q       = W^-1 R^T J_plat,R                            (41)
 * where E is the matrix of (25). Two departures from the printed text, both
 * forced by its own definitions and checked by finite differences in the
 * tests: with alpha from (A18) the bar turns by w_i = -alpha_dot m_i0 (the
 * printed (12) has +), and the relative angular velocity of (25) is expressed
 * through R_j0 (the bar's frame, the left factor of (A24)), not R_j.
 *
 * As-built geometry (prs_model.h): the same construction holds for any
 * A_i, s_i0, m_i0, L_i, PB_i; what the symmetric geometry hid is
 *   - J_S gains (m_i0 . s_i0) in row 3 + i (the bar's plane moves with the
 *     slider when the axis is not perpendicular to it), constant in time;
 *   - alpha_i is measured in the bar's plane from sp_i (s_i0 projected into
 *     it) toward up_i: alpha = atan2(l.up, l.sp), so J_alpha = (cos(alpha)
 *     up - sin(alpha) sp)^T dl/ds, which is (A18)'s form when sp = s_i0;
 *   - the spherical rest frame's first axis m_im is R_rest^T m_i0, not m_i0;
 *   - C_i need not lie at z = 0 (the bar centre's height).
 * The symmetric model keeps the (A18) expressions exactly.
 *
 * Speed (issue 14): this is most of a simulation step. The FK hands over
 * its last evaluation (R, R PB_im, C_i -> B_i and the pose's sines and
 * cosines, kinematics.h); the other sines and cosines come from the vectors
 * (no sin(acos(x))); the dynamics read the derivatives only as the vectors
 * dJ sd (aplat, abar), computed directly; prs_state_update_parts leaves out
 * the derivative matrices, which only the stiffness and the Lua state read;
 * the Jacobians are computed by rows (rows.h: a row's three columns in one
 * vector, the same operations lane by lane, so the same bits), in an AVX
 * copy of the update chosen at run time and an SSE2 one (wide = 0: the
 * scalar forms where rows lower badly without AVX).
 * bench/core_bench.c measures it as the plant calls it. */
#include "kinematics.h"
#include "prs_model.h"
#include "rows.h"
#include "small.h"

#include <math.h>
#include <stdlib.h>

/* rows.h's switch, set at start-up: valgrind 3.19 (Debian 12) stops at an
 * AVX instruction GCC emits here ("unhandled instruction bytes"), so under
 * valgrind (its preloaded vgpreload_*.so) the SSE2 copy runs, the same
 * bits; PRS_NO_AVX=1 or 0 in the environment decides instead */
int prs_rows_no_avx;
__attribute__((constructor)) static void rows_from_env(void) { /* rows.h needs GCC or Clang anyway */
  const char *e = getenv("PRS_NO_AVX"), *pre = getenv("LD_PRELOAD");
  if (e && *e) prs_rows_no_avx = strcmp(e, "0") != 0;
  else prs_rows_no_avx = pre && strstr(pre, "vgpreload_") != NULL;
}

/* O = [a]x B for B 3x3 (columns crossed with a) */
static void cross_mat(const double a[3], const double B[3][3], double O[3][3]) {
  for (int j = 0; j < 3; j++) {
    double c[3] = {B[0][j], B[1][j], B[2][j]}, r[3];
    v3_cross(a, c, r);
    O[0][j] = r[0];
    O[1][j] = r[1];
    O[2][j] = r[2];
  }
}

static void fill_nan(double *x, int n) {
  for (int k = 0; k < n; k++) x[k] = NAN;
}
static void djq(prs_state *st, const double sd[3], const double JR[3][3], const double dJR[3][3], double cps,
                double sps, double cph, double sph);

/* X = E^-1 Y for E of (25) from the cosines and sines of beta_m, beta_n,
 *   E = [1 0 sn; 0 cm -sm cn; 0 sm cm cn],
 * in closed form: its last two rows are a rotation by beta_m scaled by
 * (1, cos beta_n). cn != 0 is the caller's check (gimbal lock). */
static void e_solve(double cm, double sm, double cn, double sn, const double Y[3][3], double X[3][3]) {
  double icn = 1.0 / cn;
  for (int j = 0; j < 3; j++) {
    double y0 = Y[0][j], y1 = Y[1][j], y2 = Y[2][j], x2 = (cm * y2 - sm * y1) * icn;
    X[0][j] = y0 - sn * x2;
    X[1][j] = cm * y1 + sm * y2;
    X[2][j] = x2;
  }
}

/* X = W^-1 Y for W of (40), W = [cph sph cps 0; -sph cph cps 0; 0 -sps 1],
 * in closed form: its first two rows are a rotation by phi scaled by
 * (1, cos psi). cps != 0 is the caller's check. */
static void w_solve(double cps, double sps, double cph, double sph, const double Y[3][3], double X[3][3]) {
  double icps = 1.0 / cps;
  for (int j = 0; j < 3; j++) {
    double y0 = Y[0][j], y1 = Y[1][j], y2 = Y[2][j], x1 = (sph * y0 + cph * y1) * icps;
    X[0][j] = cph * y0 - sph * y1;
    X[1][j] = x1;
    X[2][j] = y2 + sps * x1;
  }
}

/* J_P x = r, J_P = [A B; C D] in 3x3 blocks (rows l_i, PB_i x l_i | m0_i,
 * PB_i x m0_i): by the Schur complement S = D - C A^-1 B of the bars'
 * directions A, which no configuration of the workspace makes singular
 * (three bars at 120 deg rising toward the centre), in straight-line 3x3
 * algebra: a third of the instructions of the 6x6 LU with its pivot
 * search. Where A or S is near singular, the LU with partial pivoting. */
typedef struct {
  int lu; /* the fallback: JP holds the LU factors */
  int piv[6];
  double JP[6][6];
  double Ai[3][3], B[3][3], P[3][3], Si[3][3]; /* A^-1, B, C A^-1, S^-1 */
} jp_fact;

/* The factors from the blocks: rows l_i, PB_i x l_i, m0_i, PB_i x m0_i.
 * The products C A^-1 and (C A^-1) B by rows (m3_mul's sums lane by
 * lane: the same bits). */
PRS_HOT_INLINE int jp_factor(const double A[3][3], const double B[3][3], const double C[3][3], const double D[3][3],
                             jp_fact *f) {
  memcpy(f->B, B, sizeof f->B);
  f->lu = 0;
  /* the blocks only where both are well conditioned: A's rows are unit
   * vectors (det 0.92 at Table 1's home; 0.05 is bars 20 deg from
   * coplanar), S is scaled by its largest entry; pivoting elsewhere */
  double det;
  if (m3_inv_det(A, f->Ai, &det) && fabs(det) > 0.05) {
    prs_row Ai[3], P[3], Br[3];
    for (int r = 0; r < 3; r++) Ai[r] = row_load(f->Ai[r]), Br[r] = row_load(B[r]);
    for (int r = 0; r < 3; r++) {
      P[r] = rows_comb(C[r], Ai);
      row_store(f->P[r], P[r]);
    }
    double S[3][3], ns = 0;
    for (int r = 0; r < 3; r++) {
      prs_row Sr = row_load(D[r]) - rows_comb(f->P[r], Br);
      row_store(S[r], Sr);
    }
    for (int r = 0; r < 3; r++) ns = prs_fmax(ns, prs_fmax(prs_fmax(fabs(S[r][0]), fabs(S[r][1])), fabs(S[r][2])));
    if (m3_inv_det((const double(*)[3])S, f->Si, &det) && fabs(det) > 1e-3 * ns * ns * ns) return 1;
  }
  f->lu = 1;
  for (int r = 0; r < 3; r++)
    for (int c = 0; c < 3; c++) {
      f->JP[r][c] = A[r][c];
      f->JP[r][3 + c] = B[r][c];
      f->JP[3 + r][c] = C[r][c];
      f->JP[3 + r][3 + c] = D[r][c];
    }
  return m6_lu(f->JP, f->piv);
}

static void jp_solve1(const jp_fact *f, double x[6]) {
  if (f->lu) {
    m6_lu_solve1((const double(*)[6])f->JP, f->piv, x);
    return;
  }
  double t[3], w[3], u[3], v[3];
  m3_mulv((const double(*)[3])f->P, x, t);
  for (int k = 0; k < 3; k++) t[k] = x[3 + k] - t[k];
  m3_mulv((const double(*)[3])f->Si, t, w);
  m3_mulv((const double(*)[3])f->B, w, u);
  for (int k = 0; k < 3; k++) u[k] = x[k] - u[k];
  m3_mulv((const double(*)[3])f->Ai, u, v);
  for (int k = 0; k < 3; k++) x[k] = v[k], x[3 + k] = w[k];
}

static void jp_solve3(const jp_fact *f, double X[6][3]) {
  if (f->lu) {
    m6_lu_solve3((const double(*)[6])f->JP, f->piv, X);
    return;
  }
  for (int j = 0; j < 3; j++) {
    double x[6];
    for (int r = 0; r < 6; r++) x[r] = X[r][j];
    jp_solve1(f, x);
    for (int r = 0; r < 6; r++) X[r][j] = x[r];
  }
}

/* jp_solve1 on the three columns of X at once, X by rows (the same
 * operations per lane: the same bits) */
PRS_ROW_INLINE void jp_solve_rows(const jp_fact *f, prs_row X[6]) {
  if (f->lu) {
    double Xc[6][3];
    for (int r = 0; r < 6; r++) row_store(Xc[r], X[r]);
    m6_lu_solve3((const double(*)[6])f->JP, f->piv, Xc);
    for (int r = 0; r < 6; r++) X[r] = row_load(Xc[r]);
    return;
  }
  prs_row t[3], w[3], u[3], v[3];
  for (int k = 0; k < 3; k++) t[k] = X[3 + k] - rows_comb(f->P[k], X);
  for (int k = 0; k < 3; k++) w[k] = rows_comb(f->Si[k], t);
  for (int k = 0; k < 3; k++) u[k] = X[k] - rows_comb(f->B[k], w);
  for (int k = 0; k < 3; k++) v[k] = rows_comb(f->Ai[k], u);
  for (int k = 0; k < 3; k++) X[k] = v[k], X[3 + k] = w[k];
}

/* e_solve by rows */
PRS_ROW_INLINE void e_solve_rows(double cm, double sm, double cn, double sn, const prs_row Y[3], prs_row X[3]) {
  double icn = 1.0 / cn;
  prs_row x2 = (cm * Y[2] - sm * Y[1]) * icn;
  X[0] = Y[0] - sn * x2;
  X[1] = cm * Y[1] + sm * Y[2];
  X[2] = x2;
}

/* w_solve by rows */
PRS_ROW_INLINE void w_solve_rows(double cps, double sps, double cph, double sph, const prs_row Y[3], prs_row X[3]) {
  double icps = 1.0 / cps;
  prs_row x1 = (sph * Y[0] + cph * Y[1]) * icps;
  X[0] = cph * Y[0] - sph * Y[1];
  X[1] = x1;
  X[2] = Y[2] + sps * x1;
}

prs_status prs_state_update(const prs_model *m, prs_state *st, const double s[3], const double sd[3],
                            const prs_pose *guess, prs_error *err) {
  return prs_state_update_parts(m, st, s, sd, guess, PRS_STATE_ALL, err);
}

/* The sines and cosines of the passive angles come from the vectors they
 * are the angles of (alpha: l_i in its plane; beta: R_rel's entries), and
 * those of the pose from the direct kinematics: a transcendental call is
 * made only where the angle itself is needed (the flexures' elastic terms),
 * 30 calls fewer per update than cos(acos(x)) and the like. */
/* the update; wide: the AVX copy (rows where they pay), or not (a
 * compile-time constant of PRS_ROWS_DISPATCH) */
PRS_HOT_INLINE prs_status state_update(const prs_model *m, prs_state *st, const double s[3], const double sd[3],
                                       const prs_pose *guess, unsigned parts, const int wide, prs_error *err) {
  prs_pose q;
  const prs_pose *g = guess ? guess : (st->valid ? &st->pose : NULL);
  /* the parts left NaN by the last update with rates: a simulation asks
   * for the same parts every step and need not write 99 NaNs again */
  const unsigned nan_before = st->valid && st->rates ? ~st->parts & PRS_STATE_ALL : 0;
  int iters = 0;
  prs_fk_frame fr;
  prs_status rc = prs_fk_frame_solve(m, s, g, &q, &iters, &fr, err);
  if (rc) return rc;
  if (sd)
    for (int i = 0; i < 3; i++)
      if (!isfinite(sd[i]))
        return prs_fail(err, PRS_EINVAL, "slider velocity sd[%d] = %g is not a finite number", i + 1, sd[i]);

  for (int i = 0; i < 3; i++) {
    st->s[i] = s[i];
    st->sd[i] = sd ? sd[i] : 0.0;
  }
  st->pose = q;
  st->fk_iters = iters;
  memcpy(st->R, fr.R, sizeof st->R);
  memcpy(st->PB, fr.PB, sizeof st->PB);
  const double OP[3] = {q.px, q.py, q.pz};

  /* --- position level: points, bar frames, passive coordinates --- */
  double sal[3], cal[3];                  /* sin, cos alpha_i */
  double cbm[3], sbm[3], cbn[3], sbn[3];  /* cos, sin beta_m, beta_n */
  for (int i = 0; i < 3; i++) {
    v3_add(OP, st->PB[i], st->B[i]);
    v3_scale(fr.CB[i], 1.0 / m->Lb[i], st->l[i]);
    v3_cross(st->l[i], m->m0[i], st->n0[i]);
    /* alpha as the rest angle plus the flexure's small bending, measured
     * from the rest direction (cr, sr): small.h's series instead of acos */
    const double cr = m->alpha_rest_cs[i][0], sr = m->alpha_rest_cs[i][1];
    double ay, ax; /* alpha's bending as atan2(ay, ax) */
    if (m->symmetric) { /* (A18); sin from cos: alpha is far from 0 and 180 deg */
      double c = prs_clamp1(v3_dot(st->l[i], m->s0[i])), sa = sqrt((1 - c) * (1 + c));
      ay = sa * cr - c * sr;
      ax = c * cr + sa * sr;
      cal[i] = c;
      sal[i] = sa;
    } else {
      double y = v3_dot(st->l[i], m->up[i]), x = v3_dot(st->l[i], m->sp[i]), r = sqrt(x * x + y * y);
      ay = y * cr - x * sr;
      ax = x * cr + y * sr;
      cal[i] = x / r; /* r ~ 1: l_i is a unit vector in the bar's plane */
      sal[i] = y / r;
    }
    st->zG[i] = 0.5 * (st->B[i][2] + m->OA[i][2] + s[i] * m->s0[i][2]);
    /* R_i = R [m_im n_im l_im] (A23); R_rel = R_i0^T R_i (A24), of which
     * (A26) reads the last column and the first row only: by rows, row k
     * of R [m_im n_im l_im] is R's row k times the rows (m_im,j n_im,j
     * l_im,j), so lane 0 is (R m_im)_k as m3_mulv sums it */
    double Rrel[3][3], ang[4];
    if (wide) {
      prs_row Mr[3], RM[3];
      for (int j = 0; j < 3; j++) {
        const double mj[3] = {m->mm[i][j], m->nm[i][j], m->lm[i][j]};
        Mr[j] = row_load(mj);
      }
      for (int k = 0; k < 3; k++) RM[k] = rows_comb(st->R[k], Mr);
      prs_row r0 = rows_comb(m->m0[i], RM); /* R_rel's first row */
      Rrel[0][0] = r0[0];
      Rrel[0][1] = r0[1];
      Rrel[0][2] = r0[2];
      Rrel[1][2] = rows_comb(st->n0[i], RM)[2];
      Rrel[2][2] = rows_comb(st->l[i], RM)[2];
    } else {
      double Rm[3], Rn[3], Rl[3];
      m3_mulv((const double(*)[3])st->R, m->mm[i], Rm);
      m3_mulv((const double(*)[3])st->R, m->nm[i], Rn);
      m3_mulv((const double(*)[3])st->R, m->lm[i], Rl);
      Rrel[0][0] = v3_dot(m->m0[i], Rm);
      Rrel[0][1] = v3_dot(m->m0[i], Rn);
      Rrel[0][2] = v3_dot(m->m0[i], Rl);
      Rrel[1][2] = v3_dot(st->n0[i], Rl);
      Rrel[2][2] = v3_dot(st->l[i], Rl);
    }
    /* (A26); the flexures bend by a few degrees: small.h's series, the
     * bar's four angles in one row */
    double sn = prs_clamp1(Rrel[0][2]), rm = sqrt(Rrel[1][2] * Rrel[1][2] + Rrel[2][2] * Rrel[2][2]);
    double cn = sqrt((1 - sn) * (1 + sn));
    if (wide) {
      prs_row a = row_atan2_small((prs_row){ay, -Rrel[1][2], sn, -Rrel[0][1]}, (prs_row){ax, Rrel[2][2], cn, Rrel[0][0]});
      for (int k = 0; k < 4; k++) ang[k] = a[k];
    } else {
      ang[0] = prs_atan2_small(ay, ax);
      ang[1] = prs_atan2_small(-Rrel[1][2], Rrel[2][2]);
      ang[2] = prs_atan2_small(sn, cn);
      ang[3] = prs_atan2_small(-Rrel[0][1], Rrel[0][0]);
    }
    st->alpha[i] = m->alpha_rest[i] + ang[0];
    st->beta[i][0] = ang[1];
    st->beta[i][1] = ang[2]; /* asin(sn) */
    st->beta[i][2] = ang[3];
    if (rm > 0) {
      cbm[i] = Rrel[2][2] / rm;
      sbm[i] = -Rrel[1][2] / rm;
    } else { /* atan2(0, 0) = 0 */
      cbm[i] = 1;
      sbm[i] = 0;
    }
    sbn[i] = sn;
    cbn[i] = cn;
  }

  /* --- J_plat = J_P^-1 J_S (4, 8, 9, 10) --- */
  /* The Jacobians by rows (rows.h): each row's three columns in one
   * vector, the column-by-column scalar operations lane by lane */
  double JA[3][3], JB[3][3], JC[3][3], JD[3][3]; /* J_P's blocks: rows l_i, PB_i x l_i | m0_i, PB_i x m0_i */
  jp_fact jf;
  for (int i = 0; i < 3; i++) {
    v3_copy(st->l[i], JA[i]);
    v3_cross(st->PB[i], st->l[i], JB[i]);
    v3_copy(m->m0[i], JC[i]);
    v3_cross(st->PB[i], m->m0[i], JD[i]);
  }
  prs_row Jp4[6];
  for (int i = 0; i < 3; i++) {
    Jp4[i] = row_unit(i, v3_dot(m->s0[i], st->l[i]));
    Jp4[3 + i] = row_unit(i, m->ms[i]);
  }
  if (!jp_factor((const double(*)[3])JA, (const double(*)[3])JB, (const double(*)[3])JC, (const double(*)[3])JD, &jf))
    return prs_fail(err, PRS_ESINGULAR, "platform Jacobian J_P is singular at s = (%g, %g, %g) mm", s[0] * 1e3,
                    s[1] * 1e3, s[2] * 1e3);
  jp_solve_rows(&jf, Jp4);
  for (int r = 0; r < 6; r++) row_store(st->Jplat[r], Jp4[r]);
  const double(*Jp)[3] = (const double(*)[3])st->Jplat;
  const prs_row *JT4 = Jp4, *JR4 = Jp4 + 3;

  /* --- per bar: dB/ds, dl/ds, J_alpha, J_beta, J_bar --- */
  prs_row Jl4[3][3];
  for (int i = 0; i < 3; i++) {
    prs_row t[3];
    double iL = 1.0 / m->Lb[i]; /* multiplications: 27 divisions cost ~40 ns */
    rows_cross(st->PB[i], JR4, t);
    for (int k = 0; k < 3; k++) {
      prs_row jb = JT4[k] - t[k], e = row_unit(i, m->s0[i][k]); /* dB/ds; dC/ds */
      Jl4[i][k] = (jb - e) * iL;
      row_store(st->Jbar[i][k], 0.5 * (e + jb));
    }
    double sa = sal[i], isa = 1.0 / sa;
    prs_row ja;
    if (m->symmetric) ja = -rows_comb(m->s0[i], Jl4[i]) * isa;
    else {
      double ca = cal[i], a[3];
      for (int k = 0; k < 3; k++) a[k] = ca * m->up[i][k] - sa * m->sp[i][k];
      ja = rows_comb(a, Jl4[i]);
    }
    row_store(st->Jalpha[i], ja);
    row_store(st->Jbar[i][3], ja);
    /* J_beta = E^-1 R_i0^T (J_R - [l]x J_l) without forming [l]x J_l:
     * R_i0^T [l]x v = ((m0 x l).v, (n0 x l).v, 0) for the columns m0, n0,
     * l of R_i0; E by e_solve */
    if (!(fabs(cbn[i]) > 1e-14))
      return prs_fail(err, PRS_ESINGULAR, "spherical joint %d at gimbal lock (beta_n = %g deg)", i + 1,
                      st->beta[i][1] * 180 / M_PI);
    double ml[3], nl[3];
    v3_cross(m->m0[i], st->l[i], ml);
    v3_cross(st->n0[i], st->l[i], nl);
    prs_row Y[3], X[3];
    Y[0] = rows_comb(m->m0[i], JR4) - rows_comb(ml, Jl4[i]);
    Y[1] = rows_comb(st->n0[i], JR4) - rows_comb(nl, Jl4[i]);
    Y[2] = rows_comb(st->l[i], JR4);
    e_solve_rows(cbm[i], sbm[i], cbn[i], sbn[i], Y, X);
    for (int k = 0; k < 3; k++) row_store(st->Jbeta[i][k], X[k]);
  }

  /* --- J_q = W^-1 R^T J_plat,R (40, 41) --- */
  double cps = fr.cps, sps = fr.sps, cph = fr.cph, sph = fr.sph;
  if (!(fabs(cps) > 1e-14))
    return prs_fail(err, PRS_ESINGULAR, "orientation angles singular (psi = %g deg)", q.psi * 180 / M_PI);
  {
    prs_row Rb[3], Jq4[3];
    for (int k = 0; k < 3; k++) {
      const double rk[3] = {st->R[0][k], st->R[1][k], st->R[2][k]};
      Rb[k] = rows_comb(rk, JR4);
      row_store(st->JRb[k], Rb[k]);
    }
    w_solve_rows(cps, sps, cph, sph, Rb, Jq4);
    for (int k = 0; k < 3; k++) row_store(st->Jq[k], Jq4[k]);
  }

  st->valid = 1;
  st->rates = sd != NULL;
  st->parts = parts & PRS_STATE_ALL ? (parts & PRS_STATE_ALL) | PRS_STATE_DJ : 0;
  if (!sd) {
    memset(st->dJplat, 0, sizeof st->dJplat);
    memset(st->dJalpha, 0, sizeof st->dJalpha);
    memset(st->dJbar, 0, sizeof st->dJbar);
    memset(st->dJbeta, 0, sizeof st->dJbeta);
    memset(st->dJq, 0, sizeof st->dJq);
    memset(st->vp, 0, sizeof st->vp);
    memset(st->wp, 0, sizeof st->wp);
    memset(st->wb, 0, sizeof st->wb);
    memset(st->alphad, 0, sizeof st->alphad);
    memset(st->betad, 0, sizeof st->betad);
    memset(st->aplat, 0, sizeof st->aplat);
    memset(st->abar, 0, sizeof st->abar);
    return PRS_OK;
  }

  /* --- rates --- */
  for (int k = 0; k < 3; k++) {
    st->vp[k] = Jp[k][0] * sd[0] + Jp[k][1] * sd[1] + Jp[k][2] * sd[2];
    st->wp[k] = Jp[3 + k][0] * sd[0] + Jp[3 + k][1] * sd[1] + Jp[3 + k][2] * sd[2];
  }
  m3_tmulv((const double(*)[3])st->R, st->wp, st->wb);
  double PBd[3][3], ld[3][3];
  for (int i = 0; i < 3; i++) {
    v3_cross(st->wp, st->PB[i], PBd[i]);
    for (int k = 0; k < 3; k++) ld[i][k] = row_dot(Jl4[i][k], sd);
    st->alphad[i] = st->Jalpha[i][0] * sd[0] + st->Jalpha[i][1] * sd[1] + st->Jalpha[i][2] * sd[2];
    m3_mulv((const double(*)[3])st->Jbeta[i], sd, st->betad[i]);
  }

  /* the velocity-product accelerations dJ sd, all the dynamics read of the
   * derivatives, straight from their definitions as vectors (one solve with
   * J_P's factors instead of dJ_plat's three, no 3x3 products):
   *   J_P a_plat = dJ_S sd - dJ_P (v_P, w),  a_B,i = a_T - PBd_i x w - PB_i x a_R
   * computed the same way on every path, so the dynamics are bit-identical
   * whichever parts are asked for. */
  {
    double a[6];
    for (int i = 0; i < 3; i++) {
      double a1[3], a2[3], c1[3], c2[3];
      v3_cross(PBd[i], st->l[i], a1);
      v3_cross(st->PB[i], ld[i], a2);
      v3_add(a1, a2, c1);
      v3_cross(PBd[i], m->m0[i], c2);
      a[i] = v3_dot(m->s0[i], ld[i]) * sd[i] - (v3_dot(ld[i], st->vp) + v3_dot(c1, st->wp));
      a[3 + i] = -v3_dot(c2, st->wp);
    }
    jp_solve1(&jf, a);
    memcpy(st->aplat, a, sizeof a);
    for (int i = 0; i < 3; i++) {
      double t1[3], t2[3], aB[3], iL = 1.0 / m->Lb[i];
      v3_cross(PBd[i], st->wp, t1);
      v3_cross(st->PB[i], &a[3], t2);
      for (int k = 0; k < 3; k++) {
        aB[k] = a[k] - t1[k] - t2[k];
        st->abar[i][k] = 0.5 * aB[k];
      }
      double sa = sal[i], ca = cal[i], ad = st->alphad[i];
      if (m->symmetric) st->abar[i][3] = -(v3_dot(m->s0[i], aB) * iL + ad * ca * ad) / sa;
      else {
        double u[3], b[3];
        for (int k = 0; k < 3; k++) {
          u[k] = ca * m->up[i][k] - sa * m->sp[i][k];
          b[k] = -ad * (sa * m->up[i][k] + ca * m->sp[i][k]);
        }
        st->abar[i][3] = v3_dot(u, aB) * iL + v3_dot(b, ld[i]);
      }
    }
  }

  double dJR[3][3], JR[3][3];
  const int need_dj = (parts & PRS_STATE_ALL) != 0;
  if (need_dj) {
    double Jl[3][3][3];
    for (int i = 0; i < 3; i++)
      for (int k = 0; k < 3; k++) row_store(Jl[i][k], Jl4[i][k]);
    for (int k = 0; k < 3; k++) row_store(JR[k], JR4[k]);
    /* dJ_plat = J_P^-1 (dJ_S - dJ_P J_plat) */
    double dJP[6][6];
    for (int i = 0; i < 3; i++) {
      double a1[3], a2[3], c1[3], c2[3];
      v3_cross(PBd[i], st->l[i], a1);
      v3_cross(st->PB[i], ld[i], a2);
      v3_add(a1, a2, c1);
      v3_cross(PBd[i], m->m0[i], c2);
      for (int k = 0; k < 3; k++) {
        dJP[i][k] = ld[i][k];
        dJP[i][3 + k] = c1[k];
        dJP[3 + i][k] = 0;
        dJP[3 + i][3 + k] = c2[k];
      }
    }
    double rhs[6][3];
    for (int r = 0; r < 3; r++)
      for (int j = 0; j < 3; j++) {
        double acc = r == j ? v3_dot(m->s0[r], ld[r]) : 0.0;
        for (int k = 0; k < 6; k++) acc -= dJP[r][k] * Jp[k][j];
        rhs[r][j] = acc;
      }
    for (int r = 3; r < 6; r++) /* dJP[3 + i][0..2] = 0: the same sums */
      for (int j = 0; j < 3; j++) {
        double acc = 0.0;
        for (int k = 3; k < 6; k++) acc -= dJP[r][k] * Jp[k][j];
        rhs[r][j] = acc;
      }
    jp_solve3(&jf, rhs);
    memcpy(st->dJplat, rhs, sizeof rhs);
    double dJT[3][3];
    for (int k = 0; k < 3; k++)
      for (int j = 0; j < 3; j++) {
        dJT[k][j] = rhs[k][j];
        dJR[k][j] = rhs[3 + k][j];
      }

    for (int i = 0; i < 3; i++) {
      /* dJB = dJT - [PBd]x JR - [PB]x dJR ; dJl = dJB / L */
      double t1[3][3], t2[3][3], dJB[3][3], dJl[3][3], iL = 1.0 / m->Lb[i];
      cross_mat(PBd[i], (const double(*)[3])JR, t1);
      cross_mat(st->PB[i], (const double(*)[3])dJR, t2);
      for (int k = 0; k < 3; k++)
        for (int j = 0; j < 3; j++) {
          dJB[k][j] = dJT[k][j] - t1[k][j] - t2[k][j];
          dJl[k][j] = dJB[k][j] * iL;
        }
      double sa = sal[i], ca = cal[i], isa = 1.0 / sa;
      if (m->symmetric)
        for (int j = 0; j < 3; j++) {
          double sdl = m->s0[i][0] * dJl[0][j] + m->s0[i][1] * dJl[1][j] + m->s0[i][2] * dJl[2][j];
          st->dJalpha[i][j] = -(sdl + st->Jalpha[i][j] * ca * st->alphad[i]) * isa;
        }
      else {
        /* d/dt (ca up - sa sp) = -alphad (sa up + ca sp) */
        double a[3], b[3];
        for (int k = 0; k < 3; k++) {
          a[k] = ca * m->up[i][k] - sa * m->sp[i][k];
          b[k] = -st->alphad[i] * (sa * m->up[i][k] + ca * m->sp[i][k]);
        }
        for (int j = 0; j < 3; j++)
          st->dJalpha[i][j] = a[0] * dJl[0][j] + a[1] * dJl[1][j] + a[2] * dJl[2][j] + b[0] * Jl[i][0][j] +
                              b[1] * Jl[i][1][j] + b[2] * Jl[i][2][j];
      }
      for (int k = 0; k < 3; k++)
        for (int j = 0; j < 3; j++) st->dJbar[i][k][j] = 0.5 * dJB[k][j];
      for (int j = 0; j < 3; j++) st->dJbar[i][3][j] = st->dJalpha[i][j];
      if (!(parts & PRS_STATE_DJBETA)) continue;
      /* dJ_wbar = [ld]x Jl + [l]x dJl */
      double dJwb[3][3];
      cross_mat(ld[i], (const double(*)[3])Jl[i], t1);
      cross_mat(st->l[i], (const double(*)[3])dJl, t2);
      for (int k = 0; k < 3; k++)
        for (int j = 0; j < 3; j++) dJwb[k][j] = t1[k][j] + t2[k][j];
      /* dJ_beta = E^-1 (-dE J_beta + dR_i0^T X + R_i0^T dX), X = J_R - J_wbar */
      double Jwb[3][3], X[3][3];
      cross_mat(st->l[i], (const double(*)[3])Jl[i], Jwb);
      for (int k = 0; k < 3; k++)
        for (int j = 0; j < 3; j++) X[k][j] = JR[k][j] - Jwb[k][j];
      double bmd = st->betad[i][0], bnd = st->betad[i][1];
      double cm = cbm[i], sm = sbm[i], cn = cbn[i], sn = sbn[i];
      double dE[3][3] = {{0, 0, cn * bnd},
                         {0, -sm * bmd, -cm * cn * bmd + sm * sn * bnd},
                         {0, cm * bmd, -sm * cn * bmd - cm * sn * bnd}};
      double nd[3];
      v3_cross(ld[i], m->m0[i], nd);
      double dRi0[3][3];
      for (int k = 0; k < 3; k++) {
        dRi0[k][0] = 0;
        dRi0[k][1] = nd[k];
        dRi0[k][2] = ld[i][k];
      }
      double dX[3][3], A1[3][3], A2[3][3], A3[3][3], S[3][3], Ri0[3][3]; /* R_i0: columns m0, n0, l */
      for (int k = 0; k < 3; k++) {
        Ri0[k][0] = m->m0[i][k];
        Ri0[k][1] = st->n0[i][k];
        Ri0[k][2] = st->l[i][k];
      }
      for (int k = 0; k < 3; k++)
        for (int j = 0; j < 3; j++) dX[k][j] = dJR[k][j] - dJwb[k][j];
      m3_mul((const double(*)[3])dE, (const double(*)[3])st->Jbeta[i], A1);
      m3_tmul((const double(*)[3])dRi0, (const double(*)[3])X, A2);
      m3_tmul((const double(*)[3])Ri0, (const double(*)[3])dX, A3);
      for (int k = 0; k < 3; k++)
        for (int j = 0; j < 3; j++) S[k][j] = -A1[k][j] + A2[k][j] + A3[k][j];
      e_solve(cm, sm, cn, sn, (const double(*)[3])S, st->dJbeta[i]);
    }
  } else if (!(nan_before & PRS_STATE_DJ)) {
    fill_nan(&st->dJplat[0][0], 18);
    fill_nan(&st->dJalpha[0][0], 9);
    fill_nan(&st->dJbar[0][0][0], 36);
  }
  if (!(parts & PRS_STATE_DJBETA) && !(nan_before & PRS_STATE_DJBETA)) fill_nan(&st->dJbeta[0][0][0], 27);
  if (parts & PRS_STATE_DJQ) djq(st, sd, (const double(*)[3])JR, (const double(*)[3])dJR, cps, sps, cph, sph);
  else if (!(nan_before & PRS_STATE_DJQ)) fill_nan(&st->dJq[0][0], 9);
  /* every derivative is quadratic in sd: a huge sd overflows them all.
   * Independent compares (no chain of dependent additions: that cost 80 ns) */
  int bad = 0;
  if (need_dj) { /* the matrices, linear in sd (aplat, abar may overflow first: the dynamics say so) */
    for (int k = 0; k < 18; k++) bad |= !(fabs((&st->dJplat[0][0])[k]) <= 1.79e308);
    for (int k = 0; k < 9; k++) bad |= !(fabs((&st->dJalpha[0][0])[k]) <= 1.79e308);
  } else { /* without them, the vectors dJ sd the dynamics would read */
    for (int k = 0; k < 6; k++) bad |= !(fabs(st->aplat[k]) <= 1.79e308);
    for (int k = 0; k < 12; k++) bad |= !(fabs((&st->abar[0][0])[k]) <= 1.79e308);
  }
  if (parts & PRS_STATE_DJBETA)
    for (int k = 0; k < 27; k++) bad |= !(fabs((&st->dJbeta[0][0][0])[k]) <= 1.79e308);
  if (parts & PRS_STATE_DJQ)
    for (int k = 0; k < 9; k++) bad |= !(fabs((&st->dJq[0][0])[k]) <= 1.79e308);
  if (bad) {
    st->rates = 0;
    return prs_fail(err, PRS_EINVAL,
                    "slider velocity sd = (%g, %g, %g) m/s is too large: the Jacobian derivatives overflow", sd[0],
                    sd[1], sd[2]);
  }
  return PRS_OK;
}

PRS_ROWS_DISPATCH(prs_status, update,
                  (const prs_model *m, prs_state *st, const double s[3], const double sd[3], const prs_pose *guess,
                   unsigned parts, prs_error *err),
                  return state_update(m, st, s, sd, guess, parts, prs_wide, err);)

prs_status prs_state_update_parts(const prs_model *m, prs_state *st, const double s[3], const double sd[3],
                                  const prs_pose *guess, unsigned parts, prs_error *err) {
  if (update_use_avx()) return update_avx(m, st, s, sd, guess, parts, err);
  return update_sse2(m, st, s, sd, guess, parts, err);
}

void prs_state_move(const prs_state *st, const double ds[3], prs_pose *q) {
  for (int j = 0; j < 3; j++) {
    q->px += st->Jplat[0][j] * ds[j];
    q->py += st->Jplat[1][j] * ds[j];
    q->pz += st->Jplat[2][j] * ds[j];
    q->psi += st->Jq[0][j] * ds[j];
    q->theta += st->Jq[1][j] * ds[j];
    q->phi += st->Jq[2][j] * ds[j];
  }
}

/* dJ_q = W^-1 (-dW J_q + dR^T J_R + R^T dJ_R), dR^T = -R^T [w]x */
static void djq(prs_state *st, const double sd[3], const double JR[3][3], const double dJR[3][3], double cps,
                double sps, double cph, double sph) {
  double qd[3];
  m3_mulv((const double(*)[3])st->Jq, sd, qd);
  double psd = qd[0], phd = qd[2];
  double dW[3][3] = {{-sph * phd, cph * cps * phd - sph * sps * psd, 0},
                     {-cph * phd, -sph * cps * phd - cph * sps * psd, 0},
                     {0, -cps * psd, 0}};
  double A1[3][3], wJR[3][3], A2[3][3], A3[3][3], S[3][3];
  m3_mul((const double(*)[3])dW, (const double(*)[3])st->Jq, A1);
  cross_mat(st->wp, JR, wJR);
  m3_tmul((const double(*)[3])st->R, (const double(*)[3])wJR, A2);
  m3_tmul((const double(*)[3])st->R, dJR, A3);
  for (int k = 0; k < 3; k++)
    for (int j = 0; j < 3; j++) S[k][j] = -A1[k][j] - A2[k][j] + A3[k][j];
  w_solve(cps, sps, cph, sph, (const double(*)[3])S, st->dJq);
}
