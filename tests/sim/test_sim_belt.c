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
 *  - the open-loop plant against a fine RK4 integration of the coupled
 *    equations (J2 iR^2 + M(s)) sdd = iR spring - h(s, sd) and (60), with
 *    the same held motor torques (coupled_rk4.h, written from the equations);
 *  - the default plant keeps the explicit scheme (so it steps as before,
 *    bit for bit: the reference tests of tests/sim say the numbers);
 *  - outside the stable region (no damping at all) the step stops with a
 *    PRS_ELIMIT naming the step to use, and that step runs. */
#include "check.h"
#include "prs_sim.h"
#include "sim_fixture.h"
#include "coupled_rk4.h"

#include <string.h>

static void fig8(double kt, double h, prs_sim_metrics *mt, prs_log **lg) {
  prs_actuator_params a[3];
  prs_controller_params c;
  prs_controller_params_default(&c);
  for (int i = 0; i < 3; i++) a[i] = A[i], a[i].kt = kt > 0 ? kt : a[i].kt;
  prs_error e;
  prs_profile *p = sim_pz_sine(2e-3, 0.5, 4.0, &e);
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

/* open loop, kt = 10: a 2 Hz torque swings the sliders by millimetres
 * (the mass mismatch passes the explicit scheme's level, the step goes
 * implicit), its steps every 0.5 ms ring the ~1 kHz belt mode */
static void test_open_loop_vs_rk4(void) {
  prs_actuator_params a[3];
  for (int i = 0; i < 3; i++) a[i] = A[i], a[i].kt = 10;
  prs_plant pl;
  static prs_plant_ws w;
  prs_error e;
  const double h = 0.5e-3, T = 0.5;
  CHECK(prs_plant_init(&pl, &M, a, PRS_COUPLED, h, NULL, &e) == PRS_OK, "%s", e.msg);
  double tau0[3];
  CHECK(prs_plant_reset(&pl, &w, NULL, tau0, &e) == PRS_OK, "%s", e.msg);
  rk4_state x;
  for (int i = 0; i < 3; i++)
    x.th1[i] = w.x[i][PRS_TH1], x.w1[i] = 0, x.s[i] = w.x[i][PRS_TH2] / a[i].iR, x.sd[i] = 0;
  static prs_state st;
  const int sub = 100; /* RK4 at 5 us */
  double ds_max = 0, dth_max = 0, dF_max = 0, s_swing = 0;
  for (int k = 0; k < (int)(T / h); k++) {
    double t = k * h, tm[3];
    for (int i = 0; i < 3; i++) tm[i] = tau0[i] + (0.06 + 0.02 * i) * sin(2 * M_PI * 2 * t);
    CHECK(prs_plant_step(&pl, &w, tm, &e) == PRS_OK, "t = %g: %s", t, e.msg);
    rk4_coupled_advance(&M, a, &x, tm, h, sub, &st);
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
  for (int i = 0; i < 3; i++) a[i] = A[i];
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
  for (int i = 0; i < 3; i++) a[i] = A[i], a[i].kt = 10, a[i].c1 = a[i].ct = 0;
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
  sim_fixture_init();
  RUN(test_default_explicit);
  RUN(test_guard);
  RUN(test_open_loop_vs_rk4);
  RUN(test_fig8_converges);
  return CHECK_DONE();
}
