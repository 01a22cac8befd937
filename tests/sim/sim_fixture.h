/* sim_fixture.h — what the simulation's C tests share: the nominal model M
 * and Table 1's actuators A (sim_fixture_init, first thing in main), and
 * the motion most of their runs use, a sine of pz about home. One copy, so
 * that every test runs the machine the paper describes and "Fig. 8's
 * motion" means the same profile in each file. Include after check.h. */
#ifndef PRS_TEST_SIM_FIXTURE_H
#define PRS_TEST_SIM_FIXTURE_H

#include "prs_sim.h"

static prs_model M;
static prs_actuator_params A[3];

static inline void sim_fixture_init(void) {
  prs_params pp;
  prs_params_default(&pp);
  prs_error e;
  prs_model_init(&M, &pp, &e);
  for (int i = 0; i < 3; i++) prs_actuator_params_default(&A[i]);
}

/* pz = pz_home + amp sin(2 pi f t) for duration s, the tilts held at 0
 * (Fig. 8 is amp = 2 mm, f = 0.5 Hz); NULL with e set when refused */
static inline prs_profile *sim_pz_sine(double amp, double f, double duration, prs_error *e) {
  double a[3] = {amp, 0, 0}, off[3] = {M.pz_home, 0, 0}, ph[3] = {0}, fr[3] = {f, f, f};
  return prs_profile_sine(PRS_WORKSPACE, a, off, ph, fr, duration, e);
}

#endif
