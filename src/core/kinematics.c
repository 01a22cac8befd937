/* kinematics.c — parasitic motions (A6), inverse kinematics (A13) and direct
 * kinematics (A17) of the 3PRS: the paper's closed forms for Table 1's
 * symmetric geometry, and Newton on the constraints for an as-built one.
 *
 * Symmetric (m->symmetric): the direct kinematics is Newton on the three
 * loop-closure equations f_i = (|OB_i - OC_i|^2 - L^2) / 2L (the paper's
 * (A17), scaled to metres) in the three free coordinates q = (pz, psi,
 * theta); px, py, phi are eliminated through (A6) exactly. The Jacobian is
 * analytic: the platform twist per unit dq_k is (v_k, w_k) with the chain
 * rule through phi(psi, theta), so df_i/dq_k = l_i . (v_k + w_k x PB_i).
 *
 * General (any other geometry, see prs_model.h): the constraints per leg
 * are f_i = (|B_i - C_i|^2 - L_i^2) / 2L_i = 0 and g_i = (B_i - C_i) . m_i0
 * = 0 with C_i = A_i + s_i s_i0, B_i = P + R PB_i.
 *  - IK, given (pz, psi, theta): s_i(B_i) is the minus root of f_i = 0
 *    (A13), so the unknowns are x = (px, py, phi) and the equations the
 *    three g_i(x) = 0, by Newton with dg_i = (m_i0 - (m_i0.s_i0) / (l_i.s_i0)
 *    l_i) . dB_i (the slider follows B_i along its line). Started from (A6)
 *    plus the as-built home's offsets, it takes 2-3 steps.
 *  - FK, given s: the six equations (f_i, g_i) in the six pose coordinates
 *    by Newton; the Jacobian is the paper's J_P (4, 8) times the map from
 *    angle rates to the angular velocity (Ry e_x, e_y, R e_z), and each
 *    step eliminates the planarity block first (fk_step), which costs two
 *    3x3 inverses instead of a pivoting 6x6 LU.
 * Near a computed state (prs_fk_near: the encoder's sliders a belt's
 * stretch from the true ones), the symmetric FK is a chord iteration on
 * the state's own Jacobians, which hold the inverse of the loop-closure
 * Jacobian; see there.
 * Converged solutions are checked to be the assembly mode of the IK branch
 * (0 < alpha_i < 90 deg: every bar rises from its slider toward the
 * centre), because Newton can land on a mirror configuration from a poor
 * guess, and a pose of the mirror mode (below the base) has the same IK
 * roots: it is refused, not silently mapped to the upper mode. */
#include "kinematics.h"
#include "prs_model.h"
#include "small.h"

#include <math.h>

/* Trigonometry of one orientation. phi is never needed as an angle inside
 * the solvers: (A6) gives it as atan(N/D), so cos and sin of phi follow
 * algebraically as D/r and N/r, which saves an atan2 and a sincos per
 * evaluation (the IK is dominated by its trigonometry). */
typedef struct {
  double cps, sps, cth, sth, cph, sph;
} trig_t;

PRS_HOT_INLINE void orient(double psi, double theta, trig_t *t) {
  t->cps = cos(psi);
  t->sps = sin(psi);
  t->cth = cos(theta);
  t->sth = sin(theta);
  double N = t->sps * t->sth, D = t->cps + t->cth, r = sqrt(N * N + D * D);
  if (r > 0) {
    t->cph = D / r;
    t->sph = N / r;
  } else { /* psi = theta = +-90 deg: atan2(0, 0) = 0 */
    t->cph = 1;
    t->sph = 0;
  }
}

PRS_HOT_INLINE void rot_from(const trig_t *t, double R[3][3]) {
  R[0][0] = t->cth * t->cph + t->sps * t->sth * t->sph;
  R[0][1] = -t->cth * t->sph + t->sps * t->sth * t->cph;
  R[0][2] = t->cps * t->sth;
  R[1][0] = t->cps * t->sph;
  R[1][1] = t->cps * t->cph;
  R[1][2] = -t->sps;
  R[2][0] = -t->sth * t->cph + t->sps * t->cth * t->sph;
  R[2][1] = t->sth * t->sph + t->sps * t->cth * t->cph;
  R[2][2] = t->cps * t->cth;
}

/* (A6) px, py */
PRS_HOT_INLINE void parasitic_xy(double b, const trig_t *t, double *px, double *py) {
  *px = 0.5 * b * (t->cth * t->cph + t->sps * t->sth * t->sph - t->cps * t->cph);
  *py = -b * t->cps * t->sph;
}

void prs_rotation(double psi, double theta, double phi, double R[3][3]) {
  trig_t t = {cos(psi), sin(psi), cos(theta), sin(theta), cos(phi), sin(phi)};
  rot_from(&t, R);
}

PRS_NOINLINE static prs_status ik_general(const prs_model *m, prs_pose *q, double s[3], prs_error *err);

void prs_parasitic(const prs_model *m, double psi, double theta, double *phi, double *px, double *py) {
  if (!m->symmetric) {
    prs_pose q = {0, 0, m->pz_home, psi, theta, 0};
    double s[3];
    if (!isfinite(psi) || !isfinite(theta) || ik_general(m, &q, s, NULL)) q.phi = q.px = q.py = NAN;
    if (phi) *phi = q.phi;
    if (px) *px = q.px;
    if (py) *py = q.py;
    return;
  }
  trig_t t;
  orient(psi, theta, &t);
  double x, y;
  parasitic_xy(m->p.b, &t, &x, &y);
  if (phi) *phi = prs_atan2_small(t.sps * t.sth, t.cps + t.cth); /* (A6), as the FK computes it; equals atan for cps + cth > 0 */
  if (px) *px = x;
  if (py) *py = y;
}

void prs_pose_complete(const prs_model *m, prs_pose *pose) {
  if (m->symmetric) {
    prs_parasitic(m, pose->psi, pose->theta, &pose->phi, &pose->px, &pose->py);
    return;
  }
  double s[3];
  if (!isfinite(pose->pz) || !isfinite(pose->psi) || !isfinite(pose->theta) || ik_general(m, pose, s, NULL))
    pose->px = pose->py = pose->phi = NAN;
}

/* B_i = OP + R PB_im for all i (PB_im has no z component). */
PRS_HOT_INLINE void spherical_points(const prs_model *m, double pz, const trig_t *t, double R[3][3],
                                     double PB[3][3], double B[3][3]) {
  double px, py;
  rot_from(t, R);
  parasitic_xy(m->p.b, t, &px, &py);
  for (int i = 0; i < 3; i++) {
    const double *pm = m->PBm[i];
    for (int k = 0; k < 3; k++) PB[i][k] = R[k][0] * pm[0] + R[k][1] * pm[1];
    B[i][0] = px + PB[i][0];
    B[i][1] = py + PB[i][1];
    B[i][2] = pz + PB[i][2];
  }
}

static prs_status unreachable(int i, double dist, double L, double pz, double psi, double theta, prs_error *err) {
  return prs_fail(err, PRS_EUNREACHABLE,
                  "pose unreachable by actuator %d: B_%d is %.6g mm from the slider line, "
                  "more than L = %.6g mm (pz = %.6g mm, psi = %.6g deg, theta = %.6g deg)",
                  i + 1, i + 1, dist * 1e3, L * 1e3, pz * 1e3, psi * 180 / M_PI, theta * 180 / M_PI);
}

/* The mirror assembly below the base solves (A13) too, with the bar
 * pointing down from its slider: refuse it. */
static prs_status mirror(int i, double h, double pz, double psi, double theta, prs_error *err) {
  return prs_fail(err, PRS_EUNREACHABLE,
                  "pose belongs to the other assembly mode: bar %d would point %s from its slider (B_%d %.6g mm "
                  "%s C_%d; the mirror configuration below the base) (pz = %.6g mm, psi = %.6g deg, theta = %.6g deg)",
                  i + 1, h < 0 ? "downward" : "sideways", i + 1, fabs(h) * 1e3, h < 0 ? "below" : "level with", i + 1,
                  pz * 1e3, psi * 180 / M_PI, theta * 180 / M_PI);
}

static prs_status ik_symmetric(const prs_model *m, double pz, double psi, double theta, double s[3], prs_error *err) {
  trig_t t;
  orient(psi, theta, &t);
  double R[3][3], PB[3][3], B[3][3], L = m->p.L;
  spherical_points(m, pz, &t, R, PB, B);
  for (int i = 0; i < 3; i++) {
    double AB[3];
    v3_sub(B[i], m->OA[i], AB);
    double c = v3_dot(m->s0[i], AB);
    double perp2 = v3_dot(AB, AB) - c * c; /* squared distance of B_i from actuator i's line */
    double disc = L * L - perp2;
    if (!(disc >= 0)) return unreachable(i, sqrt(perp2), L, pz, psi, theta, err);
    if (!(B[i][2] > 0)) return mirror(i, B[i][2], pz, psi, theta, err); /* C_i is at z = 0 */
    s[i] = c - sqrt(disc); /* (A13), minus branch: slider outside of B */
  }
  return PRS_OK;
}

/* General IK: Newton on the planarity conditions g_i(px, py, phi) = 0 with
 * s_i from (A13) at every step. Fills q->px, py, phi and s. */
static prs_status ik_general(const prs_model *m, prs_pose *q, double s[3], prs_error *err) {
  const double pz = q->pz;
  trig_t t;
  orient(q->psi, q->theta, &t);
  double px, py;
  parasitic_xy(m->p.b, &t, &px, &py);
  double phi = atan2(t.sph, t.cph) + m->home.phi;
  px += m->home.px;
  py += m->home.py;
  double CB[3][3];
  const int maxit = 30;
  for (int it = 0;; it++) {
    t.cph = cos(phi);
    t.sph = sin(phi);
    double R[3][3], g[3], J[3][3], gmax = 0;
    rot_from(&t, R);
    const double w[3] = {R[0][2], R[1][2], R[2][2]}; /* d/dphi: rotation about R e_z */
    for (int i = 0; i < 3; i++) {
      double PB[3], AB[3], wPB[3], k[3];
      m3_mulv((const double(*)[3])R, m->PBm[i], PB);
      AB[0] = px + PB[0] - m->OA[i][0];
      AB[1] = py + PB[1] - m->OA[i][1];
      AB[2] = pz + PB[2] - m->OA[i][2];
      double c = v3_dot(m->s0[i], AB), perp2 = v3_dot(AB, AB) - c * c, L = m->Lb[i], disc = L * L - perp2;
      if (!(disc >= 0)) return unreachable(i, sqrt(perp2), L, pz, q->psi, q->theta, err);
      double r = sqrt(disc); /* = (B_i - C_i) . s_i0 */
      s[i] = c - r;
      for (int j = 0; j < 3; j++) CB[i][j] = AB[j] - s[i] * m->s0[i][j];
      g[i] = v3_dot(CB[i], m->m0[i]);
      gmax = prs_fmax(gmax, fabs(g[i]));
      double kk = m->ms[i] / r;
      for (int j = 0; j < 3; j++) k[j] = m->m0[i][j] - kk * CB[i][j];
      v3_cross(w, PB, wPB);
      J[i][0] = k[0];
      J[i][1] = k[1];
      J[i][2] = v3_dot(k, wPB);
    }
    if (gmax <= 1e-14) break; /* metres; quadratic convergence lands far below */
    double Ji[3][3], dx[3];
    if (it == maxit || !isfinite(gmax) || !m3_inv((const double(*)[3])J, Ji))
      return prs_fail(err, PRS_ENOCONV,
                      "the planarity conditions did not converge for pz = %.6g mm, psi = %.6g deg, theta = %.6g deg "
                      "(residual %.3g mm after %d steps)",
                      pz * 1e3, q->psi * 180 / M_PI, q->theta * 180 / M_PI, gmax * 1e3, it);
    m3_mulv((const double(*)[3])Ji, g, dx);
    px -= dx[0];
    py -= dx[1];
    phi -= dx[2];
  }
  for (int i = 0; i < 3; i++) {
    double h = v3_dot(CB[i], m->up[i]);
    if (!(h > 0)) return mirror(i, h, pz, q->psi, q->theta, err);
  }
  q->px = px;
  q->py = py;
  q->phi = phi;
  return PRS_OK;
}

static prs_status check_pose_finite(double pz, double psi, double theta, prs_error *err) {
  if (!isfinite(pz) || !isfinite(psi) || !isfinite(theta))
    return prs_fail(err, PRS_EINVAL, "pose is not finite (pz = %g m, psi = %g rad, theta = %g rad)", pz, psi, theta);
  return PRS_OK;
}

prs_status prs_ik(const prs_model *m, double pz, double psi, double theta, double s[3], prs_error *err) {
  prs_status rc = check_pose_finite(pz, psi, theta, err);
  if (rc) return rc;
  if (m->symmetric) return ik_symmetric(m, pz, psi, theta, s, err);
  prs_pose q = {0, 0, pz, psi, theta, 0};
  return ik_general(m, &q, s, err);
}

prs_status prs_ik_pose(const prs_model *m, prs_pose *pose, double s[3], prs_error *err) {
  prs_status rc = check_pose_finite(pose->pz, pose->psi, pose->theta, err);
  if (rc) return rc;
  if (!m->symmetric) return ik_general(m, pose, s, err);
  if ((rc = ik_symmetric(m, pose->pz, pose->psi, pose->theta, s, err))) return rc;
  prs_parasitic(m, pose->psi, pose->theta, &pose->phi, &pose->px, &pose->py);
  return PRS_OK;
}

/* Residual (scaled to metres) and, when J != NULL, its Jacobian
 * d f / d(pz, psi, theta). R, PB and CB receive the rotation, R PB_im and
 * C_i -> B_i. */
PRS_HOT_INLINE void fk_residual(const prs_model *m, const double s[3], double pz, const trig_t *t, double f[3],
                                double J[3][3], double R[3][3], double PB[3][3], double CB[3][3]) {
  double B[3][3], L = m->p.L;
  spherical_points(m, pz, t, R, PB, B);
  for (int i = 0; i < 3; i++) {
    for (int k = 0; k < 3; k++) CB[i][k] = B[i][k] - m->OA[i][k] - s[i] * m->s0[i][k];
    f[i] = (v3_dot(CB[i], CB[i]) - L * L) / (2 * L);
  }
  if (!J) return;
  double b = m->p.b, cps = t->cps, sps = t->sps, cth = t->cth, sth = t->sth, cph = t->cph, sph = t->sph;
  /* d phi / d psi, d phi / d theta from (A6) */
  double N = sps * sth, D = cps + cth, den = D * D + N * N;
  double ph_ps = (D * cps * sth + N * sps) / den;
  double ph_th = (D * sps * cth + N * sth) / den;
  /* d px, d py (A6) through phi */
  double dpx_dph = 0.5 * b * (-cth * sph + sps * sth * cph + cps * sph);
  double px_ps = 0.5 * b * (cps * sth * sph + sps * cph) + dpx_dph * ph_ps;
  double px_th = 0.5 * b * (-sth * cph + sps * cth * sph) + dpx_dph * ph_th;
  double py_ps = b * sps * sph - b * cps * cph * ph_ps;
  double py_th = -b * cps * cph * ph_th;
  /* angular velocity per unit dpsi, dtheta: Ry ex psi' + ey theta' + w phi' */
  double w[3] = {R[0][2], R[1][2], R[2][2]};
  double wps[3] = {cth + w[0] * ph_ps, w[1] * ph_ps, -sth + w[2] * ph_ps};
  double wth[3] = {w[0] * ph_th, 1 + w[1] * ph_th, w[2] * ph_th};
  double vps[3] = {px_ps, py_ps, 0}, vth[3] = {px_th, py_th, 0};
  for (int i = 0; i < 3; i++) {
    double tt[3];
    J[i][0] = CB[i][2] / L;
    v3_cross(wps, PB[i], tt);
    v3_add(tt, vps, tt);
    J[i][1] = v3_dot(CB[i], tt) / L;
    v3_cross(wth, PB[i], tt);
    v3_add(tt, vth, tt);
    J[i][2] = v3_dot(CB[i], tt) / L;
  }
}

PRS_NOINLINE static prs_status fk_general(const prs_model *m, const double s[3], const prs_pose *start, prs_pose *out,
                                          int *iters, prs_fk_frame *fr, prs_error *err);

prs_status prs_fk(const prs_model *m, const double s[3], const prs_pose *guess, prs_pose *out, int *iters,
                  prs_error *err) {
  prs_fk_frame fr;
  return prs_fk_frame_solve(m, s, guess, out, iters, &fr, err);
}

prs_status prs_fk_frame_solve(const prs_model *m, const double s[3], const prs_pose *guess, prs_pose *out,
                              int *iters, prs_fk_frame *fr, prs_error *err) {
  for (int i = 0; i < 3; i++)
    if (!isfinite(s[i]))
      return prs_fail(err, PRS_EINVAL, "s[%d] = %g is not a finite number", i + 1, s[i]);
  if (guess && (!isfinite(guess->pz) || !isfinite(guess->psi) || !isfinite(guess->theta)))
    return prs_fail(err, PRS_EINVAL, "initial guess is not finite");
  if (!m->symmetric) return fk_general(m, s, guess ? guess : &m->home, out, iters, fr, err);
  double pz = m->pz_home, psi = 0, theta = 0;
  if (guess) {
    pz = guess->pz;
    psi = guess->psi;
    theta = guess->theta;
  }
  /* Stop after a step below 1e-9 (m or rad): convergence is quadratic with
   * a constant of order 1/L, so the error left is ~1e-17, at rounding. */
  const int maxit = 40;
  int it = 0, done = 0;
  trig_t t;
  double f[3], J[3][3], Ji[3][3], dq[3];
  double(*CB)[3] = fr->CB;
  while (it < maxit) {
    orient(psi, theta, &t);
    fk_residual(m, s, pz, &t, f, J, fr->R, fr->PB, CB);
    if (!m3_inv((const double(*)[3])J, Ji))
      return prs_fail(err, PRS_ESINGULAR,
                      "loop-closure Jacobian singular at pz = %g mm, psi = %g deg, theta = %g deg "
                      "(s = %g, %g, %g mm)",
                      pz * 1e3, psi * 180 / M_PI, theta * 180 / M_PI, s[0] * 1e3, s[1] * 1e3, s[2] * 1e3);
    m3_mulv((const double(*)[3])Ji, f, dq);
    pz -= dq[0];
    psi -= dq[1];
    theta -= dq[2];
    it++;
    double step = prs_fmax(fabs(dq[0]), prs_fmax(fabs(dq[1]), fabs(dq[2])));
    if (!isfinite(step)) break;
    if (step < 1e-9) {
      done = 1;
      break;
    }
  }
  orient(psi, theta, &t);
  fk_residual(m, s, pz, &t, f, NULL, fr->R, fr->PB, CB);
  double res = prs_fmax(fabs(f[0]), prs_fmax(fabs(f[1]), fabs(f[2])));
  if (!done || !(res < 1e-12))
    return prs_fail(err, PRS_ENOCONV,
                    "no convergence after %d Newton steps for s = (%g, %g, %g) mm "
                    "(residual %.3g mm); the slider positions may be outside the workspace, "
                    "or try another initial guess",
                    it, s[0] * 1e3, s[1] * 1e3, s[2] * 1e3, res * 1e3);
  /* assembly mode of the IK branch: every bar rises toward the centre */
  for (int i = 0; i < 3; i++)
    if (!(CB[i][2] > 0 && v3_dot(CB[i], m->s0[i]) > 0))
      return prs_fail(err, PRS_ENOCONV,
                      "converged to another assembly mode (bar %d points %s) for s = (%g, %g, %g) mm; "
                      "give an initial guess near the expected pose",
                      i + 1, CB[i][2] > 0 ? "away from the centre" : "downward", s[0] * 1e3, s[1] * 1e3, s[2] * 1e3);
  prs_pose q = {0, 0, pz, psi, theta, 0};
  parasitic_xy(m->p.b, &t, &q.px, &q.py);
  q.phi = prs_atan2_small(t.sps * t.sth, t.cps + t.cth); /* (A6): phi is second order in the tilts */
  *out = q;
  if (iters) *iters = it;
  fr->cps = t.cps;
  fr->sps = t.sps;
  fr->cth = t.cth;
  fr->sth = t.sth;
  fr->cph = t.cph;
  fr->sph = t.sph;
  return PRS_OK;
}

/* General FK: residuals f (length) and g (planarity) at the pose x =
 * (px, py, phi | pz, psi, theta) and, when Jx != NULL, their Jacobian in
 * blocks: F = df/d(px, py, phi | pz, psi, theta), G = dg/d(...), each 3x6.
 * Rows: l_i and m_i0 against dP, (PB_i x l_i) and (PB_i x m_i0) against the
 * angular velocity per unit rate of each angle (w_psi = Ry e_x, w_theta =
 * e_y, w_phi = R e_z). */
static void fk_residual6(const prs_model *m, const double C[3][3], const double x[6], double f[3], double g[3],
                         double F[3][6], double G[3][6], prs_fk_frame *fr) {
  trig_t t = {cos(x[4]), sin(x[4]), cos(x[5]), sin(x[5]), cos(x[2]), sin(x[2])};
  double(*R)[3] = fr->R, (*CB)[3] = fr->CB;
  rot_from(&t, R);
  const double P[3] = {x[0], x[1], x[3]};
  const double wps[3] = {t.cth, 0, -t.sth}, wph[3] = {R[0][2], R[1][2], R[2][2]};
  fr->cps = t.cps;
  fr->sps = t.sps;
  fr->cth = t.cth;
  fr->sth = t.sth;
  fr->cph = t.cph;
  fr->sph = t.sph;
  for (int i = 0; i < 3; i++) {
    double *PB = fr->PB[i];
    m3_mulv((const double(*)[3])R, m->PBm[i], PB);
    for (int k = 0; k < 3; k++) CB[i][k] = P[k] + PB[k] - C[i][k];
    double L = m->Lb[i];
    f[i] = (v3_dot(CB[i], CB[i]) - L * L) / (2 * L);
    g[i] = v3_dot(CB[i], m->m0[i]);
    if (!F) continue;
    double l[3], c1[3], c2[3];
    v3_scale(CB[i], 1.0 / L, l);
    v3_cross(PB, l, c1);
    v3_cross(PB, m->m0[i], c2);
    F[i][0] = l[0];
    F[i][1] = l[1];
    F[i][2] = v3_dot(wph, c1);
    F[i][3] = l[2];
    F[i][4] = v3_dot(wps, c1);
    F[i][5] = c1[1];
    G[i][0] = m->m0[i][0];
    G[i][1] = m->m0[i][1];
    G[i][2] = v3_dot(wph, c2);
    G[i][3] = m->m0[i][2];
    G[i][4] = v3_dot(wps, c2);
    G[i][5] = c2[1];
  }
}

/* The Newton step of the six constraints by block elimination: the
 * planarity block dg/d(px, py, phi) is well conditioned everywhere in the
 * workspace (horizontal axes at 120 deg), so
 *   dx = -Gx^-1 (g + Gq dq),  (Fq - Fx Gx^-1 Gq) dq = -f + Fx Gx^-1 g
 * with two closed-form 3x3 inverses, no pivoting 6x6 LU. The reduced matrix
 * is the symmetric solver's 3x3 Jacobian when the geometry is Table 1's. */
static int fk_step(const double f[3], const double g[3], const double F[3][6], const double G[3][6], double dx[3],
                   double dq[3]) {
  double Gx[3][3], Gxi[3][3], H[3][3], S[3][3], Si[3][3], Gig[3], r[3];
  for (int i = 0; i < 3; i++)
    for (int k = 0; k < 3; k++) Gx[i][k] = G[i][k];
  if (!m3_inv((const double(*)[3])Gx, Gxi)) return 0;
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) H[i][j] = Gxi[i][0] * G[0][3 + j] + Gxi[i][1] * G[1][3 + j] + Gxi[i][2] * G[2][3 + j];
  m3_mulv((const double(*)[3])Gxi, g, Gig);
  for (int i = 0; i < 3; i++) {
    for (int j = 0; j < 3; j++) S[i][j] = F[i][3 + j] - (F[i][0] * H[0][j] + F[i][1] * H[1][j] + F[i][2] * H[2][j]);
    r[i] = f[i] - (F[i][0] * Gig[0] + F[i][1] * Gig[1] + F[i][2] * Gig[2]);
  }
  if (!m3_inv((const double(*)[3])S, Si)) return 0;
  m3_mulv((const double(*)[3])Si, r, dq); /* the step to subtract */
  for (int i = 0; i < 3; i++) dx[i] = Gig[i] - (H[i][0] * dq[0] + H[i][1] * dq[1] + H[i][2] * dq[2]);
  return 1;
}

static prs_status fk_general(const prs_model *m, const double s[3], const prs_pose *start, prs_pose *out, int *iters,
                             prs_fk_frame *fr, prs_error *err) {
  double C[3][3];
  for (int i = 0; i < 3; i++)
    for (int k = 0; k < 3; k++) C[i][k] = m->OA[i][k] + s[i] * m->s0[i][k];
  double x[6] = {start->px, start->py, start->phi, start->pz, start->psi, start->theta};
  if (!isfinite(x[0]) || !isfinite(x[1]) || !isfinite(x[2])) {
    x[0] = m->home.px;
    x[1] = m->home.py;
    x[2] = m->home.phi;
  }
  /* Same stopping rule as the symmetric solver: a step below 1e-9. */
  const int maxit = 40;
  int it = 0, done = 0;
  double f[3], g[3], F[3][6], G[3][6], dx[3], dq[3];
  double(*CB)[3] = fr->CB;
  while (it < maxit) {
    fk_residual6(m, C, x, f, g, F, G, fr);
    if (!fk_step(f, g, (const double(*)[6])F, (const double(*)[6])G, dx, dq))
      return prs_fail(err, PRS_ESINGULAR,
                      "constraint Jacobian singular at pz = %g mm, psi = %g deg, theta = %g deg "
                      "(s = %g, %g, %g mm)",
                      x[3] * 1e3, x[4] * 180 / M_PI, x[5] * 180 / M_PI, s[0] * 1e3, s[1] * 1e3, s[2] * 1e3);
    double step = 0;
    for (int k = 0; k < 3; k++) {
      x[k] -= dx[k];
      x[3 + k] -= dq[k];
      step = prs_fmax(step, prs_fmax(fabs(dx[k]), fabs(dq[k])));
    }
    it++;
    if (!isfinite(step)) break;
    if (step < 1e-9) {
      done = 1;
      break;
    }
  }
  fk_residual6(m, C, x, f, g, NULL, NULL, fr);
  double res = 0;
  for (int k = 0; k < 3; k++) res = prs_fmax(res, prs_fmax(fabs(f[k]), fabs(g[k])));
  if (!done || !(res < 1e-12))
    return prs_fail(err, PRS_ENOCONV,
                    "no convergence after %d Newton steps for s = (%g, %g, %g) mm "
                    "(residual %.3g mm); the slider positions may be outside the workspace, "
                    "or try another initial guess",
                    it, s[0] * 1e3, s[1] * 1e3, s[2] * 1e3, res * 1e3);
  for (int i = 0; i < 3; i++) {
    double h = v3_dot(CB[i], m->up[i]);
    if (!(h > 0 && v3_dot(CB[i], m->sp[i]) > 0))
      return prs_fail(err, PRS_ENOCONV,
                      "converged to another assembly mode (bar %d points %s) for s = (%g, %g, %g) mm; "
                      "give an initial guess near the expected pose",
                      i + 1, h > 0 ? "away from the centre" : "downward", s[0] * 1e3, s[1] * 1e3, s[2] * 1e3);
  }
  prs_pose q = {x[0], x[1], x[3], x[4], x[5], x[2]};
  *out = q;
  if (iters) *iters = it;
  return PRS_OK;
}

/* The direct kinematics near a computed state (prs_model.h). At st the
 * loop-closure Jacobian J = df/dq of the symmetric solver satisfies
 * J G = -D with G = dq/ds (the rows pz of Jplat, psi and theta of Jq) and
 * D = diag(df_i/ds_i) = -diag(l_i . s_i0), so J^-1 = G diag(1 / l_i.s_i0):
 * the state already holds the inverse Newton needs, up to the change of J
 * between st->s and s (relative |s - st->s| / L, ~1e-4 for a belt's
 * stretch). Each step then costs one residual, no Jacobian and no inverse,
 * and contracts the error by that ratio: from the first-order guess
 * (error ~|ds|^2 / L) two or three steps reach rounding. The stopping rule
 * is stricter than Newton's (whose last step squares the error): a step
 * below 1e-13 m / rad, after which the error left is that times the
 * contraction, at rounding; a step that does not shrink at least tenfold,
 * or no stop within 6 steps, hands over to prs_fk. */
prs_status prs_fk_near(const prs_model *m, const prs_state *st, const double s[3], const prs_pose *guess,
                       prs_pose *out, int *iters, prs_error *err) {
  prs_pose g;
  const prs_pose *gp = NULL;
  int ok = st && st->valid;
  if (ok) {
    for (int i = 0; i < 3; i++) ok &= isfinite(s[i]);
  }
  if (ok) {
    if (guess) g = *guess;
    else { /* st's pose moved along its Jacobians: the first order */
      double ds[3] = {s[0] - st->s[0], s[1] - st->s[1], s[2] - st->s[2]};
      g = st->pose;
      prs_state_move(st, ds, &g);
    }
    gp = &g;
    ok = m->symmetric && isfinite(g.pz) && isfinite(g.psi) && isfinite(g.theta);
  }
  if (!ok) return prs_fk(m, s, gp, out, iters, err);
  double c[3];
  for (int i = 0; i < 3; i++) c[i] = 1.0 / v3_dot(st->l[i], m->s0[i]);
  double pz = g.pz, psi = g.psi, theta = g.theta, prev = INFINITY, f[3], R[3][3], PB[3][3], CB[3][3];
  trig_t t;
  int it = 0, done = 0;
  while (it < 6) {
    orient(psi, theta, &t);
    fk_residual(m, s, pz, &t, f, NULL, R, PB, CB);
    double r[3] = {f[0] * c[0], f[1] * c[1], f[2] * c[2]}, dq[3];
    dq[0] = st->Jplat[2][0] * r[0] + st->Jplat[2][1] * r[1] + st->Jplat[2][2] * r[2];
    dq[1] = st->Jq[0][0] * r[0] + st->Jq[0][1] * r[1] + st->Jq[0][2] * r[2];
    dq[2] = st->Jq[1][0] * r[0] + st->Jq[1][1] * r[1] + st->Jq[1][2] * r[2];
    double step = prs_fmax(fabs(dq[0]), prs_fmax(fabs(dq[1]), fabs(dq[2])));
    if (!(step <= 0.1 * prev)) break; /* not contracting (or NaN): Newton's turn */
    pz -= dq[0];
    psi -= dq[1];
    theta -= dq[2];
    it++;
    prev = step;
    if (step < 1e-13) {
      done = 1;
      break;
    }
  }
  if (done) /* the assembly mode and the residual of the last evaluation, one step of < 1e-13 away */
    for (int i = 0; i < 3; i++)
      done &= CB[i][2] > 0 && v3_dot(CB[i], m->s0[i]) > 0 && fabs(f[i]) < 1e-12;
  if (!done) {
    prs_pose q = {0, 0, pz, psi, theta, 0}; /* prs_fk reads pz, psi, theta */
    int n = 0;
    prs_status rc = prs_fk(m, s, isfinite(pz) && isfinite(psi) && isfinite(theta) ? &q : gp, out, &n, err);
    if (iters) *iters = it + n;
    return rc;
  }
  orient(psi, theta, &t);
  prs_pose q = {0, 0, pz, psi, theta, 0};
  parasitic_xy(m->p.b, &t, &q.px, &q.py);
  q.phi = prs_atan2_small(t.sps * t.sth, t.cps + t.cth); /* (A6): phi is second order in the tilts */
  *out = q;
  if (iters) *iters = it;
  return PRS_OK;
}
