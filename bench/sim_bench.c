/* sim_bench.c — speed of the mechatronic simulation: simulated seconds per
 * wall-clock second for the paper's Fig. 8 experiment (pz sine 2 mm,
 * 0.5 Hz, 4 s) at the default step (0.5 ms), both couplings, on one core.
 *
 * Each figure is the median over 15 runs (CLOCK_MONOTONIC around
 * prs_sim_run, log included), after one warm-up run. The pre-run profile
 * check (a virtual move sampled every 1 ms) is timed separately because a
 * sweep of many runs of one profile checks it once. Also: the linearised
 * bandwidth and the lifted frequency response per frequency.
 * Usage: sim_bench [filter] */
#include "prs_sim.h"

#include <malloc.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define RUNS 15

static prs_model M;
static prs_actuator_params A[3];
static prs_controller_params C;

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

/* CPU time of this process: on a shared, loaded machine the wall clock
 * also counts other people's processes; both are reported */
static double cpu(void) {
  struct timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

static int cmp(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return x < y ? -1 : x > y;
}

static double median(double *t, int n) {
  qsort(t, (size_t)n, sizeof t[0], cmp);
  return t[n / 2];
}

static void run_fig8(const char *name, prs_coupling c, int check, double log_dt, const prs_profile *p) {
  prs_sim_opts o;
  prs_sim_opts_default(&o);
  o.coupling = c;
  o.check = check;
  o.log_dt = log_dt;
  double t[RUNS], tc[RUNS];
  prs_error e;
  for (int r = -1; r < RUNS; r++) {
    prs_log *lg;
    double t0 = now(), c0 = cpu();
    if (prs_sim_run(&M, A, &C, p, &o, &lg, NULL, 0, NULL, &e)) {
      fprintf(stderr, "sim_bench: %s\n", e.msg);
      exit(1);
    }
    double dt = now() - t0, dc = cpu() - c0;
    prs_log_free(lg);
    if (r >= 0) t[r] = dt, tc[r] = dc;
  }
  double med = median(t, RUNS), medc = median(tc, RUNS), simt = prs_profile_duration(p);
  printf("%-30s wall %7.2f ms = %5.0fx real time | cpu %7.2f ms = %5.0fx | %5.2f us/step (cpu)\n", name, med * 1e3,
         simt / med, medc * 1e3, simt / medc, medc / (simt / o.h) * 1e6);
}

int main(int argc, char **argv) {
  const char *filter = argc > 1 ? argv[1] : "";
  prs_params pp;
  prs_params_default(&pp);
  prs_error e;
  prs_model_init(&M, &pp, &e);
  for (int i = 0; i < 3; i++) prs_actuator_params_default(&A[i]);
  prs_controller_params_default(&C);
  double amp[3] = {2e-3, 0, 0}, off[3] = {M.pz_home, 0, 0}, ph[3] = {0}, fr[3] = {0.5, 0.5, 0.5};
  prs_profile *p = prs_profile_sine(PRS_WORKSPACE, amp, off, ph, fr, 4.0, &e);
  printf("sim_bench: Fig. 8 (4 s simulated, h = 0.5 ms, log every step, 37 columns), median of %d runs\n", RUNS);
  if (strstr("fig8 coupled", filter) && !strstr(filter, "checked")) run_fig8("fig8 coupled", PRS_COUPLED, 0, 0, p);
  if (strstr("fig8 decoupled", filter)) run_fig8("fig8 decoupled", PRS_DECOUPLED, 0, 0, p);
  if (strstr("fig8 coupled log1ms", filter)) run_fig8("fig8 coupled, log every 1 ms", PRS_COUPLED, 0, 1e-3, p);
  if (strstr("fig8 coupled checked", filter)) run_fig8("fig8 coupled + pre-run check", PRS_COUPLED, 1, 0, p);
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
  if (strstr("fig8 coupled reuse", filter)) {
    /* Each log is 2.4 MB, pre-faulted by prs_log_reserve; glibc gives the
     * freed block back to the kernel, so every run faults it in again
     * (~560 page faults, slow on this VM). A process that runs many
     * simulations can keep freed memory instead; this is that figure. */
    mallopt(M_MMAP_THRESHOLD, 256 << 20);
    mallopt(M_TRIM_THRESHOLD, 512 << 20);
    run_fig8("fig8 coupled, memory kept", PRS_COUPLED, 0, 0, p);
  }
  prs_profile_free(p);
  return 0;
}
