/* test_kt.c — prs_ident_kt: the belt stiffness recovered from simulated
 * swept-sine logs whose k_t the estimate is not given (the nominal it gets
 * is wrong on purpose), the SYNC-rate limit, and bad input. */
#include "../check.h"
#include "prs_ident.h"
#include "prs_sim.h"

#include <stdlib.h>
#include <string.h>

static prs_model M;
static prs_controller_params C;

static prs_log *simulate(double kt, int axis, double log_dt) {
  prs_error e;
  prs_ident_kt_excite_opts eo;
  prs_ident_kt_excite_opts_default(&eo);
  eo.axis = axis;
  prs_profile *p = prs_ident_kt_excitation(&M, &eo, &e);
  CHECK(p != NULL, "%s", e.msg);
  if (!p) return NULL;
  prs_actuator_params act[3];
  for (int i = 0; i < 3; i++) prs_actuator_params_default(&act[i]), act[i].kt = kt;
  prs_sim_opts o;
  prs_sim_opts_default(&o);
  o.check = 0;
  o.log_dt = log_dt;
  prs_log *L = NULL;
  CHECK(prs_sim_run(&M, act, &C, p, &o, &L, NULL, 0, NULL, &e) == PRS_OK, "kt %g: %s", kt, e.msg);
  prs_profile_free(p);
  return L;
}

/* the nominal the estimate gets: k_t wrong (and only used in messages) */
static void nominal(prs_actuator_params act[3]) {
  for (int i = 0; i < 3; i++) prs_actuator_params_default(&act[i]), act[i].kt = 0.5;
}

static prs_status estimate_res(const prs_log *L, double period, double resolution, prs_ident_kt_result *r,
                               prs_error *e) {
  prs_ident_data d;
  prs_status rc = prs_ident_data_from_log(L, 0, &d, e);
  if (rc) return rc;
  prs_ident_kt_opts o;
  prs_ident_kt_opts_default(&o);
  o.period = period;
  o.resolution = resolution;
  o.skip = 1;
  prs_actuator_params act[3];
  nominal(act);
  rc = prs_ident_kt(&M, act, &d, &o, r, e);
  prs_ident_data_free(&d);
  return rc;
}

static prs_status estimate(const prs_log *L, double period, prs_ident_kt_result *r, prs_error *e) {
  return estimate_res(L, period, 1, r, e);
}

static void test_recover(void) {
  /* Table 1's assumed 0.1267, a softer and two stiffer belts */
  const double truth[] = {0.05, 0.1267, 0.4, 1.0};
  for (size_t q = 0; q < sizeof truth / sizeof truth[0]; q++) {
    prs_log *L = simulate(truth[q], 0, 0);
    if (!L) continue;
    for (int welch = 0; welch < 2; welch++) {
      if (welch && q != 1) continue;
      prs_ident_kt_result r;
      prs_error e;
      CHECK(estimate_res(L, welch ? 0 : 1, 1, &r, &e) == PRS_OK, "kt %g: %s", truth[q], e.msg);
      for (int i = 0; i < 3; i++) {
        double err = r.kt[i] - truth[q];
        fprintf(stderr, "  kt %-6g %s axis %d: %.5g +- %.2g (%+.2f %%, %+.2f sigma), pair %.1f/%.1f Hz, coherence %.4f\n",
                truth[q], welch ? "welch " : "period", i + 1, r.kt[i], r.sd_kt[i], 100 * err / truth[q],
                err / r.sd_kt[i], r.f_anti[i], r.f_res[i], r.coherence[i]);
        CHECK(r.fitted[i], "axis %d not fitted", i + 1);
        CHECK(fabs(err) <= 3 * r.sd_kt[i], "kt %g axis %d: %g +- %g is not within 3 sigma", truth[q], i + 1, r.kt[i],
              r.sd_kt[i]);
        /* Welch's Hann window smears the 1 Hz lines of the multisine across the
         * resonance: the estimate stays within its (larger) sigma, not 5 % */
        if (!welch) CHECK(fabs(err) <= 0.05 * truth[q], "kt %g axis %d: %g is not within 5 %%", truth[q], i + 1, r.kt[i]);
        CHECK(r.f_anti[i] < r.f_res[i] && r.f_res[i] < r.f_nyq, "pair %g %g", r.f_anti[i], r.f_res[i]);
        CHECK(r.coherence[i] > 0.95, "coherence %g", r.coherence[i]);
      }
    }
    if (q == 1) {
      /* one row per SYNC (5 ms): the resonance (127 Hz) is above the
       * Nyquist frequency, and the estimate says so instead of a value */
      prs_error e;
      prs_log *S = prs_log_resample(L, 0.005, &e);
      CHECK(S != NULL, "%s", e.msg);
      if (S) {
        prs_ident_kt_result r;
        prs_status rc = estimate(S, 1, &r, &e);
        CHECK(rc == PRS_ELIMIT && strstr(e.msg, "Nyquist 100 Hz") && strstr(e.msg, "does not resolve"), "%d %s", rc,
              e.msg);
        prs_log_free(S);
      }
    }
    prs_log_free(L);
  }
}

static void test_bad_input(void) {
  prs_error e;
  prs_ident_kt_result r;
  /* no excitation: a machine at rest */
  prs_profile *p = prs_profile_dwell(PRS_JOINT, M.g.s_rest, 3, &e);
  prs_actuator_params act[3];
  for (int i = 0; i < 3; i++) prs_actuator_params_default(&act[i]);
  prs_sim_opts o;
  prs_sim_opts_default(&o);
  o.check = 0;
  prs_log *L = NULL;
  CHECK(prs_sim_run(&M, act, &C, p, &o, &L, NULL, 0, NULL, &e) == PRS_OK, "%s", e.msg);
  prs_profile_free(p);
  if (L) {
    prs_status rc = estimate(L, 1, &r, &e);
    CHECK(rc == PRS_EINVAL && strstr(e.msg, "no excitation"), "%d %s", rc, e.msg);
    prs_log_free(L);
  }
  /* too short: 1.4 s of a 1 s period after a 1 s skip */
  L = simulate(0.1267, 0, 0);
  if (L) {
    prs_log *S = prs_log_slice(L, 0, 1.4, &e);
    CHECK(S != NULL, "%s", e.msg);
    if (S) {
      prs_status rc = estimate(S, 1, &r, &e);
      CHECK(rc == PRS_EINVAL && strstr(e.msg, "two whole periods) are needed"), "%d %s", rc, e.msg);
      prs_log_free(S);
    }
    /* a period that is not a whole number of samples */
    prs_ident_data d;
    CHECK(prs_ident_data_from_log(L, 0, &d, &e) == PRS_OK, "%s", e.msg);
    prs_ident_kt_opts ko;
    prs_ident_kt_opts_default(&ko);
    ko.period = 0.99975;
    CHECK(prs_ident_kt(&M, NULL, &d, &ko, &r, &e) == PRS_EINVAL && strstr(e.msg, "whole number of samples"), "%s",
          e.msg);
    ko.period = 1, ko.axis = 4;
    CHECK(prs_ident_kt(&M, NULL, &d, &ko, &r, &e) == PRS_EINVAL && strstr(e.msg, "axis = 4"), "%s", e.msg);
    prs_ident_data_free(&d);
    prs_log_free(L);
  }
  /* missing columns: a log with t and motor angles only */
  prs_log *N = prs_log_new();
  prs_log_add_column(N, "t", "s");
  prs_log_add_column(N, "motor_1", "rad");
  prs_log_add_column(N, "motor_2", "rad");
  prs_log_add_column(N, "motor_3", "rad");
  for (int k = 0; k < 100; k++) {
    double row[4] = {k * 5e-4, 0, 0, 0};
    prs_log_append(N, row);
  }
  CHECK(estimate(N, 0, &r, &e) == PRS_EINVAL && strstr(e.msg, "neither torque_1 nor current_1"), "%s", e.msg);
  prs_log_free(N);
}

int main(void) {
  prs_params p;
  prs_params_default(&p);
  prs_error e;
  CHECK(prs_model_init(&M, &p, &e) == PRS_OK, "%s", e.msg);
  prs_controller_params_default(&C);
  RUN(test_recover);
  RUN(test_bad_input);
  return CHECK_DONE();
}
