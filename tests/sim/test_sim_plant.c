/* test_sim_plant.c — the plant of Fig. 4 (three actuators + manipulator).
 *
 * Truths: conservation of prs_energy (T + V of the mechanism) plus the
 * actuators' energy with no damping and no control; a fine RK4 integration
 * of the coupled equations (J2 iR^2 + M(s)) sdd = iR spring - h(s, sd) and
 * (60) (coupled_rk4.h, written from the equations); the static equilibrium
 * of the reset; and the two couplings agreeing on a slow motion (they
 * differ in how the manipulator's force enters, so agreement at 0.5 Hz is
 * a physical, not a coded, fact). */
#include "check.h"
#include "prs_sim.h"
#include "sim_fixture.h"
#include "coupled_rk4.h"

#include <string.h>

static void zero_damping(prs_actuator_params a[3]) {
  for (int i = 0; i < 3; i++) {
    a[i] = A[i];
    a[i].c1 = a[i].ct = 0;
  }
}

static void test_reset_equilibrium(void) {
  for (int c = 0; c < 2; c++) {
    prs_plant pl;
    static prs_plant_ws w;
    prs_error e;
    double s0[3] = {M.s_home + 1e-3, M.s_home - 0.5e-3, M.s_home + 0.2e-3}, tau0[3];
    CHECK(prs_plant_init(&pl, &M, A, (prs_coupling)c, 0.5e-3, s0, &e) == PRS_OK, "%s", e.msg);
    CHECK(prs_plant_reset(&pl, &w, s0, tau0, &e) == PRS_OK, "%s", e.msg);
    /* held by tau0, nothing moves */
    for (int k = 0; k < 400; k++) prs_plant_step(&pl, &w, tau0, &e);
    for (int i = 0; i < 3; i++) {
      CHECK_NEAR(w.s[i], s0[i], 1e-12);
      CHECK_NEAR(w.sd[i], 0, 1e-10);
    }
    /* tau0 balances the static slider force of (59) */
    prs_state st;
    memset(&st, 0, sizeof st);
    double z[3] = {0, 0, 0}, F[3];
    prs_state_update(&M, &st, s0, z, NULL, &e);
    prs_inverse_dynamics(&M, &st, z, NULL, F, NULL);
    for (int i = 0; i < 3; i++) CHECK_NEAR(tau0[i], F[i] / A[i].iR, 1e-12);
  }
}

static void test_energy_coupled(void) {
  prs_actuator_params a[3];
  zero_damping(a);
  double h[2] = {0.5e-3, 0.25e-3}, drift[2];
  for (int r = 0; r < 2; r++) {
    prs_plant pl;
    static prs_plant_ws w;
    prs_error e;
    double s0[3] = {M.s_home + 0.5e-3, M.s_home - 0.3e-3, M.s_home + 0.1e-3};
    CHECK(prs_plant_init(&pl, &M, a, PRS_COUPLED, h[r], NULL, &e) == PRS_OK, "%s", e.msg);
    CHECK(prs_plant_reset(&pl, &w, s0, NULL, &e) == PRS_OK, "%s", e.msg);
    double zero[3] = {0, 0, 0};
    double E0 = prs_plant_energy(&pl, &w), Tmax = 0, dmax = 0;
    int n = (int)(0.5 / h[r]);
    for (int k = 0; k < n; k++) {
      CHECK(prs_plant_step(&pl, &w, zero, &e) == PRS_OK, "%s", e.msg);
      double T, V;
      prs_energy(&M, &w.st, &T, &V);
      Tmax = fmax(Tmax, T);
      dmax = fmax(dmax, fabs(prs_plant_energy(&pl, &w) - E0));
    }
    CHECK(Tmax > 1e-6, "the mechanism moved (T max %g J)", Tmax);
    drift[r] = dmax / Tmax;
    fprintf(stderr, "  h = %g ms: max |E - E0| / T_max = %.3g\n", h[r] * 1e3, drift[r]);
  }
  CHECK(drift[0] < 1e-3, "energy drift %.3g of the kinetic energy at h = 0.5 ms", drift[0]);
  /* and it is integration error: halving h reduces it (second order) */
  CHECK(drift[1] < drift[0] / 2.5, "drift %.3g -> %.3g when halving h", drift[0], drift[1]);
}

static void test_against_rk4(void) {
  prs_plant pl;
  static prs_plant_ws w;
  prs_error e;
  double s0[3] = {M.s_home + 0.4e-3, M.s_home, M.s_home - 0.2e-3}, tau0[3];
  CHECK(prs_plant_init(&pl, &M, A, PRS_COUPLED, 0.5e-3, NULL, &e) == PRS_OK, "%s", e.msg);
  CHECK(prs_plant_reset(&pl, &w, s0, tau0, &e) == PRS_OK, "%s", e.msg);
  rk4_state x;
  for (int i = 0; i < 3; i++) {
    x.th1[i] = w.x[i][PRS_TH1];
    x.w1[i] = 0;
    x.s[i] = s0[i];
    x.sd[i] = 0;
  }
  prs_state st;
  memset(&st, 0, sizeof st);
  double worst = 0;
  for (int k = 0; k < 100; k++) { /* 50 ms with a torque that excites everything */
    double t = k * 0.5e-3, tm[3];
    for (int i = 0; i < 3; i++) tm[i] = 0.02 * sin(2 * 3.14159265358979 * (5 + 3 * i) * t) * (k < 40);
    prs_plant_step(&pl, &w, tm, &e);
    rk4_coupled_advance(&M, A, &x, tm, 0.5e-3, 50, &st);
    for (int i = 0; i < 3; i++) worst = fmax(worst, fabs(w.s[i] - x.s[i]));
  }
  double moved = fabs(x.s[0] - s0[0]) + fabs(x.s[1] - s0[1]);
  CHECK(moved > 1e-5, "the sliders moved (%g m)", moved);
  /* exact LTI part + second-order remainder: within 0.1 um over 50 ms */
  CHECK(worst < 1e-7, "coupled plant vs RK4: worst |ds| = %g m", worst);
}

/* Fig. 8's motion in both couplings: slow, so they must agree */
static void test_couplings_agree_low_frequency(void) {
  prs_error e;
  prs_profile *p = sim_pz_sine(2e-3, 0.5, 2.0, &e);
  prs_controller_params c;
  prs_controller_params_default(&c);
  prs_log *lg[2];
  for (int k = 0; k < 2; k++) {
    prs_sim_opts o;
    prs_sim_opts_default(&o);
    o.coupling = (prs_coupling)k;
    CHECK(prs_sim_run(&M, A, &c, p, &o, &lg[k], NULL, 0, NULL, &e) == PRS_OK, "%s", e.msg);
  }
  static const char *const ch[] = {"motor_1", "s_1", "force_1", "torque_2", "pz"};
  for (int j = 0; j < 5; j++) {
    const double *a = prs_log_col(lg[0], prs_log_find(lg[0], ch[j])), *b = prs_log_col(lg[1], prs_log_find(lg[1], ch[j]));
    size_t n = prs_log_rows(lg[0]);
    double mn = INFINITY, mx = -INFINITY, d = 0;
    for (size_t r = 0; r < n; r++) {
      mn = fmin(mn, b[r]);
      mx = fmax(mx, b[r]);
      d = fmax(d, fabs(a[r] - b[r]));
    }
    CHECK(d < 0.01 * (mx - mn), "%s: decoupled vs coupled differ by %g (range %g)", ch[j], d, mx - mn);
  }
  prs_log_free(lg[0]);
  prs_log_free(lg[1]);
  prs_profile_free(p);
}

/* up to 60 Hz, through the mechanism's resonance region: the decoupled
 * scheme stays stable (a literal one-step lag of (59) diverges here) and
 * still agrees with the coupled one */
static void test_decoupled_stable_fast(void) {
  prs_error e;
  double amp[3] = {0.2e-3, 0, 0}, off[3] = {M.pz_home, 0, 0};
  prs_profile *p = prs_profile_chirp(PRS_WORKSPACE, amp, off, 1, 60, 3, 1, &e);
  prs_controller_params c;
  prs_controller_params_default(&c);
  double dev[2];
  for (int r = 0; r < 2; r++) {
    prs_log *lg[2];
    for (int k = 0; k < 2; k++) {
      prs_sim_opts o;
      prs_sim_opts_default(&o);
      o.coupling = (prs_coupling)k;
      o.check = 0;
      o.h = r ? 0.1e-3 : 0.5e-3;
      o.log_dt = 0.5e-3;
      CHECK(prs_sim_run(&M, A, &c, p, &o, &lg[k], NULL, 0, NULL, &e) == PRS_OK, "%s", e.msg);
    }
    const double *a = prs_log_col(lg[0], prs_log_find(lg[0], "force_1")), *b = prs_log_col(lg[1], prs_log_find(lg[1], "force_1"));
    double d = 0, mx = 0;
    for (size_t q = 0; q < prs_log_rows(lg[0]); q++) {
      d = fmax(d, fabs(a[q] - b[q]));
      mx = fmax(mx, fabs(b[q]));
    }
    CHECK(mx > 1, "force %g N", mx);
    dev[r] = d / mx;
    fprintf(stderr, "  h = %g ms: decoupled vs coupled force, 1-60 Hz chirp: %.3g of max\n", (r ? 0.1 : 0.5), dev[r]);
    prs_log_free(lg[0]);
    prs_log_free(lg[1]);
  }
  CHECK(dev[0] < 0.1, "stable and within 10 %% at h = 0.5 ms (%g)", dev[0]);
  CHECK(dev[1] < dev[0] / 3, "the couplings converge as h shrinks (%g -> %g)", dev[0], dev[1]);
  prs_profile_free(p);
}

static void test_bad_input(void) {
  prs_plant pl;
  static prs_plant_ws w;
  prs_error e;
  CHECK(prs_plant_init(&pl, &M, A, PRS_COUPLED, 0, NULL, &e) == PRS_EINVAL && strstr(e.msg, "step"), "%s", e.msg);
  prs_actuator_params a[3] = {A[0], A[1], A[2]};
  a[1].kt = -1;
  CHECK(prs_plant_init(&pl, &M, a, PRS_COUPLED, 1e-3, NULL, &e) == PRS_EINVAL && strstr(e.msg, "axis 2"), "%s", e.msg);
  CHECK(prs_plant_init(&pl, &M, A, PRS_COUPLED, 1e-3, NULL, &e) == PRS_OK, "%s", e.msg);
  CHECK(prs_plant_reset(&pl, &w, NULL, NULL, &e) == PRS_OK, "%s", e.msg);
  double t[3] = {0, NAN, 0};
  CHECK(prs_plant_step(&pl, &w, t, &e) == PRS_EINVAL && strstr(e.msg, "torque 2"), "%s", e.msg);
  prs_coupling c;
  CHECK(prs_coupling_parse("loose", &c, &e) == PRS_EINVAL && strstr(e.msg, "loose"), "%s", e.msg);
}

int main(void) {
  sim_fixture_init();
  RUN(test_reset_equilibrium);
  RUN(test_energy_coupled);
  RUN(test_against_rk4);
  RUN(test_couplings_agree_low_frequency);
  RUN(test_decoupled_stable_fast);
  RUN(test_bad_input);
  return CHECK_DONE();
}
