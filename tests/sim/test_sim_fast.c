/* test_sim_fast.c — the plant's fast mode (prs_plant_set_every) against the
 * exact plant, at the level of one prs_plant: a free vibration from an
 * offset (no control, the holding torques held, both couplings), so the
 * belt's fast dynamics and the manipulator's nonlinear forces are both
 * exercised without the controller smoothing them. Truths: the exact plant
 * (every step), the static equilibrium (held in both modes), and the pose
 * maps (prs_plant_pose is the state's own pose at an evaluation and moves
 * with the Jacobians between). The run-level bounds are tests/sim/fast_mode.lua. */
#include "check.h"
#include "prs_sim.h"
#include "sim_fixture.h"

#include <math.h>
#include <string.h>


static void test_free_vibration(void) {
  for (int c = 0; c < 2; c++) {
    static prs_plant pe, pf;
    static prs_plant_ws we, wf;
    prs_error e;
    double s0[3] = {M.s_home + 1e-3, M.s_home - 0.5e-3, M.s_home + 0.2e-3}, tau0[3];
    CHECK(prs_plant_init(&pe, &M, A, (prs_coupling)c, 0.5e-3, s0, &e) == PRS_OK, "%s", e.msg);
    CHECK(prs_plant_init(&pf, &M, A, (prs_coupling)c, 0.5e-3, s0, &e) == PRS_OK, "%s", e.msg);
    prs_plant_set_every(&pf, 10);
    CHECK(prs_plant_reset(&pe, &we, s0, tau0, &e) == PRS_OK, "%s", e.msg);
    CHECK(prs_plant_reset(&pf, &wf, s0, tau0, &e) == PRS_OK, "%s", e.msg);
    /* held: neither moves */
    for (int k = 0; k < 100; k++) prs_plant_step(&pf, &wf, tau0, &e);
    for (int i = 0; i < 3; i++) CHECK_NEAR(wf.s[i], s0[i], 1e-12);
    CHECK(prs_plant_reset(&pf, &wf, s0, tau0, &e) == PRS_OK, "%s", e.msg);
    /* a torque step of 20 % on axis 1, then 0.5 s of ringing */
    double tau[3] = {1.2 * tau0[0], tau0[1], tau0[2]}, dmax = 0, amp = 0, dF = 0;
    for (int k = 0; k < 1000; k++) {
      CHECK(prs_plant_step(&pe, &we, tau, &e) == PRS_OK, "%s", e.msg);
      CHECK(prs_plant_step(&pf, &wf, tau, &e) == PRS_OK, "%s", e.msg);
      for (int i = 0; i < 3; i++) {
        dmax = fmax(dmax, fabs(wf.s[i] - we.s[i]));
        dF = fmax(dF, fabs(wf.F[i] - we.F[i]));
        amp = fmax(amp, fabs(we.s[i] - s0[i]));
      }
      if (k % 10 == 9) CHECK(wf.since == 0, "an evaluation every 10 steps (step %d: %d since)", k, wf.since);
      else CHECK(wf.since == (k % 10) + 1, "held between (step %d: %d since)", k, wf.since);
    }
    /* measured: 7.0e-10 m (coupled), 7.5e-10 m (decoupled) of a 2.8e-4 m
     * motion, 2.5e-6 of it */
    printf("  %s: motion %.3g m, max |s fast - exact| %.3g m, |F| %.3g N\n", prs_coupling_name((prs_coupling)c), amp,
           dmax, dF);
    CHECK(amp > 1e-5, "the step moves the sliders (%g m)", amp);
    CHECK(dmax < 2e-5 * amp, "%s: fast within 2e-5 of the motion (%g of %g m)", prs_coupling_name((prs_coupling)c),
          dmax, amp);
    CHECK(dmax > 0, "the fast mode differs from the exact plant");
  }
}

static void test_pose_maps(void) {
  static prs_plant pf;
  static prs_plant_ws wf;
  prs_error e;
  double s0[3] = {M.s_home, M.s_home, M.s_home}, tau0[3];
  CHECK(prs_plant_init(&pf, &M, A, PRS_COUPLED, 0.5e-3, s0, &e) == PRS_OK, "%s", e.msg);
  prs_plant_set_every(&pf, 10);
  CHECK(prs_plant_reset(&pf, &wf, s0, tau0, &e) == PRS_OK, "%s", e.msg);
  double tau[3] = {3 * tau0[0], tau0[1], -tau0[2]};
  for (int k = 0; k < 45; k++) prs_plant_step(&pf, &wf, tau, &e);
  CHECK(wf.since == 5, "five steps past an evaluation (%d)", wf.since);
  prs_pose q, exact;
  prs_plant_pose(&wf, &q);
  CHECK(prs_fk(&M, wf.s, &wf.st.pose, &exact, NULL, &e) == PRS_OK, "%s", e.msg);
  double moved = fabs(wf.s[0] - wf.st.s[0]) + fabs(wf.s[2] - wf.st.s[2]);
  CHECK(moved > 1e-7, "the sliders moved since the evaluation (%g m)", moved);
  CHECK(fabs(q.pz - exact.pz) < 1e-3 * moved, "the moved pose is the FK's to first order (%g m)", q.pz - exact.pz);
  CHECK(fabs(q.psi - exact.psi) < 1e-2 * moved && fabs(q.theta - exact.theta) < 1e-2 * moved, "and its angles");
  double held = fabs(wf.st.pose.pz - exact.pz) + fabs(wf.st.pose.psi - exact.psi) + fabs(wf.st.pose.theta - exact.theta);
  double lin = fabs(q.pz - exact.pz) + fabs(q.psi - exact.psi) + fabs(q.theta - exact.theta);
  printf("  pose: held %.3g, moved along the Jacobians %.3g (m + rad)\n", held, lin);
  CHECK(held > 10 * lin, "the held pose alone would be further off (%g against %g)", held, lin);
  prs_plant_pose_at(&wf, wf.st.s, &q);
  CHECK(q.pz == wf.st.pose.pz && q.theta == wf.st.pose.theta, "at the evaluation's s the map is its pose");
  /* n <= 1 is the exact plant */
  prs_plant_set_every(&pf, 0);
  CHECK(pf.every == 1, "every = 0 means every step");
}

int main(void) {
  sim_fixture_init();
  RUN(test_free_vibration);
  RUN(test_pose_maps);
  return CHECK_DONE();
}
