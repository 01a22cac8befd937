/* test_sim_control.c — the loops of Fig. 6 and the sampling of the
 * simulation: PI arithmetic against its closed form, anti-windup, the
 * sampling instants t = k T exactly (a profile callback records when it is
 * asked), and zero-order holds (logged commands change only at samples). */
#include "check.h"
#include "prs_sim.h"
#include "sim_fixture.h"

#include <stdlib.h>
#include <string.h>


static void test_pi_closed_form(void) {
  prs_controller_params c;
  prs_controller_params_default(&c);
  prs_ctl_state s;
  prs_ctl_reset(&c, &s, 0);
  s.w_cmd = 0.5; /* constant error 0.5 rad/s, unsaturated */
  double dt = 1e-3;
  for (int n = 1; n <= 100; n++) {
    double i = prs_ctl_velocity(&c, &s, 0, dt);
    CHECK_NEAR(i, c.kP * 0.5 + c.kI * n * 0.5 * dt, 1e-12);
  }
  CHECK_NEAR(prs_ctl_torque(&c, &s), c.kT * s.i_cmd, 1e-15);
  /* the position loop: kV e + kff w_ff */
  c.kff = 0.5;
  CHECK_NEAR(prs_ctl_position(&c, &s, 1.0, 2.0, 0.25), 65 * 0.75 + 0.5 * 2.0, 1e-12);
  c.w_max = 10;
  CHECK_NEAR(prs_ctl_position(&c, &s, 1.0, 2.0, 0.25), 10, 0);
  /* a held current preset: zero error keeps it */
  prs_ctl_reset(&c, &s, 1.5);
  CHECK_NEAR(prs_ctl_velocity(&c, &s, 0, dt), 1.5, 1e-12);
}

static void test_antiwindup(void) {
  prs_controller_params c;
  prs_controller_params_default(&c);
  c.i_max = 2;
  prs_ctl_state s;
  prs_ctl_reset(&c, &s, 0);
  s.w_cmd = 100; /* far beyond the limit */
  for (int n = 0; n < 1000; n++) CHECK(prs_ctl_velocity(&c, &s, 0, 1e-3) == 2.0, "clamped");
  CHECK(s.saturated, "saturation flagged");
  /* conditional integration: the integral never grew while saturated
   * (without anti-windup it would be 100 rad/s * 1 s = 100 rad) */
  CHECK(fabs(s.integ) < 1e-12, "integral %g wound up", s.integ);
  /* reversing the error leaves the limit at once */
  s.w_cmd = -1;
  double i = prs_ctl_velocity(&c, &s, 0, 1e-3);
  CHECK_NEAR(i, c.kP * -1 + c.kI * -1e-3, 1e-12);
  CHECK(!s.saturated, "out of saturation");
}

static void test_ratio(void) {
  long n;
  prs_error e;
  CHECK(prs_ctl_ratio(5e-3, 0.5e-3, "T_pos", &n, &e) == PRS_OK && n == 10, "5 ms / 0.5 ms");
  CHECK(prs_ctl_ratio(0, 0.5e-3, "T_vel", &n, &e) == PRS_OK && n == 1, "0 = every step");
  CHECK(prs_ctl_ratio(5e-3, 0.3e-3, "T_pos", &n, &e) == PRS_EINVAL && strstr(e.msg, "T_pos"), "%s", e.msg);
  prs_controller_params c;
  prs_controller_params_default(&c);
  c.kV = NAN;
  CHECK(prs_controller_params_validate(&c, &e) == PRS_EINVAL && strstr(e.msg, "kV"), "%s", e.msg);
}

/* a profile that records the instants it is evaluated at */
typedef struct {
  double t[30000];
  int n;
} rec_t;

static prs_status rec_fn(void *ud, double t, double q[3], prs_error *err) {
  rec_t *r = ud;
  (void)err;
  if (r->n < 30000) r->t[r->n++] = t;
  q[0] = M.pz_home + 1e-3 * sin(t);
  q[1] = q[2] = 0;
  return 0;
}

static void test_sampling_instants(void) {
  rec_t *r = calloc(1, sizeof *r);
  prs_error e;
  prs_profile *p = prs_profile_func(PRS_WORKSPACE, 20.0, rec_fn, r, NULL, &e);
  prs_controller_params c;
  prs_controller_params_default(&c);
  prs_sim_opts o;
  prs_sim_opts_default(&o);
  o.check = 0;
  o.log_dt = 0.1;
  prs_log *lg = NULL;
  CHECK(prs_sim_run(&M, A, &c, p, &o, &lg, NULL, 0, NULL, &e) == PRS_OK, "%s", e.msg);
  /* one call for the start state, then one per position sample 0, T, 2T, ... 20 s */
  CHECK(r->n == 1 + 4001, "calls %d", r->n);
  double worst = 0;
  for (int k = 1; k < r->n; k++) worst = fmax(worst, fabs(r->t[k] - (k - 1) * 5e-3));
  /* integer step counting: no drift after 4000 periods (accumulating
   * t += 0.5 ms in floating point drifts by ~1e-12 s here) */
  CHECK(worst <= 1e-15 * 20, "sampling instants drift by %g s", worst);
  CHECK(lg && prs_log_rows(lg) == 201, "log every 0.1 s: %zu rows", lg ? prs_log_rows(lg) : 0);
  prs_log_free(lg);
  prs_profile_free(p);
  free(r);
}

/* held values change only at their loop's sampling instants */
static void test_holds(void) {
  prs_error e;
  prs_profile *p = sim_pz_sine(1e-3, 2, 0.5, &e);
  prs_controller_params c;
  prs_controller_params_default(&c);
  c.T_vel = 1e-3; /* 10 steps of 0.1 ms */
  prs_sim_opts o;
  prs_sim_opts_default(&o);
  o.h = 1e-4;
  prs_log *lg = NULL;
  CHECK(prs_sim_run(&M, A, &c, p, &o, &lg, NULL, 0, NULL, &e) == PRS_OK, "%s", e.msg);
  const double *t = prs_log_col(lg, prs_log_find(lg, "t"));
  const double *sc = prs_log_col(lg, prs_log_find(lg, "s_cmd_1"));
  const double *cur = prs_log_col(lg, prs_log_find(lg, "current_1"));
  const double *tq = prs_log_col(lg, prs_log_find(lg, "torque_1"));
  size_t n = prs_log_rows(lg);
  CHECK(n == 5001, "rows %zu", n);
  int bad_cmd = 0, bad_cur = 0, changes_cmd = 0, changes_cur = 0;
  for (size_t k = 1; k < n; k++) {
    CHECK_NEAR(t[k], k * 1e-4, 1e-15);
    int pos_sample = k % 50 == 0, vel_sample = k % 10 == 0;
    if (sc[k] != sc[k - 1]) {
      changes_cmd++;
      if (!pos_sample) bad_cmd++;
    }
    if (cur[k] != cur[k - 1]) {
      changes_cur++;
      if (!vel_sample) bad_cur++;
    }
    CHECK_NEAR(tq[k], c.kT * cur[k], 1e-15);
  }
  CHECK(bad_cmd == 0 && changes_cmd > 90, "s_cmd changed %d times, %d off the 5 ms instants", changes_cmd, bad_cmd);
  CHECK(bad_cur == 0 && changes_cur > 400, "current changed %d times, %d off the 1 ms instants", changes_cur, bad_cur);
  /* the command held is the profile at the last sample instant */
  for (size_t k = 0; k < n; k += 37) {
    double ts = floor(t[k] / 5e-3 + 1e-9) * 5e-3, q[3], s[3];
    prs_profile_eval(p, ts, q, &e);
    prs_ik(&M, q[0], q[1], q[2], s, &e);
    CHECK_NEAR(sc[k], s[0], 1e-15);
  }
  prs_log_free(lg);
  prs_profile_free(p);
}

static int cancel_after(void *ud) { return --*(int *)ud < 0; }

/* a cancel request stops the run at the next position sample, named */
static void test_cancel(void) {
  prs_error e;
  prs_profile *p = sim_pz_sine(1e-3, 1, 10, &e);
  prs_controller_params c;
  prs_controller_params_default(&c);
  prs_sim_opts o;
  prs_sim_opts_default(&o);
  int left = 100; /* 100 position samples = 0.5 s */
  o.check = 0;    /* the pre-run check polls the same callback (test_cancel_check) */
  o.cancel = cancel_after;
  o.cancel_ud = &left;
  prs_log *lg = (prs_log *)1;
  CHECK(prs_sim_run(&M, A, &c, p, &o, &lg, NULL, 0, NULL, &e) == PRS_EINTR, "cancelled: PRS_EINTR (was PRS_EINVAL before the one error type)");
  CHECK(lg == NULL && strstr(e.msg, "interrupted at t = 0.500000 s"), "%s", e.msg);
  prs_profile_free(p);
}

/* the pre-run check is cancelled too: every 4096 samples, before the run */
static void test_cancel_check(void) {
  prs_error e;
  prs_profile *p = sim_pz_sine(1e-3, 1, 3000, &e);
  prs_controller_params c;
  prs_controller_params_default(&c);
  prs_sim_opts o;
  prs_sim_opts_default(&o);
  o.log_dt = 5e-3;
  int left = 2;
  o.cancel = cancel_after;
  o.cancel_ud = &left;
  prs_log *lg = (prs_log *)1;
  CHECK(prs_sim_run(&M, A, &c, p, &o, &lg, NULL, 0, NULL, &e) == PRS_EINTR, "check cancelled: %s", e.msg);
  CHECK(lg == NULL && strstr(e.msg, "profile check: interrupted at t = 12.288"), "%s", e.msg);
  /* and the limits: refused before any work, naming the option */
  o.cancel = NULL;
  o.h = 1e-9;
  CHECK(prs_sim_run(&M, A, &c, p, &o, &lg, NULL, 0, NULL, &e) == PRS_ELIMIT && strstr(e.msg, "max_steps = 1e+07"), "%s",
        e.msg);
  prs_sim_opts_default(&o);
  CHECK(prs_sim_run(&M, A, &c, p, &o, &lg, NULL, 0, NULL, &e) == PRS_ELIMIT && strstr(e.msg, "max_rows = 2e+06"), "%s",
        e.msg);
  o.t_end = -1;
  CHECK(prs_sim_run(&M, A, &c, p, &o, &lg, NULL, 0, NULL, &e) == PRS_EINVAL && strstr(e.msg, "t_end = -1"), "%s", e.msg);
  prs_sim_opts_default(&o);
  o.current_noise = 1e308;
  o.t_end = 0.1;
  CHECK(prs_sim_run(&M, A, &c, p, &o, &lg, NULL, 0, NULL, &e) == PRS_EINVAL && strstr(e.msg, "current_noise"), "%s",
        e.msg);
  prs_profile_free(p);
}

int main(void) {
  sim_fixture_init();
  RUN(test_pi_closed_form);
  RUN(test_antiwindup);
  RUN(test_ratio);
  RUN(test_sampling_instants);
  RUN(test_holds);
  RUN(test_cancel);
  RUN(test_cancel_check);
  return CHECK_DONE();
}
