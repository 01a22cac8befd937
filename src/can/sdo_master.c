/* sdo_master.c — the master's SDO client calls: start / poll / cancel of
 * one transfer per node (non-blocking, for loops), the blocking read and
 * write built on prs_co_process + wait, the integer helpers, 0x1003 and the
 * parallel scan.
 *
 * Two rules make a misbehaving device harmless here. No transfer is ever
 * left pending: a failure leaves the client idle, prs_co_sdo_cancel
 * abandons one with the CiA 301 abort, and a blocking call cancels a
 * transfer somebody left behind before it starts its own. And a write that
 * timed out is not called failed when it may have been applied: it is read
 * back, and reported done when the device holds the value written, or
 * "not confirmed" with what the device holds.
 *
 * A late answer is never taken for a later transfer's. Each request given
 * up on (timed out, retried, cancelled) stays on the node's list of owed
 * answers; an answer from the server is first matched to the oldest owed
 * request of the same service and object (CiA 301 numbers no transaction,
 * and a server answers in order), and ignored as late when it belongs to an
 * earlier transfer. An answer to a later request, or one taken by the
 * transfer in progress, proves the server past the older ones: they are
 * forgotten; so is an owed answer after owed_horizon(), and every one when
 * the node boots or is sent NMT stop or reset (its server drops what it
 * held; a stopped node answers nothing).
 *
 * That leaves one ambiguity: a new transfer of the same service and object
 * as an owed request, whose owed answer may never come (the server took our
 * abort, or the request never arrived: a silent node, a link down). Its
 * answer would be taken as the owed one, and an owed answer coming after
 * all would be taken as its. So a blocking call fences first: it reads an
 * object nobody owes (0x1000:00, the device type every device has), and
 * the fence's answer, which a server sends after those of all older
 * requests, clears the list. A fence that is not answered fails the call:
 * no value is better than one that may be an earlier one. The non-blocking
 * calls do not fence (the real-time loop's quick stop must go at once);
 * for them a dropped owed request costs a try, never a wrong answer.
 * The price of a
 * fence is one upload; the price of guessing would be the wrong value
 * (issue 11: a read-back after a timed-out write took the held answer of
 * an earlier read of the object and called it what the device holds). */
#include "co_master_internal.h"

#include <math.h>
#include <string.h>

/* ---- owed answers ------------------------------------------------------- */
/* how long an owed answer is waited for: ten times a transfer's whole time
 * (timeout x tries), at least 1 s, at most 60 s */
static double owed_horizon(const prs_co_master *m) {
  return fmin(60.0, fmax(1.0, 10.0 * m->sdo_timeout * (m->sdo_retries + 1)));
}

void co_sdo_owe(prs_co_master *m, co_node *n) {
  /* a stopped node ignores SDO (CiA 301): nothing will come */
  if (n->nmt_stopped || n->nmt == PRS_NMT_S_STOPPED) return;
  const prs_can_frame *r = &n->sdo.req;
  co_owed o = {0};
  switch (r->data[0] >> 5) { /* the client command specifier */
  case 1: o.kind = CO_OWED_DL_INIT; break;
  case 2: o.kind = CO_OWED_UL_INIT; break;
  case 0: o.kind = CO_OWED_DL_SEG; break;
  case 3: o.kind = CO_OWED_UL_SEG; break;
  default: return; /* an abort is not answered */
  }
  o.toggle = (uint8_t)(r->data[0] >> 4 & 1);
  o.index = n->sdo.index;
  o.sub = n->sdo.sub;
  o.xfer = n->xfer;
  o.expire = prs_can_now(m->t) + owed_horizon(m);
  if (n->nowed == CO_OWED_MAX) memmove(n->owed, n->owed + 1, (size_t)(--n->nowed) * sizeof n->owed[0]);
  n->owed[n->nowed++] = o;
}

static int owed_match(const co_owed *o, const prs_can_frame *f) {
  uint8_t cs = f->data[0];
  uint16_t ix = (uint16_t)(f->data[1] | f->data[2] << 8);
  int mux = ix == o->index && f->data[3] == o->sub;
  int seg = o->kind == CO_OWED_DL_SEG || o->kind == CO_OWED_UL_SEG;
  if (cs == 0x80) return mux || (seg && !f->data[1] && !f->data[2] && !f->data[3]); /* an abort names the object */
  switch (cs >> 5) { /* the server command specifier */
  case 3: return o->kind == CO_OWED_DL_INIT && mux;
  case 2: return o->kind == CO_OWED_UL_INIT && mux;
  case 1: return o->kind == CO_OWED_DL_SEG && (cs >> 4 & 1) == o->toggle;
  case 0: return o->kind == CO_OWED_UL_SEG && (cs >> 4 & 1) == o->toggle;
  default: return 0;
  }
}

int64_t co_sdo_owed_take(prs_co_master *m, co_node *n, const prs_can_frame *f) {
  if (!n->nowed || f->len < 8) return -1;
  double now = prs_can_now(m->t);
  int k = 0;
  for (int i = 0; i < n->nowed; i++)
    if (n->owed[i].expire >= now) n->owed[k++] = n->owed[i];
  n->nowed = k;
  for (int i = 0; i < n->nowed; i++) {
    if (!owed_match(&n->owed[i], f)) continue;
    uint32_t x = n->owed[i].xfer;
    memmove(n->owed, n->owed + i + 1, (size_t)(n->nowed - i - 1) * sizeof n->owed[0]);
    n->nowed -= i + 1;
    return x;
  }
  return -1;
}

/* ---- SDO -------------------------------------------------------------- */
static int sdo_idle(prs_co_master *m, uint8_t node, uint16_t index, uint8_t sub, prs_can_err *e) {
  if (co_node_ok(node, e)) return PRS_CAN_EINVAL;
  if (m->node[node].sdo.state == PRS_SDO_BUSY)
    return prs_can_fail(e, PRS_CAN_ESTATE, "node %u: SDO 0x%04X:%02X: a transfer to 0x%04X:%02X is still in progress", node, index, sub,
                        m->node[node].sdo.index, m->node[node].sdo.sub);
  return 0;
}

/* the first request of a transfer that prs_sdo_*_begin set up: a new
 * transfer number (the owed answers of earlier ones are told apart by it),
 * the tries and the deadline restarted; a failed send leaves the client idle */
static int sdo_send_first(prs_co_master *m, co_node *n, const prs_can_frame *req, prs_can_err *e) {
  n->xfer = ++n->xfer_seq;
  n->sdo_tries = 0;
  n->sdo_deadline = prs_can_now(m->t) + m->sdo_timeout;
  int r = prs_can_send(m->t, req, e);
  if (r) n->sdo.state = PRS_SDO_IDLE;
  return r;
}

int prs_co_sdo_upload_start(prs_co_master *m, uint8_t node, uint16_t index, uint8_t sub, uint8_t *buf, size_t cap,
                            prs_can_err *e) {
  if (sdo_idle(m, node, index, sub, e)) return e ? e->code : PRS_CAN_EINVAL;
  co_node *n = &m->node[node];
  prs_can_frame req;
  if (prs_sdo_upload_begin(&n->sdo, node, index, sub, buf, cap, &req, e)) return PRS_CAN_EINVAL;
  return sdo_send_first(m, n, &req, e);
}

int prs_co_sdo_download_start(prs_co_master *m, uint8_t node, uint16_t index, uint8_t sub, const uint8_t *data,
                              size_t len, prs_can_err *e) {
  if (sdo_idle(m, node, index, sub, e)) return e ? e->code : PRS_CAN_EINVAL;
  co_node *n = &m->node[node];
  prs_can_frame req;
  if (prs_sdo_download_begin(&n->sdo, node, index, sub, data, len, &req, e)) return PRS_CAN_EINVAL;
  return sdo_send_first(m, n, &req, e);
}

prs_sdo_state prs_co_sdo_poll(prs_co_master *m, uint8_t node, size_t *len, prs_can_err *e) {
  if (node < 1 || node > 127) {
    prs_can_fail(e, PRS_CAN_EINVAL, "node %u: CANopen node ids are 1..127", node);
    return PRS_SDO_FAILED;
  }
  co_node *n = &m->node[node];
  prs_sdo_state s = n->sdo.state;
  if (s == PRS_SDO_DONE) {
    if (len) *len = n->sdo.len;
    n->sdo.state = PRS_SDO_IDLE;
  } else if (s == PRS_SDO_FAILED) {
    if (e) *e = n->sdo.err;
    n->sdo.state = PRS_SDO_IDLE;
  }
  return s;
}

int prs_co_sdo_cancel(prs_co_master *m, uint8_t node) {
  if (node < 1 || node > 127) return 0;
  co_node *n = &m->node[node];
  int busy = n->sdo.state == PRS_SDO_BUSY;
  if (busy) {
    prs_can_frame ab;
    prs_sdo_abort_frame(&n->sdo, PRS_SDO_AB_GENERAL, &ab);
    prs_can_send(m->t, &ab, NULL); /* best effort: the link may be down */
    co_sdo_owe(m, n);              /* a server that did not take the abort still answers */
    m->stats.sdo_cancelled++;
  }
  n->sdo.state = PRS_SDO_IDLE;
  return busy;
}

static int sdo_finish(prs_co_master *m, uint8_t node, size_t *len, prs_can_err *e) {
  co_node *n = &m->node[node];
  for (;;) {
    int r = prs_co_process(m, e);
    if (r < 0) {
      /* the link failed under the transfer: nothing can be sent, leave the
       * client idle so that the next call starts afresh */
      if (n->sdo.state == PRS_SDO_BUSY) co_sdo_owe(m, n);
      n->sdo.state = PRS_SDO_IDLE;
      return e ? e->code : PRS_CAN_EIO;
    }
    prs_sdo_state s = prs_co_sdo_poll(m, node, len, e);
    if (s == PRS_SDO_DONE) return 0;
    if (s == PRS_SDO_FAILED) return e ? e->code : PRS_CAN_EIO;
    if (s != PRS_SDO_BUSY) return prs_can_fail(e, PRS_CAN_ESTATE, "node %u: SDO transfer vanished", node);
    co_wait_until(m, n->sdo_deadline);
  }
}

static int owes(const co_node *n, uint8_t kind, uint16_t index, uint8_t sub) {
  for (int i = 0; i < n->nowed; i++)
    if (n->owed[i].kind == kind && n->owed[i].index == index && n->owed[i].sub == sub) return 1;
  return 0;
}

/* Before a transfer of (kind, index, sub) that the node owes an answer of:
 * uploads of an object it owes none of, until nothing of (kind, index,
 * sub) is owed. An answer to the fence comes after every older one and
 * clears the list (master.c); an answer that is a late one of an earlier
 * fence still proves the server past everything before it. Any object
 * will do, present or not: an abort answers too. There are more of them
 * than the list holds, so one is always free. */
static const struct { uint16_t index; uint8_t sub; } fence_obj[] = {
    {0x1000, 0}, {0x1001, 0}, {0x1018, 1}, {0x1018, 0}, {0x1018, 2}, {0x1018, 3}, {0x1018, 4}, {0x1000, 1}, {0x1000, 2},
    {0x1000, 3}, {0x1000, 4}, {0x1000, 5}, {0x1000, 6}, {0x1000, 7}, {0x1000, 8}, {0x1000, 9}, {0x1000, 10}};
_Static_assert(sizeof fence_obj / sizeof fence_obj[0] > CO_OWED_MAX, "a fence object is always free");

static int fence(prs_co_master *m, uint8_t node, uint8_t kind, uint16_t index, uint8_t sub, prs_can_err *e) {
  co_node *n = &m->node[node];
  if (!owes(n, kind, index, sub)) return 0;
  size_t k = 0;
  while (owes(n, CO_OWED_UL_INIT, fence_obj[k].index, fence_obj[k].sub)) k++;
  int owed = n->nowed;
  uint8_t b[8];
  prs_can_err fe;
  m->stats.sdo_fences++;
  int r = prs_co_sdo_upload_start(m, node, fence_obj[k].index, fence_obj[k].sub, b, sizeof b, &fe);
  while (!r && owes(n, kind, index, sub)) {
    if (prs_co_process(m, &fe) < 0) {
      r = fe.code;
      break;
    }
    prs_sdo_state s = prs_co_sdo_poll(m, node, NULL, &fe);
    if (s == PRS_SDO_DONE || (s == PRS_SDO_FAILED && fe.code == PRS_CAN_EABORT)) break; /* its own answer */
    if (s == PRS_SDO_FAILED) r = fe.code;
    else co_wait_until(m, n->sdo_deadline);
  }
  prs_co_sdo_cancel(m, node); /* still waiting for its own answer: not needed any more */
  if (!r || !owes(n, kind, index, sub)) return 0;
  prs_can_fail(e, r, "node %u: SDO %s 0x%04X:%02X: not sent: the node has not answered %d earlier request%s (of this object too), "
               "and a fence read of 0x%04X:%02X to tell their late answers from this one's failed: %s", node,
               kind == CO_OWED_UL_INIT ? "read" : "write", index, sub, owed, owed == 1 ? "" : "s", fence_obj[k].index,
               fence_obj[k].sub, r == PRS_CAN_ETIMEOUT ? "no answer" : fe.msg);
  return r;
}

int prs_co_sdo_read(prs_co_master *m, uint8_t node, uint16_t index, uint8_t sub, uint8_t *buf, size_t cap,
                    size_t *len, prs_can_err *e) {
  if (co_node_ok(node, e)) return PRS_CAN_EINVAL;
  prs_co_sdo_cancel(m, node); /* a transfer left in progress by a non-blocking caller */
  int r = fence(m, node, CO_OWED_UL_INIT, index, sub, e);
  if (r) return r;
  r = prs_co_sdo_upload_start(m, node, index, sub, buf, cap, e);
  return r ? r : sdo_finish(m, node, len, e);
}

static void hexbytes(char *out, size_t cap, const uint8_t *b, size_t n) {
  size_t k = 0;
  out[0] = 0;
  if (n >= 1 && n <= 4) { /* an integer, as the user wrote it */
    uint32_t v = 0;
    for (size_t i = n; i-- > 0;) v = v << 8 | b[i];
    snprintf(out, cap, "0x%0*X", (int)(2 * n), (unsigned)v);
    return;
  }
  for (size_t i = 0; i < n && k + 4 < cap; i++) k += (size_t)snprintf(out + k, cap - k, "%s%02X", i ? " " : "", b[i]);
  if (n > 0 && k + 4 >= cap) snprintf(out + k, cap - k, "...");
}

/* the read-back holds what was written: the same bytes, or for integers of
 * up to 4 bytes the same value (a server may answer a u8 with 4 bytes) */
static int same_value(const uint8_t *a, size_t na, const uint8_t *b, size_t nb) {
  if (na == nb) return !memcmp(a, b, na);
  if (na > 4 || nb > 4 || !na || !nb) return 0;
  uint32_t x = 0, y = 0;
  for (size_t i = na; i-- > 0;) x = x << 8 | a[i];
  for (size_t i = nb; i-- > 0;) y = y << 8 | b[i];
  return x == y;
}

int prs_co_sdo_write(prs_co_master *m, uint8_t node, uint16_t index, uint8_t sub, const uint8_t *data, size_t len,
                     prs_can_err *e) {
  if (co_node_ok(node, e)) return PRS_CAN_EINVAL;
  prs_co_sdo_cancel(m, node);
  prs_can_err le;
  int r = fence(m, node, CO_OWED_DL_INIT, index, sub, e);
  if (r) return r;
  r = prs_co_sdo_download_start(m, node, index, sub, data, len, e);
  if (r) return r;
  r = sdo_finish(m, node, NULL, &le);
  if (!r) return 0;
  if (!(r == PRS_CAN_ETIMEOUT && le.detail == PRS_CO_SDO_UNCONFIRMED)) {
    if (e) *e = le;
    return r;
  }
  /* The request may have arrived and only its answer been lost (a device
   * busy past timeout x tries answers late): what does the device hold? */
  char got[64], want[64];
  hexbytes(want, sizeof want, data, len);
  if (len > 256) {
    prs_can_fail(e, PRS_CAN_ETIMEOUT, "%s (%zu bytes: not read back)", le.msg, len);
    if (e) e->detail = PRS_CO_SDO_UNCONFIRMED;
    return PRS_CAN_ETIMEOUT;
  }
  uint8_t back[256];
  size_t blen = 0;
  prs_can_err re;
  if (prs_co_sdo_read(m, node, index, sub, back, sizeof back, &blen, &re)) {
    /* keep the read-back's own reason short: the write's message leads */
    const char *why = re.code == PRS_CAN_ETIMEOUT ? "no answer either"
                      : re.code == PRS_CAN_EABORT ? prs_sdo_abort_text(re.detail) : prs_status_name(re.code);
    prs_can_fail(e, PRS_CAN_ETIMEOUT, "%s Read-back failed (%s): what the device holds is unknown.", le.msg, why);
    if (e) e->detail = PRS_CO_SDO_UNCONFIRMED;
    return PRS_CAN_ETIMEOUT;
  }
  if (same_value(back, blen, data, len)) {
    m->stats.sdo_readback_ok++;
    return 0; /* applied: only the confirmation was lost */
  }
  hexbytes(got, sizeof got, back, blen);
  size_t ml = strlen(le.msg), ul = sizeof CO_UNCONFIRMED_TEXT - 1;
  if (ml > ul && !strcmp(le.msg + ml - ul, CO_UNCONFIRMED_TEXT)) le.msg[ml - ul] = 0;
  prs_can_fail(e, PRS_CAN_ETIMEOUT, "%s Read back: the device holds %s, not the value written %s.", le.msg, got, want);
  if (e) e->detail = PRS_CO_SDO_NOT_APPLIED;
  return PRS_CAN_ETIMEOUT;
}

int prs_co_sdo_read_uint(prs_co_master *m, uint8_t node, uint16_t index, uint8_t sub, int size, uint32_t *v,
                         prs_can_err *e) {
  uint8_t b[8] = {0};
  size_t n = 0;
  int r = prs_co_sdo_read(m, node, index, sub, b, sizeof b, &n, e);
  if (r) return r;
  if ((int)n != size)
    return prs_can_fail(e, PRS_CAN_EPROTO, "node %u: SDO read 0x%04X:%02X: %zu bytes received, expected %d", node, index, sub, n, size);
  uint32_t x = 0;
  for (int i = size - 1; i >= 0; i--) x = x << 8 | b[i];
  *v = x;
  return 0;
}

int prs_co_sdo_write_uint(prs_co_master *m, uint8_t node, uint16_t index, uint8_t sub, int size, uint32_t v,
                          prs_can_err *e) {
  if (size != 1 && size != 2 && size != 4)
    return prs_can_fail(e, PRS_CAN_EINVAL, "node %u: SDO write 0x%04X:%02X: size %d (1, 2 or 4)", node, index, sub, size);
  uint8_t b[4];
  for (int i = 0; i < size; i++) b[i] = (uint8_t)(v >> (8 * i));
  return prs_co_sdo_write(m, node, index, sub, b, (size_t)size, e);
}

int prs_co_read_error_field(prs_co_master *m, uint8_t node, uint32_t *codes, int cap, int *n, prs_can_err *e) {
  uint32_t cnt = 0;
  *n = 0;
  int r = prs_co_sdo_read_uint(m, node, 0x1003, 0, 1, &cnt, e);
  if (r) return r;
  for (uint32_t i = 1; i <= cnt && (int)i <= cap && i <= 254; i++) {
    r = prs_co_sdo_read_uint(m, node, 0x1003, (uint8_t)i, 4, &codes[i - 1], e);
    if (r) return r;
    *n = (int)i;
  }
  return 0;
}

int prs_co_scan(prs_co_master *m, const uint8_t want[128], double timeout, int retries, uint8_t found[128], uint32_t type[128],
                prs_can_err *e) {
  double old_timeout = m->sdo_timeout;
  int old_retries = m->sdo_retries;
  if (!(timeout > 0 && timeout <= 60) || retries < 0 || retries > 10)
    return prs_can_fail(e, PRS_CAN_EINVAL, "scan: timeout %g s in (0, 60], retries %d in 0..10", timeout, retries);
  m->sdo_timeout = timeout;
  m->sdo_retries = retries;
  uint8_t busy[128] = {0};
  memset(found, 0, 128);
  for (int n = 1; n <= 127; n++) {
    if (!want[n]) continue;
    prs_co_sdo_cancel(m, (uint8_t)n); /* a transfer somebody left behind */
    if (!prs_co_sdo_upload_start(m, (uint8_t)n, 0x1000, 0, m->scanbuf[n], 8, NULL)) busy[n] = 1;
  }
  /* the retries end every transfer by (retries + 1) x timeout; this bound
   * is a backstop with one timeout of slack */
  double end = prs_can_now(m->t) + timeout * (retries + 2);
  int rc = 0;
  for (;;) {
    if (prs_co_process(m, e) < 0) {
      rc = e ? e->code : PRS_CAN_EIO;
      break;
    }
    int left = 0;
    for (int n = 1; n <= 127; n++) {
      if (!busy[n]) continue;
      size_t len = 0;
      prs_can_err le;
      prs_sdo_state s = prs_co_sdo_poll(m, (uint8_t)n, &len, &le);
      if (s == PRS_SDO_BUSY) { left++; continue; }
      busy[n] = 0;
      const uint8_t *b = m->scanbuf[n];
      if (s == PRS_SDO_DONE && len == 4) {
        found[n] = 1;
        type[n] = (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24;
      } else if (s == PRS_SDO_FAILED && le.code == PRS_CAN_EABORT) {
        found[n] = 1; /* it answered, without a device type */
        type[n] = 0;
      }
      if (found[n]) m->node[n].known = 1;
    }
    if (!left || prs_can_now(m->t) > end) break;
    co_wait_until(m, end);
  }
  for (int n = 1; n <= 127; n++)
    if (busy[n]) prs_co_sdo_cancel(m, (uint8_t)n);
  m->sdo_timeout = old_timeout;
  m->sdo_retries = old_retries;
  return rc;
}
