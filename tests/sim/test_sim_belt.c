/* test_sim_belt.c — the coupled plant with a stiff belt at the default step.
 *
 * The bug this guards: the coupled step's remainder q carries (Mbar M(s)^-1
 * - I) times the belt force, and its explicit extrapolation made the belt
 * mode unstable when that mode sits near the step's Nyquist band (Fig. 8
 * with kt = 10 N m/rad gave a torque RMS of 0.0898 N m at h = 0.5 ms
 * against 0.0281 at 0.05 ms). Truths, none from the code under test:
 *  - convergence in h: Fig. 8 in closed loop at h = 0.5 ms and 0.05 ms
 *    (the controller's periods are the same, the motor torque is held over
 *    them) agrees in torque RMS and in the motor angles;
 *  - the open-loop plant against a fine RK4 integration, written here, of
 *    the coupled equations (J2 iR^2 + M(s)) sdd = iR spring - h(s, sd) and
 *    (60), with the same held motor torques;
 *  - the default plant keeps the explicit scheme (so it steps as before,
 *    bit for bit: the reference tests of tests/sim say the numbers);
 *  - outside the stable region (no damping at all) the step stops with a
 *    PRS_ELIMIT naming the step to use, and that step runs. */
#include "check.h"
#include "prs_sim.h"

#include <string.h>

static prs_model M;

static void fig8(double kt, double h, prs_sim_metrics *mt, prs_log **lg) {
  prs_actuator_params a[3];
  prs_controller_params c;
  prs_controller_params_default(&c);
  for (int i = 0; i < 3; i++) prs_actuator_params_default(&a[i]), a[i].kt = kt > 0 ? kt : a[i].kt;
  prs_error e;
  double amp[3] = {2e-3, 0, 0}, off[3] = {M.pz_home, 0, 0}, ph[3] = {0}, fr[3] = {0.5, 0.5, 0.5};
  prs_profile *p = prs_profile_sine(PRS_WORKSPACE, amp, off, ph, fr, 4.0, &e);
  prs_sim_opts o;
  prs_sim_opts_default(&o);
  o.h = h;
  o.log_dt = 0.5e-3;
  o.metrics = mt;
  prs_status rc = prs_sim_run(&M, a, &c, p, &o, lg, NULL, 0, NULL, &e);
  CHECK(rc == PRS_OK, "kt = %g, h = %g: %s", kt, h, e.msg);
  prs_profile_free(p);
}

/* torque RMS to 1e-5 relative, motor angles to 1e-6 rad (of a 2.6 rad
 * swing); measured: <= 7e-8 and <= 2.2e-8 rad for kt = 0.13 .. 1000 */
static void test_fig8_converges(void) {
  const double kts[] = {0, 10, 20, 100};
  for (int k = 0; k < 4; k++) {
    prs_sim_metrics m1, m2;
    prs_log *l1 = NULL, *l2 = NULL;
    fig8(kts[k], 0.5e-3, &m1, &l1);
    fig8(kts[k], 0.05e-3, &m2, &l2);
    if (!l1 || !l2) continue;
    double dmax = 0, trel = 0;
    CHECK(prs_log_rows(l1) == prs_log_rows(l2), "rows %zu, %zu", prs_log_rows(l1), prs_log_rows(l2));
    for (int i = 0; i < 3; i++) {
      char nm[16];
      snprintf(nm, sizeof nm, "motor_%d", i + 1);
      const double *a = prs_log_col(l1, prs_log_find(l1, nm)), *b = prs_log_col(l2, prs_log_find(l2, nm));
      for (size_t r = 0; r < prs_log_rows(l1) && r < prs_log_rows(l2); r++) dmax = fmax(dmax, fabs(a[r] - b[r]));
      trel = fmax(trel, fabs(m1.torque_rms[i] / m2.torque_rms[i] - 1));
    }
    fprintf(stderr, "  kt = %g: torque RMS %.6f / %.6f N m (rel %.2g), motor angles max |diff| %.3g rad\n",
            kts[k], m1.torque_rms[0], m2.torque_rms[0], trel, dmax);
    CHECK(trel < 1e-5, "kt = %g: torque RMS at 0.5 ms and 0.05 ms differ by %.3g", kts[k], trel);
    CHECK(dmax < 1e-6, "kt = %g: motor angles at 0.5 ms and 0.05 ms differ by %.3g rad", kts[k], dmax);
    /* and the converged value is the physics: a stiffer belt than Table
     * 1's assumed one adds ~7 % (the mechanism's inertia stops resting on a
     * compliant belt), not 3x */
    if (kts[k] > 0) CHECK(m2.torque_rms[0] > 0.027 && m2.torque_rms[0] < 0.029, "%g", m2.torque_rms[0]);
    prs_log_free(l1);
    prs_log_free(l2);
  }
}

/* the coupled equations by RK4 (held motor torques), from scratch */
typedef struct {
  double th1[3], w1[3], s[3], sd[3];
} cstate;

static void rhs(const prs_actuator_params *a, const cstate *x, const double tm[3], cstate *d, prs_state *st) {
  prs_error e;
  prs_state_update(&M, st, x->s, x->sd, NULL, &e);
  double Mm[3][3], hv[3], z[3] = {0, 0, 0}, b[3];
  prs_mass(&M, st, Mm);
  prs_inverse_dynamics(&M, st, z, NULL, hv, NULL);
  for (int i = 0; i < 3; i++) {
    double spring = a[i].kt * (x->th1[i] - a[i].iR * x->s[i]) + a[i].ct * (x->w1[i] - a[i].iR * x->sd[i]);
    d->th1[i] = x->w1[i];
    d->w1[i] = (tm[i] - a[i].c1 * x->w1[i] - spring) / a[i].J1;
    d->s[i] = x->sd[i];
    b[i] = a[i].iR * spring - hv[i];
    Mm[i][i] += a[i].J2 * a[i].iR * a[i].iR;
  }
  for (int c = 0; c < 3; c++) /* Gaussian elimination */
    for (int r = c + 1; r < 3; r++) {
      double f = Mm[r][c] / Mm[c][c];
      for (int k = c; k < 3; k++) Mm[r][k] -= f * Mm[c][k];
      b[r] -= f * b[c];
    }
  for (int r = 2; r >= 0; r--) {
    double v = b[r];
    for (int k = r + 1; k < 3; k++) v -= Mm[r][k] * d->sd[k];
    d->sd[r] = v / Mm[r][r];
  }
}

static void axpy(cstate *o, const cstate *x, double k, const cstate *d) {
  const double *xv = (const double *)x, *dv = (const double *)d;
  double *ov = (double *)o;
  for (int i = 0; i < 12; i++) ov[i] = xv[i] + k * dv[i];
}

/* open loop, kt = 10: a 2 Hz torque swings the sliders by millimetres
 * (the mass mismatch passes the explicit scheme's level, the step goes
 * implicit), its steps every 0.5 ms ring the ~1 kHz belt mode */
static void test_open_loop_vs_rk4(void) {
  prs_actuator_params a[3];
  for (int i = 0; i < 3; i++) prs_actuator_params_default(&a[i]), a[i].kt = 10;
  prs_plant pl;
  static prs_plant_ws w;
  prs_error e;
  const double h = 0.5e-3, T = 0.5;
  CHECK(prs_plant_init(&pl, &M, a, PRS_COUPLED, h, NULL, &e) == PRS_OK, "%s", e.msg);
  double tau0[3];
  CHECK(prs_plant_reset(&pl, &w, NULL, tau0, &e) == PRS_OK, "%s", e.msg);
  cstate x;
  for (int i = 0; i < 3; i++)
    x.th1[i] = w.x[i][PRS_TH1], x.w1[i] = 0, x.s[i] = w.x[i][PRS_TH2] / a[i].iR, x.sd[i] = 0;
  static prs_state st;
  const int sub = 100; /* RK4 at 5 us */
  double ds_max = 0, dth_max = 0, dF_max = 0, s_swing = 0;
  for (int k = 0; k < (int)(T / h); k++) {
    double t = k * h, tm[3];
    for (int i = 0; i < 3; i++) tm[i] = tau0[i] + (0.06 + 0.02 * i) * sin(2 * M_PI * 2 * t);
    CHECK(prs_plant_step(&pl, &w, tm, &e) == PRS_OK, "t = %g: %s", t, e.msg);
    double hs = h / sub;
    for (int j = 0; j < sub; j++) {
      cstate k1, k2, k3, k4, y;
      rhs(a, &x, tm, &k1, &st);
      axpy(&y, &x, hs / 2, &k1);
      rhs(a, &y, tm, &k2, &st);
      axpy(&y, &x, hs / 2, &k2);
      rhs(a, &y, tm, &k3, &st);
      axpy(&y, &x, hs, &k3);
      rhs(a, &y, tm, &k4, &st);
      double *xv = (double *)&x, *d1 = (double *)&k1, *d2 = (double *)&k2, *d3 = (double *)&k3, *d4 = (double *)&k4;
      for (int n = 0; n < 12; n++) xv[n] += hs / 6 * (d1[n] + 2 * d2[n] + 2 * d3[n] + d4[n]);
    }
    for (int i = 0; i < 3; i++) {
      ds_max = fmax(ds_max, fabs(w.s[i] - x.s[i]));
      dth_max = fmax(dth_max, fabs(w.x[i][PRS_TH1] - x.th1[i]));
      double Fp = a[i].iR * a[i].kt * (w.x[i][PRS_TH1] - w.x[i][PRS_TH2]);
      double Fr = a[i].iR * a[i].kt * (x.th1[i] - a[i].iR * x.s[i]);
      dF_max = fmax(dF_max, fabs(Fp - Fr));
      s_swing = fmax(s_swing, fabs(x.s[i] - M.s_home));
    }
  }
  fprintf(stderr, "  open loop kt = 10, h = 0.5 ms vs RK4 at 5 us: |ds| %.3g m, |dth1| %.3g rad, |dF belt| %.3g N "
                  "(swing %.3g mm, mismatch %.3g, implicit %d)\n",
          ds_max, dth_max, dF_max, s_swing * 1e3, w.mu, w.implicit);
  CHECK(s_swing > 1e-3, "the sliders moved %.3g mm", s_swing * 1e3);
  CHECK(w.implicit == 1, "the step took the belt part implicitly (mismatch %.3g, explicit to %.3g)", w.mu,
        pl.mu_explicit);
  CHECK(ds_max < 1e-8, "slider positions off RK4 by %.3g m", ds_max);
  CHECK(dth_max < 1e-5, "motor angles off RK4 by %.3g rad", dth_max);
  CHECK(dF_max < 0.01, "belt force off RK4 by %.3g N", dF_max);
}

/* the default plant: the explicit scheme holds to the top level (20 %), so
 * nothing in it changed; a stiff belt at 0.5 ms does not */
static void test_default_explicit(void) {
  prs_actuator_params a[3];
  for (int i = 0; i < 3; i++) prs_actuator_params_default(&a[i]);
  prs_plant pl;
  prs_error e;
  CHECK(prs_plant_init(&pl, &M, a, PRS_COUPLED, 0.5e-3, NULL, &e) == PRS_OK, "%s", e.msg);
  CHECK(pl.mu_explicit >= 0.2, "default plant explicit to %g", pl.mu_explicit);
  for (int i = 0; i < 3; i++) a[i].kt = 10;
  CHECK(prs_plant_init(&pl, &M, a, PRS_COUPLED, 0.5e-3, NULL, &e) == PRS_OK, "%s", e.msg);
  CHECK(pl.mu_explicit < 0.01 && pl.mu_implicit >= 0.2, "kt = 10: explicit to %g, implicit to %g", pl.mu_explicit,
        pl.mu_implicit);
}

/* no damping at all (c1 = ct = 0), kt = 10 at 0.5 ms: neither scheme holds
 * once M(s) moves off Mbar, and the step says so and which h does */
static void test_guard(void) {
  prs_actuator_params a[3];
  for (int i = 0; i < 3; i++) prs_actuator_params_default(&a[i]), a[i].kt = 10, a[i].c1 = a[i].ct = 0;
  prs_plant pl;
  static prs_plant_ws w;
  prs_error e;
  double s0[3] = {M.s_home + 1e-3, M.s_home + 1e-3, M.s_home + 1e-3};
  CHECK(prs_plant_init(&pl, &M, a, PRS_COUPLED, 0.5e-3, NULL, &e) == PRS_OK, "%s", e.msg);
  prs_status rc = prs_plant_reset(&pl, &w, s0, NULL, &e);
  fprintf(stderr, "  %s\n", rc ? e.msg : "(no error)");
  CHECK(rc == PRS_ELIMIT && strstr(e.msg, "not stable") && strstr(e.msg, "use h <="), "%d %s", rc, e.msg);
  CHECK(pl.h_hint > 0 && pl.h_hint < 0.5e-3, "h_hint %g", pl.h_hint);
  double h2 = pl.h_hint;
  if (!(h2 > 0)) return;
  CHECK(prs_plant_init(&pl, &M, a, PRS_COUPLED, h2, NULL, &e) == PRS_OK, "%s", e.msg);
  CHECK(prs_plant_reset(&pl, &w, s0, NULL, &e) == PRS_OK, "at the advised h = %g: %s", h2, e.msg);
  double zero[3] = {0, 0, 0};
  for (int k = 0; k < (int)(0.1 / h2); k++)
    if (prs_plant_step(&pl, &w, zero, &e)) {
      CHECK(0, "at the advised h = %g, step %d: %s", h2, k, e.msg);
      break;
    }
}

int main(void) {
  prs_params pp;
  prs_params_default(&pp);
  prs_error e;
  if (prs_model_init(&M, &pp, &e)) return fprintf(stderr, "%s\n", e.msg), 1;
  RUN(test_default_explicit);
  RUN(test_guard);
  RUN(test_open_loop_vs_rk4);
  RUN(test_fig8_converges);
  return CHECK_DONE();
}
