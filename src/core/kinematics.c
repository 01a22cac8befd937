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

/* Trigonometry of one orientation. phi is never needed as an angle inside
 * the solvers: (A6) gives it as atan(N/D), so cos and sin of phi follow
 * algebraically as D/r and N/r, which saves an atan2 and a sincos per
 * evaluation (the IK is dominated by its trigonometry). */
typedef struct {
  double cps, sps, cth, sth, cph, sph;
} trig_t;

static void orient(double psi, double theta, trig_t *t) {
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

static void rot_from(const trig_t *t, double R[3][3]) {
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
static void parasitic_xy(double b, const trig_t *t, double *px, double *py) {
  *px = 0.5 * b * (t->cth * t->cph + t->sps * t->sth * t->sph - t->cps * t->cph);
  *py = -b * t->cps * t->sph;
}

void prs_rotation(double psi, double theta, double phi, double R[3][3]) {
  trig_t t = {cos(psi), sin(psi), cos(theta), sin(theta), cos(phi), sin(phi)};
  rot_from(&t, R);
}

void prs_parasitic(const prs_model *m, double psi, double theta, double *phi, double *px, double *py) {
  trig_t t;
  orient(psi, theta, &t);
  double x, y;
  parasitic_xy(m->p.b, &t, &x, &y);
  if (phi) *phi = atan2(t.sps * t.sth, t.cps + t.cth); /* (A6); equals atan for cps + cth > 0 */
  if (px) *px = x;
  if (py) *py = y;
}

void prs_pose_complete(const prs_model *m, prs_pose *pose) {
  prs_parasitic(m, pose->psi, pose->theta, &pose->phi, &pose->px, &pose->py);
}

/* B_i = OP + R PB_im for all i (PB_im has no z component). */
static void spherical_points(const prs_model *m, double pz, const trig_t *t, double R[3][3], double PB[3][3],
                             double B[3][3]) {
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

prs_status prs_ik(const prs_model *m, double pz, double psi, double theta, double s[3], prs_error *err) {
  if (!isfinite(pz) || !isfinite(psi) || !isfinite(theta))
    return prs_fail(err, PRS_EINVAL, "ik: pose is not finite (pz = %g m, psi = %g rad, theta = %g rad)", pz, psi,
                    theta);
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
    if (!(disc >= 0))
      return prs_fail(err, PRS_EUNREACHABLE,
                      "ik: pose unreachable by actuator %d: B_%d is %.6g mm from the slider line, "
                      "more than L = %.6g mm (pz = %.6g mm, psi = %.6g deg, theta = %.6g deg)",
                      i + 1, i + 1, sqrt(perp2) * 1e3, L * 1e3, pz * 1e3, psi * 180 / PRS_PI, theta * 180 / PRS_PI);
    s[i] = c - sqrt(disc); /* (A13), minus branch: slider outside of B */
  }
  return PRS_OK;
}

/* Residual (scaled to metres) and, when J != NULL, its Jacobian
 * d f / d(pz, psi, theta). CB receives C_i -> B_i. */
static void fk_residual(const prs_model *m, const double s[3], double pz, const trig_t *t, double f[3],
                        double J[3][3], double CB[3][3]) {
  double R[3][3], PB[3][3], B[3][3], L = m->p.L;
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

prs_status prs_fk(const prs_model *m, const double s[3], const prs_pose *guess, prs_pose *out, int *iters,
                  prs_error *err) {
  for (int i = 0; i < 3; i++)
    if (!isfinite(s[i]))
      return prs_fail(err, PRS_EINVAL, "fk: s[%d] = %g is not a finite number", i + 1, s[i]);
  double pz = m->pz_home, psi = 0, theta = 0;
  if (guess) {
    if (!isfinite(guess->pz) || !isfinite(guess->psi) || !isfinite(guess->theta))
      return prs_fail(err, PRS_EINVAL, "fk: initial guess is not finite");
    pz = guess->pz;
    psi = guess->psi;
    theta = guess->theta;
  }
  /* Stop after a step below 1e-9 (m or rad): convergence is quadratic with
   * a constant of order 1/L, so the error left is ~1e-17, at rounding. */
  const int maxit = 40;
  int it = 0, done = 0;
  trig_t t;
  double f[3], J[3][3], Ji[3][3], dq[3], CB[3][3];
  while (it < maxit) {
    orient(psi, theta, &t);
    fk_residual(m, s, pz, &t, f, J, CB);
    if (!m3_inv((const double(*)[3])J, Ji))
      return prs_fail(err, PRS_ESINGULAR,
                      "fk: loop-closure Jacobian singular at pz = %g mm, psi = %g deg, theta = %g deg "
                      "(s = %g, %g, %g mm)",
                      pz * 1e3, psi * 180 / PRS_PI, theta * 180 / PRS_PI, s[0] * 1e3, s[1] * 1e3, s[2] * 1e3);
    m3_mulv((const double(*)[3])Ji, f, dq);
    pz -= dq[0];
    psi -= dq[1];
    theta -= dq[2];
    it++;
    double step = fmax(fabs(dq[0]), fmax(fabs(dq[1]), fabs(dq[2])));
    if (!isfinite(step)) break;
    if (step < 1e-9) {
      done = 1;
      break;
    }
  }
  orient(psi, theta, &t);
  fk_residual(m, s, pz, &t, f, NULL, CB);
  double res = fmax(fabs(f[0]), fmax(fabs(f[1]), fabs(f[2])));
  if (!done || !(res < 1e-12))
    return prs_fail(err, PRS_ENOCONV,
                    "fk: no convergence after %d Newton steps for s = (%g, %g, %g) mm "
                    "(residual %.3g mm); the slider positions may be outside the workspace, "
                    "or try another initial guess",
                    it, s[0] * 1e3, s[1] * 1e3, s[2] * 1e3, res * 1e3);
  /* assembly mode of the IK branch: every bar rises toward the centre */
  for (int i = 0; i < 3; i++)
    if (!(CB[i][2] > 0 && v3_dot(CB[i], m->s0[i]) > 0))
      return prs_fail(err, PRS_ENOCONV,
                      "fk: converged to another assembly mode (bar %d points %s) for s = (%g, %g, %g) mm; "
                      "give an initial guess near the expected pose",
                      i + 1, CB[i][2] > 0 ? "away from the centre" : "downward", s[0] * 1e3, s[1] * 1e3, s[2] * 1e3);
  prs_pose q = {0, 0, pz, psi, theta, 0};
  parasitic_xy(m->p.b, &t, &q.px, &q.py);
  q.phi = atan2(t.sps * t.sth, t.cps + t.cth);
  *out = q;
  if (iters) *iters = it;
  return PRS_OK;
}
