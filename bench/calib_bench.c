/* calib_bench.c — speed of the kinematic calibration: identification of
 * the 33 geometry parameters from 50 full-pose measurements (issue 12's
 * target: <= 50 ms), without cross-validation (each fold is one more such
 * fit), and the block of the identification Jacobian of one configuration.
 *
 * The machine is Table 1's with a fixed as-built error (0.3 mm, 0.3 deg
 * pattern), the measurements its direct kinematics with 1 um / 5 urad of
 * noise; the fit starts from Table 1's model. Each figure is the median
 * over 15 runs after one warm-up, wall clock and process CPU time (the
 * machine is shared). Usage: calib_bench */
#include "prs_kcal.h"
#include "bench_clock.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define RUNS 15
#define ROWS 50

#define now bench_clock
#define median bench_median
static uint64_t rs = 0x2545F4914F6CDD1Dull;
static double urand(void) {
  rs ^= rs << 13, rs ^= rs >> 7, rs ^= rs << 17;
  return ((rs >> 11) + 0.5) / 9007199254740992.0;
}
static double nrand(void) { return sqrt(-2 * log(urand())) * cos(2 * M_PI * urand()); }

int main(void) {
  prs_params p;
  prs_params_default(&p);
  prs_model m, t;
  prs_error e;
  prs_geometry g;
  prs_geometry_nominal(&p, &g);
  for (int i = 0; i < 3; i++) {
    for (int k = 0; k < 3; k++) g.A[i][k] += 0.3e-3 * ((i + k) % 2 ? 1 : -1), g.PB[i][k] -= 0.2e-3 * ((i * k) % 2 ? 1 : -1);
    g.L[i] += 0.25e-3 * (i - 1);
    g.s0[i][2] += 0.3 * M_PI / 180, g.m0[i][2] -= 0.2 * M_PI / 180;
  }
  if (prs_model_init(&m, &p, &e) || prs_model_init_geometry(&t, &p, &g, &e)) return fprintf(stderr, "%s\n", e.msg), 1;
  static double s[ROWS][3], y[ROWS][6];
  for (int r = 0; r < ROWS; r++) {
    prs_pose q = {0, 0, t.pz_home + 3e-3 * (2 * urand() - 1), 2 * M_PI / 180 * (2 * urand() - 1),
                  2 * M_PI / 180 * (2 * urand() - 1), 0};
    prs_pose f;
    if (prs_ik_pose(&t, &q, s[r], &e) || prs_fk(&t, s[r], &q, &f, NULL, &e)) return fprintf(stderr, "%s\n", e.msg), 1;
    double x[6] = {f.px, f.py, f.pz, f.psi, f.theta, f.phi};
    for (int c = 0; c < 6; c++) y[r][c] = x[c] + (c < 3 ? 1e-6 : 5e-6) * nrand();
  }
  prs_kcal_opts o;
  prs_kcal_opts_default(&o);
  o.folds = 0;
  prs_kcal_data d = {ROWS, (const double(*)[3])s, (const double(*)[6])y};
  double tw[RUNS], tc[RUNS];
  int iters = 0, rank = 0;
  for (int r = -1; r < RUNS; r++) {
    prs_kcal_result res;
    double w0 = now(CLOCK_MONOTONIC), c0 = now(CLOCK_PROCESS_CPUTIME_ID);
    if (prs_kcal_identify(&m, &d, &o, &res, &e)) return fprintf(stderr, "identify: %s\n", e.msg), 1;
    double w1 = now(CLOCK_MONOTONIC), c1 = now(CLOCK_PROCESS_CPUTIME_ID);
    iters = res.lsq.iters, rank = res.lsq.rank;
    prs_kcal_result_free(&res);
    if (r >= 0) tw[r] = w1 - w0, tc[r] = c1 - c0;
  }
  printf("identify 33 parameters from %d full poses: %.2f ms wall, %.2f ms CPU (median of %d; %d LM iterations, rank %d)\n",
         ROWS, median(tw, RUNS) * 1e3, median(tc, RUNS) * 1e3, RUNS, iters, rank);
  double th[PRS_KC_NPAR], J[6 * PRS_KC_NPAR];
  prs_kcal_from_geometry(&p, &g, th);
  for (int r = -1; r < RUNS; r++) {
    int rows, n = 1000;
    double w0 = now(CLOCK_MONOTONIC);
    for (int k = 0; k < n; k++) prs_kcal_block(&m, th, o.free, s[k % ROWS], NULL, o.sigma, J, &rows, &e);
    if (r >= 0) tw[r] = (now(CLOCK_MONOTONIC) - w0) / n;
  }
  printf("identification Jacobian of one configuration (6 x 33, model init included): %.2f us (median of %d)\n",
         median(tw, RUNS) * 1e6, RUNS);
  return 0;
}
