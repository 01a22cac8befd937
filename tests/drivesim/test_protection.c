/* test_protection.c — the simulated drive's own protection (issue 11), on
 * the virtual bus: the host's heartbeat lost (0x1016) with every 0x6007
 * reaction and 0x1029:1 NMT behaviour, an NMT command out of operational
 * while enabled, the RPDO deadline (0x1400:5), the software position
 * limits 0x607D in CSP and CSV, the objects' types and ranges over SDO, the
 * late SDO answer (sdo_late), and a plant whose geometry differs from the
 * controller's model. Each timing is asserted against its configured
 * value: consumer time (or deadline) plus one step, never "eventually". */
#include "dsim_bench.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define HOST 0x7F

static prs_dsim_axis axis(bench_t *x, int i) {
  prs_dsim_axis a;
  prs_dsim_axis_get(x->s, i, &a);
  return a;
}

static int32_t pos_counts(bench_t *x, int node) {
  prs_can_err e;
  uint32_t v = 0;
  prs_co_sdo_read_uint(x->m, (uint8_t)node, 0x6064, 0, 4, &v, &e);
  return (int32_t)v;
}

/* node in CSV at vel counts/s, operation enabled and NMT operational */
static int run_csv(bench_t *x, int node, int32_t vel) {
  prs_can_err e;
  prs_402_drive *d = &x->d[node - 1];
  if (prs_402_set_mode(d, PRS_402_CSV, &e) || prs_402_to(d, PRS_402_OPERATION_ENABLED, &e) ||
      prs_co_nmt(x->m, (uint8_t)node, PRS_NMT_START, &e) || prs_co_sdo_write_uint(x->m, (uint8_t)node, 0x60FF, 0, 4, (uint32_t)vel, &e)) {
    CHECK(0, "node %d to CSV at %d counts/s: %s", node, vel, e.msg);
    return -1;
  }
  return 0;
}

/* The host beats every 20 ms; node watches it with a consumer time of ms. */
static int watch_host(bench_t *x, int node, unsigned ms) {
  prs_can_err e;
  if (prs_co_heartbeat_produce(x->m, HOST, 0.02, &e) ||
      prs_co_sdo_write_uint(x->m, (uint8_t)node, 0x1016, 1, 4, (uint32_t)HOST << 16 | ms, &e)) {
    CHECK(0, "%s", e.msg);
    return -1;
  }
  return 0;
}

/* Steps of 1 ms until axis i leaves operation enabled (or tmax): the bus time then. */
static double until_not_enabled(bench_t *x, int i, double tmax) {
  prs_can_err e;
  double t0 = prs_co_now(x->m);
  while (prs_co_now(x->m) - t0 < tmax) {
    if (axis(x, i).state != PRS_402_OPERATION_ENABLED) return prs_co_now(x->m);
    prs_co_sleep(x->m, 0.001, &e);
  }
  return INFINITY;
}

static const prs_emcy *last_emcy(bench_t *x, int node) {
  prs_can_err e;
  prs_co_process(x->m, &e);
  return prs_co_emcy_get(x->m, (uint8_t)node, 0);
}

/* The default reaction (0x6007 = 3, 0x1029:1 = 0): quick stop within the
 * consumer time plus one step, EMCY 0x8130, pre-operational; the quick
 * stop ramps to standstill and (0x605A = 2) ends in switch on disabled. A
 * node without a consumer entry runs on. */
static void test_host_heartbeat_lost(void) {
  bench_t x;
  if (setup(&x)) return;
  prs_can_err e;
  uint32_t v;
  CHECK(prs_co_sdo_read_uint(x.m, 1, 0x6007, 0, 2, &v, &e) == 0 && v == 3, "0x6007 power-on %u, want 3 (quick stop)", v);
  CHECK(prs_co_sdo_read_uint(x.m, 1, 0x1029, 1, 1, &v, &e) == 0 && v == 0, "0x1029:1 power-on %u, want 0 (pre-operational)", v);
  if (watch_host(&x, 1, 100) || run_csv(&x, 1, 3000) || run_csv(&x, 2, 3000)) goto out;
  prs_co_sleep(x.m, 0.5, &e);
  CHECK(axis(&x, 0).state == PRS_402_OPERATION_ENABLED && axis(&x, 0).w1 > 3 && prs_co_emcy_count(x.m, 1) == 0,
        "stopped while the host beats: state %d, %.2f rad/s", axis(&x, 0).state, axis(&x, 0).w1);
  prs_co_heartbeat_produce(x.m, HOST, 0, &e); /* the host dies */
  double t0 = prs_co_now(x.m);
  double t = until_not_enabled(&x, 0, 0.3);
  prs_dsim_axis a = axis(&x, 0);
  CHECK(t - t0 <= 0.100 + 0.001 + 1e-9 && t - t0 > 0.100 - 0.020 - 1e-9, "quick stop %.4f s after the last chance to beat (consumer 100 ms, beats 20 ms)", t - t0);
  CHECK(a.state == PRS_402_QUICK_STOP && a.nmt == PRS_NMT_S_PREOP, "at detection: state %d (want quick stop active), NMT 0x%02X (want pre-op)", a.state, a.nmt);
  const prs_emcy *em = last_emcy(&x, 1);
  CHECK(em && em->code == 0x8130 && (em->reg & 0x10), "EMCY %04X reg %02X, want 0x8130 with the communication bit", em ? em->code : 0, em ? em->reg : 0);
  prs_co_sleep(x.m, 0.3, &e);
  a = axis(&x, 0);
  CHECK(a.state == PRS_402_SWITCH_ON_DISABLED && fabs(a.w1) < 0.5, "after the ramp: state %d, %.3f rad/s", a.state, a.w1);
  CHECK(axis(&x, 1).state == PRS_402_OPERATION_ENABLED && axis(&x, 1).w1 > 3, "node 2 (no consumer entry) stopped");
out:
  teardown(&x);
}

/* Every 0x6007 reaction, each with a 0x1029:1 behaviour. */
static void test_abort_options(void) {
  static const struct { int opt, beh, state; uint8_t nmt; } c[] = {
      {0, 1, PRS_402_OPERATION_ENABLED, PRS_NMT_S_OPERATIONAL}, /* no action, no change: nothing protects */
      {1, 0, PRS_402_FAULT, PRS_NMT_S_PREOP},
      {2, 2, PRS_402_SWITCH_ON_DISABLED, PRS_NMT_S_STOPPED},
      {3, 1, PRS_402_QUICK_STOP, PRS_NMT_S_OPERATIONAL},
  };
  for (size_t k = 0; k < sizeof c / sizeof c[0]; k++) {
    bench_t x;
    if (setup(&x)) return;
    prs_can_err e;
    if (prs_co_sdo_write_uint(x.m, 1, 0x6007, 0, 2, (uint32_t)c[k].opt, &e) || prs_co_sdo_write_uint(x.m, 1, 0x1029, 1, 1, (uint32_t)c[k].beh, &e)) {
      CHECK(0, "%s", e.msg);
      teardown(&x);
      continue;
    }
    if (!watch_host(&x, 1, 60) && !run_csv(&x, 1, 3000)) {
      prs_co_sleep(x.m, 0.2, &e);
      prs_co_heartbeat_produce(x.m, HOST, 0, &e);
      double t0 = prs_co_now(x.m);
      prs_co_sleep(x.m, 0.061, &e);
      prs_dsim_axis a = axis(&x, 0);
      CHECK(a.state == c[k].state && a.nmt == c[k].nmt, "0x6007 = %d, 0x1029:1 = %d: state %d (want %d), NMT 0x%02X (want 0x%02X) %.3f s after",
            c[k].opt, c[k].beh, a.state, c[k].state, a.nmt, c[k].nmt, prs_co_now(x.m) - t0);
      if (c[k].opt == 2) CHECK(fabs(a.w1) > 1, "disable voltage: the motor coasts (%.2f rad/s), it is not braked", a.w1);
      if (c[k].opt == 0) CHECK(a.w1 > 3, "no action: the set-point holds (%.2f rad/s)", a.w1);
      /* the EMCY goes out before a change to stopped silences the node */
      const prs_emcy *em = last_emcy(&x, 1);
      CHECK(em && em->code == 0x8130, "0x6007 = %d: EMCY %04X", c[k].opt, em ? em->code : 0);
    }
    teardown(&x);
  }
}

/* An NMT stop or pre-operational command while enabled: a stopped node
 * ignores RPDOs, so only the drive's own reaction stops it. */
static void test_nmt_out_of_operational(void) {
  static const struct { int opt; uint8_t cmd; int state; } c[] = {
      {3, PRS_NMT_STOP, PRS_402_QUICK_STOP},
      {2, PRS_NMT_PREOP, PRS_402_SWITCH_ON_DISABLED},
      {1, PRS_NMT_STOP, PRS_402_FAULT},
      {3, PRS_NMT_RESET_COMM, PRS_402_QUICK_STOP},
      {0, PRS_NMT_STOP, PRS_402_OPERATION_ENABLED}, /* what issue 11 saw: the drive pushes on */
  };
  for (size_t k = 0; k < sizeof c / sizeof c[0]; k++) {
    bench_t x;
    if (setup(&x)) return;
    prs_can_err e;
    if (prs_co_sdo_write_uint(x.m, 1, 0x6007, 0, 2, (uint32_t)c[k].opt, &e) == 0 && !run_csv(&x, 1, 3000)) {
      prs_co_sleep(x.m, 0.2, &e);
      prs_co_nmt(x.m, 0, c[k].cmd, &e); /* all nodes: node 2 is not enabled and must not change */
      prs_co_sleep(x.m, 0.001, &e);
      prs_dsim_axis a = axis(&x, 0);
      CHECK(a.state == c[k].state, "0x6007 = %d, NMT 0x%02X: state %d, want %d", c[k].opt, c[k].cmd, a.state, c[k].state);
      CHECK(axis(&x, 1).state == PRS_402_SWITCH_ON_DISABLED, "a node not enabled changed state: %d", axis(&x, 1).state);
      if (c[k].opt == 0) {
        prs_co_sleep(x.m, 0.2, &e);
        CHECK(axis(&x, 0).w1 > 3, "0x6007 = 0: the last set-point holds (%.2f rad/s)", axis(&x, 0).w1);
      }
    } else
      CHECK(0, "%s", e.msg);
    teardown(&x);
  }
}

/* RPDO deadline: no timeout before the first RPDO, EMCY 0x8250 and the
 * quick stop within the event time plus one step of the last one, NMT
 * unchanged. */
static void test_rpdo_deadline(void) {
  bench_t x;
  if (setup(&x)) return;
  prs_can_err e;
  prs_pdo_map r1 = {0x201, 1, 0, 2, {{0x6040, 0, 16, 0}, {0x60FF, 0, 32, 1}}};
  uint32_t v = 0;
  if (prs_co_pdo_configure(x.m, 1, 0, 1, &r1, &e) || prs_co_sdo_write_uint(x.m, 1, 0x1400, 5, 2, 50, &e) ||
      prs_co_sdo_read_uint(x.m, 1, 0x1400, 5, 2, &v, &e) || v != 50) {
    CHECK(0, "RPDO1 with a 50 ms deadline: %s (read back %u)", e.msg, v);
    teardown(&x);
    return;
  }
  if (run_csv(&x, 1, 0)) goto out;
  prs_co_sleep(x.m, 0.2, &e);
  CHECK(axis(&x, 0).state == PRS_402_OPERATION_ENABLED && prs_co_emcy_count(x.m, 1) == 0, "timed out before the first RPDO");
  double tlast = 0;
  for (int k = 0; k < 40; k++) {
    int64_t val[2] = {0x0F, 2000};
    prs_can_frame f;
    prs_pdo_pack(&r1, val, &f, &e);
    prs_co_send(x.m, &f, &e);
    tlast = prs_co_now(x.m);
    prs_co_sync(x.m, &e);
    prs_co_sleep(x.m, 0.02, &e); /* 20 ms < 50 ms: within the deadline */
  }
  CHECK(axis(&x, 0).state == PRS_402_OPERATION_ENABLED && prs_co_emcy_count(x.m, 1) == 0, "timed out while RPDOs came every 20 ms");
  double t = until_not_enabled(&x, 0, 0.3);
  CHECK(t - tlast <= 0.050 + 0.001 + 1e-9 && t - tlast >= 0.050 - 1e-9, "stopped %.4f s after the last RPDO (deadline 50 ms)", t - tlast);
  prs_dsim_axis a = axis(&x, 0);
  CHECK(a.state == PRS_402_QUICK_STOP && a.nmt == PRS_NMT_S_OPERATIONAL, "state %d NMT 0x%02X", a.state, a.nmt);
  const prs_emcy *em = last_emcy(&x, 1);
  CHECK(em && em->code == 0x8250 && !strcmp(prs_emcy_text(em->code), "RPDO timeout"), "EMCY %04X", em ? em->code : 0);
  CHECK(prs_co_emcy_count(x.m, 1) == 1, "%u EMCYs: a lapse is reported once", prs_co_emcy_count(x.m, 1));
out:
  teardown(&x);
}

/* 0x607D: a CSP target outside is clamped to the limit (bit 11, EMCY
 * 0x8612, no fault); CSV motion across a limit quick-stops; motion back
 * inside is allowed. */
static void test_software_limits(void) {
  bench_t x;
  if (setup(&x)) return;
  prs_can_err e;
  uint32_t v;
  int32_t p0 = pos_counts(&x, 1);
  CHECK(prs_co_sdo_write_uint(x.m, 1, 0x607D, 1, 4, (uint32_t)(p0 - 1000), &e) == 0 && prs_co_sdo_write_uint(x.m, 1, 0x607D, 2, 4, (uint32_t)(p0 + 1000), &e) == 0,
        "%s", e.msg);
  int rc = prs_co_sdo_write_uint(x.m, 1, 0x607D, 1, 4, (uint32_t)(p0 + 2000), &e);
  CHECK(rc == PRS_CAN_EABORT && e.detail == 0x06090036u, "min above max: %s", e.msg);
  CHECK(prs_co_sdo_read_uint(x.m, 1, 0x607D, 1, 4, &v, &e) == 0 && (int32_t)v == p0 - 1000, "min read back %d", (int32_t)v);
  prs_402_drive *d = &x.d[0];
  CHECK(prs_402_set_mode(d, PRS_402_CSP, &e) == 0 && prs_402_to(d, PRS_402_OPERATION_ENABLED, &e) == 0, "%s", e.msg);
  prs_co_sdo_write_uint(x.m, 1, 0x607A, 0, 4, (uint32_t)(p0 + 5000), &e);
  prs_co_sleep(x.m, 0.4, &e);
  int32_t p = pos_counts(&x, 1);
  prs_co_sdo_read_uint(x.m, 1, 0x6041, 0, 2, &v, &e);
  CHECK(abs(p - (p0 + 1000)) <= 25 && (v & 0x0800) && prs_402_decode((uint16_t)v) == PRS_402_OPERATION_ENABLED,
        "CSP target +5000 with max +1000: at %+d, statusword %04X", p - p0, v);
  const prs_emcy *em = last_emcy(&x, 1);
  CHECK(em && em->code == 0x8612 && prs_co_emcy_count(x.m, 1) == 1, "EMCY %04X, %u of them", em ? em->code : 0, prs_co_emcy_count(x.m, 1));
  prs_co_sdo_write_uint(x.m, 1, 0x607A, 0, 4, (uint32_t)(p0 + 500), &e);
  prs_co_sleep(x.m, 0.3, &e);
  p = pos_counts(&x, 1);
  prs_co_sdo_read_uint(x.m, 1, 0x6041, 0, 2, &v, &e);
  CHECK(abs(p - (p0 + 500)) <= 25 && !(v & 0x0800), "target back inside: at %+d, statusword %04X", p - p0, v);
  /* CSV on node 2: 4000 counts/s toward a limit 1000 counts away */
  int32_t q0 = pos_counts(&x, 2);
  prs_co_sdo_write_uint(x.m, 2, 0x607D, 2, 4, (uint32_t)(q0 + 1000), &e);
  prs_co_sdo_write_uint(x.m, 2, 0x607D, 1, 4, (uint32_t)(q0 - 1000), &e);
  /* quick stop option 6: stay in quick stop active, holding (with 2 the power stage goes off at
   * standstill and the slider sinks under the platform's weight: no brake is simulated) */
  prs_co_sdo_write_uint(x.m, 2, 0x605A, 0, 2, 6, &e);
  if (run_csv(&x, 2, 4000)) goto out;
  prs_co_sleep(x.m, 0.8, &e); /* unlimited, it would be 3200 counts further */
  int32_t q = pos_counts(&x, 2);
  prs_dsim_axis a = axis(&x, 1);
  CHECK(q - q0 >= 1000 && q - q0 <= 1000 + 60 && fabs(a.w1) < 0.5 && a.state == PRS_402_QUICK_STOP,
        "CSV across max +1000: at %+d, %.2f rad/s, state %d", q - q0, a.w1, a.state);
  em = last_emcy(&x, 2);
  CHECK(em && em->code == 0x8612, "node 2 EMCY %04X", em ? em->code : 0);
  /* back inside is allowed */
  prs_co_sdo_write_uint(x.m, 2, 0x60FF, 0, 4, (uint32_t)-2000, &e);
  CHECK(prs_402_to(&x.d[1], PRS_402_OPERATION_ENABLED, &e) == 0, "%s", e.msg);
  prs_co_sleep(x.m, 0.3, &e);
  CHECK(axis(&x, 1).state == PRS_402_OPERATION_ENABLED && pos_counts(&x, 2) < q - 300, "moving inward: state %d, at %+d", axis(&x, 1).state,
        pos_counts(&x, 2) - q0);
out:
  teardown(&x);
}

/* The protection objects over SDO: sizes, power-on values, ranges. */
static void test_objects(void) {
  bench_t x;
  if (setup(&x)) return;
  prs_can_err e;
  static const struct { uint16_t ix; uint8_t sub; size_t size; uint32_t val; } r[] = {
      {0x1016, 0, 1, 2}, {0x1016, 1, 4, 0}, {0x1016, 2, 4, 0}, {0x1029, 0, 1, 1}, {0x1029, 1, 1, 0}, {0x6007, 0, 2, 3},
      {0x1400, 0, 1, 5}, {0x1400, 3, 2, 0}, {0x1400, 5, 2, 0}, {0x1403, 5, 2, 0}, {0x607D, 0, 1, 2},
      {0x607D, 1, 4, 0x80000000u}, {0x607D, 2, 4, 0x7FFFFFFFu},
  };
  for (size_t i = 0; i < sizeof r / sizeof r[0]; i++) {
    uint8_t buf[8] = {0};
    size_t len = 0;
    int rc = prs_co_sdo_read(x.m, 1, r[i].ix, r[i].sub, buf, sizeof buf, &len, &e);
    uint32_t v = (uint32_t)buf[0] | (uint32_t)buf[1] << 8 | (uint32_t)buf[2] << 16 | (uint32_t)buf[3] << 24;
    CHECK(rc == 0 && len == r[i].size && v == r[i].val, "0x%04X:%02X: rc %d, %zu bytes (want %zu), 0x%X (want 0x%X)", r[i].ix, r[i].sub, rc, len,
          r[i].size, v, r[i].val);
  }
  static const struct { uint16_t ix; uint8_t sub; int size; uint32_t val, abort; } w[] = {
      {0x6007, 0, 2, 4, 0x06090030u},           /* beyond quick stop */
      {0x6007, 0, 2, 0xFFFF, 0x06090030u},      /* -1: manufacturer-specific, none simulated */
      {0x6007, 0, 4, 3, 0x06070012u},           /* INT16 */
      {0x1029, 1, 1, 3, 0x06090030u},
      {0x1016, 1, 4, 0x01000064u, 0x06090030u}, /* reserved bits */
      {0x1029, 0, 1, 1, 0x06010002u},           /* read-only */
  };
  for (size_t i = 0; i < sizeof w / sizeof w[0]; i++) {
    int rc = prs_co_sdo_write_uint(x.m, 1, w[i].ix, w[i].sub, w[i].size, w[i].val, &e);
    CHECK(rc == PRS_CAN_EABORT && e.detail == w[i].abort, "0x%04X:%02X = 0x%X: abort %08X, want %08X (%s)", w[i].ix, w[i].sub, w[i].val, e.detail, w[i].abort,
          e.msg);
  }
  /* one node in two consumer entries: CiA 301's abort */
  CHECK(prs_co_sdo_write_uint(x.m, 1, 0x1016, 1, 4, 0x007F0064u, &e) == 0, "%s", e.msg);
  int rc = prs_co_sdo_write_uint(x.m, 1, 0x1016, 2, 4, 0x007F00C8u, &e);
  CHECK(rc == PRS_CAN_EABORT && e.detail == 0x06040043u, "node 0x7F twice: %s", e.msg);
  CHECK(prs_co_sdo_write_uint(x.m, 1, 0x1016, 2, 4, 0x00200064u, &e) == 0, "another node in entry 2: %s", e.msg);
  /* reset communication restores 0x1029 and the RPDO deadline; reset node 0x6007 */
  prs_co_sdo_write_uint(x.m, 1, 0x1029, 1, 1, 2, &e);
  prs_co_sdo_write_uint(x.m, 1, 0x1400, 5, 2, 40, &e);
  prs_co_sdo_write_uint(x.m, 1, 0x6007, 0, 2, 1, &e);
  prs_co_nmt(x.m, 1, PRS_NMT_RESET_COMM, &e);
  prs_co_sleep(x.m, 0.01, &e);
  uint32_t a = 9, b = 9, c = 9;
  prs_co_sdo_read_uint(x.m, 1, 0x1029, 1, 1, &a, &e);
  prs_co_sdo_read_uint(x.m, 1, 0x1400, 5, 2, &b, &e);
  prs_co_sdo_read_uint(x.m, 1, 0x6007, 0, 2, &c, &e);
  CHECK(a == 0 && b == 0 && c == 1, "after reset communication: 0x1029:1 %u, 0x1400:5 %u, 0x6007 %u (kept)", a, b, c);
  teardown(&x);
}

/* sdo_late: the write applies when it arrives, its answer goes out the
 * injected delay later. Seen from a raw endpoint, not the master, whose
 * handling of late answers is the master's test. */
static void test_sdo_late(void) {
  bench_t x;
  if (setup(&x)) return;
  prs_can_err e;
  prs_can_transport *raw = prs_vbus_endpoint(x.b, &e);
  CHECK(raw != NULL, "%s", e.msg);
  if (!raw) goto out;
  CHECK(prs_dsim_fault_parse("sdo_late") == PRS_DSIM_SDO_LATE && !strcmp(prs_dsim_fault_name(PRS_DSIM_SDO_LATE), "sdo_late"), "name");
  CHECK(prs_dsim_inject(x.s, 1, PRS_DSIM_SDO_LATE, 300, &e) == 0, "%s", e.msg);
  prs_can_frame f = {.id = 0x601, .len = 8, .data = {0x2B, 0x40, 0x60, 0x00, 0x06, 0x00}}; /* controlword = shutdown */
  double t0 = prs_can_now(raw);
  prs_can_send(raw, &f, &e);
  prs_co_sleep(x.m, 0.010, &e);
  CHECK(axis(&x, 0).state == PRS_402_READY, "the write was not applied on arrival: state %d", axis(&x, 0).state);
  prs_can_frame g;
  int answered = 0;
  double ta = 0;
  while (prs_can_recv(raw, &g, NULL) > 0) answered += g.id == 0x581;
  CHECK(!answered, "answered within 10 ms despite sdo_late 300");
  f.data[4] = 0x07; /* switch on: a second request, answered after the first */
  prs_can_send(raw, &f, &e);
  prs_co_sleep(x.m, 0.400, &e);
  while (prs_can_recv(raw, &g, NULL) > 0)
    if (g.id == 0x581 && g.data[0] == 0x60 && g.data[1] == 0x40 && g.data[2] == 0x60 && !answered++) ta = g.t;
  CHECK(answered == 2 && fabs(ta - t0 - 0.300) < 1e-3, "%d answers, the first %.4f s after its request (want 0.300)", answered, ta - t0);
  CHECK(axis(&x, 0).state == PRS_402_SWITCHED_ON, "state %d", axis(&x, 0).state);
  prs_dsim_inject(x.s, 1, PRS_DSIM_CLEAR, 0, &e);
  uint32_t v;
  CHECK(prs_co_sdo_read_uint(x.m, 1, 0x1000, 0, 4, &v, &e) == 0, "after clear: %s", e.msg);
  prs_can_close(raw);
out:
  teardown(&x);
}

/* A plant with another bar length: its true pose is its own FK at the
 * true sliders, and differs from the controller's model's FK by the
 * geometry difference; without a plant the two agree. */
static void test_plant_geometry(void) {
  prs_params p;
  prs_params_default(&p);
  prs_model ctrl, built;
  prs_error pe;
  CHECK(prs_model_init(&ctrl, &p, &pe) == 0, "%s", pe.msg);
  p.L += 1e-3; /* the as-built bars are 1 mm longer */
  CHECK(prs_model_init(&built, &p, &pe) == 0, "%s", pe.msg);
  for (int with = 0; with < 2; with++) {
    prs_dsim_config c;
    prs_dsim_config_default(&c);
    c.model = &ctrl;
    c.plant = with ? &built : NULL;
    bench_t x;
    if (setup_cfg(&x, &c)) return;
    prs_can_err e;
    CHECK(fabs(axis(&x, 1).s - (with ? built.s_home : ctrl.s_home)) < 1e-6, "the plant starts at its own home (%g vs %g)", axis(&x, 1).s,
          with ? built.s_home : ctrl.s_home);
    if (run_csv(&x, 1, 1500)) {
      teardown(&x);
      return;
    }
    prs_co_sleep(x.m, 0.3, &e); /* off home: a pose the symmetric case would not tell apart */
    prs_co_sdo_write_uint(x.m, 1, 0x60FF, 0, 4, 0, &e);
    prs_co_sleep(x.m, 0.1, &e);
    double s[3];
    for (int i = 0; i < 3; i++) s[i] = axis(&x, i).s;
    prs_pose truth, fk_plant, fk_ctrl;
    CHECK(prs_dsim_plant_pose(x.s, &truth) == 0, "no plant pose");
    CHECK(prs_fk(with ? &built : &ctrl, s, NULL, &fk_plant, NULL, &pe) == 0 && prs_fk(&ctrl, s, NULL, &fk_ctrl, NULL, &pe) == 0, "%s", pe.msg);
    double d_truth = fabs(truth.pz - fk_plant.pz) + fabs(truth.psi - fk_plant.psi) + fabs(truth.theta - fk_plant.theta) + fabs(truth.px - fk_plant.px);
    CHECK(d_truth < 1e-9, "plant pose is not the plant's FK at the true sliders (%g)", d_truth);
    CHECK(prs_dsim_model(x.s)->p.L == ctrl.p.L && prs_dsim_plant(x.s)->p.L == (with ? built.p.L : ctrl.p.L), "models kept");
    double dz = truth.pz - fk_ctrl.pz;
    if (with) {
      /* 1 mm of bar length moves the platform by about that much at fixed sliders */
      CHECK(fabs(dz) > 1e-4 && fabs(dz) < 3e-3, "plant pz - model fk pz = %.1f um for bars 1 mm longer", dz * 1e6);
    } else
      CHECK(fabs(dz) < 1e-12, "without a plant the pose is the model's FK (%g)", dz);
    teardown(&x);
  }
}

int main(void) {
  RUN(test_host_heartbeat_lost);
  RUN(test_abort_options);
  RUN(test_nmt_out_of_operational);
  RUN(test_rpdo_deadline);
  RUN(test_software_limits);
  RUN(test_objects);
  RUN(test_sdo_late);
  RUN(test_plant_geometry);
  return CHECK_DONE();
}
