/* master.c — the CiA 301 master: the engine (process: dispatch, SDO
 * timeouts and retries, heartbeat consumer), NMT, SYNC producer, EMCY
 * history, TPDO slots, PDO remapping, and the watch for a second master
 * (own COB-IDs from another sender) and unknown nodes. The SDO client
 * calls (start, poll, cancel, the blocking read/write with read-back, scan)
 * are sdo_master.c; both share co_master_internal.h.
 *
 * prs_co_process() is the whole engine and is safe for a real-time loop:
 * it drains the transport without blocking, walks fixed arrays, and calls
 * the event callback; all memory was allocated in prs_co_new(). The
 * blocking functions below it are thin loops over process + transport
 * wait, which on the virtual bus advance simulated time instead of
 * sleeping, so timeouts are exercised faster than real time. */
#include "co_master_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

const char *prs_nmt_state_name(int s) {
  switch (s) {
  case PRS_NMT_S_BOOTUP: return "boot-up";
  case PRS_NMT_S_STOPPED: return "stopped";
  case PRS_NMT_S_OPERATIONAL: return "operational";
  case PRS_NMT_S_PREOP: return "pre-operational";
  case PRS_NMT_S_UNKNOWN: return "unknown";
  default: return "invalid";
  }
}

int prs_nmt_command_parse(const char *n) {
  if (!strcmp(n, "start")) return PRS_NMT_START;
  if (!strcmp(n, "stop")) return PRS_NMT_STOP;
  if (!strcmp(n, "preop")) return PRS_NMT_PREOP;
  if (!strcmp(n, "reset")) return PRS_NMT_RESET;
  if (!strcmp(n, "reset_comm")) return PRS_NMT_RESET_COMM;
  return -1;
}

prs_co_master *prs_co_new(prs_can_transport *t, prs_can_err *e) {
  prs_co_master *m = calloc(1, sizeof *m);
  if (!m) {
    prs_can_fail(e, PRS_CAN_ENOMEM, "%s: out of memory for the CANopen master", t->name);
    return NULL;
  }
  m->t = t;
  m->sdo_timeout = 0.1;
  m->sdo_retries = 2;
  for (int i = 0; i < 128; i++) m->node[i].nmt = PRS_NMT_S_UNKNOWN;
  return m;
}

void prs_co_free(prs_co_master *m) { free(m); }
prs_can_transport *prs_co_transport(prs_co_master *m) { return m->t; }
void prs_co_set_event_fn(prs_co_master *m, prs_co_event_fn fn, void *ctx) {
  m->fn = fn;
  m->ctx = ctx;
}
void prs_co_set_sdo_timing(prs_co_master *m, double timeout, int retries) {
  if (timeout > 0 && isfinite(timeout)) m->sdo_timeout = timeout;
  if (retries >= 0) m->sdo_retries = retries;
}
double prs_co_now(prs_co_master *m) { return prs_can_now(m->t); }
void prs_co_get_sdo_timing(const prs_co_master *m, double *timeout, int *retries) {
  *timeout = m->sdo_timeout;
  *retries = m->sdo_retries;
}

int co_node_ok(uint8_t node, prs_can_err *e) {
  if (node < 1 || node > 127) return prs_can_fail(e, PRS_CAN_EINVAL, "node %u: CANopen node ids are 1..127", node);
  return 0;
}

static void emit(prs_co_master *m, prs_co_event *ev) {
  if (m->fn) m->fn(m->ctx, ev);
}

const prs_co_stats *prs_co_get_stats(const prs_co_master *m) { return &m->stats; }

void prs_co_own_cob(prs_co_master *m, uint32_t cob, int own) {
  if (cob & ~PRS_CAN_SFF_MASK) return;
  if (own) m->own[cob >> 3] |= (uint8_t)(1u << (cob & 7));
  else m->own[cob >> 3] &= (uint8_t)~(1u << (cob & 7));
}
int prs_co_is_own_cob(const prs_co_master *m, uint32_t cob) {
  return !(cob & ~PRS_CAN_SFF_MASK) && (m->own[cob >> 3] >> (cob & 7) & 1);
}
void prs_co_node_declare(prs_co_master *m, uint8_t node, int known) {
  if (node >= 1 && node <= 127) {
    m->node[node].known = known != 0;
    if (!known) m->node[node].unknown_reported = 0;
  }
}
int prs_co_node_known(const prs_co_master *m, uint8_t node) { return node >= 1 && node <= 127 && m->node[node].known; }

/* a frame of one of our own COB-IDs that another sender produced */
static void on_foreign(prs_co_master *m, const prs_can_frame *f) {
  uint32_t cob = f->id & PRS_CAN_SFF_MASK;
  uint32_t n = ++m->foreign_n[cob];
  m->stats.foreign++;
  if (n > 1 && f->t - m->foreign_ev[cob] < PRS_CO_FOREIGN_EVERY) return;
  m->foreign_ev[cob] = f->t;
  prs_co_event ev = {0};
  ev.type = PRS_CO_EV_FOREIGN;
  ev.node = (uint8_t)(cob == PRS_CO_NMT || cob == PRS_CO_SYNC ? 0 : prs_cob_node(cob));
  ev.cob = cob;
  ev.count = n;
  ev.t = f->t;
  emit(m, &ev);
}

/* heartbeat / EMCY / SDO answer from a node: report it once if unknown */
static void seen_node(prs_co_master *m, uint8_t id, const prs_can_frame *f) {
  co_node *n = &m->node[id];
  if (n->known) return;
  m->stats.unknown_node++;
  if (n->unknown_reported) return;
  n->unknown_reported = 1;
  prs_co_event ev = {0};
  ev.type = PRS_CO_EV_UNKNOWN_NODE;
  ev.node = id;
  ev.cob = f->id & PRS_CAN_SFF_MASK;
  ev.nmt = n->nmt;
  ev.t = f->t;
  emit(m, &ev);
}

static void on_heartbeat(prs_co_master *m, uint8_t id, const prs_can_frame *f) {
  if (f->len < 1) return;
  co_node *n = &m->node[id];
  uint8_t st = f->data[0] & 0x7F;
  prs_co_event ev = {0};
  ev.node = id;
  ev.nmt = st;
  ev.t = f->t;
  n->hb_last = f->t;
  if (st == PRS_NMT_S_BOOTUP) {
    n->bootups++;
    n->nowed = 0; /* a rebooted server owes nothing */
    n->nmt_stopped = 0;
    ev.type = PRS_CO_EV_BOOTUP;
    emit(m, &ev);
  } else if (st != n->nmt && n->nmt != PRS_NMT_S_UNKNOWN) {
    ev.type = PRS_CO_EV_NMT_STATE;
    n->nmt = st;
    emit(m, &ev);
  }
  n->nmt = st;
  if (n->hb_watched && !n->hb_alive) {
    n->hb_alive = 1;
    ev.type = PRS_CO_EV_HB_BACK;
    emit(m, &ev);
  }
}

static void on_emcy(prs_co_master *m, uint8_t id, const prs_can_frame *f) {
  prs_emcy em;
  if (prs_emcy_decode(f, &em, NULL)) {
    /* a malformed EMCY is still an emergency: keep what is there */
    memset(&em, 0, sizeof em);
    em.code = f->len >= 2 ? (uint16_t)(f->data[0] | f->data[1] << 8) : 0x1000;
    em.reg = f->len >= 3 ? f->data[2] : 0x01;
    em.t = f->t;
  }
  co_node *n = &m->node[id];
  n->emcy[n->emcy_head] = em;
  n->emcy_head = (n->emcy_head + 1) % PRS_CO_EMCY_HISTORY;
  if (n->emcy_n < PRS_CO_EMCY_HISTORY) n->emcy_n++;
  prs_co_event ev = {0};
  ev.type = PRS_CO_EV_EMCY;
  ev.node = id;
  ev.emcy = em;
  ev.t = f->t;
  emit(m, &ev);
}

static void dispatch(prs_co_master *m, const prs_can_frame *f) {
  if (f->id & PRS_CAN_ERR) {
    prs_co_event ev = {0};
    ev.type = PRS_CO_EV_BUS_ERROR;
    ev.err_class = f->id & PRS_CAN_EFF_MASK;
    ev.t = f->t;
    emit(m, &ev);
    return;
  }
  if (f->id & (PRS_CAN_EFF | PRS_CAN_RTR)) return;
  uint32_t id = f->id;
  /* the transport returns only frames of other senders (prs_can.h), so one
   * of our own COB-IDs here was produced by someone else */
  if (prs_co_is_own_cob(m, id)) {
    on_foreign(m, f);
    return;
  }
  for (int i = 0; i < m->nslots; i++)
    if (m->slot[i].cob == id) {
      m->slot[i].f = *f;
      m->slot[i].count++;
      return;
    }
  uint8_t node = (uint8_t)prs_cob_node(id);
  uint32_t fn = prs_cob_function(id);
  if (!node) return;
  if (fn == PRS_CO_HEARTBEAT) {
    seen_node(m, node, f);
    on_heartbeat(m, node, f);
  } else if (fn == PRS_CO_EMCY) {
    seen_node(m, node, f);
    on_emcy(m, node, f);
  } else if (fn == PRS_CO_SDO_TX) {
    co_node *n = &m->node[node];
    /* an answer owed to a request given up on is late, unless it is an
     * earlier try of the transfer in progress (a retry asks the same) */
    int64_t owed = co_sdo_owed_take(m, n, f);
    int busy = n->sdo.state == PRS_SDO_BUSY;
    if (owed >= 0 && (!busy || (uint32_t)owed != n->xfer)) {
      m->stats.sdo_late++;
      if (!busy) seen_node(m, node, f);
      return;
    }
    if (owed >= 0) co_sdo_owe(m, n); /* taken for the try in flight: its own answer is owed now */
    if (!busy) {
      /* nothing in progress: the answer to a transfer that timed out or was
       * cancelled (or to another client) */
      m->stats.sdo_late++;
      seen_node(m, node, f);
      return;
    }
    uint32_t ign = n->sdo.ignored;
    prs_can_frame out;
    if (prs_sdo_client_rx(&n->sdo, f, &out)) prs_can_send(m->t, &out, NULL);
    if (n->sdo.ignored != ign) {
      m->stats.sdo_late++; /* not this transfer's: its deadline stands */
      return;
    }
    if (owed < 0) n->nowed = 0; /* an answer to the request in flight: the server is past every older one */
    n->known = 1;                 /* it answered */
    if (n->sdo.state == PRS_SDO_BUSY) n->sdo_deadline = prs_can_now(m->t) + m->sdo_timeout;
  }
}


static void check_deadlines(prs_co_master *m, double now) {
  for (int id = 1; id < 128; id++) {
    co_node *n = &m->node[id];
    if (n->sdo.state != PRS_SDO_BUSY || now < n->sdo_deadline) continue;
    prs_can_frame ab;
    prs_sdo_abort_frame(&n->sdo, PRS_SDO_AB_TIMEOUT, &ab);
    prs_can_send(m->t, &ab, NULL);
    co_sdo_owe(m, n); /* the server may be busy, not gone: its answer can still come */
    if (n->sdo_tries < m->sdo_retries) {
      /* restart the whole transfer: a segment cannot be safely re-sent */
      prs_sdo_xfer x = n->sdo;
      prs_can_frame req;
      if (x.upload) prs_sdo_upload_begin(&n->sdo, x.node, x.index, x.sub, x.buf, x.cap, &req, NULL);
      else prs_sdo_download_begin(&n->sdo, x.node, x.index, x.sub, x.buf, x.len, &req, NULL);
      n->sdo_tries++;
      n->sdo_deadline = now + m->sdo_timeout;
      m->stats.sdo_retries++;
      prs_can_send(m->t, &req, NULL);
    } else {
      n->sdo.state = PRS_SDO_FAILED;
      m->stats.sdo_timeouts++;
      prs_can_fail(&n->sdo.err, PRS_CAN_ETIMEOUT,
                   "node %d: SDO %s 0x%04X:%02X: no answer within %.0f ms (%d tries); abort 0x%08X (%s) sent — is the node "
                   "on the bus and not stopped?%s",
                   id, n->sdo.upload ? "read" : "write", n->sdo.index, n->sdo.sub, m->sdo_timeout * 1e3, n->sdo_tries + 1,
                   (unsigned)PRS_SDO_AB_TIMEOUT, prs_sdo_abort_text(PRS_SDO_AB_TIMEOUT),
                   n->sdo.upload ? "" : CO_UNCONFIRMED_TEXT);
      if (!n->sdo.upload) {
        n->sdo.err.detail = PRS_CO_SDO_UNCONFIRMED;
        m->stats.sdo_unconfirmed++;
      }
    }
  }
  for (int k = 0; k < m->nwatched; k++) {
    co_node *n = &m->node[m->watched[k]];
    if (n->hb_alive && now - n->hb_last > n->hb_timeout) {
      n->hb_alive = 0;
      prs_co_event ev = {0};
      ev.type = PRS_CO_EV_HB_LOST;
      ev.node = m->watched[k];
      ev.nmt = n->nmt;
      ev.t = now;
      emit(m, &ev);
    }
  }
}

int prs_co_process(prs_co_master *m, prs_can_err *e) {
  int handled = 0;
  prs_can_frame f;
  for (;;) {
    if (handled == PRS_CO_PROCESS_MAX) {
      m->stats.rx_bounded++;
      break;
    }
    int r = prs_can_recv(m->t, &f, e);
    if (r < 0) return r;
    if (r == 0) break;
    dispatch(m, &f);
    handled++;
  }
  double now = prs_can_now(m->t);
  check_deadlines(m, now);
  if (m->hb_period > 0 && now >= m->hb_next) {
    prs_can_frame hb = {0};
    hb.id = prs_cob_heartbeat(m->hb_id);
    hb.len = 1;
    hb.data[0] = PRS_NMT_S_OPERATIONAL;
    prs_co_own_cob(m, hb.id, 1);
    prs_can_send(m->t, &hb, NULL);
    m->hb_next += m->hb_period;
    if (m->hb_next <= now) m->hb_next = now + m->hb_period;
  }
  return handled;
}

/* what the master sends as a producer is its own: the same COB-ID from
 * elsewhere is a second master (SDO requests are not claimed: another
 * client on the node's default channel is a different problem) */
static void claim(prs_co_master *m, uint32_t id) {
  if (id & (PRS_CAN_EFF | PRS_CAN_RTR | PRS_CAN_ERR)) return;
  if (prs_cob_function(id) == PRS_CO_SDO_RX && prs_cob_node(id)) return;
  prs_co_own_cob(m, id, 1);
}

int prs_co_send(prs_co_master *m, const prs_can_frame *f, prs_can_err *e) {
  claim(m, f->id);
  return prs_can_send(m->t, f, e);
}

int prs_co_nmt(prs_co_master *m, uint8_t node, uint8_t cmd, prs_can_err *e) {
  if (node > 127) return prs_can_fail(e, PRS_CAN_EINVAL, "NMT: node %u (0 = all, 1..127)", node);
  if (cmd != PRS_NMT_START && cmd != PRS_NMT_STOP && cmd != PRS_NMT_PREOP && cmd != PRS_NMT_RESET && cmd != PRS_NMT_RESET_COMM)
    return prs_can_fail(e, PRS_CAN_EINVAL, "NMT: command 0x%02X is not one of 01 02 80 81 82", cmd);
  prs_can_frame f = {0};
  f.id = PRS_CO_NMT;
  f.len = 2;
  f.data[0] = cmd;
  f.data[1] = node;
  claim(m, f.id);
  int r = prs_can_send(m->t, &f, e);
  if (r) return r;
  /* stop or reset: the node's SDO server drops what it held and answers
   * nothing while stopped, so no answer is owed any more */
  for (int id = node ? node : 1; id <= (node ? node : 127); id++) {
    co_node *n = &m->node[id];
    if (cmd == PRS_NMT_STOP || cmd == PRS_NMT_RESET || cmd == PRS_NMT_RESET_COMM) n->nowed = 0;
    n->nmt_stopped = cmd == PRS_NMT_STOP;
  }
  return 0;
}

void prs_co_set_sync_overflow(prs_co_master *m, int overflow) {
  m->sync_overflow = overflow >= 2 && overflow <= 240 ? overflow : 0;
  m->sync_counter = 0;
}

int prs_co_sync(prs_co_master *m, prs_can_err *e) {
  prs_can_frame f = {0};
  f.id = PRS_CO_SYNC;
  if (m->sync_overflow) {
    m->sync_counter = m->sync_counter % m->sync_overflow + 1;
    f.len = 1;
    f.data[0] = (uint8_t)m->sync_counter;
  }
  claim(m, f.id);
  return prs_can_send(m->t, &f, e);
}

int prs_co_heartbeat_produce(prs_co_master *m, uint8_t id, double period, prs_can_err *e) {
  if (id < 1 || id > 127) return prs_can_fail(e, PRS_CAN_EINVAL, "heartbeat producer: node id %u (1..127)", id);
  if (!(period >= 0) || period > 65.535)
    return prs_can_fail(e, PRS_CAN_EINVAL, "heartbeat producer: period %g s (0 = off, up to 65.535 s)", period);
  if (m->hb_id && (m->hb_id != id || period == 0)) prs_co_own_cob(m, prs_cob_heartbeat(m->hb_id), 0);
  m->hb_id = id;
  m->hb_period = period;
  m->hb_next = prs_can_now(m->t);
  return 0;
}

int prs_co_heartbeat_watch(prs_co_master *m, uint8_t node, double timeout, prs_can_err *e) {
  if (co_node_ok(node, e)) return PRS_CAN_EINVAL;
  if (!(timeout >= 0) || !isfinite(timeout))
    return prs_can_fail(e, PRS_CAN_EINVAL, "node %u: heartbeat timeout %g s must be >= 0", node, timeout);
  co_node *n = &m->node[node];
  int k = 0;
  while (k < m->nwatched && m->watched[k] != node) k++;
  if (timeout == 0) {
    if (k < m->nwatched) m->watched[k] = m->watched[--m->nwatched];
    n->hb_watched = n->hb_alive = 0;
    return 0;
  }
  if (k == m->nwatched) m->watched[m->nwatched++] = node;
  n->known = 1;
  n->hb_watched = 1;
  n->hb_alive = 1;
  n->hb_timeout = timeout;
  n->hb_last = prs_can_now(m->t);
  return 0;
}

int prs_co_node_state(const prs_co_master *m, uint8_t node, double *last) {
  if (node < 1 || node > 127) return PRS_NMT_S_UNKNOWN;
  if (last) *last = m->node[node].hb_last;
  return m->node[node].nmt;
}
int prs_co_node_alive(const prs_co_master *m, uint8_t node) {
  return node >= 1 && node <= 127 && m->node[node].hb_watched && m->node[node].hb_alive;
}
uint32_t prs_co_bootups(const prs_co_master *m, uint8_t node) { return node <= 127 ? m->node[node].bootups : 0; }

int prs_co_emcy_count(const prs_co_master *m, uint8_t node) { return node >= 1 && node <= 127 ? m->node[node].emcy_n : 0; }
const prs_emcy *prs_co_emcy_get(const prs_co_master *m, uint8_t node, int k) {
  if (node < 1 || node > 127 || k < 0 || k >= m->node[node].emcy_n) return NULL;
  const co_node *n = &m->node[node];
  return &n->emcy[(n->emcy_head - 1 - k + 2 * PRS_CO_EMCY_HISTORY) % PRS_CO_EMCY_HISTORY];
}
void prs_co_emcy_clear(prs_co_master *m, uint8_t node) {
  if (node >= 1 && node <= 127) m->node[node].emcy_n = m->node[node].emcy_head = 0;
}


double prs_co_next_deadline(const prs_co_master *m) {
  double t = m->hb_period > 0 ? m->hb_next : INFINITY;
  for (int k = 0; k < m->nwatched; k++) {
    const co_node *n = &m->node[m->watched[k]];
    if (n->hb_alive && n->hb_last + n->hb_timeout < t) t = n->hb_last + n->hb_timeout;
  }
  for (int id = 1; id < 128; id++)
    if (m->node[id].sdo.state == PRS_SDO_BUSY && m->node[id].sdo_deadline < t) t = m->node[id].sdo_deadline;
  return t;
}

/* Wait for a frame, the caller's deadline or the master's own next deadline
 * (a heartbeat expiring), whichever is first: on the virtual bus that makes
 * the loss of a heartbeat visible at its time, not at the end of a sleep. */
void co_wait_until(prs_co_master *m, double end) {
  double d = prs_co_next_deadline(m);
  /* just past the deadline, so that process() sees it expired */
  if (d + 1e-6 < end) end = d + 1e-6;
  prs_can_wait(m->t, end);
}

void prs_co_set_cancel(prs_co_master *m, int (*cancel)(void *ctx), void *ctx) {
  m->cancel = cancel;
  m->cancel_ctx = ctx;
}

int prs_co_sleep(prs_co_master *m, double dt, prs_can_err *e) {
  double end = prs_can_now(m->t) + (dt > 0 ? dt : 0);
  for (;;) {
    if (prs_co_process(m, e) < 0) return e ? e->code : PRS_CAN_EIO;
    if (m->cancel && m->cancel(m->cancel_ctx)) return prs_can_fail(e, PRS_CAN_EINTR, "%s: interrupted", m->t->name);
    if (prs_can_now(m->t) >= end) return 0;
    co_wait_until(m, end);
  }
}

/* ---- PDO --------------------------------------------------------------- */
static int step(prs_co_master *m, uint8_t node, const char *pdo, const char *what, uint16_t index, uint8_t sub, int size,
                uint32_t v, prs_can_err *e) {
  prs_can_err le;
  if (!prs_co_sdo_write_uint(m, node, index, sub, size, v, &le)) return 0;
  int code = le.code;
  uint32_t ab = le.detail;
  prs_can_fail(e, (prs_can_code)code, "%s remap, step '%s': %s", pdo, what, le.msg);
  if (e) e->detail = ab;
  return code;
}

int prs_co_pdo_configure(prs_co_master *m, uint8_t node, int tx, int num, const prs_pdo_map *map, prs_can_err *e) {
  if (co_node_ok(node, e)) return PRS_CAN_EINVAL;
  if (num < 1 || num > 4) return prs_can_fail(e, PRS_CAN_EINVAL, "node %u: PDO number %d (1..4)", node, num);
  if (prs_pdo_bits(map, e) < 0) return PRS_CAN_EINVAL;
  if (map->n && (map->cob < 0x181 || map->cob > 0x57F))
    return prs_can_fail(e, PRS_CAN_EINVAL, "node %u: PDO COB-ID 0x%03X outside the PDO range 0x181..0x57F", node, (unsigned)map->cob);
  m->node[node].known = 1;
  /* an RPDO is produced by this master alone: the same COB-ID from another
   * sender is a second master (claimed before the remap, so that a stray
   * frame during it is seen too) */
  if (!tx && map->n) prs_co_own_cob(m, map->cob, 1);
  char pdo[16], w[64];
  snprintf(pdo, sizeof pdo, "%cPDO%d", tx ? 'T' : 'R', num);
  uint16_t comm = (uint16_t)((tx ? 0x1800 : 0x1400) + num - 1), mp = (uint16_t)((tx ? 0x1A00 : 0x1600) + num - 1);
  int r;
  if ((r = step(m, node, pdo, "COB-ID invalid (bit 31)", comm, 1, 4, PRS_CO_COB_INVALID | map->cob, e))) return r;
  if (!map->n) return step(m, node, pdo, "mapping count = 0", mp, 0, 1, 0, e);
  if ((r = step(m, node, pdo, "transmission type", comm, 2, 1, map->trans, e))) return r;
  if (tx && map->event_ms && (r = step(m, node, pdo, "event timer", comm, 5, 2, map->event_ms, e))) return r;
  if ((r = step(m, node, pdo, "mapping count = 0", mp, 0, 1, 0, e))) return r;
  for (int i = 0; i < map->n; i++) {
    snprintf(w, sizeof w, "mapping entry %d = 0x%08X", i + 1, (unsigned)prs_pdo_entry_word(&map->e[i]));
    if ((r = step(m, node, pdo, w, mp, (uint8_t)(i + 1), 4, prs_pdo_entry_word(&map->e[i]), e))) return r;
  }
  snprintf(w, sizeof w, "mapping count = %d", map->n);
  if ((r = step(m, node, pdo, w, mp, 0, 1, (uint32_t)map->n, e))) return r;
  return step(m, node, pdo, "COB-ID valid", comm, 1, 4, map->cob, e);
}

int prs_co_tpdo_watch(prs_co_master *m, uint32_t cob, prs_can_err *e) {
  int k = prs_co_tpdo_find(m, cob);
  if (k >= 0) return k;
  if (m->nslots == PRS_CO_TPDO_SLOTS) return -prs_can_fail(e, PRS_CAN_EINVAL, "TPDO %03X: all %d receive slots in use", (unsigned)cob, PRS_CO_TPDO_SLOTS);
  m->slot[m->nslots].cob = cob;
  m->slot[m->nslots].count = 0;
  return m->nslots++;
}

int prs_co_tpdo_find(const prs_co_master *m, uint32_t cob) {
  for (int i = 0; i < m->nslots; i++)
    if (m->slot[i].cob == cob) return i;
  return -1;
}

uint32_t prs_co_tpdo_get(const prs_co_master *m, int slot, prs_can_frame *f) {
  if (slot < 0 || slot >= m->nslots) return 0;
  if (f) *f = m->slot[slot].f;
  return m->slot[slot].count;
}
