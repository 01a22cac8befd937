/* bench_clock.h — the clocks and the median every benchmark of prsh
 * reports, in one place so that every figure is taken and summarised the
 * same way: seconds from clock_gettime (CLOCK_MONOTONIC for wall time,
 * CLOCK_PROCESS_CPUTIME_ID / CLOCK_THREAD_CPUTIME_ID for CPU), and the
 * median of repeated runs (the upper middle one for an even count), which
 * a shared machine's outliers move least. */
#ifndef PRS_BENCH_CLOCK_H
#define PRS_BENCH_CLOCK_H

#include <stdlib.h>
#include <time.h>

static inline double bench_clock(clockid_t id) {
  struct timespec t;
  clock_gettime(id, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static inline int bench_cmp(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return x < y ? -1 : x > y;
}

/* the median of v[0..n), sorting v in place */
static inline double bench_median(double *v, int n) {
  qsort(v, (size_t)n, sizeof *v, bench_cmp);
  return v[n / 2];
}

#endif
