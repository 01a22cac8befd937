/* test_plant_effects.c — the simulated machine's effects (prs_plant.h),
 * each against a truth that is not the code under test:
 *  - with every effect off the plant is the linear core bit for bit;
 *  - the current lag's phase at its corner frequency is -45 deg and its
 *    gain 1/sqrt(2) (first-order lag theory);
 *  - saturation: the drive's torque never exceeds tau_max and reaches it;
 *  - the hard stops hold the slider at the PLANT's s_rest + stroke (an
 *    as-built geometry whose s_rest is 1 mm off Table 1's s_home), to the
 *    stop's compliance F / stop_k;
 *  - the friction law: its value and smoothness at v = 0, and the step
 *    refusing a slope it cannot carry;
 *  - the belt law through the backlash: zero inside the band, and the
 *    static inverse used at reset;
 *  - the reset is an equilibrium with backlash and a hardening belt. */
#include "check.h"
#include "prs_plant.h"

#include <string.h>

static prs_model M;

static void test_default_is_core(void) {
  prs_actuator_params a[3];
  for (int i = 0; i < 3; i++) prs_actuator_params_default(&a[i]);
  for (int c = 0; c < 2; c++) {
    static prs_plant_desc d;
    static prs_plant_model pm;
    static prs_plant core;
    static prs_plant_ws w1, w2;
    prs_error e;
    prs_plant_desc_from_model(&d, &M, a);
    CHECK(!prs_plant_desc_has_effects(&d), "the model's plant has no effect");
    CHECK(prs_plant_model_init(&pm, &d, (prs_coupling)c, 0.5e-3, NULL, &e) == PRS_OK, "%s", e.msg);
    CHECK(prs_plant_init(&core, &M, a, (prs_coupling)c, 0.5e-3, NULL, &e) == PRS_OK, "%s", e.msg);
    double s0[3] = {M.s_home + 1e-3, M.s_home - 0.5e-3, M.s_home}, tau0[3];
    prs_plant_model_reset(&pm, &w1, s0, tau0, &e);
    prs_plant_reset(&core, &w2, s0, NULL, &e);
    int same = 1;
    for (int k = 0; k < 2000; k++) {
      double tau[3] = {tau0[0] + 0.02 * sin(k * 0.01), tau0[1] - 0.01 * cos(k * 0.003), tau0[2]};
      prs_plant_model_step(&pm, &w1, tau, &e);
      prs_plant_step(&core, &w2, tau, &e);
      same &= !memcmp(w1.x, w2.x, sizeof w1.x) && !memcmp(w1.F, w2.F, sizeof w1.F);
    }
    CHECK(same, "coupling %d: the plant without effects is the core bit for bit", c);
  }
}

static void test_current_lag_phase(void) {
  static prs_plant_desc d;
  static prs_plant_model pm;
  static prs_plant_ws w;
  prs_error e;
  prs_plant_desc_from_model(&d, &M, NULL);
  double fc = 100, h = 0.25e-3;
  for (int i = 0; i < 3; i++) d.fx[i].current_bw = fc;
  CHECK(prs_plant_model_init(&pm, &d, PRS_COUPLED, h, NULL, &e) == PRS_OK, "%s", e.msg);
  double tau0[3];
  prs_plant_model_reset(&pm, &w, NULL, tau0, &e);
  /* a small sine about the holding torque at fc; fit the drive's torque
   * over whole periods after 20 time constants */
  double amp = 1e-3, wc = 2 * M_PI * fc, sc = 0, ss = 0;
  int n0 = (int)(0.2 / h), per = (int)(1 / (fc * h)), n1 = n0 + 20 * per;
  for (int k = 0; k < n1; k++) {
    double u = amp * sin(wc * k * h), tau[3] = {tau0[0] + u, tau0[1], tau0[2]};
    if (prs_plant_model_step(&pm, &w, tau, &e)) break;
    if (k >= n0) {
      double y = w.tau_drive[0] - tau0[0];
      sc += y * cos(wc * k * h);
      ss += y * sin(wc * k * h);
    }
  }
  double N = n1 - n0, re = 2 * ss / N, im = 2 * sc / N;
  double phase = atan2(im, re) * 180 / M_PI, gain = hypot(re, im) / amp;
  CHECK_NEAR(phase, -45.0, 0.3);
  CHECK_NEAR(gain, 1 / sqrt(2.0), 0.005);
}

static void test_saturation(void) {
  static prs_plant_desc d;
  static prs_plant_model pm;
  static prs_plant_ws w;
  prs_error e;
  prs_plant_desc_from_model(&d, &M, NULL);
  for (int i = 0; i < 3; i++) {
    d.fx[i].tau_max = 0.05;
    d.fx[i].current_bw = 500;
  }
  CHECK(prs_plant_model_init(&pm, &d, PRS_COUPLED, 0.5e-3, NULL, &e) == PRS_OK, "%s", e.msg);
  double tau0[3];
  prs_plant_model_reset(&pm, &w, NULL, tau0, &e);
  double peak = 0;
  for (int k = 0; k < 200; k++) {
    double tau[3] = {k < 100 ? 1.0 : -1.0, tau0[1], tau0[2]};
    if (prs_plant_model_step(&pm, &w, tau, &e)) break;
    peak = fmax(peak, fabs(w.tau_drive[0]));
  }
  CHECK(peak <= 0.05, "the drive's torque %.17g stays within tau_max", peak);
  CHECK(peak > 0.05 * (1 - 1e-9), "and reaches it: %.17g", peak);
}

static void test_hard_stop_at_s_rest(void) {
  prs_params p;
  prs_params_default(&p);
  prs_geometry g;
  prs_geometry_nominal(&p, &g);
  for (int i = 0; i < 3; i++) g.s_rest[i] += 1e-3; /* as built: assembled 1 mm further out */
  static prs_model mb;
  prs_error e;
  CHECK(prs_model_init_geometry(&mb, &p, &g, &e) == PRS_OK, "%s", e.msg);
  static prs_plant_desc d;
  static prs_plant_model pm;
  static prs_plant_ws w;
  prs_plant_desc_from_model(&d, &mb, NULL);
  double stroke = 2e-3;
  for (int i = 0; i < 3; i++) d.fx[i].stroke = stroke;
  CHECK(prs_plant_model_init(&pm, &d, PRS_COUPLED, 0.25e-3, NULL, &e) == PRS_OK, "%s", e.msg);
  double tau0[3], s0[3] = {g.s_rest[0], g.s_rest[1], g.s_rest[2]};
  CHECK(prs_plant_model_reset(&pm, &w, s0, tau0, &e) == PRS_OK, "%s", e.msg);
  /* push axis 1 out with a constant torque well past the stop, then in */
  double push = 0.08, s_max = -1, s_min = 1;
  for (int k = 0; k < 16000; k++) {
    double tau[3] = {tau0[0] + (k < 8000 ? push : -push), tau0[1], tau0[2]};
    if (prs_plant_model_step(&pm, &w, tau, &e)) {
      CHECK(0, "step %d: %s", k, e.msg);
      break;
    }
    if (k > 6000 && k < 8000) s_max = fmax(s_max, w.s[0]);
    if (k > 14000) s_min = fmin(s_min, w.s[0]);
  }
  /* at rest against the stop the belt carries the push (and the flexures'
   * force, below push iR here); the stop deflects by at most that / stop_k */
  double iR = d.act[0].iR, comp = push * iR / d.fx[0].stop_k * 1.5;
  CHECK(s_max >= g.s_rest[0] + stroke && s_max <= g.s_rest[0] + stroke + comp,
        "stopped at s_rest + stroke = %.6f mm: s = %.6f mm (s_home + stroke = %.6f mm)", (g.s_rest[0] + stroke) * 1e3,
        s_max * 1e3, (mb.s_home + stroke) * 1e3);
  CHECK(s_min <= g.s_rest[0] - stroke && s_min >= g.s_rest[0] - stroke - comp,
        "stopped at s_rest - stroke = %.6f mm: s = %.6f mm", (g.s_rest[0] - stroke) * 1e3, s_min * 1e3);
}

static void test_friction_law(void) {
  prs_friction f = {.coulomb = 0.01, .stribeck = 0.015, .vs = 2, .viscous = 1e-4, .eps = 0.05};
  double v = 10;
  double truth = (0.01 + 0.005 * exp(-25.0)) * tanh(200.0) + 1e-3;
  CHECK_NEAR(prs_friction_force(&f, v), truth, 1e-15);
  CHECK_NEAR(prs_friction_force(&f, -v), -truth, 1e-15);
  CHECK(prs_friction_force(&f, 0) == 0, "no force at rest");
  /* smooth at zero: the slope is the documented Fs/eps + Fv */
  double dv = 1e-7;
  CHECK_NEAR((prs_friction_force(&f, dv) - prs_friction_force(&f, -dv)) / (2 * dv), prs_friction_slope0(&f), 1e-6);
  /* the breakaway peak near vs: above Coulomb at 0.5 vs */
  CHECK(prs_friction_force(&f, 1) > 0.01 + 1e-4 * 1 + 1e-3, "Stribeck peak");
  /* a slope the explicit step cannot carry is refused, naming it */
  static prs_plant_desc d;
  static prs_plant_model pm;
  prs_error e;
  prs_plant_desc_from_model(&d, &M, NULL);
  d.fx[1].motor.coulomb = 5;
  d.fx[1].motor.eps = 1e-3;
  CHECK(prs_plant_model_init(&pm, &d, PRS_COUPLED, 0.5e-3, NULL, &e) == PRS_EINVAL && strstr(e.msg, "axis 2") &&
            strstr(e.msg, "motor_eps"),
        "refused: %s", e.msg);
}

static void test_belt_law(void) {
  prs_plant_effects fx;
  prs_plant_effects_default(&fx);
  fx.backlash = 0.02;
  fx.kt_k2 = 3;
  double kt = 0.1267, ct = 1e-5;
  CHECK(prs_plant_belt_torque(&fx, kt, ct, 0.0099, 5) == 0, "inside the band: no torque, no damping");
  double d = 0.3, de = d - 0.01;
  CHECK_NEAR(prs_plant_belt_torque(&fx, kt, ct, d, 0), kt * (1 + 3 * de * de) * de, 1e-15);
  CHECK_NEAR(prs_plant_belt_torque(&fx, kt, ct, -d, 0), -kt * (1 + 3 * de * de) * de, 1e-15);
  double tau = 0.07, di = prs_plant_belt_deflection(&fx, kt, tau);
  CHECK_NEAR(prs_plant_belt_torque(&fx, kt, ct, di, 0), tau, 1e-14);
  CHECK(di > 0.01, "the inverse lies past the band");
}

static void test_reset_equilibrium_effects(void) {
  static prs_plant_desc d;
  static prs_plant_model pm;
  static prs_plant_ws w;
  prs_error e;
  prs_plant_desc_from_model(&d, &M, NULL);
  for (int i = 0; i < 3; i++) {
    d.fx[i].backlash = 0.01;
    d.fx[i].kt_k2 = 2;
    d.fx[i].motor.coulomb = 0.002;
    d.fx[i].slider.coulomb = 1;
    d.fx[i].current_bw = 300;
  }
  CHECK(prs_plant_model_init(&pm, &d, PRS_COUPLED, 0.5e-3, NULL, &e) == PRS_OK, "%s", e.msg);
  double s0[3] = {M.s_home + 1e-3, M.s_home - 0.5e-3, M.s_home + 0.2e-3}, tau0[3];
  CHECK(prs_plant_model_reset(&pm, &w, s0, tau0, &e) == PRS_OK, "%s", e.msg);
  for (int k = 0; k < 400; k++) prs_plant_model_step(&pm, &w, tau0, &e);
  for (int i = 0; i < 3; i++) {
    CHECK_NEAR(w.s[i], s0[i], 1e-11);
    CHECK_NEAR(w.sd[i], 0, 1e-9);
  }
}

int main(void) {
  prs_params p;
  prs_params_default(&p);
  prs_error e;
  if (prs_model_init(&M, &p, &e)) return 1;
  RUN(test_default_is_core);
  RUN(test_current_lag_phase);
  RUN(test_saturation);
  RUN(test_hard_stop_at_s_rest);
  RUN(test_friction_law);
  RUN(test_belt_law);
  RUN(test_reset_equilibrium_effects);
  return CHECK_DONE();
}
