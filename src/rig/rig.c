/* rig.c — the rig: configuration, enable/disable/home, the real-time loop,
 * safety stops and the run. See prs_rig.h for the thread model.
 *
 * Ownership of the CANopen master is the one rule that keeps this file
 * correct: the real-time thread owns it from rt_start() to rt_join(), the
 * main thread at every other time. Every main-thread operation that needs
 * SDO (enable, disable, home, status while stopped) stops the loop first or
 * runs before it starts. The loop publishes a snapshot of its latest sample
 * under a seqlock and its faults through an atomic flag plus a message
 * written before the flag is released. */
#define _GNU_SOURCE
#include "prs_rig.h"

#include "prs_busload.h"
#include "prs_ring.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>

#define SP_LAST 1u /* setpoint flag: the last one of the run */
#define SMP_FAULT 1u

typedef struct {
  double s_cmd[3], w_ff[3], q_cmd[3];
  uint32_t flags;
} setpoint;

enum { FAULT_NONE = 0, FAULT_WRITING = 1, FAULT_SET = 2 };

struct prs_rig {
  prs_rig_cfg cfg;
  prs_model model;
  double iR;
  /* bus */
  prs_vbus *vbus; /* owned when virtual */
  prs_can_transport *t;
  prs_can_transport *t_sim;
  prs_dsim *dsim;
  prs_co_master *co;
  prs_402_drive drv[3];
  int slot1[3], slot2[3]; /* TPDO slots (status+position, velocity+torque) */
  prs_pdo_map rpdo[3], tpdo1[3], tpdo2[3]; /* what enable mapped; the loop packs and unpacks with them */
  int enabled;
  char ident[3][80];
  /* the real-time loop */
  pthread_t th;
  int th_running;
  atomic_int stop_req;   /* main asks the loop to end (not a fault) */
  atomic_int halt;       /* quick stop requested (signal-safe) */
  atomic_int fault;      /* FAULT_* */
  char fault_msg[256];
  atomic_int run_active; /* the loop consumes setpoints */
  atomic_int run_done;   /* it consumed the last one */
  atomic_int loop_alive;
  prs_ring sp, smp;
  double hold_s[3];      /* setpoint held when no run is active */
  prs_ctl_state ctl[3];  /* CST host loops */
  prs_rig_stats stats;
  /* seqlock'd snapshot of the latest measurement */
  atomic_uint seq;
  prs_rig_sample latest;
  int have_latest;
  /* last events seen (main thread or loop; read for status) */
  prs_emcy last_emcy[3];
  atomic_int emcy_count[3];
  /* a fault injection for the simulated drives, applied by the loop at run
   * time inj_t (the loop owns the bus, so nobody else may touch the sim) */
  double rt_wall0, rt_bus0; /* realtime pacing of the virtual bus */
  atomic_int inj_pending;
  double inj_t;
  int inj_node, inj_fault;
  uint16_t inj_code;
};

const char *prs_rig_mode_name(prs_rig_mode m) { return m == PRS_RIG_CSP ? "csp" : m == PRS_RIG_CST ? "cst" : "csv"; }

int prs_rig_mode_parse(const char *name, prs_rig_mode *out) {
  if (!strcmp(name, "csv")) *out = PRS_RIG_CSV;
  else if (!strcmp(name, "csp")) *out = PRS_RIG_CSP;
  else if (!strcmp(name, "cst")) *out = PRS_RIG_CST;
  else return -1;
  return 0;
}

void prs_rig_cfg_default(prs_rig_cfg *c) {
  memset(c, 0, sizeof *c);
  snprintf(c->bus, sizeof c->bus, "virtual");
  c->nodes[0] = 1;
  c->nodes[1] = 2;
  c->nodes[2] = 3;
  c->mode = PRS_RIG_CSV;
  c->period = 5e-3;
  c->bitrate = 1e6;
  c->busload_max = 0.7;
  for (int i = 0; i < 3; i++) prs_402_units_default(&c->units[i]);
  c->gear = 14;
  c->pitch = 0.07;
  prs_controller_params_default(&c->ctl);
  prs_limits_default(&c->limits);
  c->fe_window = 3.0;
  c->hb_ms = 20;
  c->hb_timeout = 0.1;
  c->max_missed = 3;
  c->tpdo_window = 0.5;
  c->sdo_timeout = 0.3;
  c->rt_priority = 80;
  c->ring = 65536;
  prs_dsim_config_default(&c->sim);
}

double prs_rig_iR(const prs_rig_cfg *c) { return 2 * M_PI * c->gear / c->pitch; }

/* A CAN error with the rig's context in front, keeping its code. */
static prs_status fail_can(prs_error *err, const char *what, const prs_can_err *ce) {
  if (!err) return ce->code ? ce->code : PRS_EINVAL;
  *err = *ce;
  return prs_error_wrap(err, "%s: ", what);
}

/* ---- bus load ---------------------------------------------------------- */

static int rpdo_bytes(prs_rig_mode m) { return m == PRS_RIG_CST ? 4 : 6; }

static prs_busload_cfg busload_cfg(const prs_rig_cfg *c) {
  prs_busload_cfg b = {.bitrate = c->bitrate, .period = c->period, .sync_bytes = 0};
  for (int i = 0; i < 3; i++) {
    b.bytes[b.nframes++] = rpdo_bytes(c->mode);
    b.bytes[b.nframes++] = 6; /* TPDO1: statusword + position actual */
    b.bytes[b.nframes++] = 6; /* TPDO2: velocity actual + torque actual */
  }
  b.hb_period = c->hb_ms * 1e-3;
  b.hb_nodes = 3;
  return b;
}

double prs_rig_busload(const prs_rig *r) {
  prs_busload_cfg b = busload_cfg(&r->cfg);
  return prs_busload(&b);
}

/* ---- events (called inside prs_co_process on the thread owning the master) */

static void set_fault(prs_rig *r, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void set_fault(prs_rig *r, const char *fmt, ...) {
  int expect = FAULT_NONE;
  if (!atomic_compare_exchange_strong(&r->fault, &expect, FAULT_WRITING)) return; /* the first fault wins */
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(r->fault_msg, sizeof r->fault_msg, fmt, ap);
  va_end(ap);
  atomic_store_explicit(&r->fault, FAULT_SET, memory_order_release);
}

static int axis_of(const prs_rig *r, int node) {
  for (int i = 0; i < 3; i++)
    if (r->cfg.nodes[i] == node) return i;
  return -1;
}

static void on_event(void *ctx, const prs_co_event *ev) {
  prs_rig *r = ctx;
  int ax = axis_of(r, ev->node);
  switch (ev->type) {
  case PRS_CO_EV_HB_LOST:
    if (ax >= 0 && r->enabled) set_fault(r, "heartbeat of node %d (axis %d) lost", ev->node, ax + 1);
    break;
  case PRS_CO_EV_BOOTUP:
    if (ax >= 0 && r->enabled) set_fault(r, "node %d (axis %d) rebooted", ev->node, ax + 1);
    break;
  case PRS_CO_EV_EMCY:
    if (ax >= 0) {
      r->last_emcy[ax] = ev->emcy;
      atomic_fetch_add(&r->emcy_count[ax], 1);
      if (ev->emcy.code != 0 && r->enabled)
        set_fault(r, "EMCY from node %d (axis %d): 0x%04X %s", ev->node, ax + 1, ev->emcy.code,
                  prs_emcy_text(ev->emcy.code));
    }
    break;
  case PRS_CO_EV_BUS_ERROR:
    if ((ev->err_class & PRS_CAN_ERR_BUSOFF) && r->enabled) set_fault(r, "CAN controller bus-off");
    break;
  default:
    break;
  }
}

/* ---- open / close ------------------------------------------------------ */

prs_rig *prs_rig_open(const prs_rig_cfg *c, const prs_model *m, prs_error *err) {
  for (int i = 0; i < 3; i++) {
    if (c->nodes[i] < 1 || c->nodes[i] > 127) {
      prs_fail(err, PRS_EINVAL, "rig: node of axis %d = %d, expected 1..127", i + 1, c->nodes[i]);
      return NULL;
    }
    for (int j = 0; j < i; j++)
      if (c->nodes[i] == c->nodes[j]) {
        prs_fail(err, PRS_EINVAL, "rig: axes %d and %d both use node %d", j + 1, i + 1, c->nodes[i]);
        return NULL;
      }
    if (!(c->units[i].counts_per_rev > 0) || !(c->units[i].rated_torque > 0)) {
      prs_fail(err, PRS_EINVAL, "rig: axis %d: counts_per_rev and rated_torque must be positive", i + 1);
      return NULL;
    }
  }
  if (!(c->period >= 1e-4 && c->period <= 0.1)) {
    prs_fail(err, PRS_EINVAL, "rig: period = %g s, expected 0.1 ms .. 100 ms", c->period);
    return NULL;
  }
  if (!(c->gear > 0 && c->pitch > 0) || !(c->fe_window > 0) || !(c->hb_timeout > 0) || c->max_missed < 1 ||
      !(c->tpdo_window > 0 && c->tpdo_window < 1) || c->ring < 16 || !(c->sdo_timeout > 0)) {
    prs_fail(err, PRS_EINVAL, "rig: gear, pitch, fe_window, hb_timeout, sdo_timeout must be positive, max_missed >= 1, "
                              "0 < tpdo_window < 1, ring >= 16");
    return NULL;
  }
  if (prs_controller_params_validate(&c->ctl, err) || prs_limits_validate(&c->limits, err)) return NULL;
  prs_busload_cfg bl = busload_cfg(c);
  char msg[300];
  if (prs_busload_check(&bl, c->busload_max, msg, sizeof msg)) {
    prs_fail(err, PRS_EINVAL, "rig: %s", msg);
    return NULL;
  }

  prs_rig *r = calloc(1, sizeof *r);
  if (!r) {
    prs_fail(err, PRS_EINVAL, "rig: out of memory");
    return NULL;
  }
  r->cfg = *c;
  r->model = *m;
  r->iR = prs_rig_iR(c);
  if (prs_ring_init(&r->sp, c->ring, sizeof(setpoint)) || prs_ring_init(&r->smp, c->ring, sizeof(prs_rig_sample))) {
    prs_fail(err, PRS_EINVAL, "rig: out of memory for the rings");
    goto fail;
  }
  prs_can_err ce;
  if (!strcmp(c->bus, "virtual")) {
    r->vbus = prs_vbus_new();
    if (!r->vbus || !(r->t = prs_vbus_endpoint(r->vbus, &ce)) || !(r->t_sim = prs_vbus_endpoint(r->vbus, &ce))) {
      prs_fail(err, PRS_EINVAL, "rig: virtual bus: %s", r->vbus ? ce.msg : "out of memory");
      goto fail;
    }
    prs_dsim_config sc = c->sim;
    for (int i = 0; i < 3; i++) sc.nodes[i] = c->nodes[i];
    sc.model = &r->model;
    sc.counts_per_rev = c->units[0].counts_per_rev;
    if (!(r->dsim = prs_dsim_new(&sc, r->t_sim, &ce)) || prs_dsim_attach_vbus(r->dsim, &ce)) {
      fail_can(err, "rig: drive simulator", &ce);
      goto fail;
    }
  } else {
    if (!(r->t = prs_can_open(c->bus, &ce))) {
      fail_can(err, "rig", &ce);
      goto fail;
    }
  }
  if (!(r->co = prs_co_new(r->t, &ce))) {
    fail_can(err, "rig: CANopen master", &ce);
    goto fail;
  }
  prs_co_set_event_fn(r->co, on_event, r);
  prs_co_set_sdo_timing(r->co, c->sdo_timeout, 2);
  for (int i = 0; i < 3; i++) prs_402_drive_init(&r->drv[i], r->co, (uint8_t)c->nodes[i]);
  atomic_init(&r->fault, FAULT_NONE);
  prs_histo_reset(&r->stats.jitter);
  prs_histo_reset(&r->stats.compute);
  return r;
fail:
  prs_rig_close(r);
  return NULL;
}

static void rt_join(prs_rig *r);

void prs_rig_close(prs_rig *r) {
  if (!r) return;
  if (r->enabled) prs_rig_disable(r, NULL);
  rt_join(r);
  if (r->co) prs_co_free(r->co);
  if (r->dsim) prs_dsim_free(r->dsim);
  if (r->t_sim) prs_can_close(r->t_sim);
  if (r->t) prs_can_close(r->t);
  if (r->vbus) prs_vbus_free(r->vbus);
  prs_ring_free(&r->sp);
  prs_ring_free(&r->smp);
  free(r);
}

const prs_rig_cfg *prs_rig_config(const prs_rig *r) { return &r->cfg; }
const prs_model *prs_rig_model(const prs_rig *r) { return &r->model; }
prs_dsim *prs_rig_sim(prs_rig *r) { return r->dsim; }
prs_co_master *prs_rig_master(prs_rig *r) { return r->co; }
int prs_rig_enabled(const prs_rig *r) { return r->enabled; }
const char *prs_rig_fault(const prs_rig *r) {
  return atomic_load_explicit(&((prs_rig *)r)->fault, memory_order_acquire) == FAULT_SET ? r->fault_msg : "";
}

/* ---- the real-time loop ------------------------------------------------ */

static void publish(prs_rig *r, const prs_rig_sample *s) {
  unsigned q = atomic_load_explicit(&r->seq, memory_order_relaxed);
  atomic_store_explicit(&r->seq, q + 1, memory_order_relaxed);
  atomic_thread_fence(memory_order_release);
  r->latest = *s;
  atomic_store_explicit(&r->seq, q + 2, memory_order_release);
}

static int snapshot(prs_rig *r, prs_rig_sample *out) {
  for (int tries = 0; tries < 1000; tries++) {
    unsigned a = atomic_load_explicit(&r->seq, memory_order_acquire);
    if (a & 1) continue;
    prs_rig_sample s = r->latest;
    atomic_thread_fence(memory_order_acquire);
    if (atomic_load_explicit(&r->seq, memory_order_relaxed) == a) {
      *out = s;
      return r->have_latest;
    }
  }
  return 0;
}

static void sleep_until(double t) {
  struct timespec ts = {(time_t)floor(t), (long)((t - floor(t)) * 1e9)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
  }
}

/* Wait on the transport until deadline (the virtual bus advances its clock). */
static double mono_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* The loop's clock: the transport's, except on a virtual bus paced in real
 * time, where it is the wall clock mapped onto bus time. */
static double loop_clock(prs_rig *r) {
  if (r->vbus && r->cfg.realtime) return r->rt_bus0 + (mono_now() - r->rt_wall0);
  return prs_can_now(r->t);
}

static void wait_until(prs_rig *r, double deadline) {
  if (r->vbus) {
    if (r->cfg.realtime) sleep_until(r->rt_wall0 + (deadline - r->rt_bus0));
    prs_vbus_advance_to(r->vbus, deadline);
  } else {
    sleep_until(deadline);
  }
}

static void send_rpdo(prs_rig *r, int ax, uint16_t cw, int32_t target) {
  const int64_t v[2] = {cw, target};
  prs_can_frame f;
  /* the target was range-checked by its unit conversion, so packing cannot fail */
  if (prs_pdo_pack(&r->rpdo[ax], v, &f, NULL) == 0)
    prs_co_send(r->co, &f, NULL); /* a full TX queue drops the frame; the transport counts it */
}

static void quick_stop_all(prs_rig *r, const double motor[3]) {
  for (int ax = 0; ax < 3; ax++) {
    int32_t tgt = 0;
    if (r->cfg.mode == PRS_RIG_CSP) prs_402_pos_from_si(&r->cfg.units[ax], motor[ax], &tgt, NULL);
    send_rpdo(r, ax, PRS_402_CW_QUICK_STOP, tgt);
  }
  prs_co_sync(r->co, NULL); /* synchronous RPDOs take effect at the next SYNC */
  /* and at once by SDO, in case the RPDOs are not being applied */
  uint8_t cw[2] = {PRS_402_CW_QUICK_STOP, 0};
  for (int ax = 0; ax < 3; ax++) {
    prs_co_sdo_download_start(r->co, (uint8_t)r->cfg.nodes[ax], 0x6040, 0, cw, 2, NULL);
    /* one transfer per node: let it complete before the loop ends */
    for (int k = 0; k < 50; k++) {
      prs_co_process(r->co, NULL);
      if (prs_co_sdo_poll(r->co, (uint8_t)r->cfg.nodes[ax], NULL, NULL) != PRS_SDO_BUSY) break;
      if (r->vbus) prs_vbus_advance_to(r->vbus, prs_can_now(r->t) + 1e-3);
      else sleep_until(prs_can_now(r->t) + 1e-3);
    }
  }
}

static void *rt_main(void *arg) {
  prs_rig *r = arg;
  const prs_rig_cfg *c = &r->cfg;
  sigset_t ss;
  sigemptyset(&ss);
  sigaddset(&ss, SIGINT);
  pthread_sigmask(SIG_BLOCK, &ss, NULL); /* Ctrl-C is the main thread's */
  const double T = c->period;
  double t0 = prs_can_now(r->t) + T;
  r->rt_bus0 = prs_can_now(r->t);
  r->rt_wall0 = mono_now();
  uint32_t cnt1[3], cnt2[3];
  prs_can_frame f;
  for (int ax = 0; ax < 3; ax++) {
    cnt1[ax] = prs_co_tpdo_get(r->co, r->slot1[ax], &f);
    cnt2[ax] = prs_co_tpdo_get(r->co, r->slot2[ax], &f);
  }
  setpoint sp;
  memset(&sp, 0, sizeof sp);
  for (int ax = 0; ax < 3; ax++) {
    sp.s_cmd[ax] = r->hold_s[ax];
    sp.q_cmd[ax] = NAN;
  }
  /* until the first TPDOs arrive, what enable measured by SDO */
  double motor[3], vel[3] = {0}, torque[3] = {0};
  uint16_t status[3];
  prs_rig_sample first;
  snapshot(r, &first);
  for (int ax = 0; ax < 3; ax++) {
    motor[ax] = first.motor[ax];
    status[ax] = first.status[ax];
  }
  int misses = 0, underruns = 0, overruns = 0;
  long k = 0, idle_ns = 50000;
  int in_run = 0;
  double t_run0 = 0;
  while (!atomic_load(&r->stop_req)) {
    int run = atomic_load_explicit(&r->run_active, memory_order_acquire);
    if (r->vbus && !c->realtime) {
      /* lockstep: no setpoint, no cycle (simulated time stands still) */
      if (!run || prs_ring_count(&r->sp) == 0) {
        if (atomic_load(&r->halt)) goto stop;
        /* back off while idle (a rig left enabled at the prompt should not
         * wake 10,000 times a second); 50 us again as soon as work comes */
        struct timespec ts = {0, idle_ns};
        nanosleep(&ts, NULL);
        if (idle_ns < 5000000) idle_ns *= 2;
        continue;
      }
      idle_ns = 50000;
    }
    double tk = t0 + k * T;
    wait_until(r, tk);
    double wake = loop_clock(r);
    if ((!r->vbus || c->realtime) && wake > tk + T) { /* overran a whole period: skip to the next slot */
      long skip = (long)floor((wake - t0) / T) + 1 - k;
      k += skip;
      r->stats.overruns += (uint64_t)skip;
      if (++overruns >= c->max_missed) {
        set_fault(r, "real-time loop missed %d consecutive cycles (woke %.3g ms late)", overruns, (wake - tk) * 1e3);
        goto stop;
      }
      continue;
    }
    overruns = 0;
    prs_histo_add(&r->stats.jitter, wake - tk);
    if (atomic_load(&r->halt)) {
      set_fault(r, "quick stop requested (rig:stop, Ctrl-C or a failing profile)");
      goto stop;
    }
    /* SYNC, then the TPDOs it triggers */
    prs_can_err ce;
    if (prs_co_sync(r->co, &ce) && ce.code != PRS_CAN_EAGAIN) {
      set_fault(r, "SYNC: %s", ce.msg);
      goto stop;
    }
    double deadline = tk + c->tpdo_window * T;
    int have = 0;
    for (;;) {
      if (prs_co_process(r->co, &ce) < 0) {
        set_fault(r, "bus: %s", ce.msg);
        goto stop;
      }
      have = 0;
      for (int ax = 0; ax < 3; ax++)
        have += prs_co_tpdo_get(r->co, r->slot1[ax], &f) != cnt1[ax] && prs_co_tpdo_get(r->co, r->slot2[ax], &f) != cnt2[ax];
      if (have == 3 || prs_can_now(r->t) >= deadline) break;
      prs_can_wait(r->t, deadline);
    }
    if (r->t->stats.bus_off) {
      set_fault(r, "CAN controller bus-off");
      goto stop;
    }
    if (atomic_load_explicit(&r->fault, memory_order_acquire) != FAULT_NONE) goto stop; /* EMCY, heartbeat */
    double t_rx = NAN;
    int fresh[3] = {0, 0, 0};
    for (int ax = 0; ax < 3; ax++) {
      prs_can_frame f1, f2;
      uint32_t n1 = prs_co_tpdo_get(r->co, r->slot1[ax], &f1), n2 = prs_co_tpdo_get(r->co, r->slot2[ax], &f2);
      int64_t v1[2], v2[2]; /* (statusword, position), (velocity, torque) */
      if (n1 == cnt1[ax] || n2 == cnt2[ax] || prs_pdo_unpack(&r->tpdo1[ax], &f1, v1, NULL) ||
          prs_pdo_unpack(&r->tpdo2[ax], &f2, v2, NULL))
        continue; /* nothing new, or too short: counts as missing */
      fresh[ax] = 1;
      cnt1[ax] = n1;
      cnt2[ax] = n2;
      if (ax == 0) t_rx = f1.t;
      status[ax] = (uint16_t)v1[0];
      motor[ax] = prs_402_pos_to_si(&c->units[ax], (int32_t)v1[1]);
      vel[ax] = prs_402_vel_to_si(&c->units[ax], (int32_t)v2[0]);
      torque[ax] = prs_402_torque_to_si(&c->units[ax], (int16_t)v2[1]);
    }
    if (have < 3) {
      r->stats.missed_tpdo++;
      if (++misses >= c->max_missed) {
        char who[64] = "";
        int n = 0;
        for (int ax = 0; ax < 3; ax++)
          if (prs_co_tpdo_get(r->co, r->slot1[ax], &f) == cnt1[ax] || prs_co_tpdo_get(r->co, r->slot2[ax], &f) == cnt2[ax])
            n += snprintf(who + n, sizeof who - (size_t)n, "%snode %d (axis %d)", n ? ", " : "", c->nodes[ax], ax + 1);
        set_fault(r, "no TPDOs from %s for %d consecutive cycles", who, misses);
        goto stop;
      }
    } else {
      misses = 0;
    }
    for (int ax = 0; ax < 3; ax++) {
      if (!fresh[ax]) continue; /* judge a drive on what it sent this cycle */
      prs_402_state ds = prs_402_decode(status[ax]);
      if (ds == PRS_402_FAULT || ds == PRS_402_FAULT_REACTION) {
        set_fault(r, "drive %d (axis %d) reports fault (statusword 0x%04X)", c->nodes[ax], ax + 1, status[ax]);
        goto stop;
      }
      if (c->mode == PRS_RIG_CSP && (status[ax] & 0x2000)) {
        set_fault(r, "drive %d (axis %d) reports a following error (statusword bit 13)", c->nodes[ax], ax + 1);
        goto stop;
      }
      if (ds != PRS_402_OPERATION_ENABLED) {
        set_fault(r, "drive %d (axis %d) left operation enabled: %s (statusword 0x%04X)", c->nodes[ax], ax + 1,
                  prs_402_state_name(ds), status[ax]);
        goto stop;
      }
    }
    /* the setpoint of this cycle */
    if (atomic_load_explicit(&r->inj_pending, memory_order_acquire) && r->dsim && in_run && tk - t_run0 >= r->inj_t - 1e-12) {
      prs_dsim_inject(r->dsim, r->inj_node, (prs_dsim_fault)r->inj_fault, r->inj_code, NULL);
      atomic_store(&r->inj_pending, 0);
    }
    if (run) {
      setpoint nsp;
      if (prs_ring_pop(&r->sp, &nsp)) {
        if (!in_run) {
          in_run = 1;
          t_run0 = tk;
        }
        sp = nsp;
        underruns = 0;
      } else {
        r->stats.underruns++;
        if (++underruns >= c->max_missed) {
          set_fault(r, "setpoints arrived too late %d cycles in a row (the main thread is starved)", underruns);
          goto stop;
        }
        for (int ax = 0; ax < 3; ax++) sp.w_ff[ax] = 0; /* hold */
      }
    }
    for (int ax = 0; ax < 3; ax++) {
      if (sp.s_cmd[ax] < c->limits.s_min || sp.s_cmd[ax] > c->limits.s_max) {
        set_fault(r, "setpoint of axis %d, s = %.4f mm, is outside the stroke [%.4f, %.4f] mm", ax + 1,
                  sp.s_cmd[ax] * 1e3, c->limits.s_min * 1e3, c->limits.s_max * 1e3);
        goto stop;
      }
    }
    /* control */
    prs_rig_sample smp = {0};
    for (int ax = 0; ax < 3; ax++) {
      double th_cmd = sp.s_cmd[ax] * r->iR, e = th_cmd - motor[ax];
      if (fabs(e) > c->fe_window) {
        set_fault(r, "following error on axis %d: %.3f rad at the motor (%.3f mm), window %.3f rad", ax + 1, e,
                  e / r->iR * 1e3, c->fe_window);
        goto stop;
      }
      int32_t tgt = 0;
      prs_can_err ue;
      int rc = 0;
      if (c->mode == PRS_RIG_CSV) {
        double w = prs_ctl_position(&c->ctl, &r->ctl[ax], th_cmd, sp.w_ff[ax], motor[ax]);
        smp.target[ax] = w;
        rc = prs_402_vel_from_si(&c->units[ax], w, &tgt, &ue);
      } else if (c->mode == PRS_RIG_CSP) {
        smp.target[ax] = th_cmd;
        rc = prs_402_pos_from_si(&c->units[ax], th_cmd, &tgt, &ue);
      } else {
        /* CST: both loops on the host at the SYNC period */
        prs_ctl_position(&c->ctl, &r->ctl[ax], th_cmd, sp.w_ff[ax], motor[ax]);
        prs_ctl_velocity(&c->ctl, &r->ctl[ax], vel[ax], T);
        double tau = prs_ctl_torque(&c->ctl, &r->ctl[ax]);
        smp.target[ax] = tau;
        int16_t pm;
        rc = prs_402_torque_from_si(&c->units[ax], tau, &pm, &ue);
        tgt = pm;
      }
      if (rc) {
        set_fault(r, "axis %d: %s", ax + 1, ue.msg);
        goto stop;
      }
      send_rpdo(r, ax, PRS_402_CW_ENABLE_OPERATION, tgt);
      smp.s_cmd[ax] = sp.s_cmd[ax];
      smp.motor_cmd[ax] = th_cmd;
      smp.motor[ax] = motor[ax];
      smp.motor_vel[ax] = vel[ax];
      smp.torque[ax] = torque[ax];
      smp.status[ax] = status[ax];
      smp.q_cmd[ax] = sp.q_cmd[ax];
    }
    double done_t = loop_clock(r);
    prs_histo_add(&r->stats.compute, done_t - wake);
    r->stats.cycles++;
    smp.t = in_run ? tk - t_run0 : 0;
    smp.t_rx = in_run ? t_rx - t_run0 : NAN;
    publish(r, &smp);
    r->have_latest = 1;
    if (in_run) {
      if (!prs_ring_push(&r->smp, &smp)) r->stats.samples_dropped++;
      if (sp.flags & SP_LAST) {
        for (int ax = 0; ax < 3; ax++) r->hold_s[ax] = sp.s_cmd[ax];
        sp.flags = 0;
        for (int ax = 0; ax < 3; ax++) sp.w_ff[ax] = 0;
        in_run = 0;
        atomic_store(&r->run_active, 0);
        atomic_store_explicit(&r->run_done, 1, memory_order_release);
      }
    } else {
      for (int ax = 0; ax < 3; ax++) r->hold_s[ax] = sp.s_cmd[ax];
    }
    k++;
  }
  atomic_store(&r->loop_alive, 0);
  return NULL;
stop:
  quick_stop_all(r, motor);
  {
    prs_rig_sample last;
    if (snapshot(r, &last)) {
      last.flags |= SMP_FAULT;
      publish(r, &last);
    }
  }
  atomic_store(&r->run_active, 0);
  atomic_store_explicit(&r->run_done, 1, memory_order_release);
  atomic_store(&r->loop_alive, 0);
  return NULL;
}

static prs_status rt_start(prs_rig *r, prs_error *err) {
  atomic_store(&r->stop_req, 0);
  atomic_store(&r->halt, 0);
  atomic_store(&r->run_active, 0);
  atomic_store(&r->run_done, 0);
  atomic_store(&r->loop_alive, 1);
  pthread_attr_t at;
  pthread_attr_init(&at);
  int fifo = 0;
  if (!r->vbus || r->cfg.realtime) {
    static int warned = 0;
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) r->stats.mem_locked = 1;
    struct sched_param sp = {.sched_priority = r->cfg.rt_priority};
    pthread_attr_setinheritsched(&at, PTHREAD_EXPLICIT_SCHED);
    pthread_attr_setschedpolicy(&at, SCHED_FIFO);
    pthread_attr_setschedparam(&at, &sp);
    if (pthread_create(&r->th, &at, rt_main, r) == 0) {
      fifo = 1;
    } else {
      if (!warned++)
        fprintf(stderr, "prsh rig: SCHED_FIFO not permitted (%s); the loop runs at normal priority%s\n",
                strerror(errno), r->stats.mem_locked ? "" : " and memory is not locked");
    }
  }
  if (!fifo) {
    pthread_attr_destroy(&at);
    pthread_attr_init(&at);
    if (pthread_create(&r->th, &at, rt_main, r)) {
      pthread_attr_destroy(&at);
      atomic_store(&r->loop_alive, 0);
      return prs_fail(err, PRS_EINVAL, "rig: cannot start the real-time thread: %s", strerror(errno));
    }
  }
  pthread_attr_destroy(&at);
  r->stats.rt_fifo = fifo;
  r->th_running = 1;
  return PRS_OK;
}

static void rt_join(prs_rig *r) {
  if (!r->th_running) return;
  atomic_store(&r->stop_req, 1);
  pthread_join(r->th, NULL);
  r->th_running = 0;
}

/* ---- enable / disable -------------------------------------------------- */

static int sdo_u(prs_rig *r, int ax, uint16_t idx, uint8_t sub, int size, uint32_t v, prs_error *err) {
  prs_can_err ce;
  if (prs_co_sdo_write_uint(r->co, (uint8_t)r->cfg.nodes[ax], idx, sub, size, v, &ce)) {
    prs_fail(err, PRS_EINVAL, "rig enable: axis %d: %s", ax + 1, ce.msg);
    return -1;
  }
  return 0;
}

static int32_t counts_of(const prs_rig *r, int ax, double rad) {
  int32_t c = 0;
  prs_402_pos_from_si(&r->cfg.units[ax], rad, &c, NULL);
  return c;
}

prs_status prs_rig_enable(prs_rig *r, prs_error *err) {
  if (r->enabled) return PRS_OK;
  rt_join(r);
  atomic_store(&r->fault, FAULT_NONE);
  r->fault_msg[0] = 0;
  const prs_rig_cfg *c = &r->cfg;
  prs_can_err ce;
  for (int ax = 0; ax < 3; ax++) {
    uint8_t node = (uint8_t)c->nodes[ax];
    prs_co_nmt(r->co, node, PRS_NMT_PREOP, &ce);
  }
  prs_co_sleep(r->co, 0.01, &ce);
  for (int ax = 0; ax < 3; ax++) {
    uint8_t node = (uint8_t)c->nodes[ax];
    /* identity: device name 0x1008 */
    uint8_t name[64] = {0};
    size_t len = 0;
    if (prs_co_sdo_read(r->co, node, 0x1008, 0, name, sizeof name - 1, &len, &ce))
      return prs_fail(err, PRS_EINVAL, "rig enable: axis %d (node %d) does not answer: %s", ax + 1, node, ce.msg);
    snprintf(r->ident[ax], sizeof r->ident[ax], "%.*s", (int)len, (const char *)name);
    /* a fault left over from before: clear it, or refuse */
    prs_402_state s;
    if (prs_402_read_state(&r->drv[ax], &s, &ce)) return prs_fail(err, PRS_EINVAL, "rig enable: axis %d: %s", ax + 1, ce.msg);
    if (s == PRS_402_FAULT && prs_402_fault_reset(&r->drv[ax], &ce))
      return prs_fail(err, PRS_EINVAL, "rig enable: axis %d: %s", ax + 1, ce.msg);
    /* PDOs: RPDO1 controlword + target; TPDO1 statusword + position; TPDO2 velocity + torque */
    prs_pdo_map rp = {.cob = PRS_CO_RPDO(1) + node, .trans = 1, .n = 2};
    rp.e[0] = (prs_pdo_entry){0x6040, 0, 16, 0};
    rp.e[1] = c->mode == PRS_RIG_CSV   ? (prs_pdo_entry){0x60FF, 0, 32, 1}
              : c->mode == PRS_RIG_CSP ? (prs_pdo_entry){0x607A, 0, 32, 1}
                                       : (prs_pdo_entry){0x6071, 0, 16, 1};
    prs_pdo_map t1 = {.cob = PRS_CO_TPDO(1) + node, .trans = 1, .n = 2};
    t1.e[0] = (prs_pdo_entry){0x6041, 0, 16, 0};
    t1.e[1] = (prs_pdo_entry){0x6064, 0, 32, 1};
    prs_pdo_map t2 = {.cob = PRS_CO_TPDO(2) + node, .trans = 1, .n = 2};
    t2.e[0] = (prs_pdo_entry){0x606C, 0, 32, 1};
    t2.e[1] = (prs_pdo_entry){0x6077, 0, 16, 1};
    if (prs_co_pdo_configure(r->co, node, 0, 1, &rp, &ce) || prs_co_pdo_configure(r->co, node, 1, 1, &t1, &ce) ||
        prs_co_pdo_configure(r->co, node, 1, 2, &t2, &ce))
      return prs_fail(err, PRS_EINVAL, "rig enable: axis %d PDO mapping: %s", ax + 1, ce.msg);
    r->rpdo[ax] = rp;
    r->tpdo1[ax] = t1;
    r->tpdo2[ax] = t2;
    r->slot1[ax] = prs_co_tpdo_watch(r->co, t1.cob, &ce);
    r->slot2[ax] = prs_co_tpdo_watch(r->co, t2.cob, &ce);
    if (r->slot1[ax] < 0 || r->slot2[ax] < 0) return prs_fail(err, PRS_EINVAL, "rig enable: %s", ce.msg);
    /* the drive's own limits from the model's: software position limits
     * and following-error window */
    int32_t lo = counts_of(r, ax, c->limits.s_min * r->iR), hi = counts_of(r, ax, c->limits.s_max * r->iR);
    if (lo > hi) {
      int32_t tmp = lo;
      lo = hi;
      hi = tmp;
    }
    double cpr = c->units[ax].counts_per_rev;
    if (sdo_u(r, ax, 0x607D, 1, 4, (uint32_t)lo, err) || sdo_u(r, ax, 0x607D, 2, 4, (uint32_t)hi, err) ||
        sdo_u(r, ax, 0x6065, 0, 4, (uint32_t)ceil(c->fe_window / (2 * M_PI) * cpr), err) ||
        sdo_u(r, ax, 0x1017, 0, 2, c->hb_ms, err))
      return err ? err->code : PRS_EINVAL;
    int mode = c->mode == PRS_RIG_CSV ? PRS_402_CSV : c->mode == PRS_RIG_CSP ? PRS_402_CSP : PRS_402_CST;
    if (prs_402_set_mode(&r->drv[ax], mode, &ce)) return prs_fail(err, PRS_EINVAL, "rig enable: axis %d: %s", ax + 1, ce.msg);
    /* hold where it stands */
    uint32_t pos;
    if (prs_co_sdo_read_uint(r->co, node, 0x6064, 0, 4, &pos, &ce))
      return prs_fail(err, PRS_EINVAL, "rig enable: axis %d: %s", ax + 1, ce.msg);
    double th = prs_402_pos_to_si(&c->units[ax], (int32_t)pos);
    r->hold_s[ax] = th / r->iR;
    if (c->mode == PRS_RIG_CSP && sdo_u(r, ax, 0x607A, 0, 4, pos, err)) return err ? err->code : PRS_EINVAL;
    if (c->mode == PRS_RIG_CSV && sdo_u(r, ax, 0x60FF, 0, 4, 0, err)) return err ? err->code : PRS_EINVAL;
    if (c->mode == PRS_RIG_CST && sdo_u(r, ax, 0x6071, 0, 2, 0, err)) return err ? err->code : PRS_EINVAL;
    prs_ctl_reset(&c->ctl, &r->ctl[ax], 0);
  }
  for (int ax = 0; ax < 3; ax++) {
    prs_co_nmt(r->co, (uint8_t)c->nodes[ax], PRS_NMT_START, &ce);
    prs_co_heartbeat_watch(r->co, (uint8_t)c->nodes[ax], c->hb_timeout, &ce);
  }
  prs_co_sleep(r->co, 0.01, &ce);
  for (int ax = 0; ax < 3; ax++)
    if (prs_402_to(&r->drv[ax], PRS_402_OPERATION_ENABLED, &ce)) {
      for (int j = 0; j <= ax; j++) prs_402_to(&r->drv[j], PRS_402_SWITCH_ON_DISABLED, NULL);
      return prs_fail(err, PRS_EINVAL, "rig enable: axis %d: %s", ax + 1, ce.msg);
    }
  /* the first snapshot, read by SDO, until the loop publishes its own */
  prs_rig_sample first;
  memset(&first, 0, sizeof first);
  for (int ax = 0; ax < 3; ax++) {
    prs_402_state s;
    prs_402_read_state(&r->drv[ax], &s, &ce);
    first.status[ax] = r->drv[ax].statusword;
    first.motor[ax] = first.motor_cmd[ax] = r->hold_s[ax] * r->iR;
    first.s_cmd[ax] = r->hold_s[ax];
    first.q_cmd[ax] = NAN;
  }
  publish(r, &first);
  r->have_latest = 1;
  r->enabled = 1;
  prs_status rc = rt_start(r, err);
  if (rc) {
    r->enabled = 0;
    for (int ax = 0; ax < 3; ax++) prs_402_to(&r->drv[ax], PRS_402_SWITCH_ON_DISABLED, NULL);
  }
  return rc;
}

prs_status prs_rig_disable(prs_rig *r, prs_error *err) {
  rt_join(r);
  prs_can_err ce;
  int bad = 0;
  prs_error first = {0};
  for (int ax = 0; ax < 3; ax++) {
    prs_402_state s = PRS_402_UNKNOWN;
    if (prs_402_read_state(&r->drv[ax], &s, &ce) == 0 && s == PRS_402_OPERATION_ENABLED)
      prs_402_write_cw(&r->drv[ax], PRS_402_CW_QUICK_STOP, &ce);
    if (s != PRS_402_FAULT && prs_402_to(&r->drv[ax], PRS_402_SWITCH_ON_DISABLED, &ce) && !bad) {
      bad = 1;
      first = ce;
      prs_error_wrap(&first, "axis %d: ", ax + 1);
    }
    prs_co_heartbeat_watch(r->co, (uint8_t)r->cfg.nodes[ax], 0, &ce);
  }
  r->enabled = 0;
  if (bad) {
    if (err) *err = first;
    return first.code;
  }
  return PRS_OK;
}

prs_status prs_rig_home(prs_rig *r, const prs_402_homing *h, prs_error *err) {
  int was = r->enabled;
  if (was) {
    rt_join(r);
    r->enabled = 0;
  }
  prs_can_err ce;
  for (int ax = 0; ax < 3; ax++)
    if (prs_402_home(&r->drv[ax], h, &ce)) {
      prs_rig_disable(r, NULL);
      return prs_fail(err, PRS_EINVAL, "rig home: axis %d: %s", ax + 1, ce.msg);
    }
  for (int ax = 0; ax < 3; ax++) prs_402_to(&r->drv[ax], PRS_402_SWITCH_ON_DISABLED, NULL);
  return was ? prs_rig_enable(r, err) : PRS_OK;
}

/* ---- status ------------------------------------------------------------ */

prs_status prs_rig_status(prs_rig *r, prs_rig_axis_status st[3], prs_error *err) {
  memset(st, 0, 3 * sizeof *st);
  prs_rig_sample s;
  int have = 0;
  if (r->th_running && atomic_load(&r->loop_alive)) {
    have = snapshot(r, &s);
  } else {
    rt_join(r);
    prs_can_err ce;
    for (int ax = 0; ax < 3; ax++) {
      uint32_t sw = 0, pos = 0, v = 0, tq = 0;
      uint8_t node = (uint8_t)r->cfg.nodes[ax];
      if (prs_co_sdo_read_uint(r->co, node, 0x6041, 0, 2, &sw, &ce) ||
          prs_co_sdo_read_uint(r->co, node, 0x6064, 0, 4, &pos, &ce) ||
          prs_co_sdo_read_uint(r->co, node, 0x606C, 0, 4, &v, &ce) ||
          prs_co_sdo_read_uint(r->co, node, 0x6077, 0, 2, &tq, &ce))
        return prs_fail(err, PRS_EINVAL, "rig status: axis %d: %s", ax + 1, ce.msg);
      s.status[ax] = (uint16_t)sw;
      s.motor[ax] = prs_402_pos_to_si(&r->cfg.units[ax], (int32_t)pos);
      s.motor_vel[ax] = prs_402_vel_to_si(&r->cfg.units[ax], (int32_t)v);
      s.torque[ax] = prs_402_torque_to_si(&r->cfg.units[ax], (int16_t)tq);
    }
    have = 1;
  }
  if (!have) return prs_fail(err, PRS_EINVAL, "rig status: no measurement yet");
  for (int ax = 0; ax < 3; ax++) {
    st[ax].status = s.status[ax];
    st[ax].state = prs_402_decode(s.status[ax]);
    st[ax].motor = s.motor[ax];
    st[ax].s = s.motor[ax] / r->iR;
    st[ax].motor_vel = s.motor_vel[ax];
    st[ax].torque = s.torque[ax];
    st[ax].emcy_count = atomic_load(&r->emcy_count[ax]);
    st[ax].last_emcy = r->last_emcy[ax];
    /* the master belongs to the loop while it runs */
    st[ax].nmt = r->th_running ? -1 : prs_co_node_state(r->co, (uint8_t)r->cfg.nodes[ax], NULL);
  }
  return PRS_OK;
}

prs_status prs_rig_pose(prs_rig *r, prs_pose *pose, prs_error *err) {
  prs_rig_axis_status st[3];
  prs_status rc = prs_rig_status(r, st, err);
  if (rc) return rc;
  double s[3] = {st[0].s, st[1].s, st[2].s};
  return prs_fk(&r->model, s, NULL, pose, NULL, err);
}

void prs_rig_stats_get(prs_rig *r, prs_rig_stats *st) { *st = r->stats; }

void prs_rig_halt(prs_rig *r) { atomic_store(&r->halt, 1); }

prs_status prs_rig_inject_at(prs_rig *r, double t, int node, int fault, uint16_t code, prs_error *err) {
  if (!r->dsim) return prs_fail(err, PRS_EINVAL, "rig inject: only the simulated drives of a virtual rig take faults");
  if (axis_of(r, node) < 0) return prs_fail(err, PRS_EINVAL, "rig inject: node %d is not one of the rig's", node);
  if (!(t >= 0)) return prs_fail(err, PRS_EINVAL, "rig inject: time %g s must be >= 0", t);
  if (r->th_running && atomic_load(&r->loop_alive)) {
    r->inj_t = t;
    r->inj_node = node;
    r->inj_fault = fault;
    r->inj_code = code;
    atomic_store_explicit(&r->inj_pending, 1, memory_order_release);
    return PRS_OK;
  }
  prs_can_err ce;
  if (prs_dsim_inject(r->dsim, node, (prs_dsim_fault)fault, code, &ce)) return prs_fail(err, PRS_EINVAL, "rig inject: %s", ce.msg);
  return PRS_OK;
}

prs_status prs_rig_stop(prs_rig *r, prs_error *err) {
  if (r->th_running) {
    prs_rig_halt(r);
    while (atomic_load(&r->loop_alive)) {
      struct timespec ts = {0, 200000};
      nanosleep(&ts, NULL);
    }
    rt_join(r);
  } else if (r->enabled) {
    prs_can_err ce;
    for (int ax = 0; ax < 3; ax++) prs_402_write_cw(&r->drv[ax], PRS_402_CW_QUICK_STOP, &ce);
  }
  r->enabled = 0;
  (void)err;
  return PRS_OK;
}

/* ---- the run ----------------------------------------------------------- */

static const char *const axis_cols[] = {"s_cmd", "motor_cmd", "s", "motor", "motor_vel", "torque", "current", "status"};
static const char *const axis_units[] = {"m", "rad", "m", "rad", "rad/s", "N m", "A", "-"};
#define NAXC 8
static const char *const pose_cols[] = {"pz_cmd", "psi_cmd", "theta_cmd", "pz", "psi", "theta", "px", "py", "phi"};
static const char *const pose_units[] = {"m", "rad", "rad", "m", "rad", "rad", "m", "m", "rad"};

static prs_log *new_log(const prs_rig *r, const prs_profile *p) {
  prs_log *lg = prs_log_new();
  if (!lg) return NULL;
  prs_log_add_column(lg, "t", "s");
  prs_log_add_column(lg, "t_rx", "s");
  char name[32];
  for (int c = 0; c < NAXC; c++)
    for (int ax = 0; ax < 3; ax++) {
      snprintf(name, sizeof name, "%s_%d", axis_cols[c], ax + 1);
      prs_log_add_column(lg, name, axis_units[c]);
    }
  for (int c = 0; c < 9; c++) prs_log_add_column(lg, pose_cols[c], pose_units[c]);
  for (int ax = 0; ax < 3; ax++) {
    snprintf(name, sizeof name, "target_%d", ax + 1);
    prs_log_add_column(lg, name, r->cfg.mode == PRS_RIG_CSV ? "rad/s" : r->cfg.mode == PRS_RIG_CSP ? "rad" : "N m");
  }
  char buf[256];
  prs_log_set_meta(lg, "source", r->vbus ? "rig (virtual bus, simulated drives)" : "rig");
  prs_log_set_meta(lg, "bus", r->cfg.bus);
  prs_log_set_meta(lg, "mode", prs_rig_mode_name(r->cfg.mode));
  snprintf(buf, sizeof buf, "%.17g", r->cfg.period);
  prs_log_set_meta(lg, "period", buf);
  snprintf(buf, sizeof buf, "%d,%d,%d", r->cfg.nodes[0], r->cfg.nodes[1], r->cfg.nodes[2]);
  prs_log_set_meta(lg, "nodes", buf);
  snprintf(buf, sizeof buf, "%s | %s | %s", r->ident[0], r->ident[1], r->ident[2]);
  prs_log_set_meta(lg, "drives", buf);
  snprintf(buf, sizeof buf, "kV=%g kff=%g counts_per_rev=%g iR=%.17g rated_torque=%g", r->cfg.ctl.kV, r->cfg.ctl.kff,
           r->cfg.units[0].counts_per_rev, r->iR, r->cfg.units[0].rated_torque);
  prs_log_set_meta(lg, "config", buf);
  prs_profile_describe(p, buf, sizeof buf);
  prs_log_set_meta(lg, "profile", buf);
  prs_log_set_meta(lg, "prsh_version", prs_version());
  return lg;
}

static void append_sample(prs_rig *r, prs_log *lg, const prs_rig_sample *s, prs_pose *guess) {
  double row[2 + NAXC * 3 + 9 + 3];
  int k = 0;
  row[k++] = s->t;
  row[k++] = s->t_rx;
  double sm[3];
  for (int ax = 0; ax < 3; ax++) sm[ax] = s->motor[ax] / r->iR;
  for (int ax = 0; ax < 3; ax++) row[k++] = s->s_cmd[ax];
  for (int ax = 0; ax < 3; ax++) row[k++] = s->motor_cmd[ax];
  for (int ax = 0; ax < 3; ax++) row[k++] = sm[ax];
  for (int ax = 0; ax < 3; ax++) row[k++] = s->motor[ax];
  for (int ax = 0; ax < 3; ax++) row[k++] = s->motor_vel[ax];
  for (int ax = 0; ax < 3; ax++) row[k++] = s->torque[ax];
  for (int ax = 0; ax < 3; ax++) row[k++] = s->torque[ax] / r->cfg.ctl.kT;
  for (int ax = 0; ax < 3; ax++) row[k++] = s->status[ax];
  prs_pose pc = {0}, pm = {0};
  if (isnan(s->q_cmd[0])) {
    if (prs_fk(&r->model, s->s_cmd, guess, &pc, NULL, NULL)) pc.pz = pc.psi = pc.theta = NAN;
  } else {
    pc.pz = s->q_cmd[0];
    pc.psi = s->q_cmd[1];
    pc.theta = s->q_cmd[2];
  }
  if (prs_fk(&r->model, sm, guess, &pm, NULL, NULL)) {
    pm.pz = pm.psi = pm.theta = pm.px = pm.py = pm.phi = NAN;
  } else {
    *guess = pm;
  }
  row[k++] = pc.pz;
  row[k++] = pc.psi;
  row[k++] = pc.theta;
  row[k++] = pm.pz;
  row[k++] = pm.psi;
  row[k++] = pm.theta;
  row[k++] = pm.px;
  row[k++] = pm.py;
  row[k++] = pm.phi;
  for (int ax = 0; ax < 3; ax++) row[k++] = s->target[ax];
  prs_log_append(lg, row);
}

static void stats_meta(prs_rig *r, prs_log *lg) {
  char buf[300];
  prs_rig_stats *st = &r->stats;
  snprintf(buf, sizeof buf,
           "cycles=%llu missed_tpdo=%llu underruns=%llu overruns=%llu samples_dropped=%llu jitter_p50=%.3gus "
           "jitter_p99=%.3gus jitter_max=%.3gus compute_p50=%.3gus compute_max=%.3gus sched_fifo=%d mlock=%d",
           (unsigned long long)st->cycles, (unsigned long long)st->missed_tpdo, (unsigned long long)st->underruns,
           (unsigned long long)st->overruns, (unsigned long long)st->samples_dropped,
           prs_histo_quantile(&st->jitter, 0.5) * 1e6, prs_histo_quantile(&st->jitter, 0.99) * 1e6,
           st->jitter.n ? st->jitter.max * 1e6 : NAN, prs_histo_quantile(&st->compute, 0.5) * 1e6,
           st->compute.n ? st->compute.max * 1e6 : NAN, st->rt_fifo, st->mem_locked);
  prs_log_set_meta(lg, "stats", buf);
}

prs_status prs_rig_run(prs_rig *r, const prs_profile *p, int (*poll)(void *), void *ud, prs_log **out,
                       prs_error *err) {
  *out = NULL;
  if (!r->enabled || !r->th_running || !atomic_load(&r->loop_alive))
    return prs_fail(err, PRS_EINVAL, "the rig is not enabled%s%s", *prs_rig_fault(r) ? " (stopped: " : "",
                    *prs_rig_fault(r) ? prs_rig_fault(r) : "");
  if (*prs_rig_fault(r)) return prs_fail(err, PRS_EINVAL, "stopped by a fault: %s (rig:enable() again)", prs_rig_fault(r));
  /* 1. the virtual move: every pose of the profile against the model's limits */
  prs_violation v[16];
  int nv = prs_check_profile(&r->model, &r->cfg.limits, p, 0, v, 16);
  if (nv < 0) return prs_fail(err, PRS_EINVAL, "refused: the profile cannot be checked (bad arguments)");
  if (nv > 0) {
    /* the first reason in full, then every other kind of limit by name
     * (rig:check lists them all) */
    char kinds[80] = "";
    int n = 0, seen[PRS_LIM_NKINDS] = {0};
    seen[v[0].kind] = 1;
    for (int i = 1; i < (nv < 16 ? nv : 16); i++)
      if (!seen[v[i].kind]++)
        n += snprintf(kinds + n, sizeof kinds - (size_t)n, "%s%s", n ? ", " : "", prs_limit_names[v[i].kind]);
    return prs_fail(err, PRS_EINVAL, "refused, nothing moved (%d reason%s): %.110s%s%s%s", nv, nv == 1 ? "" : "s",
                    v[0].msg, n ? "; also " : "", kinds, n ? " (rig:check lists all)" : "");
  }
  /* 2. it must start where the machine stands */
  const double T = r->cfg.period, dur = prs_profile_duration(p);
  const int ws = prs_profile_space(p) == PRS_WORKSPACE;
  double q[3], s0[3];
  prs_status rc = prs_profile_eval(p, 0, q, err);
  if (rc) return rc;
  if (ws ? prs_ik(&r->model, q[0], q[1], q[2], s0, err) : (memcpy(s0, q, sizeof s0), PRS_OK)) return PRS_EINVAL;
  /* the command must not jump (compared with the setpoint the loop holds),
   * and the machine must be within the following-error window of it */
  prs_rig_sample now;
  if (!snapshot(r, &now)) return prs_fail(err, PRS_EINVAL, "no measurement from the drives yet");
  for (int ax = 0; ax < 3; ax++) {
    double d = s0[ax] - now.s_cmd[ax], dm = s0[ax] * r->iR - now.motor[ax];
    if (fabs(d) > 20e-6)
      return prs_fail(err, PRS_EINVAL,
                      "refused: the profile starts %.3f mm away from the position axis %d holds (s = %.4f mm); "
                      "rig:move_to the start pose first",
                      d * 1e3, ax + 1, now.s_cmd[ax] * 1e3);
    if (fabs(dm) > 0.5 * r->cfg.fe_window)
      return prs_fail(err, PRS_EINVAL,
                      "refused: axis %d is %.3f rad (motor) from the profile's start, more than half the "
                      "following-error window; let it settle or rig:move_to first",
                      ax + 1, dm);
  }
  /* 3. stream and record */
  long nsp = (long)floor(dur / T + 1e-9) + 1;
  prs_log *lg = new_log(r, p);
  if (!lg || prs_log_reserve(lg, (size_t)nsp + 8)) {
    prs_log_free(lg);
    return prs_fail(err, PRS_EINVAL, "out of memory for a log of %ld rows", nsp);
  }
  *out = lg;
  prs_rig_sample junk;
  while (prs_ring_pop(&r->smp, &junk)) {
  }
  atomic_store(&r->run_done, 0);
  long k = 0;
  double s_prev[3];
  memcpy(s_prev, s0, sizeof s_prev);
  prs_pose guess = {0, 0, r->model.pz_home, 0, 0, 0};
  prs_status result = PRS_OK;
  char stop_msg[sizeof err->msg] = "";
  int started = 0;
  for (;;) {
    /* keep the setpoint ring full */
    while (k < nsp && prs_ring_space(&r->sp) > 0) {
      setpoint sp;
      memset(&sp, 0, sizeof sp);
      double t = k * T;
      prs_error pe;
      if (prs_profile_eval(p, t, q, &pe) ||
          (ws && prs_ik(&r->model, q[0], q[1], q[2], sp.s_cmd, &pe))) {
        snprintf(stop_msg, sizeof stop_msg, "profile failed at t = %.4f s: %.180s", t, pe.msg);
        prs_rig_halt(r);
        k = nsp;
        break;
      }
      if (!ws) memcpy(sp.s_cmd, q, sizeof sp.s_cmd);
      for (int ax = 0; ax < 3; ax++) {
        sp.q_cmd[ax] = ws ? q[ax] : NAN;
        sp.w_ff[ax] = k ? r->iR * (sp.s_cmd[ax] - s_prev[ax]) / T : 0;
        s_prev[ax] = sp.s_cmd[ax];
      }
      if (++k == nsp) sp.flags = SP_LAST;
      prs_ring_push(&r->sp, &sp);
    }
    if (!started) {
      atomic_store_explicit(&r->run_active, 1, memory_order_release);
      started = 1;
    }
    prs_rig_sample s;
    int got = 0;
    while (prs_ring_pop(&r->smp, &s)) {
      append_sample(r, lg, &s, &guess);
      got++;
    }
    int alive = atomic_load(&r->loop_alive);
    if (atomic_load_explicit(&r->run_done, memory_order_acquire) || !alive) {
      while (prs_ring_pop(&r->smp, &s)) append_sample(r, lg, &s, &guess);
      break;
    }
    if (poll && poll(ud)) {
      if (!stop_msg[0]) snprintf(stop_msg, sizeof stop_msg, "interrupted");
      prs_rig_halt(r);
    }
    if (!got) {
      struct timespec ts = {0, r->vbus ? 50000 : 1000000};
      nanosleep(&ts, NULL);
    }
  }
  /* drop setpoints never used */
  setpoint sp;
  while (prs_ring_pop(&r->sp, &sp)) {
  }
  stats_meta(r, lg);
  const char *fault = prs_rig_fault(r);
  if (*fault || stop_msg[0]) {
    /* the loop quick-stopped the drives and ended; leave them disabled */
    rt_join(r);
    prs_rig_disable(r, NULL);
    size_t rows = prs_log_rows(lg);
    const double *tc = prs_log_col(lg, 0);
    result = prs_fail(err, PRS_EINVAL, "stopped at t = %.3f s: %s%s%s; quick stop on all axes, the log holds the %zu samples up to the stop",
                      rows ? tc[rows - 1] : 0.0, stop_msg[0] ? stop_msg : fault, stop_msg[0] && *fault ? " / " : "",
                      stop_msg[0] && *fault ? fault : "", rows);
    prs_log_set_meta(lg, "stopped", err ? err->msg : "yes");
  }
  return result;
}

int prs_rig_check(prs_rig *r, const prs_profile *p, prs_violation *v, int max) {
  return prs_check_profile(&r->model, &r->cfg.limits, p, 0, v, max);
}

prs_status prs_rig_move_to(prs_rig *r, const double q1[3], double time, int (*poll)(void *), void *ud, prs_log **out,
                           prs_error *err) {
  *out = NULL;
  if (!(time > 0)) return prs_fail(err, PRS_EINVAL, "rig move_to: time = %g s must be positive", time);
  prs_pose now;
  prs_status rc = prs_rig_pose(r, &now, err);
  if (rc) return rc;
  double q0[3] = {now.pz, now.psi, now.theta}, z[3] = {0, 0, 0};
  prs_profile *p = prs_profile_move(PRS_WORKSPACE, q0, q1, PRS_MOVE_QUINTIC, z, z, z, time, err);
  if (!p) return PRS_EINVAL;
  rc = prs_rig_run(r, p, poll, ud, out, err);
  prs_profile_free(p);
  return rc;
}
