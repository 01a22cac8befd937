/* freqresp.c — frequency response and -3 dB bandwidth of the closed loop,
 * two independent ways: the linearised sampled-data loop, and simulated
 * sines through the full nonlinear simulation.
 *
 * Why lifting: the position loop samples every T_pos = 5 ms, the velocity
 * loop every T_vel and the plant is held in between, so the loop is not an
 * LTI system and a continuous transfer function with a "delay" would be
 * wrong by several percent near 10 Hz. Over one position period the loop is
 * an exact linear map xi_{k+1} = Phi xi_k + Gamma w_k (plant states +
 * velocity integrators + held currents; w the held velocity command),
 * composed step by step from the plant's exact ZOH discretisation and the
 * velocity-loop updates — the same arithmetic, in the same order, as
 * sim.c. With the position loop closed the response to a sampled sine is
 * (e^{jwT} I - Phi + k_V Gamma C) Xi = g Gamma Theta (solved with the
 * Eigen unit's complex solve), and what a sine fit to the simulated log
 * measures is the fundamental of the intersample states, (1/N) sum_j
 * X_j e^{-jw j h}, which is what prs_freqresp returns. */
#include "prs_linalg.h"
#include "prs_sim.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define NX 18 /* z (12) + velocity integrators (3) + held currents (3) */

static void matmul(int n, int m, int k, const double *A, const double *B, double *C) {
  for (int i = 0; i < n; i++)
    for (int j = 0; j < k; j++) {
      double s = 0;
      for (int l = 0; l < m; l++) s += A[i * m + l] * B[l * k + j];
      C[i * k + j] = s;
    }
}

/* G = d(pz, psi, theta)/ds at s */
static prs_status dof_jacobian(const prs_model *m, const double s[3], double G[3][3], prs_error *err) {
  prs_state st;
  memset(&st, 0, sizeof st);
  prs_status rc = prs_state_update(m, &st, s, NULL, NULL, err);
  if (rc) return rc;
  for (int j = 0; j < 3; j++) {
    G[0][j] = st.Jplat[2][j];
    G[1][j] = st.Jq[0][j];
    G[2][j] = st.Jq[1][j];
  }
  return PRS_OK;
}

static int inv3(const double A[3][3], double X[3][3]) {
  double d = A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) - A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0]) +
             A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]);
  if (!(fabs(d) > 0)) return -1;
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) {
      int r0 = (j + 1) % 3, r1 = (j + 2) % 3, c0 = (i + 1) % 3, c1 = (i + 2) % 3;
      X[i][j] = (A[r0][c0] * A[r1][c1] - A[r0][c1] * A[r1][c0]) / d;
    }
  return 0;
}

typedef struct {
  int N;            /* steps per position period */
  double *Phi, *Gam; /* (N+1) x NX x NX and (N+1) x NX x 3: xi_j = Phi_j xi_0 + Gam_j w */
  double G[3][3], Ginv[3][3];
  double iR[3];
} lifted;

static void lifted_free(lifted *L) {
  free(L->Phi);
  free(L->Gam);
}

static prs_status build(const prs_model *m, const prs_actuator_params act[3], const prs_controller_params *c,
                        const double pose[3], double h, lifted *L, prs_error *err) {
  memset(L, 0, sizeof *L);
  prs_status rc = prs_controller_params_validate(c, err);
  if (rc) return rc;
  long n_pos, n_vel;
  if ((rc = prs_ctl_ratio(c->T_pos, h, "controller T_pos", &n_pos, err))) return rc;
  if ((rc = prs_ctl_ratio(c->T_vel, h, "controller T_vel", &n_vel, err))) return rc;
  if (n_pos % n_vel)
    return prs_fail(err, PRS_EINVAL, "frequency response: T_pos = %g s must be a multiple of T_vel = %g s", c->T_pos, c->T_vel);
  if (n_pos > 100000) return prs_fail(err, PRS_EINVAL, "frequency response: T_pos / h = %ld is too large", n_pos);
  double s0[3];
  if ((rc = prs_ik(m, pose[0], pose[1], pose[2], s0, err))) return rc;
  prs_plant *P = malloc(sizeof *P); /* ~4 kB: keep it off the stack */
  if (!P) return prs_fail(err, PRS_EINVAL, "frequency response: out of memory");
  rc = prs_plant_init(P, m, act, PRS_COUPLED, h, s0, err);
  if (rc) {
    free(P);
    return rc;
  }
  if ((rc = dof_jacobian(m, s0, L->G, err)) || inv3(L->G, L->Ginv)) {
    free(P);
    return rc ? rc : prs_fail(err, PRS_ESINGULAR, "frequency response: singular DOF Jacobian at the pose");
  }
  for (int i = 0; i < 3; i++) L->iR[i] = act[i].iR;
  int N = (int)n_pos;
  L->N = N;
  L->Phi = calloc((size_t)(N + 1) * NX * NX, sizeof(double));
  L->Gam = calloc((size_t)(N + 1) * NX * 3, sizeof(double));
  if (!L->Phi || !L->Gam) {
    free(P);
    lifted_free(L);
    return prs_fail(err, PRS_EINVAL, "frequency response: out of memory");
  }
  /* plant step Pm (xi -> xi) and velocity-loop update Cm, Rc */
  double Pm[NX * NX], Cm[NX * NX], Rc[NX * 3], S[NX * NX], R[NX * 3];
  memset(Pm, 0, sizeof Pm);
  memset(Cm, 0, sizeof Cm);
  memset(Rc, 0, sizeof Rc);
  for (int r = 0; r < 12; r++) {
    for (int q = 0; q < 12; q++) Pm[r * NX + q] = P->Ad[r][q];
    for (int i = 0; i < 3; i++) Pm[r * NX + 15 + i] = P->Bd[r][i] * c->kT;
  }
  for (int r = 12; r < NX; r++) Pm[r * NX + r] = 1;
  double dt = c->T_vel > 0 ? c->T_vel : h;
  for (int r = 0; r < 12; r++) Cm[r * NX + r] = 1;
  for (int i = 0; i < 3; i++) {
    Cm[(12 + i) * NX + 12 + i] = 1;
    Cm[(12 + i) * NX + 3 + i] = -dt;
    Rc[(12 + i) * 3 + i] = dt;
    Cm[(15 + i) * NX + 3 + i] = -(c->kP + c->kI * dt);
    Cm[(15 + i) * NX + 12 + i] = c->kI;
    Rc[(15 + i) * 3 + i] = c->kP + c->kI * dt;
  }
  free(P);
  for (int r = 0; r < NX; r++) L->Phi[r * NX + r] = 1;
  for (int j = 0; j < N; j++) {
    const double *Pj = L->Phi + (size_t)j * NX * NX, *Gj = L->Gam + (size_t)j * NX * 3;
    double *Pn = L->Phi + (size_t)(j + 1) * NX * NX, *Gn = L->Gam + (size_t)(j + 1) * NX * 3;
    if (j % n_vel == 0) {
      matmul(NX, NX, NX, Pm, Cm, S);
      matmul(NX, NX, 3, Pm, Rc, R);
    } else {
      memcpy(S, Pm, sizeof S);
      memset(R, 0, sizeof R);
    }
    matmul(NX, NX, NX, S, Pj, Pn);
    matmul(NX, NX, 3, S, Gj, Gn);
    for (int q = 0; q < NX * 3; q++) Gn[q] += R[q];
  }
  return PRS_OK;
}

/* H (3x3 complex, [out][in]) at f for the lifted loop */
static prs_status respond(const lifted *L, const prs_controller_params *c, double h, double f, double Hre[9],
                          double Him[9], prs_error *err) {
  int N = L->N;
  double T = N * h, w = (2 * M_PI) * f;
  const double *Phi = L->Phi + (size_t)N * NX * NX, *Gam = L->Gam + (size_t)N * NX * 3;
  double Are[NX * NX], Aim[NX * NX], bre[NX * 3], bim[NX * 3], xre[NX * 3], xim[NX * 3];
  double cz = cos(w * T), sz = sin(w * T);
  /* g = kV + kff (1 - e^{-jwT}) / T */
  double gre = c->kV + c->kff * (1 - cz) / T, gim = c->kff * sz / T;
  for (int r = 0; r < NX; r++)
    for (int q = 0; q < NX; q++) {
      double v = -Phi[r * NX + q];
      if (q < 3) v += c->kV * Gam[r * 3 + q]; /* + kV Gamma C_theta1 */
      Are[r * NX + q] = v + (r == q ? cz : 0);
      Aim[r * NX + q] = r == q ? sz : 0;
    }
  /* Theta columns: input DOF e_k -> iR Ginv e_k */
  double Th[3][3];
  for (int i = 0; i < 3; i++)
    for (int k = 0; k < 3; k++) Th[i][k] = L->iR[i] * L->Ginv[i][k];
  for (int r = 0; r < NX; r++)
    for (int k = 0; k < 3; k++) {
      double gt = 0;
      for (int i = 0; i < 3; i++) gt += Gam[r * 3 + i] * Th[i][k];
      bre[r * 3 + k] = gre * gt;
      bim[r * 3 + k] = gim * gt;
    }
  char msg[160];
  if (prs_la_csolve(NX, 3, Are, Aim, bre, bim, xre, xim, msg, sizeof msg))
    return prs_fail(err, PRS_ESINGULAR, "frequency response at %g Hz: %s", f, msg);
  /* W = g Theta - kV C_theta1 Xi (3 x 3 complex) */
  double Wre[9], Wim[9];
  for (int i = 0; i < 3; i++)
    for (int k = 0; k < 3; k++) {
      Wre[i * 3 + k] = gre * Th[i][k] - c->kV * xre[i * 3 + k];
      Wim[i * 3 + k] = gim * Th[i][k] - c->kV * xim[i * 3 + k];
    }
  /* fundamental of ds over the period */
  double Yre[9] = {0}, Yim[9] = {0};
  for (int j = 0; j < N; j++) {
    const double *Pj = L->Phi + (size_t)j * NX * NX, *Gj = L->Gam + (size_t)j * NX * 3;
    double ce = cos(w * j * h), se = -sin(w * j * h);
    for (int i = 0; i < 3; i++) {
      int r = 6 + i;
      for (int k = 0; k < 3; k++) {
        double xr = 0, xi = 0;
        for (int q = 0; q < NX; q++) {
          xr += Pj[r * NX + q] * xre[q * 3 + k];
          xi += Pj[r * NX + q] * xim[q * 3 + k];
        }
        for (int q = 0; q < 3; q++) {
          xr += Gj[r * 3 + q] * Wre[q * 3 + k];
          xi += Gj[r * 3 + q] * Wim[q * 3 + k];
        }
        Yre[i * 3 + k] += (xr * ce - xi * se) / N;
        Yim[i * 3 + k] += (xr * se + xi * ce) / N;
      }
    }
  }
  for (int o = 0; o < 3; o++)
    for (int k = 0; k < 3; k++) {
      double re = 0, im = 0;
      for (int i = 0; i < 3; i++) {
        re += L->G[o][i] * Yre[i * 3 + k];
        im += L->G[o][i] * Yim[i * 3 + k];
      }
      Hre[o * 3 + k] = re;
      Him[o * 3 + k] = im;
    }
  return PRS_OK;
}

prs_status prs_freqresp(const prs_model *m, const prs_actuator_params act[3], const prs_controller_params *c,
                        const double pose[3], double h, int nf, const double *f, double *H_re, double *H_im,
                        prs_error *err) {
  if (nf < 0 || (nf && (!f || !H_re || !H_im))) return prs_fail(err, PRS_EINVAL, "frequency response: bad arguments");
  for (int k = 0; k < nf; k++)
    if (!(f[k] >= 0) || !isfinite(f[k])) return prs_fail(err, PRS_EINVAL, "frequency response: f[%d] = %g Hz must be >= 0", k + 1, f[k]);
  lifted L;
  prs_status rc = build(m, act, c, pose, h, &L, err);
  if (rc) return rc;
  for (int k = 0; k < nf && !rc; k++) rc = respond(&L, c, h, f[k], H_re + 9 * k, H_im + 9 * k, err);
  lifted_free(&L);
  return rc;
}

/* first crossing of 1/sqrt(2) on a geometric grid, refined by bisection
 * in log f; gain(f) supplied by the caller */
typedef prs_status (*gain_fn)(void *ud, int j, double f, double *g, prs_error *err);

static prs_status crossing(gain_fn fn, void *ud, int j, double g0, double fmax, double tol, double *bw,
                           prs_error *err) {
  const double lvl = g0 / sqrt(2.0);
  double flo = 1.0, glo, g;
  prs_status rc = fn(ud, j, flo, &glo, err);
  if (rc) return rc;
  if (glo < lvl)
    return prs_fail(err, PRS_EINVAL, "bandwidth of DOF %d: gain %.3f already 3 dB below the static gain %.3f at %g Hz",
                    j + 1, glo, g0, flo);
  double fhi = flo;
  for (;;) {
    fhi = flo * 1.3;
    if (fhi > fmax) return prs_fail(err, PRS_EINVAL, "bandwidth of DOF %d: no -3 dB crossing below %g Hz", j + 1, fmax);
    if ((rc = fn(ud, j, fhi, &g, err))) return rc;
    if (g < lvl) break;
    flo = fhi;
  }
  while (fhi / flo - 1 > tol) {
    double fm = sqrt(flo * fhi);
    if ((rc = fn(ud, j, fm, &g, err))) return rc;
    if (g < lvl) fhi = fm;
    else flo = fm;
  }
  *bw = sqrt(flo * fhi);
  return PRS_OK;
}

typedef struct {
  lifted *L;
  const prs_controller_params *c;
  double h;
} lin_ud;

static prs_status lin_gain(void *ud, int j, double f, double *g, prs_error *err) {
  lin_ud *u = ud;
  double re[9], im[9];
  prs_status rc = respond(u->L, u->c, u->h, f, re, im, err);
  if (rc) return rc;
  *g = hypot(re[j * 3 + j], im[j * 3 + j]);
  return PRS_OK;
}

prs_status prs_bandwidth_linear(const prs_model *m, const prs_actuator_params act[3],
                                const prs_controller_params *c, const double pose[3], double h, double bw[3],
                                double g0s[3], prs_error *err) {
  lifted L;
  prs_status rc = build(m, act, c, pose, h, &L, err);
  if (rc) return rc;
  lin_ud u = {&L, c, h};
  double fmax = 0.45 / c->T_pos; /* below the position loop's Nyquist */
  for (int j = 0; j < 3 && !rc; j++) {
    double g0;
    rc = lin_gain(&u, j, 0, &g0, err);
    if (!rc && g0s) g0s[j] = g0;
    if (!rc) rc = crossing(lin_gain, &u, j, g0, fmax, 1e-6, &bw[j], err);
  }
  lifted_free(&L);
  return rc;
}

/* One measuring run of p (freed here) to t_end (0: the profile's end): the
 * caller's options without its metrics, log target, checks, decimation and
 * current noise, since these runs need their own full-rate, noise-free
 * logs. *lg (the caller frees it) with its time column *t and DOF j's *y. */
static prs_status measure(const prs_model *m, const prs_actuator_params act[3], const prs_controller_params *c,
                          prs_profile *p, const prs_sim_opts *o, double t_end, int j, prs_log **lg, const double **t,
                          const double **y, prs_error *err) {
  prs_sim_opts oo = *o;
  oo.metrics_only = 0, oo.metrics = NULL, oo.into = NULL;
  oo.check = 0;
  oo.t_end = t_end;
  oo.log_dt = 0;
  oo.current_noise = 0;
  *lg = NULL;
  prs_status rc = prs_sim_run(m, act, c, p, &oo, lg, NULL, 0, NULL, err);
  prs_profile_free(p);
  if (rc) return rc;
  static const char *const names[3] = {"pz", "psi", "theta"};
  *t = prs_log_col(*lg, prs_log_find(*lg, "t"));
  *y = prs_log_col(*lg, prs_log_find(*lg, names[j]));
  return PRS_OK;
}

prs_status prs_sine_gain(const prs_model *m, const prs_actuator_params act[3], const prs_controller_params *c,
                         const double pose[3], const prs_sim_opts *o, int j, double amp, double f, double *gain,
                         double *phase, prs_error *err) {
  if (j < 0 || j > 2) return prs_fail(err, PRS_EINVAL, "DOF %d, expected 1..3", j + 1);
  if (!(f > 0) || !isfinite(f) || !(amp > 0) || !isfinite(amp))
    return prs_fail(err, PRS_EINVAL, "f = %g Hz and amp = %g must be > 0", f, amp);
  /* settle 0.4 s (the transient is below 1e-4 after 0.3 s with Table 1's
   * gains), then fit at least 4 whole periods and 0.25 s */
  double periods = 4;
  double t_fit = ceil(0.4 * f) / f, t_end = t_fit + fmax(periods, ceil(0.25 * f)) / f;
  double a3[3] = {0, 0, 0}, ph[3] = {0, 0, 0}, fr[3] = {f, f, f};
  a3[j] = amp;
  prs_profile *p = prs_profile_sine(PRS_WORKSPACE, a3, pose, ph, fr, t_end, err);
  if (!p) return PRS_EINVAL;
  prs_log *lg;
  const double *t, *y;
  prs_status rc = measure(m, act, c, p, o, t_end, j, &lg, &t, &y, err);
  if (rc) return rc;
  size_t n = prs_log_rows(lg);
  /* least squares y = a + b cos wt + c sin wt over t >= t_fit */
  double S[3][3] = {{0}}, r[3] = {0};
  double w = (2 * M_PI) * f;
  for (size_t k = 0; k < n; k++) {
    if (t[k] < t_fit - 1e-12 || t[k] >= t_end - 1e-12) continue;
    double b[3] = {1, cos(w * t[k]), sin(w * t[k])};
    for (int a = 0; a < 3; a++) {
      r[a] += b[a] * y[k];
      for (int q = 0; q < 3; q++) S[a][q] += b[a] * b[q];
    }
  }
  prs_log_free(lg);
  double Si[3][3];
  if (inv3(S, Si)) return prs_fail(err, PRS_ESINGULAR, "degenerate fit at %g Hz", f);
  double x[3];
  for (int a = 0; a < 3; a++) x[a] = Si[a][0] * r[0] + Si[a][1] * r[1] + Si[a][2] * r[2];
  /* input amp sin(wt) is the phasor -j amp; output b cos + c sin = (b - jc) */
  *gain = hypot(x[1], x[2]) / amp;
  if (phase) *phase = atan2(x[1], x[2]);
  return PRS_OK;
}

typedef struct {
  const prs_model *m;
  const prs_actuator_params *act;
  const prs_controller_params *c;
  const double *pose;
  const prs_sim_opts *o;
  const double *amp;
} sweep_ud;

static prs_status sweep_gain(void *ud, int j, double f, double *g, prs_error *err) {
  sweep_ud *u = ud;
  return prs_sine_gain(u->m, u->act, u->c, u->pose, u->o, j, u->amp[j], f, g, NULL, err);
}

prs_status prs_static_gain(const prs_model *m, const prs_actuator_params act[3], const prs_controller_params *c,
                           const double pose[3], const prs_sim_opts *o, int j, double amp, double *gain,
                           prs_error *err) {
  if (j < 0 || j > 2) return prs_fail(err, PRS_EINVAL, "static step: DOF %d, expected 1..3", j + 1);
  if (!(amp > 0) || !isfinite(amp)) return prs_fail(err, PRS_EINVAL, "amp = %g must be > 0", amp);
  /* a small smooth step, then hold until the integrators have settled */
  double q1[3] = {pose[0], pose[1], pose[2]};
  q1[j] += amp;
  prs_profile *parts[2];
  parts[0] = prs_profile_move(PRS_WORKSPACE, pose, q1, PRS_MOVE_QUINTIC, NULL, NULL, NULL, 0.05, err);
  if (!parts[0]) return PRS_EINVAL;
  parts[1] = prs_profile_dwell(PRS_WORKSPACE, q1, 1.0, err);
  prs_profile *p = parts[1] ? prs_profile_concat(2, parts, err) : NULL;
  prs_profile_free(parts[0]);
  prs_profile_free(parts[1]);
  if (!p) return PRS_EINVAL;
  prs_log *lg;
  const double *t, *y;
  prs_status rc = measure(m, act, c, p, o, 0, j, &lg, &t, &y, err);
  if (rc) return rc;
  size_t n = prs_log_rows(lg), cnt = 0;
  double acc = 0, T = t[n - 1];
  for (size_t k = 0; k < n; k++)
    if (t[k] >= T - 0.2) {
      acc += y[k];
      cnt++;
    }
  *gain = (acc / (double)cnt - y[0]) / amp;
  prs_log_free(lg);
  return PRS_OK;
}

prs_status prs_bandwidth_sweep(const prs_model *m, const prs_actuator_params act[3],
                               const prs_controller_params *c, const double pose[3], const prs_sim_opts *o,
                               const double amp[3], double bw[3], double g0s[3], prs_error *err) {
  sweep_ud u = {m, act, c, pose, o, amp};
  prs_status rc = PRS_OK;
  double fmax = 0.45 / c->T_pos;
  for (int j = 0; j < 3 && !rc; j++) {
    double g0;
    rc = prs_static_gain(m, act, c, pose, o, j, amp[j], &g0, err);
    if (!rc && g0s) g0s[j] = g0;
    if (!rc) rc = crossing(sweep_gain, &u, j, g0, fmax, 1e-3, &bw[j], err);
  }
  return rc;
}
