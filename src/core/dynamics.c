/* dynamics.c — inverse dynamics (59) by the Principle of Energy Equivalence,
 * mass matrix, energies, forward dynamics, stiffness and modes.
 *
 * Each subsystem's Lagrange equations are mapped to the sliders by the
 * transpose of its Jacobian (33). The local coordinates of the bars
 * (x_G, y_G, z_G, alpha) and of the platform translation are true
 * coordinates, so J^T M (J sdd + dJ sd) is their exact contribution. The
 * platform rotation uses the Boltzmann-Hamel form of (43-47), which for the
 * quasi-velocities w_pm reduces to Euler's equations in UVW:
 *     (R^T J_plat,R)^T (I_P dw_pm + w_pm x I_P w_pm),  dw_pm = R^T dw_world.
 * That is the same vector as (47) written without W, dW and dw_pm/dq.
 *
 * Elastic terms. As printed, (59) counts each flexure twice: the spherical
 * term J_beta^T K beta appears from the platform (50) and again from the
 * bars (58); the revolute term from the couplings (52) and again from the
 * bars (58). elastic = "energy" counts each flexure's energy once, so that
 * F . sd = d(T + V)/dt exactly; elastic = "paper" keeps the printed doubling
 * (elastic_factor = 2), equivalent to doubling kr, ksf and kst.
 *
 * The flexures' rest state is the model's (alpha_rest, the spherical rest
 * frames): the assembly configuration of the as-built geometry. Nothing
 * here depends on the symmetry: every term goes through the Jacobians. */
#include "prs_linalg.h"
#include "prs_model.h"
#include "small.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

const char *const prs_id_term_names[PRS_ID_NTERMS] = {"sliders",  "bars",      "plat_trans", "plat_rot",
                                                      "revolute", "spherical", "gravity",    "external"};

/* o += A^T x for A rows x 3 */
static void add_AtX(int rows, const double (*A)[3], const double *x, double o[3]) {
  for (int r = 0; r < rows; r++)
    for (int j = 0; j < 3; j++) o[j] += A[r][j] * x[r];
}

/* The static forces (elastic + gravity) and, when dG != NULL, their
 * derivative along the state's sd (with sd = e_k this is column k of K). */
static void static_forces(const prs_model *m, const prs_state *st, double rev[3], double sph[3], double grav[3]) {
  const prs_params *p = &m->p;
  double ef = m->elastic_factor;
  for (int j = 0; j < 3; j++) rev[j] = sph[j] = grav[j] = 0;
  for (int i = 0; i < 3; i++) {
    double da = ef * p->kr * (st->alpha[i] - m->alpha_rest[i]);
    for (int j = 0; j < 3; j++) rev[j] += st->Jalpha[i][j] * da;
    double Kb[3] = {ef * p->ksf * st->beta[i][0], ef * p->ksf * st->beta[i][1], ef * p->kst * st->beta[i][2]};
    add_AtX(3, (const double(*)[3])st->Jbeta[i], Kb, sph);
    for (int j = 0; j < 3; j++) grav[j] += p->Mb * p->g * st->Jbar[i][2][j];
  }
  for (int j = 0; j < 3; j++) grav[j] += p->Mplat * p->g * st->Jplat[2][j];
}

/* The platform's rotation for the world angular acceleration aw: Euler in
 * UVW, mapped back to world, then through J_plat,R^T, added to o (the
 * inverse dynamics' and prs_bias's, the same operations) */
static void plat_rotation(const prs_params *p, const prs_state *st, const double aw[3], double o[3]) {
  const double I[3] = {p->Iu, p->Iv, p->Iw};
  double dwb[3], Iw[3], gyro[3], tb[3], tw[3];
  m3_tmulv((const double(*)[3])st->R, aw, dwb);
  for (int k = 0; k < 3; k++) Iw[k] = I[k] * st->wb[k];
  v3_cross(st->wb, Iw, gyro);
  for (int k = 0; k < 3; k++) tb[k] = I[k] * dwb[k] + gyro[k];
  m3_mulv((const double(*)[3])st->R, tb, tw);
  add_AtX(3, (const double(*)[3])&st->Jplat[3], tw, o);
}

void prs_inverse_dynamics(const prs_model *m, const prs_state *st, const double sdd[3], const prs_wrench *ext,
                          double F[3], prs_id_terms *terms) {
  const prs_params *p = &m->p;
  prs_id_terms t;
  memset(&t, 0, sizeof t);
  const double Mbi[4] = {p->Mb, p->Mb, p->Mb, p->IbG};

  for (int j = 0; j < 3; j++) t.sliders[j] = p->Mi * sdd[j];

  for (int i = 0; i < 3; i++) {
    double f[4];
    for (int r = 0; r < 4; r++) {
      double a = st->abar[i][r]; /* dJbar sd */
      for (int j = 0; j < 3; j++) a += st->Jbar[i][r][j] * sdd[j];
      f[r] = Mbi[r] * a;
    }
    add_AtX(4, (const double(*)[3])st->Jbar[i], f, t.bars);
  }

  double ap[3], aw[3];
  for (int k = 0; k < 3; k++) {
    ap[k] = st->aplat[k]; /* dJplat sd */
    aw[k] = st->aplat[3 + k];
    for (int j = 0; j < 3; j++) {
      ap[k] += st->Jplat[k][j] * sdd[j];
      aw[k] += st->Jplat[3 + k][j] * sdd[j];
    }
    ap[k] *= p->Mplat;
  }
  add_AtX(3, (const double(*)[3])st->Jplat, ap, t.plat_trans);

  plat_rotation(p, st, aw, t.plat_rot);

  static_forces(m, st, t.revolute, t.spherical, t.gravity);

  if (ext) {
    double fw[3], mom[3], tw2[3];
    m3_mulv((const double(*)[3])st->R, ext->f, fw); /* (34) */
    v3_cross(ext->at, ext->f, mom);
    m3_mulv((const double(*)[3])st->R, mom, tw2);
    double e[3] = {0, 0, 0};
    add_AtX(3, (const double(*)[3])st->Jplat, fw, e);
    add_AtX(3, (const double(*)[3])&st->Jplat[3], tw2, e);
    for (int j = 0; j < 3; j++) t.external[j] = -e[j];
  }

  for (int j = 0; j < 3; j++)
    F[j] = t.sliders[j] + t.bars[j] + t.plat_trans[j] + t.plat_rot[j] + t.revolute[j] + t.spherical[j] +
           t.gravity[j] + t.external[j];
  if (terms) *terms = t;
}

/* prs_inverse_dynamics at sdd = 0, ext = NULL, term for term in the same
 * order: each J sdd added to a velocity product there is a sum of zeros,
 * and x + 0 is x, so the forces are the same bits (a -0 sum aside, which
 * no sum of forces can tell). Its products by zero are 54 multiply-adds of
 * the simulation's every step. */
void prs_bias(const prs_model *m, const prs_state *st, double h[3]) {
  const prs_params *p = &m->p;
  const double Mbi[4] = {p->Mb, p->Mb, p->Mb, p->IbG};
  double bars[3] = {0, 0, 0}, trans[3] = {0, 0, 0}, rot[3] = {0, 0, 0}, rev[3], sph[3], grav[3];
  for (int i = 0; i < 3; i++) {
    double f[4];
    for (int r = 0; r < 4; r++) f[r] = Mbi[r] * st->abar[i][r];
    add_AtX(4, (const double(*)[3])st->Jbar[i], f, bars);
  }
  double ap[3], aw[3];
  for (int k = 0; k < 3; k++) {
    ap[k] = p->Mplat * st->aplat[k];
    aw[k] = st->aplat[3 + k];
  }
  add_AtX(3, (const double(*)[3])st->Jplat, ap, trans);
  plat_rotation(p, st, aw, rot);
  static_forces(m, st, rev, sph, grav);
  for (int j = 0; j < 3; j++) h[j] = bars[j] + trans[j] + rot[j] + rev[j] + sph[j] + grav[j];
}

prs_status prs_id_check(const prs_state *st, const double sdd[3], const prs_wrench *ext, const double F[3],
                        prs_error *err) {
  if (isfinite(F[0]) && isfinite(F[1]) && isfinite(F[2])) return PRS_OK;
  char w[160] = "";
  if (ext)
    snprintf(w, sizeof w, ", fext = (%g, %g, %g) N at (%g, %g, %g) m", ext->f[0], ext->f[1], ext->f[2], ext->at[0],
             ext->at[1], ext->at[2]);
  const double *sd = st->sd;
  return prs_fail(err, PRS_EINVAL,
                  "slider forces are not finite (F = (%g, %g, %g) N): the inputs are too large "
                  "(sd = (%g, %g, %g) m/s, sdd = (%g, %g, %g) m/s^2%s)",
                  F[0], F[1], F[2], sd[0], sd[1], sd[2], sdd[0], sdd[1], sdd[2], w);
}

void prs_mass(const prs_model *m, const prs_state *st, double M[3][3]) {
  const prs_params *p = &m->p;
  const double Mbi[4] = {p->Mb, p->Mb, p->Mb, p->IbG};
  const double I[3] = {p->Iu, p->Iv, p->Iw};
  /* one triangle, mirrored: M is symmetric by construction (J^T M J);
   * the left factors J m once (the products as the sums take them) */
  double bm[3][4][3], pm[3][3], rm[3][3];
  for (int a = 0; a < 3; a++) {
    for (int i = 0; i < 3; i++)
      for (int r = 0; r < 4; r++) bm[i][r][a] = st->Jbar[i][r][a] * Mbi[r];
    for (int k = 0; k < 3; k++) {
      pm[k][a] = p->Mplat * st->Jplat[k][a];
      rm[k][a] = st->JRb[k][a] * I[k];
    }
  }
  for (int a = 0; a < 3; a++)
    for (int b = a; b < 3; b++) {
      double v = a == b ? p->Mi : 0.0;
      for (int i = 0; i < 3; i++)
        for (int r = 0; r < 4; r++) v += bm[i][r][a] * st->Jbar[i][r][b];
      for (int k = 0; k < 3; k++) v += pm[k][a] * st->Jplat[k][b] + rm[k][a] * st->JRb[k][b];
      M[a][b] = M[b][a] = v;
    }
}

void prs_energy(const prs_model *m, const prs_state *st, double *T, double *V) {
  const prs_params *p = &m->p;
  double M[3][3], Msd[3];
  prs_mass(m, st, M);
  m3_mulv((const double(*)[3])M, st->sd, Msd);
  if (T) *T = 0.5 * v3_dot(st->sd, Msd);
  if (V) {
    double v = p->Mplat * p->g * st->pose.pz, e = 0;
    for (int i = 0; i < 3; i++) {
      v += p->Mb * p->g * st->zG[i];
      double da = st->alpha[i] - m->alpha_rest[i];
      e += 0.5 * p->kr * da * da + 0.5 * p->ksf * (st->beta[i][0] * st->beta[i][0] + st->beta[i][1] * st->beta[i][1]) +
           0.5 * p->kst * st->beta[i][2] * st->beta[i][2];
    }
    *V = v + m->elastic_factor * e;
  }
}

prs_status prs_forward_dynamics(const prs_model *m, const prs_state *st, const double F[3], const prs_wrench *ext,
                                double sdd[3], prs_error *err) {
  for (int j = 0; j < 3; j++)
    if (!isfinite(F[j])) return prs_fail(err, PRS_EINVAL, "forward_dynamics: F[%d] = %g is not finite", j + 1, F[j]);
  double h[3], M[3][3], Mi[3][3], r[3];
  const double zero[3] = {0, 0, 0};
  prs_inverse_dynamics(m, st, zero, ext, h, NULL);
  prs_status rc = prs_id_check(st, zero, ext, h, err);
  if (rc) return rc;
  prs_mass(m, st, M);
  if (!m3_inv((const double(*)[3])M, Mi)) return prs_fail(err, PRS_ESINGULAR, "forward_dynamics: mass matrix singular");
  for (int j = 0; j < 3; j++) r[j] = F[j] - h[j];
  m3_mulv((const double(*)[3])Mi, r, sdd);
  if (!isfinite(sdd[0]) || !isfinite(sdd[1]) || !isfinite(sdd[2]))
    return prs_fail(err, PRS_EINVAL, "accelerations overflow (sdd = (%g, %g, %g) m/s^2) for F = (%g, %g, %g) N",
                    sdd[0], sdd[1], sdd[2], F[0], F[1], F[2]);
  return PRS_OK;
}

prs_status prs_stiffness(const prs_model *m, const double s[3], double K[3][3], prs_error *err) {
  prs_state st0 = {0}, st = {0};
  prs_status rc = prs_state_update(m, &st0, s, NULL, NULL, err);
  if (rc) return rc;
  const prs_params *p = &m->p;
  double ef = m->elastic_factor;
  for (int k = 0; k < 3; k++) {
    double e[3] = {0, 0, 0};
    e[k] = 1;
    rc = prs_state_update(m, &st, s, e, &st0.pose, err);
    if (rc) return rc;
    double col[3] = {0, 0, 0};
    for (int i = 0; i < 3; i++) {
      /* revolute: d/ds_k [kr (alpha - alpha0) J_alpha^T] */
      double da = st.alpha[i] - m->alpha_rest[i], dad = st.alphad[i];
      for (int j = 0; j < 3; j++) col[j] += ef * p->kr * (dad * st.Jalpha[i][j] + da * st.dJalpha[i][j]);
      /* spherical: d/ds_k [J_beta^T K beta] */
      double kb[3] = {ef * p->ksf, ef * p->ksf, ef * p->kst};
      for (int r = 0; r < 3; r++)
        for (int j = 0; j < 3; j++)
          col[j] += kb[r] * (st.dJbeta[i][r][j] * st.beta[i][r] + st.Jbeta[i][r][j] * st.betad[i][r]);
      for (int j = 0; j < 3; j++) col[j] += p->Mb * p->g * st.dJbar[i][2][j];
    }
    for (int j = 0; j < 3; j++) col[j] += p->Mplat * p->g * st.dJplat[2][j];
    for (int j = 0; j < 3; j++) K[j][k] = col[j];
  }
  return PRS_OK;
}

prs_status prs_modes(const prs_model *m, const double s[3], double freq[3], double shapes[3][3], prs_error *err) {
  double K[3][3], M[3][3], lam[3], V[9];
  prs_state st = {0};
  prs_status rc = prs_stiffness(m, s, K, err);
  if (rc) return rc;
  rc = prs_state_update(m, &st, s, NULL, NULL, err);
  if (rc) return rc;
  prs_mass(m, &st, M);
  char msg[160];
  if (prs_la_gsymeig(3, &K[0][0], &M[0][0], lam, V, msg, sizeof msg))
    return prs_fail(err, PRS_ESINGULAR, "modes: %s", msg);
  /* a negative eigenvalue: unstable about s (gravity beats the flexures);
   * there are no modes to report, only a divergence rate */
  double big = fmax(fabs(lam[0]), fabs(lam[2]));
  if (lam[0] < -1e-9 * big)
    return prs_fail(err, PRS_EUNSTABLE,
                    "unstable configuration at s = (%g, %g, %g) mm: the stiffness has a negative eigenvalue "
                    "(K v = lambda M v with lambda = %.6g 1/s^2: the mechanism diverges at %.4g 1/s instead of "
                    "oscillating; kr, ksf, kst too small against gravity?)",
                    s[0] * 1e3, s[1] * 1e3, s[2] * 1e3, lam[0], sqrt(-lam[0]));
  for (int c = 0; c < 3; c++) {
    freq[c] = sqrt(fmax(lam[c], 0.0)) / (2 * M_PI);
    int bi = 0;
    for (int r = 1; r < 3; r++)
      if (fabs(V[r * 3 + c]) > fabs(V[bi * 3 + c])) bi = r;
    double sg = V[bi * 3 + c] < 0 ? -1.0 : 1.0;
    for (int r = 0; r < 3; r++) shapes[r][c] = sg * V[r * 3 + c];
  }
  return PRS_OK;
}
