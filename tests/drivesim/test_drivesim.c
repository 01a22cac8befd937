/* test_drivesim.c — the master and CiA 402 layer against the simulated
 * drives on the virtual bus: scan, the enable sequence and every state
 * change, modes, homing, PDO streaming at a 5 ms SYNC, EMCY and heartbeat
 * loss, fault reset, each injected failure with its message, and the SDO
 * server's aborts. Physical truths: the static slider forces of the model's
 * inverse dynamics (59) must appear as the drives' holding torques, and
 * positions must integrate the velocities the drives report. */
#include "../can/can_test_util.h"
#include "dsim_bench.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static void test_scan_identity(void) {
  bench_t x;
  if (setup(&x)) return;
  prs_can_err e;
  for (int n = 1; n <= 3; n++) {
    CHECK(prs_co_bootups(x.m, (uint8_t)n) == 1 && count_ev(&x.log, PRS_CO_EV_BOOTUP, n) == 1, "node %d boot-up", n);
    uint32_t v;
    CHECK(prs_co_sdo_read_uint(x.m, (uint8_t)n, 0x1000, 0, 4, &v, &e) == 0 && v == 0x00020192u, "device type %08X", v);
    char name[64];
    size_t len;
    CHECK(prs_co_sdo_read(x.m, (uint8_t)n, 0x1008, 0, (uint8_t *)name, sizeof name, &len, &e) == 0, "%s", e.msg);
    name[len] = 0;
    char want[64];
    snprintf(want, sizeof want, "prsh drivesim axis %d", n);
    CHECK(!strcmp(name, want), "name '%s'", name); /* > 4 bytes: a segmented upload */
    CHECK(prs_co_sdo_read_uint(x.m, (uint8_t)n, 0x1018, 4, 4, &v, &e) == 0 && v == 1000u + (uint32_t)n, "serial %u", v);
  }
  uint32_t v;
  CHECK(prs_co_sdo_read_uint(x.m, 4, 0x1000, 0, 4, &v, &e) == PRS_CAN_ETIMEOUT && strstr(e.msg, "node 4"), "%s", e.msg);
  teardown(&x);
}

static void test_enable_and_every_transition(void) {
  prs_dsim_config c;
  prs_dsim_config_default(&c);
  bench_t x;
  if (setup_cfg(&x, &c)) return;
  prs_can_err e;
  prs_402_drive *d = &x.d[0];
  prs_402_state s;
  /* quick stop option 6: stay in quick stop active, so that state can be left by command */
  CHECK(prs_co_sdo_write_uint(x.m, 1, 0x605A, 0, 2, 6, &e) == 0, "%s", e.msg);
  CHECK(prs_402_read_state(d, &s, &e) == 0 && s == PRS_402_SWITCH_ON_DISABLED, "power-on state %s", prs_402_state_name(s));
  CHECK(prs_402_to(d, PRS_402_OPERATION_ENABLED, &e) == 0, "%s", e.msg);
  CHECK(prs_402_read_state(d, &s, &e) == 0 && s == PRS_402_OPERATION_ENABLED && (d->statusword & 0x6F) == 0x27, "sw %04X", d->statusword);
  static const prs_402_state all[] = {PRS_402_SWITCH_ON_DISABLED, PRS_402_READY, PRS_402_SWITCHED_ON, PRS_402_OPERATION_ENABLED,
                                      PRS_402_QUICK_STOP, PRS_402_FAULT};
  for (int a = 0; a < 6; a++)
    for (int b = 0; b < 5; b++) {
      if (a == 5) {
        prs_dsim_inject(x.s, 1, PRS_DSIM_EMCY, 0x3210, &e);
      } else if (prs_402_to(d, all[a], &e)) {
        CHECK(0, "to start %s: %s", prs_402_state_name(all[a]), e.msg);
        continue;
      }
      CHECK(prs_402_read_state(d, &s, &e) == 0 && s == all[a], "start %s, is %s", prs_402_state_name(all[a]), prs_402_state_name(s));
      int rc = prs_402_to(d, all[b], &e);
      CHECK(rc == 0, "%s -> %s: %s", prs_402_state_name(all[a]), prs_402_state_name(all[b]), e.msg);
      CHECK(prs_402_read_state(d, &s, &e) == 0 && s == all[b], "%s -> %s ended in %s", prs_402_state_name(all[a]), prs_402_state_name(all[b]),
            prs_402_state_name(s));
    }
  CHECK(prs_402_to(d, PRS_402_FAULT, &e) == PRS_CAN_EINVAL && strstr(e.msg, "cannot be commanded"), "%s", e.msg);
  teardown(&x);
}

static void test_modes(void) {
  bench_t x;
  if (setup(&x)) return;
  prs_can_err e;
  prs_402_drive *d = &x.d[1];
  int m;
  CHECK(prs_402_get_mode(d, &m, &e) == 0 && m == 0, "power-on mode %d", m);
  static const int modes[] = {PRS_402_CSV, PRS_402_CSP, PRS_402_CST, PRS_402_PP, PRS_402_HM, PRS_402_CSV};
  for (int i = 0; i < 6; i++) {
    CHECK(prs_402_set_mode(d, modes[i], &e) == 0, "mode %d: %s", modes[i], e.msg);
    CHECK(prs_402_get_mode(d, &m, &e) == 0 && m == modes[i], "0x6061 = %d, want %d", m, modes[i]);
  }
  /* asking for the current mode succeeds with one read and no write */
  uint64_t tx0 = x.tm->stats.tx;
  CHECK(prs_402_set_mode(d, PRS_402_CSV, &e) == 0 && x.tm->stats.tx - tx0 == 1, "same mode: %llu frames", (unsigned long long)(x.tm->stats.tx - tx0));
  CHECK(prs_402_set_mode(d, PRS_402_IP, &e) == PRS_CAN_EABORT && strstr(e.msg, "0x6060:00") && strstr(e.msg, "0x06090030"), "%s", e.msg);
  teardown(&x);
}

static void test_homing(void) {
  bench_t x;
  prs_dsim_config c;
  prs_dsim_config_default(&c);
  c.act.kt *= 50; /* a stiff belt, so that the slider is where the motor says (the geometry below ignores belt stretch) */
  if (setup_cfg(&x, &c)) return;
  prs_can_err e;
  prs_402_drive *d = &x.d[0];
  /* 37: the current position becomes 0 */
  int32_t before;
  uint32_t v;
  prs_co_sdo_read_uint(x.m, 1, 0x6064, 0, 4, &v, &e);
  before = (int32_t)v;
  CHECK(before > 100, "power-on position %d (s_home is not 0)", before);
  prs_402_homing h = {37, 0, 0, 0, 0, 0, 5};
  CHECK(prs_402_home(d, &h, &e) == 0, "%s", e.msg);
  prs_co_sdo_read_uint(x.m, 1, 0x6064, 0, 4, &v, &e);
  CHECK(abs((int32_t)v) <= 2, "after homing 37: %d", (int32_t)v);
  /* -2: current threshold, negative direction, against the hard stop at s_home - 5 mm, then 2000 counts off it */
  prs_402_homing hs = {-2, 3000, 2000, 0, 2000, 1500, 20};
  double t0 = prs_co_now(x.m);
  CHECK(prs_402_home(d, &hs, &e) == 0, "%s", e.msg);
  prs_dsim_axis a;
  prs_dsim_axis_get(x.s, 0, &a);
  const prs_model *mo = prs_dsim_model(x.s);
  double iR = 2 * M_PI * 14 / 0.07;
  /* stop, then the offset in slider metres; the stop itself gives under the push (spring 2e5 N/m at the motor): 0.8 mm */
  double expect = mo->s_home - 5e-3 + 2000.0 / 4096 * 2 * M_PI / iR;
  CHECK(fabs(a.s - expect) < 0.8e-3, "homed at s = %.4f mm, expected about %.4f mm (%.2f s)", a.s * 1e3, expect * 1e3, prs_co_now(x.m) - t0);
  prs_co_sdo_read_uint(x.m, 1, 0x6064, 0, 4, &v, &e);
  CHECK(abs((int32_t)v) <= 3, "position after -2: %d", (int32_t)v);
  /* an unsupported method is refused by the drive, named */
  prs_402_homing bad = {1, 0, 0, 0, 0, 0, 1};
  CHECK(prs_402_home(d, &bad, &e) == PRS_CAN_EABORT && strstr(e.msg, "0x6098"), "%s", e.msg);
  /* a threshold the current limit can never reach: the drive reports a homing error */
  prs_402_homing never = {-1, 3000, 2000, 0, 0, 60000, 30};
  int rc = prs_402_home(d, &never, &e);
  CHECK(rc == PRS_CAN_ESTATE && strstr(e.msg, "homing error") && strstr(e.msg, "method -1"), "rc %d %s", rc, e.msg);
  teardown(&x);
}

static int map_csv(bench_t *x, int node) {
  prs_can_err e;
  uint8_t n = (uint8_t)node;
  prs_pdo_map r1 = {0x200u + n, 1, 0, 2, {{0x6040, 0, 16, 0}, {0x60FF, 0, 32, 1}}};
  prs_pdo_map t1 = {0x180u + n, 1, 0, 2, {{0x6041, 0, 16, 0}, {0x6064, 0, 32, 1}}};
  prs_pdo_map t2 = {0x280u + n, 1, 0, 2, {{0x606C, 0, 32, 1}, {0x6077, 0, 16, 1}}};
  if (prs_co_pdo_configure(x->m, n, 0, 1, &r1, &e) || prs_co_pdo_configure(x->m, n, 1, 1, &t1, &e) ||
      prs_co_pdo_configure(x->m, n, 1, 2, &t2, &e)) {
    CHECK(0, "%s", e.msg);
    return -1;
  }
  prs_co_tpdo_watch(x->m, t1.cob, &e);
  prs_co_tpdo_watch(x->m, t2.cob, &e);
  return 0;
}

/* runs the CSV stream; returns per cycle the position of node 1 in out[] */
static int stream_csv(bench_t *x, int cycles, int32_t vel, int32_t *out_pos, int16_t *out_tq, double *out_t) {
  prs_can_err e;
  for (int n = 1; n <= 3; n++) {
    if (map_csv(x, n)) return -1;
    if (prs_402_set_mode(&x->d[n - 1], PRS_402_CSV, &e) || prs_402_to(&x->d[n - 1], PRS_402_OPERATION_ENABLED, &e)) {
      CHECK(0, "%s", e.msg);
      return -1;
    }
  }
  prs_co_nmt(x->m, 0, PRS_NMT_START, &e);
  prs_co_sleep(x->m, 0.001, &e);
  prs_pdo_map r1 = {0, 1, 0, 2, {{0x6040, 0, 16, 0}, {0x60FF, 0, 32, 1}}};
  prs_pdo_map t1 = {0, 1, 0, 2, {{0x6041, 0, 16, 0}, {0x6064, 0, 32, 1}}};
  prs_pdo_map t2 = {0, 1, 0, 2, {{0x606C, 0, 32, 1}, {0x6077, 0, 16, 1}}};
  int s1 = prs_co_tpdo_find(x->m, 0x181), s2 = prs_co_tpdo_find(x->m, 0x281);
  for (int k = 0; k < cycles; k++) {
    for (int n = 1; n <= 3; n++) {
      r1.cob = 0x200u + (uint32_t)n;
      int64_t v[2] = {0x0F, vel};
      prs_can_frame f;
      prs_pdo_pack(&r1, v, &f, &e);
      prs_co_send(x->m, &f, &e);
    }
    prs_co_sync(x->m, &e);
    prs_co_process(x->m, &e);
    prs_can_frame f1, f2;
    uint32_t c1 = prs_co_tpdo_get(x->m, s1, &f1), c2 = prs_co_tpdo_get(x->m, s2, &f2);
    if (c1 != (uint32_t)k + 1 || c2 != (uint32_t)k + 1) {
      CHECK(0, "cycle %d: TPDO counts %u %u", k, c1, c2);
      return -1;
    }
    int64_t a[2], b[2];
    t1.cob = 0x181;
    t2.cob = 0x281;
    prs_pdo_unpack(&t1, &f1, a, &e);
    prs_pdo_unpack(&t2, &f2, b, &e);
    if (out_pos) out_pos[k] = (int32_t)a[1];
    if (out_tq) out_tq[k] = (int16_t)b[1];
    if (out_t) out_t[k] = f1.t;
    prs_co_sleep(x->m, 0.005, &e);
  }
  return 0;
}

static void test_pdo_streaming(void) {
  bench_t x;
  if (setup(&x)) return;
  enum { N = 400 };
  static int32_t pos[N];
  static int16_t tq[N];
  static double t[N];
  if (stream_csv(&x, N, 0, pos, tq, t)) {
    teardown(&x);
    return;
  }
  /* SYNC every 5 ms of bus time, TPDO taken at the SYNC */
  for (int k = 1; k < N; k++)
    if (fabs(t[k] - t[k - 1] - 0.005) > 1e-9) {
      CHECK(0, "period at %d: %g", k, t[k] - t[k - 1]);
      break;
    }
  /* holding still: the torque is the static slider force of (59) through the transmission */
  prs_dsim_axis a[3];
  for (int i = 0; i < 3; i++) prs_dsim_axis_get(x.s, i, &a[i]);
  const prs_model *mo = prs_dsim_model(x.s);
  prs_state st;
  memset(&st, 0, sizeof st);
  double s[3] = {a[0].s, a[1].s, a[2].s}, z[3] = {0, 0, 0}, F[3];
  prs_error pe;
  CHECK(prs_state_update(mo, &st, s, z, NULL, &pe) == 0, "%s", pe.msg);
  prs_inverse_dynamics(mo, &st, z, NULL, F, NULL);
  double iR = 2 * M_PI * 14 / 0.07;
  double tau = F[0] / iR, meas = tq[N - 1] * 1e-3 * 0.177;
  CHECK(fabs(meas - tau) < 0.6e-3 + 0.02 * fabs(tau), "holding torque %.5f N m, model F/iR = %.5f N m (F = %.3f N)", meas, tau, F[0]);
  CHECK(fabs(tau) > 1e-4, "static torque %.6f is too small to test anything", tau);
  teardown(&x);
}

static void test_streaming_velocity_and_determinism(void) {
  enum { N = 200 };
  static int32_t p1[N], p2[N];
  static int16_t q1[N], q2[N];
  bench_t x;
  if (setup(&x)) return;
  if (stream_csv(&x, N, 2000, p1, q1, NULL)) {
    teardown(&x);
    return;
  }
  /* positions integrate the commanded 2000 counts/s once the loop has settled */
  double rate = (p1[N - 1] - p1[N / 2]) / ((N - 1 - N / 2) * 0.005);
  CHECK(fabs(rate - 2000) < 100, "position rate %.1f counts/s for a 2000 counts/s command", rate);
  teardown(&x);
  if (setup(&x)) return;
  stream_csv(&x, N, 2000, p2, q2, NULL);
  CHECK(!memcmp(p1, p2, sizeof p1) && !memcmp(q1, q2, sizeof q1), "two identical runs differ");
  teardown(&x);
  /* a perturbed run (seeded noise) differs from the nominal one, and repeats itself */
  prs_dsim_config c;
  prs_dsim_config_default(&c);
  c.torque_noise = 0.002;
  c.coulomb = 0.003;
  c.kt_neg = 0.5;
  c.quantise = 1;
  c.seed = 42;
  static int32_t p3[N], p4[N];
  static int16_t q3[N], q4[N];
  if (setup_cfg(&x, &c)) return;
  stream_csv(&x, N, 2000, p3, q3, NULL);
  teardown(&x);
  if (setup_cfg(&x, &c)) return;
  stream_csv(&x, N, 2000, p4, q4, NULL);
  teardown(&x);
  CHECK(!memcmp(q3, q4, sizeof q3) && !memcmp(p3, p4, sizeof p3), "seeded perturbations are not reproducible");
  CHECK(memcmp(q1, q3, sizeof q1) != 0, "perturbations changed nothing");
}

static void test_emcy_and_fault_reset(void) {
  bench_t x;
  if (setup(&x)) return;
  prs_can_err e;
  prs_402_drive *d = &x.d[2];
  CHECK(prs_402_to(d, PRS_402_OPERATION_ENABLED, &e) == 0, "%s", e.msg);
  prs_dsim_inject(x.s, 3, PRS_DSIM_EMCY, 0x2310, &e);
  prs_co_process(x.m, &e);
  const prs_emcy *em = prs_co_emcy_get(x.m, 3, 0);
  CHECK(em && em->code == 0x2310 && (em->reg & 0x03) == 0x03 && !strcmp(prs_emcy_text(em->code), "overcurrent"), "emcy");
  CHECK(count_ev(&x.log, PRS_CO_EV_EMCY, 3) == 1, "emcy events");
  prs_402_state s;
  prs_402_read_state(d, &s, &e);
  CHECK(s == PRS_402_FAULT, "state %s", prs_402_state_name(s));
  uint32_t codes[8];
  int n;
  CHECK(prs_co_read_error_field(x.m, 3, codes, 8, &n, &e) == 0 && n == 1 && codes[0] == 0x2310, "0x1003: n %d", n);
  CHECK(prs_402_fault_reset(d, &e) == 0, "%s", e.msg);
  prs_402_read_state(d, &s, &e);
  CHECK(s == PRS_402_SWITCH_ON_DISABLED, "after reset %s", prs_402_state_name(s));
  em = prs_co_emcy_get(x.m, 3, 0);
  CHECK(em && em->code == 0x0000, "no error-reset EMCY");
  /* a fault that stays: the reset fails and says which fault */
  prs_dsim_inject(x.s, 3, PRS_DSIM_STUCK_FAULT, 0x4210, &e);
  int rc = prs_402_fault_reset(d, &e);
  CHECK(rc == PRS_CAN_ESTATE && strstr(e.msg, "node 3") && strstr(e.msg, "did not clear") && strstr(e.msg, "0x4210") &&
            strstr(e.msg, "overtemperature"), "%s", e.msg);
  rc = prs_402_to(d, PRS_402_OPERATION_ENABLED, &e);
  CHECK(rc != 0 && strstr(e.msg, "did not clear"), "to() through a stuck fault: %s", e.msg);
  prs_dsim_inject(x.s, 3, PRS_DSIM_CLEAR, 0, &e);
  CHECK(prs_402_to(d, PRS_402_OPERATION_ENABLED, &e) == 0, "after clear: %s", e.msg);
  /* following error injected */
  prs_dsim_inject(x.s, 3, PRS_DSIM_FOLLOWING_ERROR, 0, &e);
  prs_co_process(x.m, &e);
  em = prs_co_emcy_get(x.m, 3, 0);
  CHECK(em && em->code == 0x8611 && !strcmp(prs_emcy_text(em->code), "following error"), "following error EMCY");
  teardown(&x);
}

static void test_real_following_error(void) {
  bench_t x;
  if (setup(&x)) return;
  prs_can_err e;
  prs_402_drive *d = &x.d[0];
  prs_co_sdo_write_uint(x.m, 1, 0x6065, 0, 4, 500, &e); /* window 500 counts */
  CHECK(prs_402_set_mode(d, PRS_402_CSP, &e) == 0 && prs_402_to(d, PRS_402_OPERATION_ENABLED, &e) == 0, "%s", e.msg);
  uint32_t p;
  prs_co_sdo_read_uint(x.m, 1, 0x6064, 0, 4, &p, &e);
  prs_co_sdo_write_uint(x.m, 1, 0x607A, 0, 4, (uint32_t)((int32_t)p + 30000), &e); /* a step no loop can follow */
  prs_co_sleep(x.m, 0.05, &e);
  prs_402_state s;
  prs_402_read_state(d, &s, &e);
  const prs_emcy *em = prs_co_emcy_get(x.m, 1, 0);
  CHECK(s == PRS_402_FAULT && em && em->code == 0x8611, "state %s", prs_402_state_name(s));
  teardown(&x);
}

static void test_heartbeat_loss(void) {
  bench_t x;
  if (setup(&x)) return;
  prs_can_err e;
  CHECK(prs_co_sdo_write_uint(x.m, 2, 0x1017, 0, 2, 20, &e) == 0, "%s", e.msg);
  prs_co_heartbeat_watch(x.m, 2, 0.05, &e);
  prs_co_sleep(x.m, 0.2, &e);
  CHECK(prs_co_node_alive(x.m, 2) && count_ev(&x.log, PRS_CO_EV_HB_LOST, 2) == 0, "lost while beating");
  prs_dsim_inject(x.s, 2, PRS_DSIM_NO_HEARTBEAT, 0, &e);
  double t0 = prs_co_now(x.m);
  prs_co_sleep(x.m, 0.2, &e);
  CHECK(!prs_co_node_alive(x.m, 2) && count_ev(&x.log, PRS_CO_EV_HB_LOST, 2) == 1, "loss not detected");
  for (int i = 0; i < x.log.n; i++)
    if (x.log.ev[i].type == PRS_CO_EV_HB_LOST) CHECK(x.log.ev[i].t - t0 <= 0.05 + 0.02 + 1e-6, "detected %.3f s after the last beat", x.log.ev[i].t - t0);
  /* SDO still works: only the heartbeat stopped */
  uint32_t v;
  CHECK(prs_co_sdo_read_uint(x.m, 2, 0x1000, 0, 4, &v, &e) == 0, "%s", e.msg);
  prs_dsim_inject(x.s, 2, PRS_DSIM_CLEAR, 0, &e);
  prs_co_sleep(x.m, 0.05, &e);
  CHECK(prs_co_node_alive(x.m, 2) && count_ev(&x.log, PRS_CO_EV_HB_BACK, 2) == 1, "heartbeat back");
  /* silent: nothing at all */
  prs_dsim_inject(x.s, 2, PRS_DSIM_SILENT, 0, &e);
  prs_co_sleep(x.m, 0.2, &e);
  CHECK(count_ev(&x.log, PRS_CO_EV_HB_LOST, 2) == 2, "silent node still beating");
  CHECK(prs_co_sdo_read_uint(x.m, 2, 0x1000, 0, 4, &v, &e) == PRS_CAN_ETIMEOUT && strstr(e.msg, "node 2") && strstr(e.msg, "no answer"), "%s", e.msg);
  /* no_sdo: heartbeats go on, SDO does not */
  prs_dsim_inject(x.s, 1, PRS_DSIM_NO_SDO, 0, &e);
  CHECK(prs_co_sdo_read_uint(x.m, 1, 0x6041, 0, 2, &v, &e) == PRS_CAN_ETIMEOUT && strstr(e.msg, "node 1: SDO read 0x6041:00: no answer"), "%s", e.msg);
  teardown(&x);
}

static void test_server_aborts_and_nmt(void) {
  bench_t x;
  if (setup(&x)) return;
  prs_can_err e;
  uint32_t v;
  struct { uint16_t ix; uint8_t sub; int size; uint32_t val; uint32_t abort; } w[] = {
      {0x1A00, 1, 4, 0x60640020u, 0x06010000u}, /* remap while TPDO1 is valid */
      {0x6041, 0, 2, 0, 0x06010002u},           /* read-only */
      {0x2000, 0, 4, 0, 0x06020000u},           /* no such object */
      {0x1018, 9, 4, 0, 0x06090011u},           /* no such sub-index */
      {0x6040, 0, 4, 0, 0x06070012u},           /* 4 bytes into a UINT16 */
      {0x6060, 0, 1, 7, 0x06090030u},           /* interpolated position mode not simulated */
  };
  for (size_t i = 0; i < sizeof w / sizeof w[0]; i++) {
    int rc = prs_co_sdo_write_uint(x.m, 1, w[i].ix, w[i].sub, w[i].size, w[i].val, &e);
    CHECK(rc == PRS_CAN_EABORT && e.detail == w[i].abort, "0x%04X:%02X: abort %08X, want %08X (%s)", w[i].ix, w[i].sub, e.detail, w[i].abort, e.msg);
  }
  /* mapping something unmappable, and too much */
  prs_pdo_map bad = {0x181, 1, 0, 1, {{0x1000, 0, 32, 0}}};
  CHECK(prs_co_pdo_configure(x.m, 1, 1, 1, &bad, &e) == PRS_CAN_EABORT && e.detail == 0x06040041u, "%s", e.msg);
  prs_co_sdo_write_uint(x.m, 1, 0x1A00, 0, 1, 0, &e);
  prs_co_sdo_write_uint(x.m, 1, 0x1A00, 1, 4, 0x60640020u, &e);
  prs_co_sdo_write_uint(x.m, 1, 0x1A00, 2, 4, 0x606C0020u, &e);
  prs_co_sdo_write_uint(x.m, 1, 0x1A00, 3, 4, 0x60410010u, &e);
  CHECK(prs_co_sdo_write_uint(x.m, 1, 0x1A00, 0, 1, 3, &e) == PRS_CAN_EABORT && e.detail == 0x06040042u, "80 bits: %s", e.msg);
  /* NMT stop: no SDO; start: SDO again; reset: boot-up and defaults back */
  prs_co_nmt(x.m, 1, PRS_NMT_STOP, &e);
  CHECK(prs_co_sdo_read_uint(x.m, 1, 0x1000, 0, 4, &v, &e) == PRS_CAN_ETIMEOUT, "stopped node answered");
  prs_co_nmt(x.m, 1, PRS_NMT_PREOP, &e);
  CHECK(prs_co_sdo_read_uint(x.m, 1, 0x1000, 0, 4, &v, &e) == 0, "%s", e.msg);
  prs_co_sdo_write_uint(x.m, 1, 0x1017, 0, 2, 100, &e);
  prs_co_nmt(x.m, 1, PRS_NMT_RESET, &e);
  prs_co_sleep(x.m, 0.01, &e);
  CHECK(prs_co_bootups(x.m, 1) == 2, "boot-ups %u", prs_co_bootups(x.m, 1));
  CHECK(prs_co_sdo_read_uint(x.m, 1, 0x1017, 0, 2, &v, &e) == 0 && v == 0, "0x1017 after reset %u", v);
  CHECK(prs_co_sdo_read_uint(x.m, 1, 0x1A00, 0, 1, &v, &e) == 0 && v == 1, "TPDO1 mapping after reset %u", v);
  teardown(&x);
}

static void test_quick_stop(void) {
  bench_t x;
  if (setup(&x)) return;
  prs_can_err e;
  prs_402_drive *d = &x.d[0];
  CHECK(prs_402_set_mode(d, PRS_402_CSV, &e) == 0 && prs_402_to(d, PRS_402_OPERATION_ENABLED, &e) == 0, "%s", e.msg);
  prs_co_sdo_write_uint(x.m, 1, 0x60FF, 0, 4, 4000, &e);
  prs_co_sleep(x.m, 0.3, &e);
  prs_dsim_axis a;
  prs_dsim_axis_get(x.s, 0, &a);
  CHECK(a.w1 > 4, "moving at %.2f rad/s", a.w1);
  CHECK(prs_402_quick_stop(d, &e) == 0, "%s", e.msg);
  prs_402_state s = PRS_402_QUICK_STOP;
  for (int i = 0; i < 500 && s == PRS_402_QUICK_STOP; i++) {
    prs_co_sleep(x.m, 0.001, &e);
    prs_402_read_state(d, &s, &e);
  }
  prs_dsim_axis_get(x.s, 0, &a);
  /* option 2: ramp to standstill, then switch on disabled (the power stage off) */
  CHECK(fabs(a.w1) < 0.5 && s == PRS_402_SWITCH_ON_DISABLED, "after quick stop (option 2): %.2f rad/s, %s", a.w1, prs_402_state_name(s));
  /* option 6: stay in quick stop active, holding standstill */
  prs_co_sdo_write_uint(x.m, 1, 0x605A, 0, 2, 6, &e);
  CHECK(prs_402_to(d, PRS_402_OPERATION_ENABLED, &e) == 0, "%s", e.msg);
  prs_co_sleep(x.m, 0.3, &e);
  CHECK(prs_402_quick_stop(d, &e) == 0, "%s", e.msg);
  prs_co_sleep(x.m, 0.2, &e);
  prs_dsim_axis_get(x.s, 0, &a);
  prs_402_read_state(d, &s, &e);
  CHECK(fabs(a.w1) < 0.5 && s == PRS_402_QUICK_STOP && (d->statusword & 0x0400), "after quick stop (option 6): %.2f rad/s, %s, sw %04X", a.w1,
        prs_402_state_name(s), d->statusword);
  CHECK(prs_402_quick_stop(d, &e) == 0, "quick stop of a stopped drive: %s", e.msg);
  teardown(&x);
}

static void test_cst_csp_and_event_pdo(void) {
  bench_t x;
  if (setup(&x)) return;
  prs_can_err e;
  /* CST: the torque the drive applies is the target, per mille of 0x6076 */
  prs_402_drive *d = &x.d[0];
  CHECK(prs_402_set_mode(d, PRS_402_CST, &e) == 0 && prs_402_to(d, PRS_402_OPERATION_ENABLED, &e) == 0, "%s", e.msg);
  prs_co_sdo_write_uint(x.m, 1, 0x6071, 0, 2, (uint16_t)(int16_t)-50, &e);
  prs_co_sleep(x.m, 0.01, &e);
  uint32_t v;
  prs_co_sdo_read_uint(x.m, 1, 0x6077, 0, 2, &v, &e);
  prs_dsim_axis a;
  prs_dsim_axis_get(x.s, 0, &a);
  CHECK((int16_t)v == -50 && fabs(a.torque - (-0.050 * 0.177)) < 1e-12, "CST torque %d per mille, %.6f N m", (int16_t)v, a.torque);
  /* CSP streamed by RPDO at 5 ms: a ramp of 20 counts per cycle is followed within the P loop's lag */
  prs_402_drive *d2 = &x.d[1];
  prs_pdo_map r = {0x202, 1, 0, 2, {{0x6040, 0, 16, 0}, {0x607A, 0, 32, 1}}};
  prs_pdo_map t = {0x182, 1, 0, 2, {{0x6041, 0, 16, 0}, {0x6064, 0, 32, 1}}};
  CHECK(prs_co_pdo_configure(x.m, 2, 0, 1, &r, &e) == 0 && prs_co_pdo_configure(x.m, 2, 1, 1, &t, &e) == 0, "%s", e.msg);
  int slot = prs_co_tpdo_watch(x.m, 0x182, &e);
  CHECK(prs_402_set_mode(d2, PRS_402_CSP, &e) == 0 && prs_402_to(d2, PRS_402_OPERATION_ENABLED, &e) == 0, "%s", e.msg);
  prs_co_nmt(x.m, 2, PRS_NMT_START, &e);
  prs_co_sdo_read_uint(x.m, 2, 0x6064, 0, 4, &v, &e);
  int32_t p0 = (int32_t)v, last = 0;
  for (int k = 1; k <= 200; k++) {
    int64_t val[2] = {0x0F, p0 + 20 * k};
    prs_can_frame f;
    prs_pdo_pack(&r, val, &f, &e);
    prs_co_send(x.m, &f, &e);
    prs_co_sync(x.m, &e);
    prs_co_process(x.m, &e);
    prs_co_sleep(x.m, 0.005, &e);
  }
  prs_can_frame f;
  prs_co_tpdo_get(x.m, slot, &f);
  int64_t out[2];
  prs_pdo_unpack(&t, &f, out, &e);
  last = (int32_t)out[1];
  /* the target applied at the last SYNC was p0 + 20*199 (one period of transport delay), and a
   * P loop lags a ramp of 4000 counts/s by 4000 / kV = 62 counts */
  double lag = (p0 + 20.0 * 199) - last;
  CHECK(prs_402_decode((uint16_t)out[0]) == PRS_402_OPERATION_ENABLED && lag > 20 && lag < 120, "CSP lag %.0f counts (theory about 62)", lag);
  /* an event-timer TPDO (transmission type 255, every 10 ms) */
  prs_pdo_map ev = {0x383, 255, 10, 1, {{0x6041, 0, 16, 0}}};
  CHECK(prs_co_pdo_configure(x.m, 3, 1, 3, &ev, &e) == 0, "%s", e.msg);
  int s3 = prs_co_tpdo_watch(x.m, 0x383, &e);
  prs_co_nmt(x.m, 3, PRS_NMT_START, &e);
  uint32_t c0 = prs_co_tpdo_get(x.m, s3, NULL);
  prs_co_sleep(x.m, 0.1, &e);
  uint32_t c1 = prs_co_tpdo_get(x.m, s3, NULL);
  CHECK(c1 - c0 >= 9 && c1 - c0 <= 11, "event TPDO: %u frames in 100 ms at 10 ms", c1 - c0);
  teardown(&x);
}

static int cancel_after(void *ctx) {
  int *n = ctx;
  return --*n < 0;
}

static void test_interrupted_homing(void) {
  bench_t x;
  if (setup(&x)) return;
  prs_can_err e;
  prs_402_drive *d = &x.d[0];
  int budget = 50; /* about half a second of homing polls, then "Ctrl-C" */
  prs_402_homing h = {-2, 3000, 2000, 0, 0, 1500, 20};
  CHECK(prs_402_set_mode(d, PRS_402_HM, &e) == 0, "%s", e.msg);
  prs_co_set_cancel(x.m, cancel_after, &budget);
  double t0 = prs_co_now(x.m);
  int rc = prs_402_home(d, &h, &e);
  prs_co_set_cancel(x.m, NULL, NULL);
  CHECK(rc == PRS_CAN_EINTR && strstr(e.msg, "node 1: homing stopped") && strstr(e.msg, "interrupted"), "rc %d: %s", rc, e.msg);
  CHECK(prs_co_now(x.m) - t0 < 2, "cancel took %.2f s", prs_co_now(x.m) - t0);
  prs_co_sleep(x.m, 0.3, &e);
  prs_dsim_axis a;
  prs_dsim_axis_get(x.s, 0, &a);
  prs_402_state s;
  prs_402_read_state(d, &s, &e);
  /* the drive stopped searching: it holds where it was, homing not attained */
  CHECK(fabs(a.w1) < 0.5 && s == PRS_402_OPERATION_ENABLED && (d->statusword & 0x3400) == 0x0400, "after cancel: %.2f rad/s, sw %04X", a.w1,
        d->statusword);
  teardown(&x);
}

static void test_drive_watches_the_master(void) {
  bench_t x;
  if (setup(&x)) return;
  prs_can_err e;
  prs_402_drive *d = &x.d[0];
  CHECK(prs_co_heartbeat_produce(x.m, 0x7F, 0.02, &e) == 0, "%s", e.msg);
  CHECK(prs_co_sdo_write_uint(x.m, 1, 0x1016, 1, 4, 0x7Fu << 16 | 100, &e) == 0, "%s", e.msg); /* master 0x7F, 100 ms */
  /* 0x6007 = 1: a lost connection is a fault (the default, 3, quick-stops: test_protection.c) */
  CHECK(prs_co_sdo_write_uint(x.m, 1, 0x6007, 0, 2, 1, &e) == 0, "%s", e.msg);
  CHECK(prs_402_set_mode(d, PRS_402_CSV, &e) == 0 && prs_402_to(d, PRS_402_OPERATION_ENABLED, &e) == 0, "%s", e.msg);
  prs_co_sleep(x.m, 0.5, &e);
  prs_402_state s;
  prs_402_read_state(d, &s, &e);
  CHECK(s == PRS_402_OPERATION_ENABLED && prs_co_emcy_count(x.m, 1) == 0, "faulted while the master beats: %s", prs_402_state_name(s));
  prs_co_heartbeat_produce(x.m, 0x7F, 0, &e); /* the host "dies" */
  double t0 = prs_co_now(x.m);
  prs_co_sleep(x.m, 0.3, &e);
  prs_402_read_state(d, &s, &e);
  const prs_emcy *em = prs_co_emcy_get(x.m, 1, 0);
  CHECK(s == PRS_402_FAULT && em && em->code == 0x8130 && !strcmp(prs_emcy_text(em->code), "life guard or heartbeat error"), "state %s",
        prs_402_state_name(s));
  CHECK(em && em->t - t0 <= 0.1 + 1e-6 && em->t - t0 > 0.07, "drive noticed after %.3f s (timeout 100 ms, last beat <= 20 ms before)", em ? em->t - t0 : -1);
  teardown(&x);
}

/* Scheduled injection: faults wait in the simulator and apply in the step
 * that reaches their bus time, in time order whatever the call order; the
 * queue has a limit; unschedule drops what waits. */
static const prs_co_event *first_emcy(const evlog *l, int node) {
  for (int i = 0; i < l->n; i++)
    if (l->ev[i].type == PRS_CO_EV_EMCY && l->ev[i].node == node) return &l->ev[i];
  return NULL;
}

static void test_scheduled_injection(void) {
  bench_t x;
  if (setup(&x)) return;
  prs_can_err e;
  double t0 = prs_can_now(x.tm);
  /* called out of order: node 2 at +50 ms, then node 3 at +20 ms */
  CHECK(prs_dsim_inject_at(x.s, t0 + 0.050, 2, PRS_DSIM_EMCY, 0x2310, &e) == 0, "%s", e.msg);
  CHECK(prs_dsim_inject_at(x.s, t0 + 0.020, 3, PRS_DSIM_EMCY, 0x3210, &e) == 0, "%s", e.msg);
  CHECK(prs_dsim_pending(x.s) == 2, "pending %d", prs_dsim_pending(x.s));
  prs_dsim_axis a;
  prs_co_sleep(x.m, 0.010, &e); /* +10 ms: nothing yet */
  CHECK(count_ev(&x.log, PRS_CO_EV_EMCY, 2) == 0 && count_ev(&x.log, PRS_CO_EV_EMCY, 3) == 0, "a fault before its time");
  CHECK(prs_dsim_pending(x.s) == 2, "pending at +10 ms: %d", prs_dsim_pending(x.s));
  prs_co_sleep(x.m, 0.020, &e); /* +30 ms: node 3 only */
  const prs_co_event *ev3 = first_emcy(&x.log, 3);
  CHECK(ev3 && ev3->emcy.code == 0x3210, "node 3's fault at +20 ms");
  if (ev3) CHECK(ev3->t >= t0 + 0.020 - 1e-9 && ev3->t < t0 + 0.0205, "node 3's EMCY at +%.6f s, scheduled +0.020", ev3->t - t0);
  CHECK(count_ev(&x.log, PRS_CO_EV_EMCY, 2) == 0, "node 2 faulted before +50 ms");
  CHECK(prs_dsim_pending(x.s) == 1, "pending at +30 ms: %d", prs_dsim_pending(x.s));
  prs_dsim_axis_get(x.s, 2, &a);
  CHECK(a.state == PRS_402_FAULT, "axis 3 state %d", a.state);
  prs_dsim_axis_get(x.s, 1, &a);
  CHECK(a.state != PRS_402_FAULT, "axis 2 in fault at +30 ms");
  prs_co_sleep(x.m, 0.030, &e); /* +60 ms: node 2 too */
  const prs_co_event *ev2 = first_emcy(&x.log, 2);
  CHECK(ev2 && ev2->emcy.code == 0x2310, "node 2's fault at +50 ms");
  if (ev2) CHECK(ev2->t >= t0 + 0.050 - 1e-9 && ev2->t < t0 + 0.0505, "node 2's EMCY at +%.6f s, scheduled +0.050", ev2->t - t0);
  if (ev2 && ev3) CHECK(ev3->t < ev2->t, "applied out of time order");
  CHECK(prs_dsim_pending(x.s) == 0, "pending at +60 ms: %d", prs_dsim_pending(x.s));
  /* the limit, then unschedule: nothing of it applies */
  double t1 = prs_can_now(x.tm);
  int ok = 0;
  for (int k = 0; k < PRS_DSIM_MAX_SCHEDULED; k++) ok += prs_dsim_inject_at(x.s, t1 + 0.010, 1, PRS_DSIM_EMCY, 0x2310, &e) == 0;
  CHECK(ok == PRS_DSIM_MAX_SCHEDULED, "%d of %d scheduled", ok, PRS_DSIM_MAX_SCHEDULED);
  int rc = prs_dsim_inject_at(x.s, t1 + 0.010, 1, PRS_DSIM_EMCY, 0x2310, &e);
  CHECK(rc == PRS_CAN_EINVAL && strstr(e.msg, "64 faults already scheduled") && !strstr(e.msg, "drivesim"), "over the limit: %d %s", rc, e.msg);
  CHECK(prs_dsim_pending(x.s) == PRS_DSIM_MAX_SCHEDULED, "pending %d", prs_dsim_pending(x.s));
  rc = prs_dsim_inject_at(x.s, t1, 9, PRS_DSIM_EMCY, 0, &e);
  CHECK(rc == PRS_CAN_EINVAL && strstr(e.msg, "node id 9"), "unknown node: %s", e.msg);
  rc = prs_dsim_inject_at(x.s, NAN, 1, PRS_DSIM_EMCY, 0, &e);
  CHECK(rc == PRS_CAN_EINVAL && strstr(e.msg, "not finite"), "NaN time: %s", e.msg);
  prs_dsim_unschedule(x.s);
  CHECK(prs_dsim_pending(x.s) == 0, "pending after unschedule %d", prs_dsim_pending(x.s));
  prs_co_sleep(x.m, 0.030, &e);
  CHECK(count_ev(&x.log, PRS_CO_EV_EMCY, 1) == 0, "an unscheduled fault applied");
  prs_dsim_axis_get(x.s, 0, &a);
  CHECK(a.state != PRS_402_FAULT, "axis 1 in fault after unschedule");
  teardown(&x);
}

int main(void) {
  RUN(test_scheduled_injection);
  RUN(test_drive_watches_the_master);
  RUN(test_interrupted_homing);
  RUN(test_cst_csp_and_event_pdo);
  RUN(test_scan_identity);
  RUN(test_enable_and_every_transition);
  RUN(test_modes);
  RUN(test_homing);
  RUN(test_pdo_streaming);
  RUN(test_streaming_velocity_and_determinism);
  RUN(test_emcy_and_fault_reset);
  RUN(test_real_following_error);
  RUN(test_heartbeat_loss);
  RUN(test_server_aborts_and_nmt);
  RUN(test_quick_stop);
  return CHECK_DONE();
}
