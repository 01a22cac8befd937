/* kinematics.c — parasitic motions (A6), inverse kinematics (A13) and direct
 * kinematics (A17) of the 3PRS.
 *
 * The direct kinematics is Newton on the three loop-closure equations
 * f_i = (|OB_i - OC_i|^2 - L^2) / 2L (the paper's (A17), scaled to metres)
 * in the three free coordinates q = (pz, psi, theta); px, py, phi are
 * eliminated through (A6) exactly. The Jacobian is analytic: the platform
 * twist per unit dq_k is (v_k, w_k) with the chain rule through phi(psi,
 * theta), so df_i/dq_k = l_i . (v_k + w_k x PB_i). Converged solutions are
 * checked to be the assembly mode of the IK branch (0 < alpha_i < 90 deg),
 * because Newton can land on a mirror configuration from a poor guess. */
#include "prs_model.h"
#include "small.h"

#include <math.h>

void prs_rotation(double psi, double theta, double phi, double R[3][3]) {
  double cps = cos(psi), sps = sin(psi), cth = cos(theta), sth = sin(theta), cph = cos(phi), sph = sin(phi);
  R[0][0] = cth * cph + sps * sth * sph;
  R[0][1] = -cth * sph + sps * sth * cph;
  R[0][2] = cps * sth;
  R[1][0] = cps * sph;
  R[1][1] = cps * cph;
  R[1][2] = -sps;
  R[2][0] = -sth * cph + sps * cth * sph;
  R[2][1] = sth * sph + sps * cth * cph;
  R[2][2] = cps * cth;
}

void prs_parasitic(const prs_model *m, double psi, double theta, double *phi, double *px, double *py) {
  double b = m->p.b, cps = cos(psi), sps = sin(psi), cth = cos(theta), sth = sin(theta);
  double ph = atan2(sps * sth, cps + cth); /* (A6); atan2 equals atan for cps + cth > 0 */
  double cph = cos(ph), sph = sin(ph);
  if (phi) *phi = ph;
  if (px) *px = 0.5 * b * (cth * cph + sps * sth * sph - cps * cph);
  if (py) *py = -b * cps * sph;
}

void prs_pose_complete(const prs_model *m, prs_pose *pose) {
  prs_parasitic(m, pose->psi, pose->theta, &pose->phi, &pose->px, &pose->py);
}

/* B_i = OP + R PB_im for all i. */
static void spherical_points(const prs_model *m, const prs_pose *q, double R[3][3], double PB[3][3],
                             double B[3][3]) {
  prs_rotation(q->psi, q->theta, q->phi, R);
  double OP[3] = {q->px, q->py, q->pz};
  for (int i = 0; i < 3; i++) {
    m3_mulv((const double(*)[3])R, m->PBm[i], PB[i]);
    v3_add(OP, PB[i], B[i]);
  }
}

prs_status prs_ik(const prs_model *m, double pz, double psi, double theta, double s[3], prs_error *err) {
  if (!isfinite(pz) || !isfinite(psi) || !isfinite(theta))
    return prs_fail(err, PRS_EINVAL, "ik: pose is not finite (pz = %g m, psi = %g rad, theta = %g rad)", pz, psi,
                    theta);
  prs_pose q = {0, 0, pz, psi, theta, 0};
  prs_pose_complete(m, &q);
  double R[3][3], PB[3][3], B[3][3], L = m->p.L;
  spherical_points(m, &q, R, PB, B);
  for (int i = 0; i < 3; i++) {
    double AB[3];
    v3_sub(B[i], m->OA[i], AB);
    double c = v3_dot(m->s0[i], AB);
    double perp2 = v3_dot(AB, AB) - c * c; /* squared distance of B_i from actuator i's line */
    double disc = L * L - perp2;
    if (!(disc >= 0))
      return prs_fail(err, PRS_EUNREACHABLE,
                      "ik: pose unreachable by actuator %d: B_%d is %.6g mm from the slider line, "
                      "more than L = %.6g mm (pz = %.6g mm, psi = %.6g deg, theta = %.6g deg)",
                      i + 1, i + 1, sqrt(perp2) * 1e3, L * 1e3, pz * 1e3, psi * 180 / PRS_PI, theta * 180 / PRS_PI);
    s[i] = c - sqrt(disc); /* (A13), minus branch: slider outside of B */
  }
  return PRS_OK;
}

/* Residual (scaled to metres) and its Jacobian d f / d(pz, psi, theta). */
static void fk_residual(const prs_model *m, const double s[3], const prs_pose *q, double f[3], double J[3][3]) {
  double R[3][3], PB[3][3], B[3][3], L = m->p.L;
  spherical_points(m, q, R, PB, B);
  double b = m->p.b, cps = cos(q->psi), sps = sin(q->psi), cth = cos(q->theta), sth = sin(q->theta);
  double cph = cos(q->phi), sph = sin(q->phi);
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
    double CB[3];
    for (int k = 0; k < 3; k++) CB[k] = B[i][k] - m->OA[i][k] - s[i] * m->s0[i][k];
    f[i] = (v3_dot(CB, CB) - L * L) / (2 * L);
    double t[3];
    J[i][0] = CB[2] / L;
    v3_cross(wps, PB[i], t);
    v3_add(t, vps, t);
    J[i][1] = v3_dot(CB, t) / L;
    v3_cross(wth, PB[i], t);
    v3_add(t, vth, t);
    J[i][2] = v3_dot(CB, t) / L;
  }
}

prs_status prs_fk(const prs_model *m, const double s[3], const prs_pose *guess, prs_pose *out, int *iters,
                  prs_error *err) {
  for (int i = 0; i < 3; i++)
    if (!isfinite(s[i]))
      return prs_fail(err, PRS_EINVAL, "fk: s[%d] = %g is not a finite number", i + 1, s[i]);
  prs_pose q = {0, 0, m->pz_home, 0, 0, 0};
  if (guess) {
    if (!isfinite(guess->pz) || !isfinite(guess->psi) || !isfinite(guess->theta))
      return prs_fail(err, PRS_EINVAL, "fk: initial guess is not finite");
    q.pz = guess->pz;
    q.psi = guess->psi;
    q.theta = guess->theta;
  }
  prs_pose_complete(m, &q);
  const int maxit = 40;
  int it = 0, polish = 0;
  double f[3], J[3][3], Ji[3][3], dq[3];
  for (;;) {
    fk_residual(m, s, &q, f, J);
    if (!m3_inv((const double(*)[3])J, Ji))
      return prs_fail(err, PRS_ESINGULAR,
                      "fk: loop-closure Jacobian singular at pz = %g mm, psi = %g deg, theta = %g deg "
                      "(s = %g, %g, %g mm)",
                      q.pz * 1e3, q.psi * 180 / PRS_PI, q.theta * 180 / PRS_PI, s[0] * 1e3, s[1] * 1e3, s[2] * 1e3);
    m3_mulv((const double(*)[3])Ji, f, dq);
    q.pz -= dq[0];
    q.psi -= dq[1];
    q.theta -= dq[2];
    prs_pose_complete(m, &q);
    it++;
    double step = fmax(fabs(dq[0]), fmax(fabs(dq[1]), fabs(dq[2])));
    if (!isfinite(step)) break;
    if (polish) break;
    if (step < 1e-13) polish = 1; /* quadratic convergence: one more step reaches rounding level */
    if (it >= maxit) break;
  }
  fk_residual(m, s, &q, f, J);
  double res = fmax(fabs(f[0]), fmax(fabs(f[1]), fabs(f[2])));
  if (!polish || !(res < 1e-12))
    return prs_fail(err, PRS_ENOCONV,
                    "fk: no convergence after %d Newton steps for s = (%g, %g, %g) mm "
                    "(residual %.3g mm); the slider positions may be outside the workspace, "
                    "or try another initial guess",
                    it, s[0] * 1e3, s[1] * 1e3, s[2] * 1e3, res * 1e3);
  /* assembly mode of the IK branch: every bar rises toward the centre */
  double R[3][3], PB[3][3], B[3][3];
  spherical_points(m, &q, R, PB, B);
  for (int i = 0; i < 3; i++) {
    double CB[3];
    for (int k = 0; k < 3; k++) CB[k] = B[i][k] - m->OA[i][k] - s[i] * m->s0[i][k];
    if (!(CB[2] > 0 && v3_dot(CB, m->s0[i]) > 0))
      return prs_fail(err, PRS_ENOCONV,
                      "fk: converged to another assembly mode (bar %d points %s) for s = (%g, %g, %g) mm; "
                      "give an initial guess near the expected pose",
                      i + 1, CB[2] > 0 ? "away from the centre" : "downward", s[0] * 1e3, s[1] * 1e3, s[2] * 1e3);
  }
  *out = q;
  if (iters) *iters = it;
  return PRS_OK;
}
