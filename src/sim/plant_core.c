/* plant_core.c — the plant of Fig. 4: three actuators (actuator.c)
 * driving one manipulator, coupled or decoupled (prs_plant in
 * prs_actuator.h), and its step.
 *
 * Why the plant is integrated this way. The fast dynamics (motor, belt
 * spring k_t, transmission, the mechanism's inertia and stiffness about a
 * reference pose) are linear; only a small remainder of the manipulator's
 * forces is not. So each coupling splits its equations into an LTI part,
 * discretised exactly once with prs_la_expm (zero-order hold on the motor
 * torque, which the velocity loop holds anyway), and a remainder held over
 * one step. That costs one manipulator evaluation (direct kinematics +
 * Jacobians) per step, is exact for small motions whatever the step, and
 * makes the bandwidth of the simulation and of the linearised loop agree.
 *
 * coupled: z = (dth1[3], w1[3], ds[3], sd[3]) about s_ref, and
 *   J1 w1'          = tau_m - c1 w1 - kt (th1 - iR s) - ct (w1 - iR sd)
 *   Mbar sdd        = iR [kt (th1 - iR s) + ct (w1 - iR sd)] - K_ref ds + q
 *   Mbar = diag(J2 iR^2) + M(s_ref),
 * where q, the remainder, is recomputed after every step from the exact
 * forward dynamics (J2 iR^2 + M(s)) sdd = iR spring - h(s, sd), and held
 * over the next step by second-order extrapolation (1.5 q_k - 0.5 q_k-1);
 * its belt-force part is taken implicitly where that is not stable (a stiff
 * belt: see "Stability of the coupled step" in plant_stability.c).
 * Since q is the exact difference, K_ref and M(s_ref) only set accuracy:
 * with no damping and no control the total energy is conserved to the
 * integration error (tested).
 *
 * decoupled (the paper): each axis is (60) with the slider force as a
 * disturbance from the inverse dynamics (59) of the previous step's
 * reached motion (sdd by finite difference of the reached sd). Taken
 * literally this diverges: the mechanism's reflected inertia M_ii / iR^2
 * (~1.9e-7 kg m^2) is about four times J2, so the one-step-lagged inertial
 * force overcompensates with a gain of about -4 per step, whatever the
 * step; and the lagged flexure stiffness acts as a negative damping K h
 * (~12 N s/m at 0.5 ms) against the belt's c_t iR^2 (~17 N s/m). We
 * therefore keep each axis's own constant inertia M_ii(s_ref) and stiffness
 * K_ii(s_ref) inside its linear model (exactly discretised), and feed only
 * the rest of (59) — cross-axis inertia and stiffness, the change of M and
 * K with s, velocity terms, gravity — as the disturbance, extrapolated
 * over the step (1.5 d_k - 0.5 d_k-1). The structure is the paper's
 * (per-axis actuator models disturbed by the manipulator's forces); the
 * numerics are stable. In the limit h -> 0 both couplings solve the same
 * equations, so they must agree on slow motions (tested).
 */
#include "plant_internal.h"
#include "prs_actuator.h"
#include "prs_linalg.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

/* A 3x3 (symmetric positive definite here) by Cramer: adj(A) and det(A),
 * A^-1 = adj / det; -1 when singular. One adjugate serves both a solve and
 * the inverse (the coupled step needs both of M every step). */
static int adj3(const double (*A)[3], double adj[3][3], double *det) {
  adj[0][0] = A[1][1] * A[2][2] - A[1][2] * A[2][1];
  adj[1][0] = A[1][2] * A[2][0] - A[1][0] * A[2][2];
  adj[2][0] = A[1][0] * A[2][1] - A[1][1] * A[2][0];
  double d = A[0][0] * adj[0][0] + A[0][1] * adj[1][0] + A[0][2] * adj[2][0];
  if (!(fabs(d) > 0) || !isfinite(d)) return -1;
  adj[0][1] = A[0][2] * A[2][1] - A[0][1] * A[2][2];
  adj[0][2] = A[0][1] * A[1][2] - A[0][2] * A[1][1];
  adj[1][1] = A[0][0] * A[2][2] - A[0][2] * A[2][0];
  adj[1][2] = A[0][2] * A[1][0] - A[0][0] * A[1][2];
  adj[2][1] = A[0][1] * A[2][0] - A[0][0] * A[2][1];
  adj[2][2] = A[0][0] * A[1][1] - A[0][1] * A[1][0];
  *det = d;
  return 0;
}

/* x = A^-1 b = adj b / det */
static void adj3_solve(const double (*adj)[3], double det, const double *b, double *restrict x) {
  for (int i = 0; i < 3; i++) x[i] = (adj[i][0] * b[0] + adj[i][1] * b[1] + adj[i][2] * b[2]) / det;
}

/* A^-1 = adj / det, entry by entry: the columns of adj3_solve for the unit
 * vectors, to the bit */
static void adj3_inverse(const double (*adj)[3], double det, double inv[3][3]) {
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) inv[i][j] = adj[i][j] / det;
}

static int solve3(const double (*A)[3], const double *b, double *x) {
  double adj[3][3], det;
  if (adj3(A, adj, &det)) return -1;
  adj3_solve((const double(*)[3])adj, det, b, x);
  return 0;
}

/* A^-1 (left unset when singular) */
static void inverse3(const double (*A)[3], double inv[3][3]) {
  double adj[3][3], det;
  if (!adj3(A, adj, &det)) adj3_inverse((const double(*)[3])adj, det, inv);
}

/* The coupled plant's LTI part, continuous: 12 states, 6 inputs (tau_m, q). */
void prs_plant_coupled_ss(const prs_plant *pl, double A[12][12], double B[12][6]) {
  memset(A, 0, 144 * sizeof(double));
  memset(B, 0, 72 * sizeof(double));
  double Mi[3][3]; /* Mbar^-1 */
  inverse3(pl->Mbar, Mi);
  for (int i = 0; i < 3; i++) {
    const prs_actuator_params *a = &pl->act[i];
    A[i][3 + i] = 1;                                  /* dth1' = w1 */
    A[3 + i][i] = -a->kt / a->J1;                     /* w1' */
    A[3 + i][3 + i] = -(a->c1 + a->ct) / a->J1;
    A[3 + i][6 + i] = a->kt * a->iR / a->J1;
    A[3 + i][9 + i] = a->ct * a->iR / a->J1;
    B[3 + i][i] = 1 / a->J1;
    A[6 + i][9 + i] = 1;                              /* ds' = sd */
  }
  /* sdd = Mi [ f(spring) - K ds + q ] */
  for (int r = 0; r < 3; r++)
    for (int j = 0; j < 3; j++) {
      const prs_actuator_params *a = &pl->act[j];
      double mij = Mi[r][j];
      A[9 + r][j] += mij * a->iR * a->kt;
      A[9 + r][3 + j] += mij * a->iR * a->ct;
      A[9 + r][6 + j] += -mij * a->iR * a->iR * a->kt;
      A[9 + r][9 + j] += -mij * a->iR * a->iR * a->ct;
      double mk = 0;
      for (int l = 0; l < 3; l++) mk += Mi[r][l] * pl->Kref[l][j];
      A[9 + r][6 + j] += -mk;
      B[9 + r][3 + j] = mij;
    }
}

prs_status prs_plant_coupled_discretise(prs_plant *pl, prs_error *err) {
  double A[12][12], B[12][6];
  prs_plant_coupled_ss(pl, A, B);
  prs_status rc = prs_zoh(12, 6, &A[0][0], &B[0][0], pl->h, &pl->Ad[0][0], &pl->Bd[0][0], err);
  /* the step's operator [Ad Bd] by columns, for prs_plant_step */
  for (int r = 0; r < 12; r++) {
    for (int c = 0; c < 12; c++) pl->ABt[c][r] = pl->Ad[r][c];
    for (int c = 0; c < 6; c++) pl->ABt[12 + c][r] = pl->Bd[r][c];
  }
  return rc;
}

/* the per-axis models at step h (prs_plant_init's, also for a trial h) */
prs_status prs_plant_decoupled_discretise(const prs_plant *pl, double h, prs_actuator_disc disc[3], prs_error *err) {
  for (int i = 0; i < 3; i++) {
    /* (60) with J2 + M_ii/iR^2 and a spring K_ii/iR^2 from th2 to ground */
    const prs_actuator_params *a = &pl->act[i];
    double J2l = pl->Mref_diag[i] / (a->iR * a->iR), A[4][4], B[4][2];
    prs_actuator_ss(a, J2l, A, B);
    A[3][2] -= pl->Kref[i][i] / (a->iR * a->iR) / (a->J2 + J2l);
    disc[i].p = *a;
    disc[i].J2_load = J2l;
    disc[i].h = h;
    prs_status rc = prs_zoh(4, 2, &A[0][0], &B[0][0], h, &disc[i].Ad[0][0], &disc[i].Bd[0][0], err);
    if (rc) return rc;
  }
  return PRS_OK;
}

prs_status prs_plant_init(prs_plant *pl, const prs_model *m, const prs_actuator_params act[3], prs_coupling c,
                          double h, const double s_ref[3], prs_error *err) {
  memset(pl, 0, sizeof *pl);
  if (!m) return prs_fail(err, PRS_EINVAL, "no model");
  if (!(h > 0) || !isfinite(h) || h > 0.1) return prs_fail(err, PRS_EINVAL, "step h = %g s must be in (0, 0.1]", h);
  if (c != PRS_COUPLED && c != PRS_DECOUPLED) return prs_fail(err, PRS_EINVAL, "unknown coupling %d", (int)c);
  for (int i = 0; i < 3; i++) {
    prs_status rc = prs_actuator_params_validate(&act[i], err);
    if (rc) {
      char msg[sizeof err->msg];
      snprintf(msg, sizeof msg, "%s", err ? err->msg : "");
      return prs_fail(err, rc, "axis %d: %s", i + 1, msg);
    }
    pl->act[i] = act[i];
  }
  pl->m = m;
  pl->coupling = c;
  pl->h = h;
  for (int i = 0; i < 3; i++) {
    pl->s_ref[i] = s_ref ? s_ref[i] : m->s_home;
    pl->th_ref[i] = act[i].iR * pl->s_ref[i];
  }
  prs_state st;
  memset(&st, 0, sizeof st);
  prs_status rc = prs_state_update(m, &st, pl->s_ref, NULL, NULL, err);
  if (rc) return rc;
  double M[3][3];
  prs_mass(m, &st, M);
  rc = prs_stiffness(m, pl->s_ref, pl->Kref, err);
  if (rc) return rc;
  for (int i = 0; i < 3; i++) {
    for (int j = 0; j < 3; j++) pl->Mbar[i][j] = M[i][j];
    pl->J2r[i] = act[i].J2 * act[i].iR * act[i].iR;
    pl->Mbar[i][i] += pl->J2r[i];
    pl->Mref_diag[i] = M[i][i];
  }
  if (c == PRS_DECOUPLED) {
    if ((rc = prs_plant_decoupled_discretise(pl, h, pl->disc, err))) return rc;
    if ((rc = prs_plant_decoupled_stability(pl, err))) return rc;
  } else {
    if ((rc = prs_plant_coupled_discretise(pl, err))) return rc;
    if ((rc = prs_plant_coupled_stability(pl, err))) return rc;
  }
  return PRS_OK;
}

/* transmission force on slider i (N): iR [kt (th1 - th2) + ct (w1 - w2)] */
static double trans_force(const prs_actuator_params *a, const double x[4]) {
  return a->iR * (a->kt * (x[PRS_TH1] - x[PRS_TH2]) + a->ct * (x[PRS_W1] - x[PRS_W2]));
}

/* the reached slider motion from the axes' (th2, w2); s and sd are not in
 * *w (restrict: -O3 otherwise tests at run time whether they overlap) */
static prs_status slider_motion(const prs_plant *pl, const prs_plant_ws *w, double s[restrict 3],
                                double sd[restrict 3], prs_error *err) {
  for (int i = 0; i < 3; i++) {
    s[i] = w->x[i][PRS_TH2] / pl->act[i].iR;
    sd[i] = w->x[i][PRS_W2] / pl->act[i].iR;
  }
  /* finite when the sum is (else the axis that is not, or an overflow) */
  if (isfinite(s[0] + s[1] + s[2] + sd[0] + sd[1] + sd[2])) return PRS_OK;
  for (int i = 0; i < 3; i++)
    if (!isfinite(s[i]) || !isfinite(sd[i]))
      return prs_fail(err, PRS_EINVAL, "axis %d diverged (s = %g m, sd = %g m/s)", i + 1, s[i], sd[i]);
  return PRS_OK;
}

/* coupled: the remainder q outside the LTI model for the reached sdd, and
 * the slider force F, from the transmission forces f */
static void coupled_remainder(const prs_plant *pl, prs_plant_ws *restrict w, const double s[3], const double f[3],
                              const double sdd[3]) {
  for (int i = 0; i < 3; i++) {
    double lin = f[i];
    for (int j = 0; j < 3; j++) lin -= pl->Kref[i][j] * (s[j] - pl->s_ref[j]);
    double mb = 0;
    for (int j = 0; j < 3; j++) mb += pl->Mbar[i][j] * sdd[j];
    w->q_prev[i] = w->q[i];
    w->q[i] = mb - lin - w->f_ext[i];
    w->sdd[i] = sdd[i];
    w->F[i] = f[i] + w->f_ext[i] - pl->J2r[i] * sdd[i];
  }
}

/* coupled, exact mode: D = Mbar M^-1 - I and mu = |D| at the evaluation
 * (M with the J2 iR^2 diagonal), the scheme for the next step, or the
 * error when neither is stable at this mismatch (plant_stability.c) */
static prs_status coupled_scheme(const prs_plant *pl, prs_plant_ws *w, const double (*Mi)[3], const double f[3],
                                 prs_error *err) {
  double mu = 0;
  for (int i = 0; i < 3; i++) {
    double row = 0;
    for (int j = 0; j < 3; j++) {
      double d = -(i == j);
      for (int l = 0; l < 3; l++) d += pl->Mbar[i][l] * Mi[l][j];
      w->Dm_prev[i][j] = w->have_prev ? w->Dm[i][j] : d;
      w->Dm[i][j] = d;
      row += fabs(d);
    }
    if (row > mu) mu = row; /* fmax(mu, row) without the libm call (a NaN row is skipped, as by fmax) */
    w->fb[i] = f[i];
  }
  w->mu = mu;
  int restart = 0;
  if (!w->implicit && mu > pl->mu_explicit && mu <= pl->mu_implicit) w->implicit = restart = 1;
  if (mu > (w->implicit ? pl->mu_implicit : pl->mu_explicit)) {
    double lim = fmax(pl->mu_explicit, pl->mu_implicit);
    char use[112];
    if (mu > PRS_PLANT_MU_MAX)
      snprintf(use, sizeof use, "a mismatch beyond %g %% is not checked: take the reference pose nearer the motion",
               100 * PRS_PLANT_MU_MAX);
    else if (pl->h_hint > 0) snprintf(use, sizeof use, "use h <= %g s", pl->h_hint);
    else snprintf(use, sizeof use, "no step down to h/256 is: lower kt or raise ct");
    char upto[64];
    if (lim > 0) snprintf(upto, sizeof upto, "beyond the %.3g %% up to which it is", 100 * lim);
    else snprintf(upto, sizeof upto, "and it is stable only at that pose");
    return prs_fail(err, PRS_ELIMIT,
                    "the coupled plant's step h = %g s is not stable here: the manipulator's inertia is %.3g %% off "
                    "the reference pose's (|Mbar M(s)^-1 - I|), %s, with the belt mode at ~%.0f Hz (kt = %g "
                    "N m/rad); %s",
                    pl->h, 100 * mu, upto, pl->f_belt, pl->act[0].kt, use);
  }
  if (w->implicit)
    for (int i = 0; i < 3; i++) {
      /* q keeps only the slow rest; D f is taken at the step's two ends */
      for (int j = 0; j < 3; j++) w->q[i] -= w->Dm[i][j] * f[j];
      if (restart) {
        w->q_prev[i] = w->q[i];
        for (int j = 0; j < 3; j++) w->Dm_prev[i][j] = w->Dm[i][j];
      }
    }
  return PRS_OK;
}

/* decoupled: the disturbance outside each axis's own model */
static void decoupled_remainder(const prs_plant *pl, prs_plant_ws *w, const double s[3]) {
  for (int i = 0; i < 3; i++) {
    w->q_prev[i] = w->q[i];
    w->q[i] = w->F[i] - pl->Mref_diag[i] * w->sdd[i] - pl->Kref[i][i] * s[i];
  }
}

/* Evaluate the manipulator at the axes' (th2, w2): s, sd, the exact sdd of
 * the coupled equations (or the decoupled finite-difference sdd), F, and the
 * coupled remainder q. */
static prs_status evaluate(const prs_plant *pl, prs_plant_ws *w, prs_error *err) {
  const prs_model *m = pl->m;
  double s[3], sd[3];
  prs_status rc = slider_motion(pl, w, s, sd, err);
  if (rc) return rc;
  /* warm start the direct kinematics from the previous pose moved along
   * the Jacobians: the Newton iteration then stops after one step (in the
   * fast mode the state is some steps old: move it from its own s) */
  prs_pose guess, *g = NULL;
  if (w->st.valid) {
    const double *sp = pl->every > 1 ? w->st.s : w->s;
    double ds[3] = {s[0] - sp[0], s[1] - sp[1], s[2] - sp[2]};
    guess = w->st.pose;
    prs_state_move(&w->st, ds, &guess);
    g = &guess;
  }
  rc = prs_state_update_parts(m, &w->st, s, sd, g, PRS_STATE_DYNAMICS, err); /* what the step reads: ID, M, energy, the warm start */
  if (rc && pl->coupling == PRS_DECOUPLED && w->have_prev) {
    /* the decoupled scheme's known limit: its per-axis models take the
     * mechanism's forces one step late, which a stiff belt makes grow. The
     * init check (plant_stability.c, "Stability of the decoupled step")
     * refuses what grows at s_ref; where the mechanism is lost anyway, say
     * so and what steps it */
    double jump = 0;
    for (int i = 0; i < 3; i++) jump = fmax(jump, fabs(s[i] - w->s[i]));
    if (jump > 1e-3) /* 1 mm in a step: 2 m/s at 0.5 ms, no motion of this machine */
      return prs_error_wrap(err, "the decoupled plant diverged (the sliders moved %.3g mm in the last step of %g s; its "
                          "per-axis models take the manipulator's forces one step late, which a stiff belt, kt = %g "
                          "N m/rad, makes unstable: coupling = \"coupled\" steps it, or a smaller h): ",
                          jump * 1e3, pl->h, pl->act[0].kt);
  }
  if (rc) return rc;
  double hv[3];
  prs_bias(m, &w->st, hv); /* h(s, sd) */
  int hold = pl->every > 1;
  if (pl->coupling == PRS_COUPLED) {
    double M[3][3], f[3], rhs[3], sdd[3];
    prs_mass(m, &w->st, M);
    for (int i = 0; i < 3; i++) {
      const prs_actuator_params *a = &pl->act[i];
      M[i][i] += pl->J2r[i];
      f[i] = trans_force(a, w->x[i]);
      rhs[i] = f[i] + w->f_ext[i] - hv[i];
    }
    double adj[3][3], det, Mi[3][3]; /* one adjugate of M for sdd and M^-1 */
    if (adj3((const double(*)[3])M, adj, &det))
      return prs_fail(err, PRS_ESINGULAR, "singular mass matrix at s = (%g, %g, %g) m", s[0], s[1], s[2]);
    adj3_solve((const double(*)[3])adj, det, rhs, sdd);
    coupled_remainder(pl, w, s, f, sdd);
    if (!hold) {
      adj3_inverse((const double(*)[3])adj, det, Mi);
      if ((rc = coupled_scheme(pl, w, (const double(*)[3])Mi, f, err))) return rc;
    }
  } else {
    for (int i = 0; i < 3; i++) w->sdd[i] = w->have_prev ? (sd[i] - w->sd[i]) / pl->h : 0.0;
    prs_inverse_dynamics(m, &w->st, w->sdd, NULL, w->F, NULL);
    decoupled_remainder(pl, w, s);
  }
  if (hold) { /* the lines the fast mode follows until the next evaluation */
    for (int i = 0; i < 3; i++) {
      w->dq_e[i] = w->q[i] - w->q_e[i];
      w->q_e[i] = w->q[i];
      w->dhv_e[i] = hv[i] - w->hv_e[i];
      w->hv_e[i] = hv[i];
      w->ds_e[i] = s[i] - w->s_e[i];
      w->s_e[i] = s[i];
    }
    if (pl->coupling == PRS_DECOUPLED) prs_mass(m, &w->st, w->Mh);
  }
  for (int i = 0; i < 3; i++) {
    w->s[i] = s[i];
    w->sd[i] = sd[i];
  }
  w->since = 0;
  w->have_prev = 1;
  return PRS_OK;
}

/* Fast mode. Between two evaluations of the manipulator (every n steps)
 * the step stays the exact LTI core (the belt, the actuators, the
 * mechanism's linearised inertia and stiffness) and only the remainder q
 * is not recomputed: it is extrapolated linearly from the last two
 * evaluations, q(t_e + j h) = q_e + (q_e - q_e-n) j / n, so that the
 * step's own 1.5 q_j - 0.5 q_j-1 is q at the step's middle, as in the
 * exact plant. The reached sdd and F follow from the LTI part with that q
 * (coupled: Mbar sdd = f + f_ext - K_ref ds + q; decoupled: F = q +
 * M_ii sdd + K_ii s). What is left out is q's variation within n steps
 * beyond a straight line: the change of M(s) times the belt's fast
 * transmission force, and the curvature of the slow nonlinear forces. (A
 * variant that recomputed q every step from the held M(s_e) and h(s_e, sd_e)
 * moved by K(s_ref) was 30 times further off on Fig. 8: its jumps at each
 * evaluation excite the belt.) The pose is moved along the Jacobians of the
 * evaluation (prs_plant_pose). The error against the exact plant is
 * measured in tests/sim/fast_mode.lua and stated in doc/guide.md. */
static prs_status evaluate_held(const prs_plant *pl, prs_plant_ws *w, prs_error *err) {
  double s[3], sd[3];
  prs_status rc = slider_motion(pl, w, s, sd, err);
  if (rc) return rc;
  w->since++;
  double frac = (double)w->since / pl->every;
  if (pl->coupling == PRS_COUPLED) {
    for (int i = 0; i < 3; i++) {
      w->q_prev[i] = w->q[i];
      w->q[i] = w->q_e[i] + w->dq_e[i] * frac;
    }
    double rhs[3], f[3];
    for (int i = 0; i < 3; i++) {
      f[i] = trans_force(&pl->act[i], w->x[i]);
      rhs[i] = f[i] + w->f_ext[i] + w->q[i];
      for (int j = 0; j < 3; j++) rhs[i] -= pl->Kref[i][j] * (s[j] - pl->s_ref[j]);
    }
    for (int i = 0; i < 3; i++) {
      w->sdd[i] = pl->Mbar_inv[i][0] * rhs[0] + pl->Mbar_inv[i][1] * rhs[1] + pl->Mbar_inv[i][2] * rhs[2];
      w->F[i] = f[i] + w->f_ext[i] - pl->J2r[i] * w->sdd[i];
    }
  } else {
    /* the disturbance holds the other axes' inertia, M_ij sdd_j, which
     * moves with the belt, and the flexures' force, which each axis's
     * model balances at once: F = M(s_e) sdd + h, h moved by K(s_ref)
     * from s_e and the rest of it on its line */
    for (int i = 0; i < 3; i++) w->sdd[i] = (sd[i] - w->sd[i]) / pl->h;
    for (int i = 0; i < 3; i++) {
      w->F[i] = w->hv_e[i] + w->dhv_e[i] * frac;
      for (int j = 0; j < 3; j++)
        w->F[i] += w->Mh[i][j] * w->sdd[j] + pl->Kref[i][j] * (s[j] - w->st.s[j] - w->ds_e[j] * frac);
    }
    decoupled_remainder(pl, w, s);
  }
  for (int i = 0; i < 3; i++) {
    w->s[i] = s[i];
    w->sd[i] = sd[i];
  }
  return PRS_OK;
}

void prs_plant_set_every(prs_plant *pl, int n) {
  pl->every = n > 1 ? n : 1;
  inverse3(pl->Mbar, pl->Mbar_inv);
}

void prs_plant_pose_at(const prs_plant_ws *w, const double s[3], prs_pose *out) {
  const prs_state *st = &w->st;
  double ds[3] = {s[0] - st->s[0], s[1] - st->s[1], s[2] - st->s[2]};
  *out = st->pose;
  prs_state_move(st, ds, out);
}

void prs_plant_pose(const prs_plant_ws *w, prs_pose *out) {
  if (w->since == 0) *out = w->st.pose;
  else prs_plant_pose_at(w, w->s, out);
}

prs_status prs_plant_reset(const prs_plant *pl, prs_plant_ws *w, const double s0[3], double tau0[3],
                           prs_error *err) {
  memset(w, 0, sizeof *w);
  double s[3];
  for (int i = 0; i < 3; i++) {
    s[i] = s0 ? s0[i] : pl->m->s_home;
    if (!isfinite(s[i])) return prs_fail(err, PRS_EINVAL, "initial s[%d] = %g is not finite", i + 1, s[i]);
  }
  static const double zero[3] = {0, 0, 0};
  prs_status rc = prs_state_update_parts(pl->m, &w->st, s, zero, NULL, PRS_STATE_DYNAMICS, err);
  if (rc) return rc;
  double F0[3];
  prs_inverse_dynamics(pl->m, &w->st, zero, NULL, F0, NULL);
  for (int i = 0; i < 3; i++) {
    const prs_actuator_params *a = &pl->act[i];
    w->x[i][PRS_TH2] = a->iR * s[i];
    w->x[i][PRS_TH1] = a->iR * s[i] + F0[i] / (a->iR * a->kt);
    w->tau_m[i] = F0[i] / a->iR;
    if (tau0) tau0[i] = w->tau_m[i];
  }
  rc = evaluate(pl, w, err);
  if (rc) return rc;
  for (int i = 0; i < 3; i++) w->q_prev[i] = w->q[i], w->dq_e[i] = w->dhv_e[i] = w->ds_e[i] = 0;
  w->have_prev = 1;
  return PRS_OK;
}

prs_status prs_plant_refresh(const prs_plant *pl, prs_plant_ws *w, prs_error *err) {
  prs_status rc = evaluate(pl, w, err);
  if (rc) return rc;
  for (int i = 0; i < 3; i++) w->q_prev[i] = w->q[i], w->dq_e[i] = w->dhv_e[i] = w->ds_e[i] = 0;
  memcpy(w->Dm_prev, w->Dm, sizeof w->Dm);
  return PRS_OK;
}

/* the implicit half of D f: with f' = Cb z' the belt forces at the step's
 * end, z' = zp + Bq D f'/2 and so (I - Gb D/2) f' = Cb zp */
static void implicit_belt(const prs_plant *pl, const double (*D)[3], double zn[12]) {
  double H[3][3], g[3], fe[3], v[3];
  for (int i = 0; i < 3; i++) {
    const prs_actuator_params *a = &pl->act[i];
    g[i] = a->iR * (a->kt * (zn[i] - a->iR * zn[6 + i]) + a->ct * (zn[3 + i] - a->iR * zn[9 + i]));
    for (int j = 0; j < 3; j++) {
      double gd = 0;
      for (int l = 0; l < 3; l++) gd += pl->Gb[i][l] * D[l][j];
      H[i][j] = (i == j) - 0.5 * gd;
    }
  }
  if (solve3(H, g, fe)) return; /* |Gb D| ~ mu << 1: not singular */
  for (int i = 0; i < 3; i++) v[i] = 0.5 * (D[i][0] * fe[0] + D[i][1] * fe[1] + D[i][2] * fe[2]);
  for (int r = 0; r < 12; r++) zn[r] += pl->Bd[r][3] * v[0] + pl->Bd[r][4] * v[1] + pl->Bd[r][5] * v[2];
}

/* zn = [Ad Bd] v, the coupled step's 12 x 18 product: each row is summed
 * over c = 0..17 in order (0 + a_r0 v0 + a_r1 v1 + ...) as a dot product
 * would, to the bit, but column by column, so that the 12 rows are
 * independent lanes of vectors (the compiler left the plain loop scalar:
 * half the instructions of the step were this product). Four lanes where
 * the CPU has AVX (chosen at run time; no FMA, so every lane rounds as the
 * two-lane code does), else two. */
#if defined(__GNUC__)
typedef double v2d __attribute__((vector_size(16)));
#if defined(__x86_64__)
typedef double v4d __attribute__((vector_size(32)));
__attribute__((target("avx"))) static void step_product_avx(const double (*ABt)[12], const double v[18],
                                                           double zn[12]) {
  v4d z0 = {0, 0, 0, 0}, z1 = z0, z2 = z0, a0, a1, a2; /* rows 0-3, 4-7, 8-11, in registers */
  for (int c = 0; c < 18; c++) {
    v4d vc = {v[c], v[c], v[c], v[c]};
    memcpy(&a0, &ABt[c][0], sizeof a0);
    memcpy(&a1, &ABt[c][4], sizeof a1);
    memcpy(&a2, &ABt[c][8], sizeof a2);
    z0 += a0 * vc;
    z1 += a1 * vc;
    z2 += a2 * vc;
  }
  memcpy(zn, &z0, sizeof z0);
  memcpy(zn + 4, &z1, sizeof z1);
  memcpy(zn + 8, &z2, sizeof z2);
}
#endif
static void step_product(const double (*ABt)[12], const double v[18], double zn[12]) {
#if defined(__x86_64__)
  if (__builtin_cpu_supports("avx")) {
    step_product_avx(ABt, v, zn);
    return;
  }
#endif
  v2d acc[6] = {{0, 0}, {0, 0}, {0, 0}, {0, 0}, {0, 0}, {0, 0}};
  for (int c = 0; c < 18; c++) {
    v2d vc = {v[c], v[c]};
    for (int j = 0; j < 6; j++) {
      v2d a;
      memcpy(&a, &ABt[c][2 * j], sizeof a);
      acc[j] += a * vc;
    }
  }
  memcpy(zn, acc, sizeof acc);
}
#else
static void step_product(const double (*ABt)[12], const double v[18], double zn[12]) {
  for (int r = 0; r < 12; r++) zn[r] = 0;
  for (int c = 0; c < 18; c++)
    for (int r = 0; r < 12; r++) zn[r] += ABt[c][r] * v[c];
}
#endif

prs_status prs_plant_step(const prs_plant *pl, prs_plant_ws *w, const double tau_m[3], prs_error *err) {
  for (int i = 0; i < 3; i++) {
    if (!isfinite(tau_m[i])) return prs_fail(err, PRS_EINVAL, "motor torque %d = %g is not finite", i + 1, tau_m[i]);
    w->tau_m[i] = tau_m[i];
  }
  if (pl->coupling == PRS_DECOUPLED) {
    for (int i = 0; i < 3; i++) {
      /* the axis's own inertia and stiffness are in its model; the rest of
       * (59) is the disturbance, extrapolated over the step */
      double tau = (1.5 * w->q[i] - 0.5 * w->q_prev[i] - w->f_ext[i]) / pl->act[i].iR;
      prs_actuator_step(&pl->disc[i], w->x[i], tau_m[i], tau);
    }
  } else {
    /* v = (z, u): z = (dth1, w1, ds, sd) about s_ref, u = (tau_m, q) */
    double v[18], zn[12];
    double *z = v, *u = v + 12;
    for (int i = 0; i < 3; i++) {
      const prs_actuator_params *a = &pl->act[i];
      z[i] = w->x[i][PRS_TH1] - pl->th_ref[i];
      z[3 + i] = w->x[i][PRS_W1];
      z[6 + i] = w->x[i][PRS_TH2] / a->iR - pl->s_ref[i];
      z[9 + i] = w->x[i][PRS_W2] / a->iR;
      u[i] = tau_m[i];
      u[3 + i] = 1.5 * w->q[i] - 0.5 * w->q_prev[i] + w->f_ext[i];
    }
    double Dh[3][3]; /* implicit: D at the step's middle */
    if (w->implicit)
      for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) Dh[i][j] = 1.5 * w->Dm[i][j] - 0.5 * w->Dm_prev[i][j];
        u[3 + i] += 0.5 * (Dh[i][0] * w->fb[0] + Dh[i][1] * w->fb[1] + Dh[i][2] * w->fb[2]);
      }
    step_product(pl->ABt, v, zn);
    if (w->implicit) implicit_belt(pl, Dh, zn);
    for (int i = 0; i < 3; i++) {
      const prs_actuator_params *a = &pl->act[i];
      w->x[i][PRS_TH1] = zn[i] + pl->th_ref[i];
      w->x[i][PRS_W1] = zn[3 + i];
      w->x[i][PRS_TH2] = a->iR * (zn[6 + i] + pl->s_ref[i]);
      w->x[i][PRS_W2] = a->iR * zn[9 + i];
    }
  }
  if (pl->every > 1 && w->since + 1 < pl->every) return evaluate_held(pl, w, err);
  return evaluate(pl, w, err);
}

double prs_plant_energy(const prs_plant *pl, const prs_plant_ws *w) {
  double T, V;
  prs_energy(pl->m, &w->st, &T, &V);
  double E = T + V;
  for (int i = 0; i < 3; i++) E += prs_actuator_energy(&pl->act[i], w->x[i]);
  return E;
}
