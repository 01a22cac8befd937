/* rig_bench.c — the rig's speed and timing on this machine.
 *
 *  1. lockstep: the paper's Fig. 8 profile (pz sine 2 mm, 0.5 Hz) for 10 s
 *     at a 5 ms SYNC on the virtual bus with the simulated drives; reports
 *     simulated seconds per wall second, median of 5 runs (target >= 50x);
 *  2. real time: the same profile paced by clock_nanosleep (virtual bus in
 *     realtime mode, so the loop, the master and the simulated drives run
 *     exactly as they would against a kernel bus, only the frames stay in
 *     process); reports the loop's wake-up jitter and compute time (p50,
 *     p99, max) from its own histograms. This kernel is not PREEMPT_RT and
 *     the process may not get SCHED_FIFO: read the figures with that in mind.
 * Usage: rig_bench [seconds]   (default 10) */
#include "prs_rig.h"
#include "bench_clock.h"

#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static double wall(void) { return bench_clock(CLOCK_MONOTONIC); }


static prs_model M;

static int run_once(int realtime, double secs, double *wall_s, prs_rig_stats *st) {
  prs_rig_cfg c;
  prs_rig_cfg_default(&c);
  c.realtime = realtime;
  prs_error e;
  prs_rig *r = prs_rig_open(&c, &M, &e);
  if (!r || prs_rig_enable(r, &e)) {
    fprintf(stderr, "rig: %s\n", e.msg);
    return -1;
  }
  double q[3] = {M.pz_home, 0, 0};
  prs_log *lg = NULL;
  if (prs_rig_move_to(r, q, 0.2, NULL, NULL, &lg, &e)) {
    fprintf(stderr, "move_to: %s\n", e.msg);
    return -1;
  }
  prs_log_free(lg);
  double amp[3] = {2e-3, 0, 0}, off[3] = {M.pz_home, 0, 0}, ph[3] = {0, 0, 0}, f[3] = {0.5, 0, 0};
  prs_profile *p = prs_profile_sine(PRS_WORKSPACE, amp, off, ph, f, secs, &e);
  prs_rig_stats before;
  prs_rig_stats_get(r, &before);
  double t0 = wall();
  prs_status rc = prs_rig_run(r, p, NULL, NULL, &lg, &e);
  *wall_s = wall() - t0;
  if (rc) fprintf(stderr, "run: %s\n", e.msg);
  prs_rig_stats_get(r, st);
  prs_log_free(lg);
  prs_profile_free(p);
  prs_rig_close(r);
  return rc ? -1 : 0;
}

int main(int argc, char **argv) {
  double secs = argc > 1 ? atof(argv[1]) : 10;
  prs_params pp;
  prs_params_default(&pp);
  prs_model_init(&M, &pp, NULL);
  double w[5];
  prs_rig_stats st;
  for (int i = 0; i < 5; i++)
    if (run_once(0, secs, &w[i], &st)) return 1;
  double wm = bench_median(w, 5);
  printf("rig, virtual bus, lockstep: Fig. 8 for %.0f s at 5 ms: %.3f s wall (median of 5) = %.0fx real time (target >= 50x)\n",
         secs, wm, secs / wm);
  double wr;
  if (run_once(1, secs, &wr, &st)) return 1;
  printf("rig, real-time pacing, %.0f s (%llu cycles, SCHED_FIFO %s, memory %slocked):\n", secs,
         (unsigned long long)st.cycles, st.rt_fifo ? "yes" : "no", st.mem_locked ? "" : "not ");
  printf("  wake-up jitter  p50 %6.0f us   p99 %6.0f us   max %6.0f us\n", prs_histo_quantile(&st.jitter, 0.5) * 1e6,
         prs_histo_quantile(&st.jitter, 0.99) * 1e6, st.jitter.max * 1e6);
  printf("  compute time    p50 %6.0f us   p99 %6.0f us   max %6.0f us\n", prs_histo_quantile(&st.compute, 0.5) * 1e6,
         prs_histo_quantile(&st.compute, 0.99) * 1e6, st.compute.max * 1e6);
  printf("  missed cycles %llu, missed TPDOs %llu, setpoint underruns %llu\n", (unsigned long long)st.overruns,
         (unsigned long long)st.missed_tpdo, (unsigned long long)st.underruns);
  return 0;
}
