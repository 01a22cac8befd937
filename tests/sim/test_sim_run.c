/* test_sim_run.c — the whole simulation.
 *
 * Truths: Fig. 8's motor angle amplitude is 2 mm * ds/dpz * i_R (IK of the
 * commanded extremes); the logged slider force equals the inverse dynamics
 * (59) of the logged motion (finite-difference rates); the motor torque
 * balances force/i_R + friction + inertia; determinism bit for bit; the
 * static gain of the loop equals G (I + K/k_b)^-1 G^-1 from the
 * manipulator's stiffness K and the belt k_b = k_t i_R^2 (the position loop
 * holds the motor angle, the belt stretches); the two bandwidth methods
 * (lifted linear loop, simulated sines) agree within 5 %; a profile beyond
 * a limit is refused before anything runs. */
#include "check.h"
#include "prs_sim.h"
#include "sim_fixture.h"

#include <string.h>

static prs_controller_params C;

static const double *col(const prs_log *l, const char *n) {
  int c = prs_log_find(l, n);
  CHECK(c >= 0, "column %s", n);
  return c >= 0 ? prs_log_col(l, c) : NULL;
}

static prs_profile *fig8(double T) {
  prs_error e;
  return sim_pz_sine(2e-3, 0.5, T, &e);
}

static void test_fig8(void) {
  prs_error e;
  prs_profile *p = fig8(4);
  prs_sim_opts o;
  prs_sim_opts_default(&o);
  prs_log *lg;
  CHECK(prs_sim_run(&M, A, &C, p, &o, &lg, NULL, 0, NULL, &e) == PRS_OK, "%s", e.msg);
  double sp[3], sm[3];
  prs_ik(&M, M.pz_home + 2e-3, 0, 0, sp, &e);
  prs_ik(&M, M.pz_home - 2e-3, 0, 0, sm, &e);
  double expect = A[0].iR * (sp[0] - sm[0]) / 2; /* ~2.51 rad */
  CHECK(fabs(expect - 2.51) < 0.05, "IK amplitude %g rad", expect);
  size_t n = prs_log_rows(lg);
  for (int i = 1; i <= 3; i++) {
    char nm[16];
    snprintf(nm, sizeof nm, "motor_%d", i);
    const double *m = col(lg, nm);
    double mn = INFINITY, mx = -INFINITY;
    for (size_t k = n / 4; k < n; k++) mn = fmin(mn, m[k]), mx = fmax(mx, m[k]);
    /* the loop lags and the motor angle is within 1 % of the command */
    CHECK(fabs((mx - mn) / 2 - expect) < 0.01 * expect, "%s amplitude %g rad, expected %g", nm, (mx - mn) / 2, expect);
  }
  /* force = inverse dynamics (59) of the logged motion */
  const double *t = col(lg, "t"), *s1 = col(lg, "s_1"), *s2 = col(lg, "s_2"), *s3 = col(lg, "s_3");
  const double *f1 = col(lg, "force_1"), *tq1 = col(lg, "torque_1"), *w1 = col(lg, "motor_vel_1");
  const double *sv[3] = {s1, s2, s3};
  prs_state st;
  memset(&st, 0, sizeof st);
  double worst = 0, fmaxv = 0, worst_tq = 0, tq_rms = 0;
  double h = t[1] - t[0];
  for (size_t k = 200; k + 200 < n; k += 50) {
    double s[3], sd[3], sdd[3], F[3];
    for (int i = 0; i < 3; i++) {
      s[i] = sv[i][k];
      sd[i] = (sv[i][k + 1] - sv[i][k - 1]) / (2 * h);
      sdd[i] = (sv[i][k + 1] - 2 * sv[i][k] + sv[i][k - 1]) / (h * h);
    }
    prs_state_update(&M, &st, s, sd, NULL, &e);
    prs_inverse_dynamics(&M, &st, sdd, NULL, F, NULL);
    worst = fmax(worst, fabs(F[0] - f1[k]));
    fmaxv = fmax(fmaxv, fabs(f1[k]));
    /* quasi-static torque balance: tau ~ F/iR + c1 w1 + J1 w1' (averaged
     * over the 0.5 ms holds, so compare over a 5 ms window) */
    double tavg = 0, wd = (w1[k + 10] - w1[k - 10]) / (20 * h);
    for (int j = -5; j < 5; j++) tavg += tq1[k + j] / 10;
    double model = F[0] / A[0].iR + A[0].c1 * w1[k] + A[0].J1 * wd;
    worst_tq = fmax(worst_tq, fabs(tavg - model));
    tq_rms = fmax(tq_rms, fabs(tavg));
  }
  CHECK(fmaxv > 10, "the flexures need tens of newtons (max |F| = %g N)", fmaxv);
  CHECK(worst < 0.01 * fmaxv, "force vs inverse dynamics of the logged motion: %g N of %g N", worst, fmaxv);
  CHECK(worst_tq < 0.05 * tq_rms, "torque balance: %g N m of %g N m", worst_tq, tq_rms);
  prs_log_free(lg);
  prs_profile_free(p);
}

static int same_log(const prs_log *a, const prs_log *b) {
  if (prs_log_rows(a) != prs_log_rows(b) || prs_log_cols(a) != prs_log_cols(b)) return 0;
  for (int c = 0; c < prs_log_cols(a); c++)
    if (memcmp(prs_log_col(a, c), prs_log_col(b, c), prs_log_rows(a) * sizeof(double))) return 0;
  return 1;
}

static void test_deterministic(void) {
  prs_error e;
  prs_profile *p = fig8(1);
  prs_sim_opts o;
  prs_sim_opts_default(&o);
  o.current_noise = 0.01;
  o.encoder_counts = 4 * 512;
  o.seed = 7;
  prs_log *a, *b, *c;
  CHECK(prs_sim_run(&M, A, &C, p, &o, &a, NULL, 0, NULL, &e) == PRS_OK, "%s", e.msg);
  CHECK(prs_sim_run(&M, A, &C, p, &o, &b, NULL, 0, NULL, &e) == PRS_OK, "%s", e.msg);
  o.seed = 8;
  CHECK(prs_sim_run(&M, A, &C, p, &o, &c, NULL, 0, NULL, &e) == PRS_OK, "%s", e.msg);
  CHECK(same_log(a, b), "same inputs, same log bit for bit");
  CHECK(!same_log(a, c), "another seed, other noise");
  /* the noise is on the measured current only, with the rms asked for */
  const double *ca = col(a, "current_1"), *tq = col(a, "torque_1");
  double ss = 0;
  size_t n = prs_log_rows(a);
  for (size_t k = 0; k < n; k++) ss += (ca[k] - tq[k] / C.kT) * (ca[k] - tq[k] / C.kT);
  CHECK(fabs(sqrt(ss / n) - 0.01) < 0.001, "current noise rms %g A", sqrt(ss / n));
  /* encoder quantisation: logged motor angles on the count grid */
  const double *m1 = col(a, "motor_1");
  double q = 6.283185307179586 / (4 * 512), off = 0;
  for (size_t k = 0; k < n; k += 97) off = fmax(off, fabs(m1[k] / q - round(m1[k] / q)));
  CHECK(off < 1e-6, "motor angle on the encoder grid (%g counts off)", off);
  prs_log_free(a);
  prs_log_free(b);
  prs_log_free(c);
  prs_profile_free(p);
}

static void test_refused_before_running(void) {
  prs_error e;
  prs_profile *p = sim_pz_sine(8e-3, 0.5, 2, &e);
  prs_sim_opts o;
  prs_sim_opts_default(&o);
  prs_log *lg = (prs_log *)1;
  prs_violation v[8];
  int nv = 0;
  CHECK(prs_sim_run(&M, A, &C, p, &o, &lg, v, 8, &nv, &e) == PRS_EINVAL, "refused");
  CHECK(lg == NULL && nv > 0 && strstr(e.msg, "refused") && strstr(e.msg, "t = "), "%s", e.msg);
  int stroke = 0;
  for (int k = 0; k < nv && k < 8; k++) stroke |= v[k].kind == PRS_LIM_STROKE;
  CHECK(stroke, "the stroke is among the reasons");
  prs_profile_free(p);
  /* a step that does not divide the loop periods */
  p = fig8(1);
  o.h = 0.3e-3;
  CHECK(prs_sim_run(&M, A, &C, p, &o, &lg, NULL, 0, NULL, &e) == PRS_EINVAL && strstr(e.msg, "T_pos"), "%s", e.msg);
  prs_profile_free(p);
}

static void test_static_gain_and_bandwidth(void) {
  prs_error e;
  double pose[3] = {M.pz_home, 0, 0}, bl[3], g0[3], bs[3], gs[3];
  CHECK(prs_bandwidth_linear(&M, A, &C, pose, 0.5e-3, bl, g0, &e) == PRS_OK, "%s", e.msg);
  /* static gain from the stiffness: s = s_cmd - (K/k_b) s  =>  (I + K/k_b)^-1 */
  double s0[3], K[3][3];
  prs_ik(&M, pose[0], 0, 0, s0, &e);
  prs_stiffness(&M, s0, K, &e);
  prs_state st;
  memset(&st, 0, sizeof st);
  prs_state_update(&M, &st, s0, NULL, NULL, &e);
  double G[3][3], kb = A[0].kt * A[0].iR * A[0].iR;
  for (int j = 0; j < 3; j++) G[0][j] = st.Jplat[2][j], G[1][j] = st.Jq[0][j], G[2][j] = st.Jq[1][j];
  for (int d = 0; d < 3; d++) {
    /* solve (I + K/kb) x = G^-1 e_d by Gauss on [I + K/kb | ...]: use the
     * identity G (I + K/kb)^-1 G^-1 e_d; find y = G^-1 e_d first */
    double Gm[3][4], y[3];
    for (int r = 0; r < 3; r++) {
      for (int c = 0; c < 3; c++) Gm[r][c] = G[r][c];
      Gm[r][3] = r == d;
    }
    for (int c = 0; c < 3; c++)
      for (int r = c + 1; r < 3; r++) {
        double f = Gm[r][c] / Gm[c][c];
        for (int k = c; k < 4; k++) Gm[r][k] -= f * Gm[c][k];
      }
    for (int r = 2; r >= 0; r--) {
      y[r] = Gm[r][3];
      for (int k = r + 1; k < 3; k++) y[r] -= Gm[r][k] * y[k];
      y[r] /= Gm[r][r];
    }
    double Bm[3][4], x[3];
    for (int r = 0; r < 3; r++) {
      for (int c = 0; c < 3; c++) Bm[r][c] = (r == c) + K[r][c] / kb;
      Bm[r][3] = y[r];
    }
    for (int c = 0; c < 3; c++)
      for (int r = c + 1; r < 3; r++) {
        double f = Bm[r][c] / Bm[c][c];
        for (int k = c; k < 4; k++) Bm[r][k] -= f * Bm[c][k];
      }
    for (int r = 2; r >= 0; r--) {
      x[r] = Bm[r][3];
      for (int k = r + 1; k < 3; k++) x[r] -= Bm[r][k] * x[k];
      x[r] /= Bm[r][r];
    }
    double gd = G[d][0] * x[0] + G[d][1] * x[1] + G[d][2] * x[2];
    CHECK_NEAR(g0[d], gd, 1e-6 * gd);
  }
  fprintf(stderr, "  linear: bandwidth %.3f %.3f %.3f Hz, static gain %.4f %.4f %.4f\n", bl[0], bl[1], bl[2], g0[0], g0[1], g0[2]);
  CHECK(bl[0] > 5 && bl[0] < 50, "pz bandwidth %g Hz plausible for kV = 65/s", bl[0]);
  CHECK_NEAR(bl[1], bl[2], 1e-3 * bl[1]); /* psi and theta are alike at home */
  prs_sim_opts o;
  prs_sim_opts_default(&o);
  double amp[3] = {1e-6, 1e-5, 1e-5};
  CHECK(prs_bandwidth_sweep(&M, A, &C, pose, &o, amp, bs, gs, &e) == PRS_OK, "%s", e.msg);
  fprintf(stderr, "  sweep:  bandwidth %.3f %.3f %.3f Hz, static gain %.4f %.4f %.4f\n", bs[0], bs[1], bs[2], gs[0], gs[1], gs[2]);
  for (int j = 0; j < 3; j++) {
    CHECK(fabs(bs[j] - bl[j]) < 0.05 * bl[j], "DOF %d: sweep %g Hz vs linear %g Hz", j + 1, bs[j], bl[j]);
    CHECK(fabs(gs[j] - g0[j]) < 0.01 * g0[j], "DOF %d: static gain sweep %g vs linear %g", j + 1, gs[j], g0[j]);
  }
  /* the sampled position loop matters: at 10 Hz a 5 ms hold is ~0.16 rad
   * of phase; the lifted response's phase must match the simulated sine's */
  double f = 10, re[9], im[9], g, ph;
  CHECK(prs_freqresp(&M, A, &C, pose, 0.5e-3, 1, &f, re, im, &e) == PRS_OK, "%s", e.msg);
  CHECK(prs_sine_gain(&M, A, &C, pose, &o, 0, 1e-6, f, &g, &ph, &e) == PRS_OK, "%s", e.msg);
  CHECK_NEAR(g, hypot(re[0], im[0]), 1e-3 * g);
  CHECK_NEAR(ph, atan2(im[0], re[0]), 2e-3);
  /* with velocity feed-forward and a 1 kHz velocity loop the two still
   * agree (the lifted model's feed-forward and loop-rate paths), and the
   * feed-forward raises the gain at 10 Hz */
  prs_controller_params cf = C;
  cf.kff = 1;
  cf.T_vel = 1e-3;
  double ref = hypot(re[0], im[0]);
  CHECK(prs_freqresp(&M, A, &cf, pose, 0.5e-3, 1, &f, re, im, &e) == PRS_OK, "%s", e.msg);
  CHECK(prs_sine_gain(&M, A, &cf, pose, &o, 0, 1e-6, f, &g, &ph, &e) == PRS_OK, "%s", e.msg);
  CHECK_NEAR(g, hypot(re[0], im[0]), 1e-3 * g);
  CHECK_NEAR(ph, atan2(im[0], re[0]), 2e-3);
  CHECK(g > ref, "feed-forward: gain %g at 10 Hz vs %g without", g, ref);
}

int main(void) {
  sim_fixture_init();
  prs_controller_params_default(&C);
  RUN(test_fig8);
  RUN(test_deterministic);
  RUN(test_refused_before_running);
  RUN(test_static_gain_and_bandwidth);
  return CHECK_DONE();
}
