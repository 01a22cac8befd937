/* sdo_client.c — the SDO client transfer machine and the abort-code table.
 *
 * Pure: frames in, frames out. The master adds the clock (timeouts,
 * retries); the tests feed it byte-exact server frames written from CiA
 * 301. Expedited transfers for up to 4 bytes, segmented otherwise; the
 * toggle bit is checked on every segment and a wrong one aborts with
 * PRS_SDO_AB_TOGGLE, as the standard requires, rather than silently
 * resyncing. The abort table below is keyed by the names of prs_canopen.h. */
#include "prs_canopen.h"

#include <string.h>

static const struct {
  uint32_t code;
  const char *text;
} aborts[] = {
    {PRS_SDO_AB_TOGGLE, "toggle bit not alternated"},
    {PRS_SDO_AB_TIMEOUT, "SDO protocol timed out"},
    {PRS_SDO_AB_CS, "client/server command specifier not valid or unknown"},
    {PRS_SDO_AB_BLKSIZE, "invalid block size"},
    {PRS_SDO_AB_SEQNO, "invalid sequence number"},
    {PRS_SDO_AB_CRC, "CRC error"},
    {PRS_SDO_AB_NOMEM, "out of memory"},
    {PRS_SDO_AB_ACCESS, "unsupported access to an object"},
    {PRS_SDO_AB_WRITE_ONLY, "attempt to read a write-only object"},
    {PRS_SDO_AB_READ_ONLY, "attempt to write a read-only object"},
    {PRS_SDO_AB_NO_OBJECT, "object does not exist in the object dictionary"},
    {PRS_SDO_AB_NO_MAP, "object cannot be mapped to the PDO"},
    {PRS_SDO_AB_MAP_LEN, "number and length of mapped objects would exceed the PDO length"},
    {PRS_SDO_AB_PARAM_INCOMPAT, "general parameter incompatibility"},
    {PRS_SDO_AB_DEV_INCOMPAT, "general internal incompatibility in the device"},
    {PRS_SDO_AB_HW, "access failed due to a hardware error"},
    {PRS_SDO_AB_TYPE_LEN, "data type does not match, length of service parameter does not match"},
    {PRS_SDO_AB_TYPE_HIGH, "data type does not match, length of service parameter too high"},
    {PRS_SDO_AB_TYPE_LOW, "data type does not match, length of service parameter too low"},
    {PRS_SDO_AB_NO_SUB, "sub-index does not exist"},
    {PRS_SDO_AB_VALUE, "invalid value for parameter"},
    {PRS_SDO_AB_VALUE_HIGH, "value of parameter written too high"},
    {PRS_SDO_AB_VALUE_LOW, "value of parameter written too low"},
    {PRS_SDO_AB_MAX_LT_MIN, "maximum value is less than minimum value"},
    {PRS_SDO_AB_NO_RESOURCE, "resource not available: SDO connection"},
    {PRS_SDO_AB_GENERAL, "general error"},
    {PRS_SDO_AB_STORE, "data cannot be transferred or stored to the application"},
    {PRS_SDO_AB_LOCAL, "data cannot be transferred or stored to the application because of local control"},
    {PRS_SDO_AB_STATE, "data cannot be transferred or stored to the application because of the present device state"},
    {PRS_SDO_AB_NO_OD, "object dictionary dynamic generation fails or no object dictionary is present"},
    {PRS_SDO_AB_NO_DATA, "no data available"},
};

const char *prs_sdo_abort_text(uint32_t code) {
  for (size_t i = 0; i < sizeof aborts / sizeof aborts[0]; i++)
    if (aborts[i].code == code) return aborts[i].text;
  return "unknown abort code";
}

static void put_mux(prs_can_frame *f, uint8_t cs, uint16_t index, uint8_t sub) {
  memset(f, 0, sizeof *f);
  f->len = 8;
  f->data[0] = cs;
  f->data[1] = (uint8_t)(index & 0xFF);
  f->data[2] = (uint8_t)(index >> 8);
  f->data[3] = sub;
}

void prs_sdo_abort_frame(const prs_sdo_xfer *x, uint32_t code, prs_can_frame *out) {
  put_mux(out, 0x80, x->index, x->sub);
  out->id = prs_cob_sdo_rx(x->node);
  for (int i = 0; i < 4; i++) out->data[4 + i] = (uint8_t)(code >> (8 * i));
}

static int check_node(uint8_t node, prs_can_err *e) {
  if (node < 1 || node > 127) return prs_can_fail(e, PRS_CAN_EINVAL, "node %u: CANopen node ids are 1..127", node);
  return 0;
}

int prs_sdo_upload_begin(prs_sdo_xfer *x, uint8_t node, uint16_t index, uint8_t sub, uint8_t *buf, size_t cap,
                         prs_can_frame *req, prs_can_err *e) {
  if (check_node(node, e)) return PRS_CAN_EINVAL;
  memset(x, 0, sizeof *x);
  x->node = node;
  x->index = index;
  x->sub = sub;
  x->upload = 1;
  x->buf = buf;
  x->cap = cap;
  x->state = PRS_SDO_BUSY;
  put_mux(req, 0x40, index, sub);
  req->id = prs_cob_sdo_rx(node);
  x->req = *req;
  return 0;
}

int prs_sdo_download_begin(prs_sdo_xfer *x, uint8_t node, uint16_t index, uint8_t sub, const uint8_t *data,
                           size_t len, prs_can_frame *req, prs_can_err *e) {
  if (check_node(node, e)) return PRS_CAN_EINVAL;
  if (len > 0xFFFFFFFFu) return prs_can_fail(e, PRS_CAN_EINVAL, "node %u: SDO write 0x%04X:%02X of %zu bytes is too long", node, index, sub, len);
  memset(x, 0, sizeof *x);
  x->node = node;
  x->index = index;
  x->sub = sub;
  x->upload = 0;
  x->buf = (uint8_t *)data; /* only read for a download */
  x->len = len;
  x->state = PRS_SDO_BUSY;
  if (len >= 1 && len <= 4) {
    /* expedited, size indicated: 001 0 nn 1 1, n = 4 - len unused bytes */
    put_mux(req, (uint8_t)(0x23 | ((4 - len) << 2)), index, sub);
    memcpy(req->data + 4, data, len);
    x->pos = len;
  } else {
    put_mux(req, 0x21, index, sub); /* segmented, size in bytes 4..7 */
    for (int i = 0; i < 4; i++) req->data[4 + i] = (uint8_t)(len >> (8 * i));
    x->segmented = 1;
  }
  req->id = prs_cob_sdo_rx(node);
  x->req = *req;
  return 0;
}

static const char *what(const prs_sdo_xfer *x) { return x->upload ? "read" : "write"; }

/* Fail the transfer; when code != 0 also produce the abort frame to send. */
static int fail(prs_sdo_xfer *x, uint32_t code, prs_can_frame *out, prs_can_code c, const char *why) {
  x->state = PRS_SDO_FAILED;
  prs_can_fail(&x->err, c, "node %u: SDO %s 0x%04X:%02X: %s", x->node, what(x), x->index, x->sub, why);
  if (code) {
    prs_sdo_abort_frame(x, code, out);
    return 1;
  }
  return 0;
}

static int mux_ok(const prs_sdo_xfer *x, const prs_can_frame *f) {
  return f->data[1] == (x->index & 0xFF) && f->data[2] == (x->index >> 8) && f->data[3] == x->sub;
}

static uint32_t le32(const uint8_t *p) { return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24; }

/* next download segment (or upload segment request) into out */
static void next_download_segment(prs_sdo_xfer *x, prs_can_frame *out) {
  size_t k = x->len - x->pos;
  if (k > 7) k = 7;
  memset(out, 0, sizeof *out);
  out->id = prs_cob_sdo_rx(x->node);
  out->len = 8;
  int last = x->pos + k == x->len;
  out->data[0] = (uint8_t)((x->toggle << 4) | ((7 - k) << 1) | (last ? 1 : 0));
  if (k) memcpy(out->data + 1, x->buf + x->pos, k);
  x->pos += k;
  x->req = *out;
}

static void upload_segment_request(prs_sdo_xfer *x, prs_can_frame *out) {
  memset(out, 0, sizeof *out);
  out->id = prs_cob_sdo_rx(x->node);
  out->len = 8;
  out->data[0] = (uint8_t)(0x60 | (x->toggle << 4));
  x->req = *out;
}

/* an answer that belongs to another (earlier) transfer: ignore it */
static int late(prs_sdo_xfer *x) {
  x->ignored++;
  return 0;
}

static int mux_zero(const prs_can_frame *f) { return !f->data[1] && !f->data[2] && !f->data[3]; }

int prs_sdo_client_rx(prs_sdo_xfer *x, const prs_can_frame *f, prs_can_frame *out) {
  if (x->state != PRS_SDO_BUSY) return 0;
  if ((f->id & (PRS_CAN_EFF | PRS_CAN_RTR | PRS_CAN_ERR)) || f->id != prs_cob_sdo_tx(x->node)) return 0;
  char why[160];
  if (f->len < 8) {
    snprintf(why, sizeof why, "server response of %u bytes (SDO frames have 8)", f->len);
    return fail(x, PRS_SDO_AB_CS, out, PRS_CAN_EPROTO, why);
  }
  uint8_t cs = f->data[0];
  int scs = cs >> 5;
  if (cs == 0x80) {
    /* an abort names its object; one for another object ends an earlier
     * transfer (all-zero multiplexers are taken: some servers send them in
     * segment aborts) */
    if (!mux_ok(x, f) && !mux_zero(f)) return late(x);
    uint32_t code = le32(f->data + 4);
    x->state = PRS_SDO_FAILED;
    prs_can_fail(&x->err, PRS_CAN_EABORT, "node %u: SDO %s 0x%04X:%02X aborted by the drive: 0x%08X %s", x->node, what(x),
                 x->index, x->sub, (unsigned)code, prs_sdo_abort_text(code));
    x->err.detail = code;
    return 0;
  }
  /* what the last request asks for: the initiate answer (upload 0x40,
   * download 0x21/0x23..) or a segment's (0x60|t upload, 000t.... download) */
  int expect_init = (x->req.data[0] & 0xE0) == (x->upload ? 0x40 : 0x20);
  if (x->upload) {
    if (scs == 2 && expect_init) {
      /* initiate upload response: 010 0 nn e s */
      /* a response for another object is a late answer to an earlier, timed-out request
       * (the retry after it is this one): ignore it, the timeout still bounds the wait */
      if (!mux_ok(x, f)) return late(x);
      if (cs & 0x02) { /* expedited */
        size_t n = (cs & 0x01) ? 4 - ((cs >> 2) & 3) : 4;
        if (n > x->cap) {
          snprintf(why, sizeof why, "%zu bytes do not fit the %zu-byte buffer", n, x->cap);
          x->state = PRS_SDO_FAILED;
          prs_can_fail(&x->err, PRS_CAN_EPROTO, "node %u: SDO read 0x%04X:%02X: %s", x->node, x->index, x->sub, why);
          return 0;
        }
        memcpy(x->buf, f->data + 4, n);
        x->len = n;
        x->state = PRS_SDO_DONE;
        return 0;
      }
      x->segmented = 1;
      if (cs & 0x01) {
        x->size_indicated = le32(f->data + 4);
        if (x->size_indicated > x->cap) {
          snprintf(why, sizeof why, "object is %zu bytes, larger than the %zu-byte buffer", x->size_indicated, x->cap);
          return fail(x, PRS_SDO_AB_NOMEM, out, PRS_CAN_EPROTO, why);
        }
      }
      x->toggle = 0;
      upload_segment_request(x, out);
      return 1;
    }
    if (!expect_init && scs == 0) {
      /* upload segment response: 000 t nnn c */
      if (((cs >> 4) & 1) != x->toggle) return fail(x, PRS_SDO_AB_TOGGLE, out, PRS_CAN_EPROTO, "toggle bit not alternated (server segment out of sequence)");
      size_t n = 7 - ((cs >> 1) & 7);
      if (x->len + n > x->cap) {
        snprintf(why, sizeof why, "data longer than the %zu-byte buffer", x->cap);
        return fail(x, PRS_SDO_AB_NOMEM, out, PRS_CAN_EPROTO, why);
      }
      memcpy(x->buf + x->len, f->data + 1, n);
      x->len += n;
      if (cs & 1) {
        if (x->size_indicated && x->len != x->size_indicated) {
          snprintf(why, sizeof why, "server announced %zu bytes but sent %zu", x->size_indicated, x->len);
          x->state = PRS_SDO_FAILED;
          prs_can_fail(&x->err, PRS_CAN_EPROTO, "node %u: SDO read 0x%04X:%02X: %s", x->node, x->index, x->sub, why);
          return 0;
        }
        x->state = PRS_SDO_DONE;
        return 0;
      }
      x->toggle ^= 1;
      upload_segment_request(x, out);
      return 1;
    }
  } else {
    if (cs == 0x60 && expect_init) {
      /* initiate download response */
      if (!mux_ok(x, f)) return late(x); /* a late answer to an earlier request: see above */
      if (!x->segmented) {
        x->state = PRS_SDO_DONE;
        return 0;
      }
      x->toggle = 0;
      next_download_segment(x, out);
      return 1;
    }
    if (!expect_init && (cs & 0xEF) == 0x20) {
      /* download segment response: 001 t 0000 */
      if (((cs >> 4) & 1) != x->toggle) return fail(x, PRS_SDO_AB_TOGGLE, out, PRS_CAN_EPROTO, "toggle bit not alternated (server response out of sequence)");
      if (x->pos == x->len) {
        x->state = PRS_SDO_DONE;
        return 0;
      }
      x->toggle ^= 1;
      next_download_segment(x, out);
      return 1;
    }
  }
  /* A valid server command of another kind (scs 0..3: segment or initiate
   * answer of upload or download) answers some other request: an earlier
   * transfer's late answer (an upload answer while a download to the same
   * object is in progress). Not this transfer's business: ignore. */
  if (scs <= 3) return late(x);
  snprintf(why, sizeof why, "unexpected server command specifier 0x%02X", cs);
  return fail(x, PRS_SDO_AB_CS, out, PRS_CAN_EPROTO, why);
}
