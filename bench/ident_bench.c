/* ident_bench.c — speed of the dynamic identification (issue 13's targets):
 *   regressor   Y (3 x 22) for one state, from its prs_state_update (<= 3 us);
 *               printed apart: the state update itself and Y alone;
 *   identify    10 s at 1 kHz (10 000 samples x 3 axes) of a periodic
 *               excitation (5 periods of 2 s): averaging, FFT
 *               differentiation, 2000 state updates, WLS (<= 0.5 s); and
 *               the same log through the Gaussian path (10 000 rows).
 * Medians over repeated runs after a warm-up, wall clock and process CPU
 * (the machine is shared). Usage: ident_bench */
#include "prs_ident.h"
#include "bench_clock.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define now bench_clock
#define median bench_median

int main(void) {
  prs_params p;
  prs_params_default(&p);
  prs_model m;
  prs_error e;
  if (prs_model_init(&m, &p, &e)) return fprintf(stderr, "%s\n", e.msg), 1;
  prs_ident_cfg c;
  prs_ident_cfg_default(&c, NULL);
  prs_ident_base b;
  if (prs_ident_base_compute(&m, &c, NULL, 200, 1, 0, &b, &e)) return fprintf(stderr, "%s\n", e.msg), 1;
  double pi[PRS_IDENT_NP];
  prs_ident_params_of(&m, NULL, pi);
  /* a fixed 5-harmonic series, 2 s period */
  enum { N = 10000, REP = 2000, RUNS = 11 };
  double T = 2, w0 = 2 * M_PI / T, amp[3][5];
  for (int i = 0; i < 3; i++)
    for (int k = 0; k < 5; k++) amp[i][k] = 0.8e-3 / (k + 1) * ((i + k) % 2 ? 1 : -1);
  static double t[N], th[3][N], tau[3][N];
  static double S[REP][3], SD[REP][3], SDD[REP][3];
  prs_state st;
  memset(&st, 0, sizeof st);
  for (int k = 0; k < N; k++) {
    double tk = k * 1e-3, s[3], sd[3], sdd[3];
    for (int i = 0; i < 3; i++) {
      s[i] = m.g.s_rest[i], sd[i] = sdd[i] = 0;
      for (int h = 1; h <= 5; h++) {
        double ph = h * w0 * tk + i;
        s[i] += amp[i][h - 1] * sin(ph), sd[i] += amp[i][h - 1] * h * w0 * cos(ph);
        sdd[i] -= amp[i][h - 1] * h * w0 * h * w0 * sin(ph);
      }
    }
    if (k < REP) memcpy(S[k], s, sizeof s), memcpy(SD[k], sd, sizeof sd), memcpy(SDD[k], sdd, sizeof sdd);
    if (prs_state_update(&m, &st, s, sd, NULL, &e)) return fprintf(stderr, "%s\n", e.msg), 1;
    double Y[3][PRS_IDENT_NP];
    prs_ident_regressor(&m, &c, &st, sdd, Y);
    t[k] = tk;
    for (int i = 0; i < 3; i++) {
      double v = 0;
      for (int j = 0; j < PRS_IDENT_NP; j++) v += Y[i][j] * pi[j];
      th[i][k] = c.iR[i] * s[i], tau[i][k] = v + 1e-3 * sin(1e3 * tk * (i + 1.3)); /* deterministic "noise" */
    }
  }
  double wr[RUNS], wu[RUNS], wy[RUNS], sink = 0;
  for (int run = 0; run <= RUNS; run++) {
    double Y[3][PRS_IDENT_NP];
    double t0 = now(CLOCK_MONOTONIC);
    for (int k = 0; k < REP; k++) {
      prs_state_update(&m, &st, S[k], SD[k], NULL, &e);
      prs_ident_regressor(&m, &c, &st, SDD[k], Y);
      sink += Y[0][0];
    }
    double t1 = now(CLOCK_MONOTONIC);
    for (int k = 0; k < REP; k++) {
      prs_state_update(&m, &st, S[k], SD[k], NULL, &e);
      sink += st.Jplat[0][0];
    }
    double t2 = now(CLOCK_MONOTONIC);
    for (int k = 0; k < REP; k++) {
      prs_ident_regressor(&m, &c, &st, SDD[k], Y);
      sink += Y[1][1];
    }
    double t3 = now(CLOCK_MONOTONIC);
    if (run) wr[run - 1] = (t1 - t0) / REP * 1e6, wu[run - 1] = (t2 - t1) / REP * 1e6, wy[run - 1] = (t3 - t2) / REP * 1e6;
  }
  printf("regressor per state (state update + Y): median %.3f us  [update alone %.3f us, Y alone %.3f us]  (target <= 3 us)\n",
         median(wr, RUNS), median(wu, RUNS), median(wy, RUNS));
  prs_ident_data d = {.n = N, .t = t};
  for (int i = 0; i < 3; i++) d.th[i] = th[i], d.tau[i] = tau[i];
  double wall[RUNS], cpu[RUNS], gw[RUNS];
  prs_ident_opts o;
  prs_ident_opts_default(&o);
  o.period = T;
  prs_ident_result r;
  for (int run = 0; run <= RUNS; run++) {
    double a = now(CLOCK_MONOTONIC), ca = now(CLOCK_PROCESS_CPUTIME_ID);
    if (prs_ident_dynamic(&m, &c, &b, &d, &o, &r, &e)) return fprintf(stderr, "%s\n", e.msg), 1;
    double z = now(CLOCK_MONOTONIC), cz = now(CLOCK_PROCESS_CPUTIME_ID);
    prs_ident_opts og;
    prs_ident_opts_default(&og);
    prs_ident_result rg;
    double g0 = now(CLOCK_MONOTONIC);
    if (prs_ident_dynamic(&m, &c, &b, &d, &og, &rg, &e)) return fprintf(stderr, "%s\n", e.msg), 1;
    double g1 = now(CLOCK_MONOTONIC);
    if (run) wall[run - 1] = (z - a) * 1e3, cpu[run - 1] = (cz - ca) * 1e3, gw[run - 1] = (g1 - g0) * 1e3;
  }
  printf("identify 10 s at 1 kHz, periodic (%d periods, %zu rows): median %.2f ms wall, %.2f ms CPU  (target <= 500 ms)\n",
         r.periods, r.rows, median(wall, RUNS), median(cpu, RUNS));
  printf("identify 10 s at 1 kHz, Gaussian path (all 10 000 rows): median %.2f ms wall\n", median(gw, RUNS));
  return sink == 12345.678 ? 2 : 0;
}
