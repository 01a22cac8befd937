/* sim_bench.c — speed of the mechatronic simulation: simulated seconds per
 * wall-clock second for the paper's Fig. 8 experiment (pz sine 2 mm,
 * 0.5 Hz, 4 s) at the default step (0.5 ms), both couplings, on one core.
 *
 * Each figure is the median over 15 runs (CLOCK_MONOTONIC and the
 * process's CPU clock around prs_sim_run, log included), after one warm-up
 * run. Today's figure (the exact mode) runs beside the fast mode (fast =
 * true), the metrics-only mode (no log), both (also with the manipulator
 * evaluated every 20 steps, "fast/20"), and the reuse of one log across
 * runs (into), each with its speed-up over the exact run. The pre-run profile
 * check (a virtual move sampled every 1 ms) is timed separately because a
 * sweep of many runs of one profile checks it once. Also: the linearised
 * bandwidth and the lifted frequency response per frequency.
 * Usage: sim_bench [--once] [filter], e.g. sim_bench "fig8 coupled" (the
 * modes of one coupling), sim_bench "fig8 modes" (both couplings); a filter
 * that is one line's name exactly (sim_bench "fig8 coupled, metrics only")
 * runs that line alone. --once runs each line once without a warm-up, for
 * callgrind: `valgrind --tool=callgrind sim_bench --once "fig8 coupled,
 * one log reused (into)"` counts one run's instructions (the into line
 * then reuses nothing: its one run allocates its log). */
#include "prs_sim.h"
#include "bench_clock.h"

#include <malloc.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define RUNS 15

static int RUNS_N = RUNS, WARMUP = 1;
static const char *ONLY; /* the filter, when it names one line */

static prs_model M;
static prs_actuator_params A[3];
static prs_controller_params C;

static double now(void) { return bench_clock(CLOCK_MONOTONIC); }

/* CPU time of this process: on a shared, loaded machine the wall clock
 * also counts other people's processes; both are reported */
static double cpu(void) { return bench_clock(CLOCK_PROCESS_CPUTIME_ID); }
#define median bench_median

typedef struct {
  double wall, cpu; /* s, medians */
} timing;

/* mode: 0 exact, bit 1 fast, bit 2 metrics only, bit 4 into (one log
 * reused), bit 8 the manipulator every 20 steps (fast) */
enum { FAST = 1, METRICS = 2, INTO = 4, EVERY20 = 8 };

static timing run_fig8(const char *name, prs_coupling c, int check, double log_dt, int mode, const prs_profile *p,
                       const timing *ref) {
  if (ONLY && strcmp(name, ONLY)) return ref ? *ref : (timing){0, 0};
  prs_sim_opts o;
  prs_sim_opts_default(&o);
  o.coupling = c;
  o.check = check;
  o.log_dt = log_dt;
  o.fast = (mode & FAST) != 0;
  o.metrics_only = (mode & METRICS) != 0;
  if (mode & EVERY20) o.manipulator_every = 20;
  prs_sim_metrics mt;
  o.metrics = &mt;
  double t[RUNS], tc[RUNS];
  prs_error e;
  prs_log *keep = NULL;
  for (int r = -WARMUP; r < RUNS_N; r++) {
    prs_log *lg;
    o.into = (mode & INTO) ? keep : NULL;
    double t0 = now(), c0 = cpu();
    if (prs_sim_run(&M, A, &C, p, &o, &lg, NULL, 0, NULL, &e)) {
      fprintf(stderr, "sim_bench: %s\n", e.msg);
      exit(1);
    }
    double dt = now() - t0, dc = cpu() - c0;
    if (mode & INTO) keep = lg;
    else prs_log_free(lg);
    if (r >= 0) t[r] = dt, tc[r] = dc;
  }
  prs_log_free(keep);
  timing m = {median(t, RUNS_N), median(tc, RUNS_N)};
  double simt = prs_profile_duration(p);
  printf("%-36s wall %7.2f ms = %5.0fx real time | cpu %7.2f ms = %5.0fx | %5.2f us/step", name, m.wall * 1e3,
         simt / m.wall, m.cpu * 1e3, simt / m.cpu, m.cpu / (simt / o.h) * 1e6);
  if (ref && ref->cpu > 0) printf(" | %4.1fx faster (cpu)", ref->cpu / m.cpu);
  printf("\n");
  return m;
}

int main(int argc, char **argv) {
  if (argc > 1 && !strcmp(argv[1], "--once")) {
    RUNS_N = 1, WARMUP = 0;
    argc--, argv++;
  }
  const char *filter = argc > 1 ? argv[1] : "";
  if (strchr(filter, ',') || strchr(filter, '(')) ONLY = filter; /* a line's name, not a group */
  prs_params pp;
  prs_params_default(&pp);
  prs_error e;
  prs_model_init(&M, &pp, &e);
  for (int i = 0; i < 3; i++) prs_actuator_params_default(&A[i]);
  prs_controller_params_default(&C);
  double amp[3] = {2e-3, 0, 0}, off[3] = {M.pz_home, 0, 0}, ph[3] = {0}, fr[3] = {0.5, 0.5, 0.5};
  prs_profile *p = prs_profile_sine(PRS_WORKSPACE, amp, off, ph, fr, 4.0, &e);
  printf("sim_bench: Fig. 8 (4 s simulated, h = 0.5 ms, every column logged every step), median of %d runs\n", RUNS_N);
  /* today's figure (exact) beside the fast and metrics-only modes, each
   * with its speed-up over the exact run of the same coupling */
  const struct {
    const char *name, *key;
    prs_coupling c;
  } cps[] = {{"coupled", "fig8 coupled", PRS_COUPLED}, {"decoupled", "fig8 decoupled", PRS_DECOUPLED}};
  for (int k = 0; k < 2; k++) {
    if (!ONLY && !strstr(cps[k].key, filter) && !strstr("fig8 modes", filter)) continue;
    char nm[80];
    snprintf(nm, sizeof nm, "fig8 %s (exact)", cps[k].name);
    timing ref = run_fig8(nm, cps[k].c, 0, 0, 0, p, NULL);
    snprintf(nm, sizeof nm, "fig8 %s, one log reused (into)", cps[k].name);
    run_fig8(nm, cps[k].c, 0, 0, INTO, p, &ref);
    snprintf(nm, sizeof nm, "fig8 %s, fast", cps[k].name);
    run_fig8(nm, cps[k].c, 0, 0, FAST, p, &ref);
    snprintf(nm, sizeof nm, "fig8 %s, fast + into", cps[k].name);
    run_fig8(nm, cps[k].c, 0, 0, FAST | INTO, p, &ref);
    snprintf(nm, sizeof nm, "fig8 %s, metrics only", cps[k].name);
    run_fig8(nm, cps[k].c, 0, 0, METRICS, p, &ref);
    snprintf(nm, sizeof nm, "fig8 %s, fast + metrics only", cps[k].name);
    run_fig8(nm, cps[k].c, 0, 0, FAST | METRICS, p, &ref);
    snprintf(nm, sizeof nm, "fig8 %s, fast/20 + metrics only", cps[k].name);
    run_fig8(nm, cps[k].c, 0, 0, FAST | METRICS | EVERY20, p, &ref);
  }
  if (ONLY || strstr("fig8 coupled log1ms", filter)) run_fig8("fig8 coupled, log every 1 ms", PRS_COUPLED, 0, 1e-3, 0, p, NULL);
  if (ONLY || strstr("fig8 coupled checked", filter)) run_fig8("fig8 coupled + pre-run check", PRS_COUPLED, 1, 0, 0, p, NULL);
  if (strstr("check", filter)) {
    prs_limits l;
    prs_limits_default(&l);
    prs_violation v[8];
    double t[RUNS];
    for (int r = 0; r < RUNS; r++) {
      double t0 = now();
      prs_check_profile(&M, &l, p, 0, v, 8);
      t[r] = now() - t0;
    }
    printf("%-34s %8.2f ms (4001 poses, %.2f us each)\n", "profile check (1 ms samples)", median(t, RUNS) * 1e3,
           median(t, RUNS) / 4001 * 1e6);
  }
  if (strstr("bandwidth linear", filter)) {
    double pose[3] = {M.pz_home, 0, 0}, bw[3], t[RUNS];
    for (int r = 0; r < RUNS; r++) {
      double t0 = now();
      prs_bandwidth_linear(&M, A, &C, pose, 0.5e-3, bw, NULL, &e);
      t[r] = now() - t0;
    }
    printf("%-34s %8.2f ms (3 DOF)\n", "bandwidth, linearised", median(t, RUNS) * 1e3);
  }
  if (ONLY ? !strcmp(ONLY, "fig8 coupled, memory kept") : strstr("fig8 coupled reuse", filter) != NULL) {
    /* Each log is 2.4 MB, pre-faulted by prs_log_reserve; glibc gives the
     * freed block back to the kernel, so every run faults it in again
     * (~560 page faults, slow on this VM). A process that runs many
     * simulations can keep freed memory instead; this is that figure. */
    mallopt(M_MMAP_THRESHOLD, 256 << 20);
    mallopt(M_TRIM_THRESHOLD, 512 << 20);
    run_fig8("fig8 coupled, memory kept", PRS_COUPLED, 0, 0, 0, p, NULL);
  }
  prs_profile_free(p);
  return 0;
}
