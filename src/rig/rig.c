/* rig.c — the rig's public entry points: configuration (defaults, the
 * option table, validation), open and close, the accessors, the bus-load
 * budget, and the CANopen events that can stop the loop. The rest of the
 * rig is one concern per file: rt_loop.c (the real-time loop), rig_enable.c
 * (enable, PDO mapping, disable, homing), rig_status.c (status, pose,
 * injection, stop), rig_run.c (the run), rig_log.c (its log) and
 * rig_virtual.c (the only file that knows the virtual bus). See
 * rig_internal.h for the ownership rule that keeps them correct. */
#include "rig_internal.h"

#include "prs_busload.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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
  c->host_node = 127;
  c->host_hb_ms = 20;
  c->drive_hb_timeout_ms = 100;
  c->rpdo_timeout_ms = 100;
  c->stop_option = 3;
  c->accept_unprotected = 0;
  c->stop_timeout = 0.5;
  c->max_duration = 600;
}

double prs_rig_iR(const prs_rig_cfg *c) { return 2 * M_PI * c->gear / c->pitch; }

#define F(field, type, lo, hi, unit, doc) {#field, offsetof(prs_rig_cfg, field), unit, doc, type, lo, hi}
const prs_param_info prs_rig_cfg_table[] = {
    F(period, PRS_PT_DOUBLE, 1e-4, 0.1, "s", "SYNC period"),
    F(bitrate, PRS_PT_DOUBLE, 1e4, 1e6, "bit/s", "bus bit rate, for the bus-load check"),
    F(busload_max, PRS_PT_DOUBLE, 0.01, 1, "-", "refused above this fraction of the bit rate"),
    F(gear, PRS_PT_DOUBLE, 1e-3, 1e4, "-", "gearbox ratio (i_R = 2 pi gear / pitch)"),
    F(pitch, PRS_PT_DOUBLE, 1e-4, 10, "m", "belt travel per gearbox output turn"),
    {"kV", offsetof(prs_rig_cfg, ctl.kV), "1/s", "host position-loop gain (CSV, CST)", PRS_PT_DOUBLE, 0, 1e6},
    {"kff", offsetof(prs_rig_cfg, ctl.kff), "-", "velocity feed-forward factor", PRS_PT_DOUBLE, 0, 2},
    F(fe_window, PRS_PT_DOUBLE, 1e-3, 1e4, "rad", "host following-error limit at the motor"),
    F(hb_ms, PRS_PT_U16, 1, 65535, "ms", "heartbeat producer time set on the drives"),
    F(hb_timeout, PRS_PT_DOUBLE, 1e-3, 60, "s", "heartbeat loss after this"),
    F(max_missed, PRS_PT_INT, 1, 1000, "cycles", "consecutive missed TPDOs / underruns / overruns before a stop"),
    F(tpdo_window, PRS_PT_DOUBLE, 0.01, 0.99, "-", "fraction of the period to wait for TPDOs after SYNC"),
    F(sdo_timeout, PRS_PT_DOUBLE, 1e-3, 10, "s", "per SDO request during set-up"),
    F(rt_priority, PRS_PT_INT, 1, 99, "-", "SCHED_FIFO priority of the loop"),
    F(realtime, PRS_PT_BOOL, 0, 1, "", "virtual bus paced by the wall clock instead of lockstep"),
    F(host_node, PRS_PT_INT, 1, 127, "-", "node id of the host's heartbeat, watched by the drives (0x1016)"),
    F(host_hb_ms, PRS_PT_U16, 1, 65535, "ms", "host heartbeat period (own thread, from enable to close)"),
    F(drive_hb_timeout_ms, PRS_PT_U16, 1, 65535, "ms", "consumer time 0x1016 on the drives: they stop this long after the host's last heartbeat"),
    F(rpdo_timeout_ms, PRS_PT_U16, 0, 65535, "ms", "RPDO deadline 0x1400:05 on the drives (0 = not configured)"),
    F(stop_option, PRS_PT_INT, -32768, 3, "-", "0x6007 abort connection option: 0 none, 1 fault, 2 disable voltage, 3 quick stop"),
    F(accept_unprotected, PRS_PT_BOOL, 0, 1, "", "enable although a drive refuses a protection object (a warning instead of an error)"),
    F(stop_timeout, PRS_PT_DOUBLE, 0.01, 10, "s", "time the drives have to confirm a quick stop (statusword)"),
    F(max_duration, PRS_PT_DOUBLE, 1e-3, 1e6, "s", "longest run or move accepted (memory: about 300 bytes per period)"),
    {.name = NULL}};
#undef F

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

const char *prs_rig_stop_kind_name(prs_rig_stop_kind k) {
  static const char *const names[PRS_RIG_STOP_NKINDS] = {
      "", "emcy", "heartbeat", "following_error", "drive_fault", "drive_state", "nmt", "link", "foreign_master",
      "missed_tpdo", "underrun", "overrun", "stroke", "profile", "interrupted", "stop", "range"};
  return k >= 0 && k < PRS_RIG_STOP_NKINDS ? names[k] : "";
}

/* The loop's fault: the first one wins. The message fits fault_msg
 * (1024: one line per reason, the longest is a few hundred bytes). */
void rig_set_fault(prs_rig *r, prs_rig_stop_kind kind, const char *fmt, ...) {
  int expect = FAULT_NONE;
  if (!atomic_compare_exchange_strong(&r->fault, &expect, FAULT_WRITING)) return; /* the first fault wins */
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(r->fault_msg, sizeof r->fault_msg, fmt, ap);
  va_end(ap);
  r->fault_kind = kind;
  atomic_store_explicit(&r->fault, FAULT_SET, memory_order_release);
}

void rig_str_printf(rig_str *b, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  int n = vsnprintf(NULL, 0, fmt, ap);
  va_end(ap);
  if (n < 0) return;
  if (b->n + (size_t)n + 1 > b->cap) {
    size_t cap = (b->n + (size_t)n + 1) * 2;
    char *s = realloc(b->s, cap);
    if (!s) return; /* out of memory: the message stays as it was */
    b->s = s;
    b->cap = cap;
  }
  va_start(ap, fmt);
  vsnprintf(b->s + b->n, b->cap - b->n, fmt, ap);
  va_end(ap);
  b->n += (size_t)n;
}

void rig_stop_msg_set(prs_rig *r, prs_rig_stop_kind kind, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  int n = vsnprintf(NULL, 0, fmt, ap);
  va_end(ap);
  char *s = n >= 0 ? malloc((size_t)n + 1) : NULL;
  if (!s) return;
  va_start(ap, fmt);
  vsnprintf(s, (size_t)n + 1, fmt, ap);
  va_end(ap);
  free(r->stop_msg);
  r->stop_msg = s;
  r->stop_kind = kind;
}

prs_rig_stop_kind prs_rig_stop_kind_get(const prs_rig *r) { return r->stop_kind; }
const char *prs_rig_stop_message(const prs_rig *r) { return r->stop_msg ? r->stop_msg : ""; }
const char *prs_rig_warnings(const prs_rig *r) { return r->warn.s ? r->warn.s : ""; }
unsigned prs_rig_unconfirmed(const prs_rig *r) { return r->unconfirmed; }

int rig_axis_of(const prs_rig *r, int node) {
  for (int i = 0; i < 3; i++)
    if (r->cfg.nodes[i] == node) return i;
  return -1;
}

static void on_event(void *ctx, const prs_co_event *ev) {
  prs_rig *r = ctx;
  int ax = rig_axis_of(r, ev->node);
  switch (ev->type) {
  case PRS_CO_EV_HB_LOST:
    if (ax >= 0 && r->enabled)
      rig_set_fault(r, PRS_RIG_STOP_HEARTBEAT, "heartbeat of node %d (axis %d) lost", ev->node, ax + 1);
    break;
  case PRS_CO_EV_BOOTUP:
    if (ax >= 0 && r->enabled)
      rig_set_fault(r, PRS_RIG_STOP_NMT, "node %d (axis %d) rebooted (boot-up message)", ev->node, ax + 1);
    break;
  case PRS_CO_EV_NMT_STATE:
    /* a drive that leaves operational no longer acts on RPDOs (stopped:
     * nor on SDO): the loop no longer commands it */
    if (ax >= 0 && r->enabled && ev->nmt != PRS_NMT_S_OPERATIONAL)
      rig_set_fault(r, PRS_RIG_STOP_NMT, "node %d (axis %d) left NMT operational: %s", ev->node, ax + 1,
                    prs_nmt_state_name(ev->nmt));
    break;
  case PRS_CO_EV_EMCY:
    if (ax >= 0) {
      r->last_emcy[ax] = ev->emcy;
      atomic_fetch_add(&r->emcy_count[ax], 1);
      if (ev->emcy.code != 0 && r->enabled)
        rig_set_fault(r, PRS_RIG_STOP_EMCY, "EMCY from node %d (axis %d): 0x%04X %s", ev->node, ax + 1, ev->emcy.code,
                  prs_emcy_text(ev->emcy.code));
    }
    break;
  case PRS_CO_EV_FOREIGN:
    /* a frame only this master sends, from another sender: a second master
     * (or a stray node) commands the drives too */
    if (r->enabled)
      rig_set_fault(r, PRS_RIG_STOP_FOREIGN_MASTER,
                    "another sender on the bus uses this master's COB-ID 0x%03X (%s): a second master? (%u frame%s)",
                    (unsigned)ev->cob,
                    ev->cob == PRS_CO_NMT                                ? "NMT"
                    : ev->cob == PRS_CO_SYNC                             ? "SYNC"
                    : prs_cob_function(ev->cob) == PRS_CO_HEARTBEAT      ? "heartbeat"
                    : (ev->cob >= 0x200 && ev->cob < 0x580)              ? "RPDO"
                                                                         : "own",
                    (unsigned)ev->count, ev->count == 1 ? "" : "s");
    break;
  case PRS_CO_EV_UNKNOWN_NODE:
    /* reported (rig:status), not a stop: a node the rig does not drive */
    if (ev->node >= 1 && ev->node <= 127) {
      atomic_fetch_or(&r->unknown[ev->node / 32], 1u << (ev->node % 32));
      r->unknown_cob[ev->node] = (uint16_t)ev->cob;
    }
    break;
  case PRS_CO_EV_BUS_ERROR:
    if ((ev->err_class & PRS_CAN_ERR_BUSOFF) && r->enabled) rig_set_fault(r, PRS_RIG_STOP_LINK, "CAN controller bus-off");
    break;
  default:
    break;
  }
}


/* ---- errors ------------------------------------------------------------ */

/* A CAN error of axis ax as "axis 1 (node 1)<what>: <what failed>", keeping
 * its code and detail. The CAN layer names the node it addressed
 * ("node 1: SDO read ..."); the axis context names it already, so that
 * leading "node N: " (exactly the node of this axis) is not repeated. */
prs_status rig_fail_axis(const prs_rig *r, prs_error *err, int ax, const prs_can_err *ce, const char *what) {
  if (!err) return ce->code ? ce->code : PRS_EIO;
  *err = *ce;
  if (!err->code) err->code = PRS_EIO;
  char lead[16];
  int n = snprintf(lead, sizeof lead, "node %d: ", r->cfg.nodes[ax]);
  if (!strncmp(err->msg, lead, (size_t)n)) memmove(err->msg, err->msg + n, strlen(err->msg + n) + 1);
  return prs_error_wrap(err, "axis %d (node %d)%s: ", ax + 1, r->cfg.nodes[ax], what ? what : "");
}

/* ---- open / close ------------------------------------------------------ */

prs_rig *prs_rig_open(const prs_rig_cfg *c, const prs_model *m, prs_error *err) {
  for (int i = 0; i < 3; i++) {
    if (c->nodes[i] < 1 || c->nodes[i] > 127) {
      prs_fail(err, PRS_EINVAL, "node of axis %d = %d, expected 1..127", i + 1, c->nodes[i]);
      return NULL;
    }
    for (int j = 0; j < i; j++)
      if (c->nodes[i] == c->nodes[j]) {
        prs_fail(err, PRS_EINVAL, "axes %d and %d both use node %d", j + 1, i + 1, c->nodes[i]);
        return NULL;
      }
    if (!(c->units[i].counts_per_rev > 0) || !(c->units[i].rated_torque > 0)) {
      prs_fail(err, PRS_EINVAL, "axis %d: counts_per_rev and rated_torque must be positive", i + 1);
      return NULL;
    }
  }
  if (!(c->period >= 1e-4 && c->period <= 0.1)) {
    prs_fail(err, PRS_EINVAL, "period = %g s, expected 0.1 ms .. 100 ms", c->period);
    return NULL;
  }
  if (!(c->gear > 0 && c->pitch > 0) || !(c->fe_window > 0) || !(c->hb_timeout > 0) || c->max_missed < 1 ||
      !(c->tpdo_window > 0 && c->tpdo_window < 1) || c->ring < 16 || !(c->sdo_timeout > 0)) {
    prs_fail(err, PRS_EINVAL, "gear, pitch, fe_window, hb_timeout, sdo_timeout must be positive, max_missed >= 1, "
                              "0 < tpdo_window < 1, ring >= 16");
    return NULL;
  }
  for (int i = 0; i < 3; i++)
    if (c->host_node == c->nodes[i]) {
      prs_fail(err, PRS_EINVAL, "host_node = %d is also the node of axis %d", c->host_node, i + 1);
      return NULL;
    }
  if (c->host_node < 1 || c->host_node > 127 || c->host_hb_ms < 1 || c->drive_hb_timeout_ms <= c->host_hb_ms) {
    prs_fail(err, PRS_EINVAL,
             "host_node = %d (1..127), host_hb_ms = %d ms must be shorter than drive_hb_timeout_ms = %d ms "
             "(the drives' consumer time; 3 to 5 periods is usual)",
             c->host_node, c->host_hb_ms, c->drive_hb_timeout_ms);
    return NULL;
  }
  if (c->rpdo_timeout_ms && c->rpdo_timeout_ms < 2 * c->period * 1e3) {
    prs_fail(err, PRS_EINVAL, "rpdo_timeout_ms = %d ms is shorter than two periods (%g ms): the drives would time out",
             c->rpdo_timeout_ms, 2 * c->period * 1e3);
    return NULL;
  }
  if (!(c->stop_timeout > 0) || !(c->max_duration > 0)) {
    prs_fail(err, PRS_EINVAL, "stop_timeout and max_duration must be positive");
    return NULL;
  }
  if (prs_controller_params_validate(&c->ctl, err) || prs_limits_validate(&c->limits, err)) return NULL;
  prs_busload_cfg bl = busload_cfg(c);
  char msg[300];
  if (prs_busload_check(&bl, c->busload_max, msg, sizeof msg)) {
    prs_fail(err, PRS_EINVAL, "%s", msg);
    return NULL;
  }

  prs_rig *r = calloc(1, sizeof *r);
  if (!r) {
    prs_fail(err, PRS_ENOMEM, "out of memory");
    return NULL;
  }
  r->cfg = *c;
  r->model = *m;
  r->iR = prs_rig_iR(c);
  r->meas_rng = c->sim.seed ? c->sim.seed : 0x9E3779B97F4A7C15ull;
  /* the home convention (prs_rig.h): drive position 0 is the model's home */
  for (int i = 0; i < 3; i++) {
    r->units[i] = c->units[i];
    r->units[i].offset += r->iR * r->model.s_home;
  }
  if (prs_ring_init(&r->sp, c->ring, sizeof(rig_setpoint)) || prs_ring_init(&r->smp, c->ring, sizeof(prs_rig_sample))) {
    prs_fail(err, PRS_ENOMEM, "out of memory for the rings (%zu samples)", c->ring);
    goto fail;
  }
  if (rig_bus_open(&r->bus, c, &r->model, err)) goto fail;
  r->t = r->bus.t;
  prs_can_err ce;
  if (!(r->co = prs_co_new(r->t, &ce))) {
    if (err) *err = ce;
    prs_error_wrap(err, "CANopen master: ");
    goto fail;
  }
  prs_co_set_event_fn(r->co, on_event, r);
  prs_co_node_declare(r->co, (uint8_t)c->host_node, 1); /* the host's own heartbeat (its own socket) */
  for (int i = 0; i < 3; i++) prs_co_node_declare(r->co, (uint8_t)c->nodes[i], 1);
  prs_co_set_sdo_timing(r->co, c->sdo_timeout, 2);
  for (int i = 0; i < 3; i++) prs_402_drive_init(&r->drv[i], r->co, (uint8_t)c->nodes[i]);
  atomic_init(&r->fault, FAULT_NONE);
  prs_histo_reset(&r->stats.jitter);
  prs_histo_reset(&r->stats.compute);
  if (r->bus.power_on && r->bus.power_on(r->bus.priv, r->co, c, err)) goto fail;
  return r;
fail:
  prs_rig_close(r);
  return NULL;
}

void prs_rig_close(prs_rig *r) {
  if (!r) return;
  if (r->enabled) prs_rig_disable(r, NULL);
  rig_rt_join(r);
  if (r->hb) rig_hb_thread_stop(r->hb);
  if (r->co) prs_co_free(r->co);
  rig_bus_close(&r->bus);
  prs_ring_free(&r->sp);
  prs_ring_free(&r->smp);
  free(r->stop_msg);
  free(r->warn.s);
  free(r);
}

const prs_rig_cfg *prs_rig_config(const prs_rig *r) { return &r->cfg; }
const prs_model *prs_rig_model(const prs_rig *r) { return &r->model; }
prs_dsim *prs_rig_sim(prs_rig *r) { return r->bus.sim; }
prs_co_master *prs_rig_master(prs_rig *r) { return r->co; }
int prs_rig_enabled(const prs_rig *r) { return r->enabled; }
const char *prs_rig_fault(const prs_rig *r) {
  return atomic_load_explicit(&((prs_rig *)r)->fault, memory_order_acquire) == FAULT_SET ? r->fault_msg : "";
}
