/* can_bench.c — speed of the CANopen layers on the virtual bus (no kernel):
 * the protocol codecs (ns per frame), a blocking SDO read against the
 * simulated drives (us per read), and the lockstep cyclic loop of three
 * drives in CSV at a 5 ms SYNC — RPDO x3, SYNC, TPDO x6, host position loop
 * — in simulated seconds per wall second, physics included.
 * Each figure is the median of 9 runs after a warm-up; wall and CPU time
 * are both given because this machine is shared. Usage: can_bench */
#include "prs_cia402.h"
#include "prs_drivesim.h"
#include "prs_od.h"
#include "bench_clock.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define RUNS 9

#define clk bench_clock
#define median bench_median

static volatile uint64_t sink;

static double bench_codecs(int which) {
  prs_can_frame req, out;
  uint8_t buf[8];
  prs_sdo_xfer x;
  prs_pdo_map m = {0x181, 1, 0, 3, {{0x6041, 0, 16, 0}, {0x6064, 0, 32, 1}, {0x6077, 0, 16, 1}}};
  prs_can_frame f = {0x181, 8, {0x37, 0x16, 0, 0, 1, 0, 0x9C, 0xFF}, 0};
  const int N = 1000000;
  double t0 = clk(CLOCK_MONOTONIC);
  for (int i = 0; i < N; i++) {
    if (which == 0) {
      prs_sdo_upload_begin(&x, 1, 0x6041, 0, buf, sizeof buf, &req, NULL);
      prs_can_frame r = {0x581, 8, {0x4B, 0x41, 0x60, 0, (uint8_t)i, 0x16, 0, 0}, 0};
      prs_sdo_client_rx(&x, &r, &out);
      sink += buf[0];
    } else {
      int64_t v[3];
      f.data[4] = (uint8_t)i;
      prs_pdo_unpack(&m, &f, v, NULL);
      prs_pdo_pack(&m, v, &out, NULL);
      sink += out.data[4];
    }
  }
  return (clk(CLOCK_MONOTONIC) - t0) / N * 1e9;
}

typedef struct {
  prs_vbus *b;
  prs_can_transport *tm, *ts;
  prs_co_master *m;
  prs_dsim *s;
} bench_t;

static int open_bench(bench_t *x) {
  prs_can_err e;
  prs_dsim_config c;
  prs_dsim_config_default(&c);
  x->b = prs_vbus_new();
  x->tm = prs_vbus_endpoint(x->b, &e);
  x->ts = prs_vbus_endpoint(x->b, &e);
  x->s = prs_dsim_new(&c, x->ts, &e);
  if (!x->s) {
    fprintf(stderr, "%s\n", e.msg);
    return -1;
  }
  prs_dsim_attach_vbus(x->s, &e);
  x->m = prs_co_new(x->tm, &e);
  prs_co_sleep(x->m, 0.001, &e);
  return 0;
}
static void close_bench(bench_t *x) {
  prs_co_free(x->m);
  prs_dsim_free(x->s);
  prs_can_close(x->tm);
  prs_can_close(x->ts);
  prs_vbus_free(x->b);
}

static double bench_sdo(void) {
  bench_t x;
  if (open_bench(&x)) return NAN;
  uint32_t v;
  prs_can_err e;
  const int N = 20000;
  double t0 = clk(CLOCK_MONOTONIC);
  for (int i = 0; i < N; i++) prs_co_sdo_read_uint(x.m, 1, 0x6041, 0, 2, &v, &e);
  double dt = clk(CLOCK_MONOTONIC) - t0;
  close_bench(&x);
  return dt / N * 1e6;
}

/* 10 simulated seconds of the CSV loop; returns wall and cpu seconds */
static int bench_cycle(double *wall, double *cpu) {
  bench_t x;
  if (open_bench(&x)) return -1;
  prs_can_err e;
  prs_pdo_map r1 = {0, 1, 0, 2, {{0x6040, 0, 16, 0}, {0x60FF, 0, 32, 1}}};
  prs_pdo_map t1 = {0, 1, 0, 2, {{0x6041, 0, 16, 0}, {0x6064, 0, 32, 1}}};
  prs_pdo_map t2 = {0, 1, 0, 2, {{0x606C, 0, 32, 1}, {0x6077, 0, 16, 1}}};
  int slot[3][2];
  prs_402_drive d;
  for (int n = 1; n <= 3; n++) {
    r1.cob = 0x200u + (uint32_t)n;
    t1.cob = 0x180u + (uint32_t)n;
    t2.cob = 0x280u + (uint32_t)n;
    prs_co_pdo_configure(x.m, (uint8_t)n, 0, 1, &r1, &e);
    prs_co_pdo_configure(x.m, (uint8_t)n, 1, 1, &t1, &e);
    prs_co_pdo_configure(x.m, (uint8_t)n, 1, 2, &t2, &e);
    slot[n - 1][0] = prs_co_tpdo_watch(x.m, t1.cob, &e);
    slot[n - 1][1] = prs_co_tpdo_watch(x.m, t2.cob, &e);
    prs_402_drive_init(&d, x.m, (uint8_t)n);
    prs_402_set_mode(&d, PRS_402_CSV, &e);
    if (prs_402_to(&d, PRS_402_OPERATION_ENABLED, &e)) {
      fprintf(stderr, "%s\n", e.msg);
      close_bench(&x);
      return -1;
    }
  }
  prs_co_nmt(x.m, 0, PRS_NMT_START, &e);
  const double iR = 2 * M_PI * 14 / 0.07, cpc = 4096 / (2 * M_PI), s0 = 0.3e-3;
  double w0 = clk(CLOCK_MONOTONIC), c0 = clk(CLOCK_PROCESS_CPUTIME_ID), tb = prs_co_now(x.m);
  for (int k = 0; k < 2000; k++) {
    prs_co_sync(x.m, &e);
    prs_co_process(x.m, &e);
    double t = prs_co_now(x.m) - tb;
    for (int n = 0; n < 3; n++) {
      prs_can_frame f;
      int64_t a[2], v[2];
      t1.cob = 0x181u + (uint32_t)n;
      prs_co_tpdo_get(x.m, slot[n][0], &f);
      prs_pdo_unpack(&t1, &f, a, NULL);
      double cmd = (s0 + 2e-3 * sin(2 * M_PI * 0.5 * t)) * iR * cpc;
      v[0] = 0x0F;
      v[1] = (int64_t)llround(65 * (cmd - (double)a[1]));
      r1.cob = 0x201u + (uint32_t)n;
      prs_pdo_pack(&r1, v, &f, NULL);
      prs_co_send(x.m, &f, &e);
    }
    prs_co_sleep(x.m, 0.005, &e);
  }
  *wall = clk(CLOCK_MONOTONIC) - w0;
  *cpu = clk(CLOCK_PROCESS_CPUTIME_ID) - c0;
  close_bench(&x);
  return 0;
}

int main(void) {
  double v[RUNS], w[RUNS], c[RUNS];
  bench_codecs(0);
  for (int i = 0; i < RUNS; i++) v[i] = bench_codecs(0);
  printf("SDO client, expedited upload (begin + response)   %8.1f ns\n", median(v, RUNS));
  for (int i = 0; i < RUNS; i++) v[i] = bench_codecs(1);
  printf("PDO unpack + pack, 3 objects                       %8.1f ns\n", median(v, RUNS));
  bench_sdo();
  for (int i = 0; i < RUNS; i++) v[i] = bench_sdo();
  printf("blocking SDO read from a simulated drive (vbus)    %8.2f us\n", median(v, RUNS));
  bench_cycle(&w[0], &c[0]);
  for (int i = 0; i < RUNS; i++)
    if (bench_cycle(&w[i], &c[i])) return 1;
  double mw = median(w, RUNS), mc = median(c, RUNS);
  printf("CSV loop, 3 drives, 5 ms SYNC, 10 s simulated:     %8.3f s wall (%.0fx real time), %.3f s CPU (%.0fx)\n", mw, 10 / mw, mc, 10 / mc);
  printf("  per 5 ms cycle (SYNC, 6 TPDOs, 3 RPDOs, 20 plant steps of 0.25 ms): %.1f us wall\n", mw / 2000 * 1e6);
  return 0;
}
