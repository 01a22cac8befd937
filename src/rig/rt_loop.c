/* rt_loop.c — THE real-time loop: the one file to audit for real-time
 * safety.
 *
 * Rules this file keeps: it allocates nothing, takes no lock (the main
 * thread and the loop share only the two SPSC rings, the seqlock'd snapshot
 * and atomic flags), never calls Lua, and does not know which transport it
 * runs on: it waits through the transport's wait() (which, on a simulated
 * bus, advances simulated time instead of sleeping) and paces itself as the
 * wiring said (rig_pace). One cycle is six named steps:
 *   wait_for_cycle   the absolute deadline t0 + k T (or idle in lockstep)
 *   read_feedback    SYNC, then the TPDOs it triggers, until the window ends
 *   check_drives     missed TPDOs, a drive's fault / following error / state
 *   take_setpoint    the next setpoint of the run (or hold), stroke check
 *   compute_and_send the host loops (CSV, CST) or the position (CSP), RPDOs
 *   publish_sample   the snapshot, the sample ring, the end of a run
 * Any step that finds a reason to stop records it with rig_set_fault (a
 * kind and a message) and the loop quick-stops all three axes, then keeps
 * reading the drives until each confirms an end state or stop_timeout
 * passes (confirm_stop): a stop is reported done only when it is.
 *
 * Stale feedback is never integrated: an axis whose TPDOs did not come
 * this cycle gets the command it got last (CSV, CST; in CSP the position
 * stream does not use feedback and goes on), until max_missed. */
#define _GNU_SOURCE
#include "rig_internal.h"

#include <errno.h>
#include <math.h>
#include <sched.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>

/* ---- the snapshot (seqlock: one writer, the loop or a stopped rig's main) */

void rig_publish(prs_rig *r, const prs_rig_sample *s) {
  unsigned q = atomic_load_explicit(&r->seq, memory_order_relaxed);
  atomic_store_explicit(&r->seq, q + 1, memory_order_relaxed);
  atomic_thread_fence(memory_order_release);
  r->latest = *s;
  atomic_store_explicit(&r->seq, q + 2, memory_order_release);
}

int rig_snapshot(prs_rig *r, prs_rig_sample *out) {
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

/* ---- time ------------------------------------------------------------- */

static double mono_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static void sleep_until_mono(double t) {
  struct timespec ts = {(time_t)floor(t), (long)((t - floor(t)) * 1e9)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
  }
}

/* The loop's clock: the transport's in lockstep; paced by the wall clock,
 * the monotonic clock mapped onto bus time at the loop's start (on a kernel
 * bus the two are the same clock and the mapping is the identity). */
static double loop_clock(prs_rig *r) {
  if (r->bus.pace == RIG_PACE_WALL) return r->rt_bus0 + (mono_now() - r->rt_wall0);
  return prs_can_now(r->t);
}

/* Until the transport's clock reaches t: frames that arrive meanwhile
 * (heartbeats, EMCY) are handled as they come. On a simulated bus the wait
 * advances the clock; on a kernel bus it sleeps in poll(). */
static int wait_bus(prs_rig *r, double t) {
  prs_can_err ce;
  while (prs_can_now(r->t) < t)
    if (prs_can_wait(r->t, t) && prs_co_process(r->co, &ce) < 0) {
      r->link_down = 1;
      rig_set_fault(r, PRS_RIG_STOP_LINK, "bus: %s", ce.msg);
      return -1;
    }
  return 0;
}

/* Paced by the wall clock: an absolute clock_nanosleep first (precise, the
 * jitter the stats measure), then the transport catches up. */
static int wait_until(prs_rig *r, double deadline) {
  if (r->bus.pace == RIG_PACE_WALL) sleep_until_mono(r->rt_wall0 + (deadline - r->rt_bus0));
  return wait_bus(r, deadline);
}

/* ---- frames ----------------------------------------------------------- */

static void send_rpdo(prs_rig *r, int ax, uint16_t cw, int32_t target) {
  const int64_t v[2] = {cw, target};
  prs_can_frame f;
  prs_can_err ce;
  /* the target was range-checked by its unit conversion, so packing cannot fail */
  if (prs_pdo_pack(&r->rpdo[ax], v, &f, NULL) == 0 && prs_co_send(r->co, &f, &ce) && ce.code != PRS_CAN_EAGAIN)
    r->link_down = 1; /* a full TX queue drops the frame (the transport counts it); anything else is the link */
}

static void send_quick_stop_rpdos(prs_rig *r, const double motor[3], unsigned mask) {
  for (int ax = 0; ax < 3; ax++) {
    if (!(mask & 1u << ax)) continue;
    int32_t tgt = 0;
    if (r->cfg.mode == PRS_RIG_CSP) prs_402_pos_from_si(&r->units[ax], motor[ax], &tgt, NULL);
    send_rpdo(r, ax, PRS_402_CW_QUICK_STOP, tgt);
  }
}

/* The quick stop: in the RPDO (effective at the next SYNC) and at once by
 * SDO on every node together, in case the RPDOs are not being applied.
 * The SDO transfers are not waited for here: confirm_stop follows them. */
static void quick_stop_all(prs_rig *r, const double motor[3]) {
  send_quick_stop_rpdos(r, motor, 7);
  prs_can_err ce;
  if (prs_co_sync(r->co, &ce) && ce.code != PRS_CAN_EAGAIN) r->link_down = 1;
  uint8_t cw[2] = {PRS_402_CW_QUICK_STOP, 0};
  for (int ax = 0; ax < 3; ax++) prs_co_sdo_download_start(r->co, (uint8_t)r->cfg.nodes[ax], 0x6040, 0, cw, 2, NULL);
}

/* An end state of a quick stop: quick stop active, switch on disabled (the
 * ramp is over, option 2), or fault. */
static int stop_end_state(uint16_t sw) {
  prs_402_state s = prs_402_decode(sw);
  return s == PRS_402_QUICK_STOP || s == PRS_402_SWITCH_ON_DISABLED || s == PRS_402_FAULT;
}

/* ---- the cycle -------------------------------------------------------- */

typedef struct {
  double T, t0;  /* period, bus time of cycle 0 */
  long k;        /* cycle index: this cycle is due at t0 + k T */
  double tk, wake;
  uint32_t cnt1[3], cnt2[3]; /* TPDO receive counters last consumed */
  rig_setpoint sp;           /* the setpoint in force */
  double motor[3], vel[3], torque[3];
  uint16_t status[3];
  int fresh[3], have;        /* which axes sent both TPDOs this cycle */
  double t_rx;
  int misses, underruns, overruns;
  int run, in_run;
  double t_run0;
  long idle_ns;
  int32_t last_tgt[3];       /* the command sent last, held while the feedback is stale */
  int have_tgt[3];
  double last_target[3];
  double outside[3];         /* recovering: how far outside the stroke the setpoint is */
} loop_state;

enum { STEP_GO = 0, STEP_SKIP = 1, STEP_STOP = -1 };

static void loop_init(prs_rig *r, loop_state *L) {
  memset(L, 0, sizeof *L);
  L->T = r->cfg.period;
  /* cycle 0 as rig_rt_start announced it (next_cycle), so that an
   * injection made before this thread ran refers to the right time */
  L->t0 = atomic_load(&r->next_cycle);
  r->rt_bus0 = prs_can_now(r->t);
  r->rt_wall0 = mono_now();
  prs_can_frame f;
  for (int ax = 0; ax < 3; ax++) {
    L->cnt1[ax] = prs_co_tpdo_get(r->co, r->slot1[ax], &f);
    L->cnt2[ax] = prs_co_tpdo_get(r->co, r->slot2[ax], &f);
    L->sp.s_cmd[ax] = r->hold_s[ax];
    L->sp.q_cmd[ax] = NAN;
  }
  /* until the first TPDOs arrive, what enable measured by SDO */
  prs_rig_sample first;
  rig_snapshot(r, &first);
  for (int ax = 0; ax < 3; ax++) {
    L->motor[ax] = first.motor[ax];
    L->status[ax] = first.status[ax];
    double sv = first.s_cmd[ax];
    L->outside[ax] = sv < r->cfg.limits.s_min ? r->cfg.limits.s_min - sv : sv > r->cfg.limits.s_max ? sv - r->cfg.limits.s_max : 0;
  }
  L->idle_ns = 50000;
}

static int wait_for_cycle(prs_rig *r, loop_state *L) {
  const prs_rig_cfg *c = &r->cfg;
  L->run = atomic_load_explicit(&r->run_active, memory_order_acquire);
  if (r->bus.pace == RIG_PACE_LOCKSTEP) {
    /* no setpoint, no cycle (simulated time stands still) */
    if (!L->run || prs_ring_count(&r->sp) == 0) {
      if (atomic_load(&r->halt)) return STEP_STOP;
      /* back off while idle (a rig left enabled at the prompt should not
       * wake 10,000 times a second); 50 us again as soon as work comes */
      struct timespec ts = {0, L->idle_ns};
      nanosleep(&ts, NULL);
      if (L->idle_ns < 5000000) L->idle_ns *= 2;
      return STEP_SKIP;
    }
    L->idle_ns = 50000;
  }
  L->tk = L->t0 + L->k * L->T;
  if (wait_until(r, L->tk)) return STEP_STOP;
  L->wake = loop_clock(r);
  if (r->bus.pace == RIG_PACE_WALL && L->wake > L->tk + L->T) { /* overran a whole period: skip to the next slot */
    long skip = (long)floor((L->wake - L->t0) / L->T) + 1 - L->k;
    L->k += skip;
    r->stats.overruns += (uint64_t)skip;
    if (++L->overruns >= c->max_missed) {
      rig_set_fault(r, PRS_RIG_STOP_OVERRUN, "real-time loop missed %d consecutive cycles (woke %.3g ms late)", L->overruns,
                    (L->wake - L->tk) * 1e3);
      return STEP_STOP;
    }
    return STEP_SKIP;
  }
  L->overruns = 0;
  prs_histo_add(&r->stats.jitter, L->wake - L->tk);
  int hk = atomic_load(&r->halt);
  if (hk) {
    rig_set_fault(r, (prs_rig_stop_kind)hk, "%s",
                  hk == PRS_RIG_STOP_INTERRUPTED ? "interrupted (Ctrl-C or a signal)"
                  : hk == PRS_RIG_STOP_PROFILE   ? "the profile failed"
                                                 : "quick stop requested (rig:stop)");
    return STEP_STOP;
  }
  return STEP_GO;
}

static int tpdo_new(prs_rig *r, const loop_state *L, int ax) {
  prs_can_frame f;
  return prs_co_tpdo_get(r->co, r->slot1[ax], &f) != L->cnt1[ax] && prs_co_tpdo_get(r->co, r->slot2[ax], &f) != L->cnt2[ax];
}

static int read_feedback(prs_rig *r, loop_state *L) {
  const prs_rig_cfg *c = &r->cfg;
  prs_can_err ce;
  if (prs_co_sync(r->co, &ce) && ce.code != PRS_CAN_EAGAIN) {
    r->link_down = 1;
    rig_set_fault(r, PRS_RIG_STOP_LINK, "SYNC: %s", ce.msg);
    return STEP_STOP;
  }
  double deadline = L->tk + c->tpdo_window * L->T;
  for (;;) {
    if (prs_co_process(r->co, &ce) < 0) {
      r->link_down = 1;
      rig_set_fault(r, PRS_RIG_STOP_LINK, "bus: %s", ce.msg);
      return STEP_STOP;
    }
    L->have = 0;
    for (int ax = 0; ax < 3; ax++) L->have += tpdo_new(r, L, ax);
    if (L->have == 3 || prs_can_now(r->t) >= deadline) break;
    prs_can_wait(r->t, deadline);
  }
  L->t_rx = NAN;
  for (int ax = 0; ax < 3; ax++) {
    L->fresh[ax] = 0;
    prs_can_frame f1, f2;
    uint32_t n1 = prs_co_tpdo_get(r->co, r->slot1[ax], &f1), n2 = prs_co_tpdo_get(r->co, r->slot2[ax], &f2);
    int64_t v1[2], v2[2]; /* (statusword, position), (velocity, torque) */
    if (n1 == L->cnt1[ax] || n2 == L->cnt2[ax] || prs_pdo_unpack(&r->tpdo1[ax], &f1, v1, NULL) ||
        prs_pdo_unpack(&r->tpdo2[ax], &f2, v2, NULL))
      continue; /* nothing new, or too short: counts as missing */
    L->fresh[ax] = 1;
    L->cnt1[ax] = n1;
    L->cnt2[ax] = n2;
    if (ax == 0) L->t_rx = f1.t;
    L->status[ax] = (uint16_t)v1[0];
    L->motor[ax] = prs_402_pos_to_si(&r->units[ax], (int32_t)v1[1]);
    L->vel[ax] = prs_402_vel_to_si(&r->units[ax], (int32_t)v2[0]);
    L->torque[ax] = prs_402_torque_to_si(&r->units[ax], (int16_t)v2[1]);
  }
  return STEP_GO;
}

static int check_drives(prs_rig *r, loop_state *L) {
  const prs_rig_cfg *c = &r->cfg;
  if (r->t->stats.bus_off) {
    r->link_down = 1;
    rig_set_fault(r, PRS_RIG_STOP_LINK, "CAN controller bus-off");
    return STEP_STOP;
  }
  if (atomic_load_explicit(&r->fault, memory_order_acquire) != FAULT_NONE) return STEP_STOP; /* EMCY, heartbeat */
  if (L->have < 3) {
    r->stats.missed_tpdo++;
    if (++L->misses >= c->max_missed) {
      /* exactly the axes whose TPDOs did not come this cycle */
      char who[96] = "";
      int n = 0;
      for (int ax = 0; ax < 3; ax++)
        if (!L->fresh[ax])
          n += snprintf(who + n, sizeof who - (size_t)n, "%snode %d (axis %d)", n ? ", " : "", c->nodes[ax], ax + 1);
      rig_set_fault(r, PRS_RIG_STOP_MISSED, "no TPDOs from %s for %d consecutive cycles", who, L->misses);
      return STEP_STOP;
    }
  } else {
    L->misses = 0;
  }
  for (int ax = 0; ax < 3; ax++) {
    if (!L->fresh[ax]) continue; /* judge a drive on what it sent this cycle */
    uint16_t sw = L->status[ax];
    prs_402_state ds = prs_402_decode(sw);
    if (ds == PRS_402_FAULT || ds == PRS_402_FAULT_REACTION) {
      rig_set_fault(r, PRS_RIG_STOP_DRIVE_FAULT, "drive %d (axis %d) reports fault (statusword 0x%04X)", c->nodes[ax], ax + 1, sw);
      return STEP_STOP;
    }
    if (c->mode == PRS_RIG_CSP && (sw & 0x2000)) {
      rig_set_fault(r, PRS_RIG_STOP_FOLLOWING_ERROR, "drive %d (axis %d) reports a following error (statusword bit 13)", c->nodes[ax], ax + 1);
      return STEP_STOP;
    }
    if (ds != PRS_402_OPERATION_ENABLED) {
      rig_set_fault(r, PRS_RIG_STOP_DRIVE_STATE, "drive %d (axis %d) left operation enabled: %s (statusword 0x%04X)", c->nodes[ax], ax + 1,
                    prs_402_state_name(ds), sw);
      return STEP_STOP;
    }
  }
  return STEP_GO;
}

static int take_setpoint(prs_rig *r, loop_state *L) {
  const prs_rig_cfg *c = &r->cfg;
  if (L->run) {
    rig_setpoint nsp;
    if (prs_ring_pop(&r->sp, &nsp)) {
      if (!L->in_run) {
        L->in_run = 1;
        L->t_run0 = L->tk;
      }
      L->sp = nsp;
      L->underruns = 0;
    } else {
      r->stats.underruns++;
      if (++L->underruns >= c->max_missed) {
        rig_set_fault(r, PRS_RIG_STOP_UNDERRUN, "setpoints arrived too late %d cycles in a row (the main thread is starved)", L->underruns);
        return STEP_STOP;
      }
      for (int ax = 0; ax < 3; ax++) L->sp.w_ff[ax] = 0; /* hold */
    }
  }
  for (int ax = 0; ax < 3; ax++) {
    double s = L->sp.s_cmd[ax];
    double out = s < c->limits.s_min ? c->limits.s_min - s : s > c->limits.s_max ? s - c->limits.s_max : 0;
    /* recovering: outside the stroke is allowed while it gets no further out */
    if (out > 0 && r->recovering && out <= L->outside[ax] + 1e-9) {
      L->outside[ax] = out;
      continue;
    }
    if (out > 0) {
      rig_set_fault(r, PRS_RIG_STOP_STROKE, "setpoint of axis %d, s = %.4f mm, is outside the stroke [%.4f, %.4f] mm", ax + 1, s * 1e3,
                    c->limits.s_min * 1e3, c->limits.s_max * 1e3);
      return STEP_STOP;
    }
  }
  return STEP_GO;
}

static int compute_and_send(prs_rig *r, loop_state *L, prs_rig_sample *smp) {
  const prs_rig_cfg *c = &r->cfg;
  for (int ax = 0; ax < 3; ax++) {
    double th_cmd = L->sp.s_cmd[ax] * r->iR, e = th_cmd - L->motor[ax];
    if (fabs(e) > c->fe_window) {
      rig_set_fault(r, PRS_RIG_STOP_FOLLOWING_ERROR, "following error on axis %d: %.3f rad at the motor (%.3f mm), window %.3f rad", ax + 1, e,
                    e / r->iR * 1e3, c->fe_window);
      return STEP_STOP;
    }
    int32_t tgt = 0;
    prs_can_err ue;
    int rc = 0;
    if (!L->fresh[ax] && L->have_tgt[ax] && c->mode != PRS_RIG_CSP) {
      /* stale feedback: hold the last command, integrate nothing */
      tgt = L->last_tgt[ax];
      smp->target[ax] = L->last_target[ax];
    } else if (c->mode == PRS_RIG_CSV) {
      double w = prs_ctl_position(&c->ctl, &r->ctl[ax], th_cmd, L->sp.w_ff[ax], L->motor[ax]);
      smp->target[ax] = w;
      rc = prs_402_vel_from_si(&r->units[ax], w, &tgt, &ue);
    } else if (c->mode == PRS_RIG_CSP) {
      smp->target[ax] = th_cmd;
      rc = prs_402_pos_from_si(&r->units[ax], th_cmd, &tgt, &ue);
    } else {
      /* CST: both loops on the host at the SYNC period */
      prs_ctl_position(&c->ctl, &r->ctl[ax], th_cmd, L->sp.w_ff[ax], L->motor[ax]);
      prs_ctl_velocity(&c->ctl, &r->ctl[ax], L->vel[ax], L->T);
      double tau = prs_ctl_torque(&c->ctl, &r->ctl[ax]);
      smp->target[ax] = tau;
      int16_t pm;
      rc = prs_402_torque_from_si(&r->units[ax], tau, &pm, &ue);
      tgt = pm;
    }
    if (rc) {
      rig_set_fault(r, PRS_RIG_STOP_RANGE, "axis %d: %s", ax + 1, ue.msg);
      return STEP_STOP;
    }
    L->last_tgt[ax] = tgt;
    L->last_target[ax] = smp->target[ax];
    L->have_tgt[ax] = 1;
    send_rpdo(r, ax, PRS_402_CW_ENABLE_OPERATION, tgt);
    smp->s_cmd[ax] = L->sp.s_cmd[ax];
    smp->motor_cmd[ax] = th_cmd;
    smp->motor[ax] = L->motor[ax];
    smp->motor_vel[ax] = L->vel[ax];
    smp->torque[ax] = L->torque[ax];
    smp->status[ax] = L->status[ax];
    smp->q_cmd[ax] = L->sp.q_cmd[ax];
  }
  return STEP_GO;
}

static void publish_sample(prs_rig *r, loop_state *L, prs_rig_sample *smp) {
  prs_histo_add(&r->stats.compute, loop_clock(r) - L->wake);
  r->stats.cycles++;
  smp->t = L->in_run ? L->tk - L->t_run0 : 0;
  smp->t_rx = L->in_run ? L->t_rx - L->t_run0 : NAN;
  rig_publish(r, smp);
  r->have_latest = 1;
  if (L->in_run) {
    if (!prs_ring_push(&r->smp, smp)) r->stats.samples_dropped++;
    if (L->sp.flags & SP_LAST) {
      for (int ax = 0; ax < 3; ax++) {
        r->hold_s[ax] = L->sp.s_cmd[ax];
        L->sp.w_ff[ax] = 0;
      }
      L->sp.flags = 0;
      L->in_run = 0;
      /* the next run starts at the next cycle: say when, before saying done */
      atomic_store(&r->next_cycle, L->t0 + (L->k + 1) * L->T);
      atomic_store(&r->run_active, 0);
      atomic_store_explicit(&r->run_done, 1, memory_order_release);
    }
  } else {
    for (int ax = 0; ax < 3; ax++) r->hold_s[ax] = L->sp.s_cmd[ax];
  }
}

/* After the quick stop: every period, SYNC and read the TPDOs; an axis
 * without a TPDO is asked by SDO (0x6041); a node that reports NMT stopped
 * is taken to pre-operational first (a stopped node takes no SDO, and
 * pre-operational acts on no PDO), until every axis shows an end state or
 * stop_timeout passes. Unconfirmed axes keep getting the quick stop. */
static void confirm_stop(prs_rig *r, loop_state *L) {
  const prs_rig_cfg *c = &r->cfg;
  const double T = c->period;
  double end = loop_clock(r) + c->stop_timeout;
  unsigned ok = 0;
  int upload[3] = {0, 0, 0}, nmt_sent[3] = {0, 0, 0};
  uint8_t buf[3][4];
  uint32_t seen[3];
  prs_can_frame f;
  for (int ax = 0; ax < 3; ax++) seen[ax] = prs_co_tpdo_get(r->co, r->slot1[ax], &f);
  for (;;) {
    double t = loop_clock(r), window = t + c->tpdo_window * T;
    prs_can_err ce;
    if (prs_co_sync(r->co, &ce) && ce.code != PRS_CAN_EAGAIN) r->link_down = 1;
    while (prs_can_now(r->t) < window) {
      if (prs_co_process(r->co, &ce) < 0) r->link_down = 1;
      if (r->link_down && r->bus.pace == RIG_PACE_LOCKSTEP) break;
      prs_can_wait(r->t, window);
    }
    prs_co_process(r->co, &ce);
    for (int ax = 0; ax < 3; ax++) {
      if (ok & 1u << ax) continue;
      uint8_t node = (uint8_t)c->nodes[ax];
      uint32_t n1 = prs_co_tpdo_get(r->co, r->slot1[ax], &f);
      int64_t v1[2];
      if (n1 != seen[ax] && prs_pdo_unpack(&r->tpdo1[ax], &f, v1, NULL) == 0) {
        seen[ax] = n1;
        r->stop_sw[ax] = (uint16_t)v1[0];
        if (stop_end_state(r->stop_sw[ax])) {
          ok |= 1u << ax;
          continue;
        }
      }
      if (!nmt_sent[ax] && prs_co_node_state(r->co, node, NULL) == PRS_NMT_S_STOPPED) {
        prs_co_nmt(r->co, node, PRS_NMT_PREOP, NULL);
        nmt_sent[ax] = 1;
      }
      size_t len = 0;
      prs_sdo_state st = prs_co_sdo_poll(r->co, node, &len, NULL);
      if (st == PRS_SDO_BUSY) continue;
      if (st == PRS_SDO_DONE && upload[ax] && len == 2) {
        r->stop_sw[ax] = (uint16_t)(buf[ax][0] | buf[ax][1] << 8);
        if (stop_end_state(r->stop_sw[ax])) {
          ok |= 1u << ax;
          upload[ax] = 0;
          continue;
        }
      }
      /* not there yet: the quick stop again by SDO if the drive is still
       * enabled as last read, then ask again */
      if (upload[ax] && st == PRS_SDO_DONE && prs_402_decode(r->stop_sw[ax]) == PRS_402_OPERATION_ENABLED) {
        uint8_t cw[2] = {PRS_402_CW_QUICK_STOP, 0};
        prs_co_sdo_download_start(r->co, node, 0x6040, 0, cw, 2, NULL);
        upload[ax] = 0;
      } else {
        upload[ax] = prs_co_sdo_upload_start(r->co, node, 0x6041, 0, buf[ax], sizeof buf[ax], NULL) == 0;
      }
    }
    send_quick_stop_rpdos(r, L->motor, 7u & ~ok);
    if (ok == 7 || loop_clock(r) >= end) break;
    wait_until(r, t + T);
    if (r->bus.pace == RIG_PACE_LOCKSTEP && prs_can_now(r->t) < t + T) break; /* the clock cannot move: give up */
  }
  r->confirmed = ok;
  r->unconfirmed = 7u & ~ok;
  /* nothing left pending: the next SDO to a drive works as soon as it answers */
  for (int ax = 0; ax < 3; ax++) prs_co_sdo_cancel(r->co, (uint8_t)c->nodes[ax]);
  for (int ax = 0; ax < 3; ax++) {
    r->unconfirmed_why[ax] = NULL;
    if (ok & 1u << ax) continue;
    int st = prs_co_node_state(r->co, (uint8_t)c->nodes[ax], NULL);
    r->unconfirmed_why[ax] = r->link_down                ? "link down (sending failed)"
                             : st == PRS_NMT_S_STOPPED   ? "node stopped (NMT): it takes no PDO and no SDO"
                             : st == PRS_NMT_S_PREOP     ? "node pre-operational, no answer by SDO"
                                                         : "no answer (no TPDO, no SDO response)";
  }
}

static void *rt_main(void *arg) {
  prs_rig *r = arg;
  sigset_t ss;
  sigemptyset(&ss);
  sigaddset(&ss, SIGINT);
  sigaddset(&ss, SIGTERM);
  sigaddset(&ss, SIGHUP);
  sigaddset(&ss, SIGQUIT);
  pthread_sigmask(SIG_BLOCK, &ss, NULL); /* Ctrl-C and the termination signals are the main thread's */
  loop_state L;
  loop_init(r, &L);
  while (!atomic_load(&r->stop_req)) {
    int rc = wait_for_cycle(r, &L);
    if (rc == STEP_SKIP) continue;
    prs_rig_sample smp = {0};
    if (rc || read_feedback(r, &L) || check_drives(r, &L) || take_setpoint(r, &L) || compute_and_send(r, &L, &smp))
      goto stop;
    publish_sample(r, &L, &smp);
    L.k++;
    if (!L.in_run) atomic_store(&r->next_cycle, L.t0 + L.k * L.T);
  }
  atomic_store(&r->loop_alive, 0);
  return NULL;
stop:
  quick_stop_all(r, L.motor);
  confirm_stop(r, &L);
  {
    prs_rig_sample last;
    if (rig_snapshot(r, &last)) {
      last.flags |= SMP_FAULT;
      rig_publish(r, &last);
    }
  }
  atomic_store(&r->run_active, 0);
  atomic_store_explicit(&r->run_done, 1, memory_order_release);
  atomic_store(&r->loop_alive, 0);
  return NULL;
}

/* ---- start / join (main thread) -------------------------------------- */

prs_status rig_rt_start(prs_rig *r, prs_error *err) {
  r->confirmed = 0;
  atomic_store(&r->next_cycle, prs_can_now(r->t) + r->cfg.period);
  atomic_store(&r->stop_req, 0);
  atomic_store(&r->halt, 0);
  atomic_store(&r->run_active, 0);
  atomic_store(&r->run_done, 0);
  atomic_store(&r->loop_alive, 1);
  pthread_attr_t at;
  pthread_attr_init(&at);
  int fifo = 0;
  if (r->bus.pace == RIG_PACE_WALL) {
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
    int e = pthread_create(&r->th, &at, rt_main, r);
    if (e) {
      pthread_attr_destroy(&at);
      atomic_store(&r->loop_alive, 0);
      return prs_fail(err, e == EAGAIN ? PRS_ENOMEM : PRS_EINVAL, "cannot start the real-time thread: %s", strerror(e));
    }
  }
  pthread_attr_destroy(&at);
  r->stats.rt_fifo = fifo;
  r->th_running = 1;
  return PRS_OK;
}

void rig_rt_join(prs_rig *r) {
  if (!r->th_running) return;
  atomic_store(&r->stop_req, 1);
  pthread_join(r->th, NULL);
  r->th_running = 0;
}
