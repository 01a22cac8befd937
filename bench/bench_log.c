/* bench_log.c — what the log costs: appending in the simulation's hot loop,
 * saving and loading CSV, and the cross-correlation delay of prs.compare.
 *
 * The log of the Fig. 8 experiment is the model: 28 columns (t and the
 * per-axis and pose channels of doc/COLLAB.md), at the simulation's 1 kHz
 * log rate for 20 s = 20001 rows. Each figure is the median of 7 runs
 * (CLOCK_MONOTONIC) after a warm-up run.
 * Usage: bench_log [filter] */
#include "prs_log.h"
#include "bench_clock.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define RUNS 7
#define NCOL 28
#define NROW 20001

static volatile double sink;
static char path[] = "/tmp/prs_bench_log_XXXXXX";

static double now(void) { return bench_clock(CLOCK_MONOTONIC); }

static prs_log *make(int reserve) {
  prs_log *log = prs_log_new();
  char name[32];
  prs_log_add_column(log, "t", "s");
  for (int c = 1; c < NCOL; c++) {
    snprintf(name, sizeof name, "ch_%d", c);
    prs_log_add_column(log, name, "rad");
  }
  if (reserve) prs_log_reserve(log, NROW);
  return log;
}

static void fill(prs_log *log) {
  double row[NCOL];
  for (int r = 0; r < NROW; r++) {
    double t = r * 1e-3;
    row[0] = t;
    for (int c = 1; c < NCOL; c++) row[c] = 2.5 * sin(2 * M_PI * 0.5 * t + c) + 1e-3 * c;
    prs_log_append(log, row);
  }
}

typedef double (*bench_fn)(void); /* returns the seconds of the timed part */

static double b_reserve(void) {
  prs_log *log = make(0);
  double t0 = now();
  prs_log_reserve(log, NROW);
  double dt = now() - t0;
  prs_log_free(log);
  return dt;
}

static double b_append(void) {
  prs_log *log = make(1);
  double row[NCOL];
  for (int c = 0; c < NCOL; c++) row[c] = c;
  double t0 = now();
  for (int r = 0; r < NROW; r++) {
    row[0] = r;
    prs_log_append(log, row);
  }
  double dt = now() - t0;
  sink = prs_log_col(log, 0)[NROW - 1];
  prs_log_free(log);
  return dt;
}

static double b_save(void) {
  prs_log *log = make(1);
  fill(log);
  prs_error pe = {0};
  const char *err = pe.msg;
  double t0 = now();
  if (prs_log_save_csv(log, path, &pe)) fprintf(stderr, "%s\n", err);
  double dt = now() - t0;
  prs_log_free(log);
  return dt;
}

static double b_load(void) {
  prs_error pe = {0};
  const char *err = pe.msg;
  double t0 = now();
  prs_log *log = prs_log_load_csv(path, &pe);
  double dt = now() - t0;
  if (!log) fprintf(stderr, "%s\n", err);
  prs_log_free(log);
  return dt;
}

static double b_delay(void) {
  /* one channel, 20001 samples at 1 ms, +-1 s of lag: prs.compare's default */
  double *x = malloc(sizeof(double) * NROW), *y = malloc(sizeof(double) * NROW);
  for (int i = 0; i < NROW; i++) {
    double t = i * 1e-3;
    x[i] = sin(2 * M_PI * 1.3 * t) + 0.5 * sin(2 * M_PI * 4.1 * t);
    y[i] = sin(2 * M_PI * 1.3 * (t - 0.037)) + 0.5 * sin(2 * M_PI * 4.1 * (t - 0.037));
  }
  prs_delay d;
  double t0 = now();
  prs_delay_estimate(x, y, NROW, 1e-3, 1000, &d);
  double dt = now() - t0;
  sink = d.delay;
  free(x);
  free(y);
  return dt;
}

static double median(bench_fn f) {
  double t[RUNS];
  f();
  for (int i = 0; i < RUNS; i++) t[i] = f();
  return bench_median(t, RUNS);
}

int main(int argc, char **argv) {
  const char *filter = argc > 1 ? argv[1] : "";
  int fd = mkstemp(path);
  if (fd < 0) return 1;
  close(fd);
  /* a file for load to read */
  b_save();
  struct {
    const char *name;
    bench_fn f;
    double per; /* divide by this to report per unit */
    const char *unit;
  } B[] = {
      {"log_reserve (20001 rows x 28, pre-faulted)", b_reserve, 1, "s"},
      {"log_append (28 cols, reserved)", b_append, NROW, "ns/row"},
      {"log_save_csv (20001 x 28)", b_save, 1, "s"},
      {"log_load_csv (20001 x 28)", b_load, 1, "s"},
      {"delay_estimate (20001 samples, +-1000 lags)", b_delay, 1, "s"},
  };
  for (size_t i = 0; i < sizeof B / sizeof B[0]; i++) {
    if (!strstr(B[i].name, filter)) continue;
    double s = median(B[i].f);
    if (!strcmp(B[i].unit, "ns/row"))
      printf("%-46s %10.1f ns/row\n", B[i].name, s / B[i].per * 1e9);
    else
      printf("%-46s %10.4f s\n", B[i].name, s);
  }
  struct {
    long long size;
  } st = {0};
  FILE *f = fopen(path, "rb");
  if (f) {
    fseek(f, 0, SEEK_END);
    st.size = ftell(f);
    fclose(f);
  }
  printf("%-46s %10.2f MB\n", "csv size", (double)st.size / 1e6);
  unlink(path);
  return 0;
}
