/* plant_stability.c — the plant's step (plant_core.c) analysed once, at
 * init, for both couplings: which scheme the coupled step takes and up to
 * which mass mismatch, and whether the decoupled step holds at all; where
 * neither holds, the error names the belt mode and a step that does.
 * Separate from the step because it is linear algebra on the linearised
 * step (eigenvalues with Eigen through prs_linalg.h), run at init only. */
#include "plant_internal.h"
#include "prs_actuator.h"
#include "prs_linalg.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* ---- Stability of the coupled step --------------------------------------
 *
 * The remainder q is the exact forward dynamics minus the LTI model, so it
 * holds D f with D = Mbar M(s)^-1 - I and f the belt (transmission) force:
 * a small fraction (|D| ~ 0.6 % per mm of slider travel on Table 1's
 * machine) of the belt mode's own force, fed back explicitly by the
 * extrapolation 1.5 q_k - 0.5 q_k-1. For the assumed belt (115 Hz) that is
 * harmless; a stiff belt puts the mode near the step's Nyquist band (kt =
 * 10 N m/rad: ~1 kHz, omega h ~ 3 at h = 0.5 ms), where the explicit term
 * with D < 0 (M(s) < Mbar) is negative damping larger than the belt's own
 * c_t: the discrete step, linearised, has eigenvalues outside the unit
 * circle (|z| = 1.007 per step at kt = 10, h = 0.5 ms, D = -1 %), and the
 * run is wrong without an error (or diverges). The remedy is to take D f
 * implicitly, at the mean of the step's two ends (trapezoid): with f' =
 * Cb z' the end's belt force, the step solves a 3x3 system (I - Gb D/2) f' =
 * Cb z_pred (Gb = Cb Bq, constant), and only the slow rest of q stays
 * extrapolated. Measured (tests/sim/test_sim_belt.c) this converges in
 * h for kt = 10 .. 1000 at 0.5 ms.
 *
 * Which scheme and where it is valid is decided once, at init, from the
 * eigenvalues of the linearised step (15 states: z and the previous
 * remainder) with D = d I for d = +-mu over the levels below. The explicit
 * scheme is kept while it adds no growth at all (spectral radius <= the
 * exact LTI's): the default plant therefore steps exactly as before. The
 * implicit one is accepted while its slowest mode decays at least half as
 * fast as the LTI's (or grows by less than 0.2/s when the LTI has no
 * damping). Beyond both, the step fails naming the mismatch, the belt
 * mode and a step found stable. Not covered: the fast mode (every > 1,
 * its own error is measured in tests/sim/fast_mode.lua). */
static const double mu_levels[] = {PRS_PLANT_MU_MAX, 0.1, 0.05, 0.02, 0.01, 0.005};
#define NLEVELS (int)(sizeof mu_levels / sizeof mu_levels[0])

/* the belt mode's estimate (Hz): the stiffest axis's kt iR^2 on its
 * diagonal inertia, as both errors name it */
static double belt_mode(const prs_plant *pl) {
  double fb = 0;
  for (int i = 0; i < 3; i++) {
    const prs_actuator_params *a = &pl->act[i];
    fb = fmax(fb, sqrt(a->kt * a->iR * a->iR / pl->Mbar[i][i]) / (2 * M_PI));
  }
  return fb;
}

/* the belt forces f = Cb z in the coupled coordinates (3 x 12) */
static void belt_rows(const prs_plant *pl, double Cb[3][12]) {
  memset(Cb, 0, 36 * sizeof(double));
  for (int i = 0; i < 3; i++) {
    const prs_actuator_params *a = &pl->act[i];
    Cb[i][i] = a->iR * a->kt;
    Cb[i][3 + i] = a->iR * a->ct;
    Cb[i][6 + i] = -a->iR * a->iR * a->kt;
    Cb[i][9 + i] = -a->iR * a->iR * a->ct;
  }
}

/* spectral radius of the linearised step with D = d I (implicit: scheme 1) */
static int step_radius(const prs_plant *pl, double d, int implicit, double *rho) {
  enum { N = 15 };
  double Cb[3][12], C[3][12], P[N * N], R[N * N], A[N * N], re[N], im[N];
  belt_rows(pl, Cb);
  /* q = d (f - Kref ds): explicit all of it; implicit only d (-Kref ds) */
  for (int i = 0; i < 3; i++)
    for (int c = 0; c < 12; c++) C[i][c] = (implicit ? 0 : Cb[i][c]) - (c >= 6 && c < 9 ? pl->Kref[i][c - 6] : 0);
  memset(P, 0, sizeof P);
  memset(R, 0, sizeof R);
  for (int r = 0; r < N; r++) P[r * N + r] = 1;
  for (int r = 0; r < 12; r++) {
    for (int c = 0; c < 12; c++) {
      double v = pl->Ad[r][c];
      for (int l = 0; l < 3; l++) {
        double bq = pl->Bd[r][3 + l] * d;
        v += 1.5 * bq * C[l][c];
        if (implicit) {
          v += 0.5 * bq * Cb[l][c];
          P[r * N + c] -= 0.5 * bq * Cb[l][c];
        }
      }
      R[r * N + c] = v;
    }
    for (int l = 0; l < 3; l++) R[r * N + 12 + l] = -0.5 * pl->Bd[r][3 + l];
  }
  for (int l = 0; l < 3; l++)
    for (int c = 0; c < 12; c++) R[(12 + l) * N + c] = d * C[l][c];
  if (implicit) {
    if (prs_la_solve(N, N, P, R, A, NULL, 0)) return -1;
  } else memcpy(A, R, sizeof A);
  if (prs_la_eig(N, A, re, im, NULL, 0)) return -1;
  double r = 0;
  for (int i = 0; i < N; i++) r = fmax(r, hypot(re[i], im[i]));
  *rho = r;
  return 0;
}

/* the slowest decay of the exact equations with D = d I (M(s) = Mbar /
 * (1 + d)): the largest real part of the continuous eigenvalues (1/s), the
 * LTI part's rows of sdd scaled by 1 + d */
static int true_rate(const prs_plant *pl, double d, double *sigma) {
  double A[12][12], B[12][6], re[12], im[12];
  prs_plant_coupled_ss(pl, A, B);
  for (int r = 9; r < 12; r++)
    for (int c = 0; c < 12; c++) A[r][c] *= 1 + d;
  if (prs_la_eig(12, &A[0][0], re, im, NULL, 0)) return -1;
  double s = -INFINITY;
  for (int i = 0; i < 12; i++) s = fmax(s, re[i]);
  *sigma = s;
  return 0;
}

/* the scheme holds at d when its slowest mode decays no slower than the
 * exact equations' within 10 % of that rate + 0.05/s */
static int scheme_holds(const prs_plant *pl, double d, int implicit) {
  double rho, st;
  if (step_radius(pl, d, implicit, &rho) || true_rate(pl, d, &st)) return 0;
  return log(rho) / pl->h <= st + 0.1 * fabs(st) + 0.05;
}

/* the largest level at which the scheme holds for d = +-level (0: none) */
static double stable_level(const prs_plant *pl, int implicit) {
  for (int k = 0; k < NLEVELS; k++)
    if (scheme_holds(pl, mu_levels[k], implicit) && scheme_holds(pl, -mu_levels[k], implicit)) return mu_levels[k];
  return 0;
}

/* at init: the levels of both schemes, the step to advise beyond them */
prs_status prs_plant_coupled_stability(prs_plant *pl, prs_error *err) {
  double Cb[3][12];
  belt_rows(pl, Cb);
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) {
      double g = 0;
      for (int c = 0; c < 12; c++) g += Cb[i][c] * pl->Bd[c][3 + j];
      pl->Gb[i][j] = g;
    }
  pl->f_belt = belt_mode(pl);
  pl->mu_explicit = stable_level(pl, 0);
  pl->mu_implicit = pl->mu_explicit < mu_levels[0] ? fmax(stable_level(pl, 1), pl->mu_explicit) : mu_levels[0];
  pl->h_hint = 0;
  if (pl->mu_implicit < mu_levels[0]) {
    /* a step at which the implicit scheme holds to the top level */
    prs_plant tp = *pl;
    for (int k = 1; k <= 8 && !pl->h_hint; k++) {
      tp.h = pl->h / (1 << k);
      prs_status rc = prs_plant_coupled_discretise(&tp, err);
      if (rc) return rc;
      if (stable_level(&tp, 1) >= mu_levels[0]) pl->h_hint = tp.h;
    }
  }
  return PRS_OK;
}

/* ---- Stability of the decoupled step ------------------------------------
 *
 * The decoupled scheme feeds the cross-axis inertia and stiffness of (59)
 * back one step late (sdd by finite difference, the remainder extrapolated),
 * which a stiff belt makes grow (kt = 10 N m/rad diverges at h = 0.5 ms and
 * at 0.1 ms). Linearised about s_ref at rest, with the remainder
 *   q_i = sum_{j != i} M_ij (sd_j,k - sd_j,k-1) / h + K_ij ds_j,
 * the step is linear in (x of the three axes, sd_k-1, q_k-1), 18 states:
 *   x'    = Ad x + Bt (1.5 q_k - 0.5 q_k-1),  q_k = Qx x + Qs sd_k-1,
 *   sd_k  = S x.
 * At init its spectral radius is compared with the exact equations'
 * slowest decay (true_rate): a mode that grows where the machine does not
 * (by more than 10 % of that rate + 0.05/s) refuses the plant before it
 * steps, naming the belt mode and a step, h / 2^k, at which it holds. */
static int decoupled_radius(const prs_plant *pl, const prs_actuator_disc disc[3], double h, double *rho) {
  enum { N = 18 };
  double A[N * N], re[N], im[N], Qx[3][12], Qs[3][3];
  memset(A, 0, sizeof A);
  memset(Qx, 0, sizeof Qx);
  memset(Qs, 0, sizeof Qs);
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) {
      if (i == j) continue;
      const double M = pl->Mbar[i][j], iR = pl->act[j].iR; /* off the diagonal: M(s_ref) */
      Qx[i][4 * j + 2] = pl->Kref[i][j] / iR;
      Qx[i][4 * j + 3] = M / (h * iR);
      Qs[i][j] = -M / h;
    }
  for (int i = 0; i < 3; i++) /* x rows of axis i: Ad_i x_i + Bd_i[:,1] tau_i, tau_i = (1.5 q_k - 0.5 q_k-1)_i / iR */
    for (int r = 0; r < 4; r++) {
      double *row = A + (4 * i + r) * N, bt = disc[i].Bd[r][1] / pl->act[i].iR;
      for (int c = 0; c < 4; c++) row[4 * i + c] = disc[i].Ad[r][c];
      for (int c = 0; c < 12; c++) row[c] += 1.5 * bt * Qx[i][c];
      for (int c = 0; c < 3; c++) row[12 + c] = 1.5 * bt * Qs[i][c];
      row[15 + i] = -0.5 * bt;
    }
  for (int j = 0; j < 3; j++) {
    A[(12 + j) * N + 4 * j + 3] = 1 / pl->act[j].iR; /* sd_k, the next step's previous */
    for (int c = 0; c < 12; c++) A[(15 + j) * N + c] = Qx[j][c];
    for (int c = 0; c < 3; c++) A[(15 + j) * N + 12 + c] = Qs[j][c];
  }
  if (prs_la_eig(N, A, re, im, NULL, 0)) return -1;
  double r = 0;
  for (int i = 0; i < N; i++) r = fmax(r, hypot(re[i], im[i]));
  *rho = r;
  return 0;
}

/* growth per second of the decoupled step beyond the machine's own (a
 * growth up to 10 % of its rate + 0.05/s is let pass), or NAN when the
 * eigenvalues fail; *rho (may be NULL) the step's spectral radius */
static double decoupled_excess(const prs_plant *pl, const prs_actuator_disc disc[3], double h, double sigma,
                               double *rho) {
  double r;
  if (decoupled_radius(pl, disc, h, &r)) return NAN;
  if (rho) *rho = r;
  return log(r) / h - (fmax(sigma, 0) + 0.1 * fabs(sigma) + 0.05);
}

prs_status prs_plant_decoupled_stability(prs_plant *pl, prs_error *err) {
  double sigma;
  if (true_rate(pl, 0, &sigma)) return PRS_OK; /* no reference: the run's own divergence check remains */
  double rho, ex = decoupled_excess(pl, pl->disc, pl->h, sigma, &rho);
  if (!(ex > 0)) return PRS_OK; /* holds (or unknown: NAN) */
  double hint = 0;
  for (int k = 1; k <= 8 && !hint; k++) {
    prs_actuator_disc d[3];
    double h = pl->h / (1 << k);
    prs_status rc = prs_plant_decoupled_discretise(pl, h, d, err);
    if (rc) return rc;
    if (decoupled_excess(pl, d, h, sigma, NULL) <= 0) hint = h;
  }
  char use[96];
  if (hint > 0) snprintf(use, sizeof use, "coupling = \"coupled\" steps it, or h <= %g s", hint);
  else snprintf(use, sizeof use, "coupling = \"coupled\" steps it (no step down to h/256 does)");
  return prs_fail(err, PRS_ELIMIT,
                  "the decoupled plant's step h = %g s is not stable for this machine: its per-axis models take the "
                  "manipulator's cross-axis forces one step late, which with the belt mode at ~%.0f Hz (kt = %g N "
                  "m/rad) grows by a factor %.4g per step where the machine does not grow; %s",
                  pl->h, belt_mode(pl), pl->act[0].kt, rho, use);
}
