/* od.c — object dictionary lookup and typed access, and the SDO server.
 *
 * Size rules follow CiA 301's abort codes: an integer written with more
 * bytes than its type is PRS_SDO_AB_TYPE_HIGH (0x06070012), fewer
 * PRS_SDO_AB_TYPE_LOW (0x06070013); a string longer than its capacity
 * PRS_SDO_AB_TYPE_HIGH. Write-only does not exist here, read-only is
 * PRS_SDO_AB_READ_ONLY. Segmented transfers are bounded by the server's
 * 256-byte buffer (PRS_SDO_AB_NOMEM beyond it). */
#include "prs_od.h"
#include "prs_canopen.h"

#include <stdlib.h>
#include <string.h>

int prs_od_type_size(int t) {
  switch (t) {
  case PRS_OD_U8: case PRS_OD_I8: return 1;
  case PRS_OD_U16: case PRS_OD_I16: return 2;
  case PRS_OD_U32: case PRS_OD_I32: return 4;
  default: return 0;
  }
}

static int cmp(const void *a, const void *b) {
  const prs_od_entry *x = a, *y = b;
  uint32_t kx = (uint32_t)x->index << 8 | x->sub, ky = (uint32_t)y->index << 8 | y->sub;
  return kx < ky ? -1 : kx > ky;
}

int prs_od_init(prs_od *od, prs_od_entry *en, int n, prs_od_hook hook, void *ctx, prs_can_err *e) {
  qsort(en, (size_t)n, sizeof *en, cmp);
  for (int i = 0; i < n; i++) {
    if (i && !cmp(&en[i - 1], &en[i]))
      return prs_can_fail(e, PRS_CAN_EINVAL, "object dictionary: 0x%04X:%02X defined twice", en[i].index, en[i].sub);
    int sz = prs_od_type_size(en[i].type);
    if (sz) en[i].size = (uint16_t)sz;
    else if (en[i].type != PRS_OD_STR || !en[i].size)
      return prs_can_fail(e, PRS_CAN_EINVAL, "object dictionary: 0x%04X:%02X has a bad type or size", en[i].index, en[i].sub);
  }
  od->e = en;
  od->n = n;
  od->hook = hook;
  od->ctx = ctx;
  return 0;
}

const prs_od_entry *prs_od_find(const prs_od *od, uint16_t index, uint8_t sub, int *index_exists) {
  int lo = 0, hi = od->n - 1;
  uint32_t k = (uint32_t)index << 8 | sub;
  if (index_exists) *index_exists = 0;
  while (lo <= hi) {
    int mid = (lo + hi) / 2;
    uint32_t km = (uint32_t)od->e[mid].index << 8 | od->e[mid].sub;
    if (km == k) {
      if (index_exists) *index_exists = 1;
      return &od->e[mid];
    }
    if (km < k) lo = mid + 1;
    else hi = mid - 1;
  }
  if (index_exists) {
    /* lo is the insertion point: a neighbour with the same index means the object exists */
    if ((lo < od->n && od->e[lo].index == index) || (lo > 0 && od->e[lo - 1].index == index)) *index_exists = 1;
  }
  return NULL;
}

uint32_t prs_od_read(const prs_od *od, uint16_t index, uint8_t sub, uint8_t *buf, size_t cap, size_t *n) {
  int ix;
  const prs_od_entry *en = prs_od_find(od, index, sub, &ix);
  if (!en) return ix ? PRS_SDO_AB_NO_SUB : PRS_SDO_AB_NO_OBJECT;
  if (!(en->access & PRS_OD_R)) return PRS_SDO_AB_WRITE_ONLY;
  size_t len = en->type == PRS_OD_STR ? strnlen((const char *)en->ptr, en->size) : en->size;
  if (len > cap) return PRS_SDO_AB_NOMEM;
  memcpy(buf, en->ptr, len); /* integers are stored little-endian on x86/ARM: the host order */
  *n = len;
  return 0;
}

uint32_t prs_od_write_internal(prs_od *od, const prs_od_entry *en, const uint8_t *data, size_t n) {
  if (en->type == PRS_OD_STR) {
    if (n > en->size) return PRS_SDO_AB_TYPE_HIGH;
  } else {
    if (n > en->size) return PRS_SDO_AB_TYPE_HIGH;
    if (n < en->size) return PRS_SDO_AB_TYPE_LOW;
  }
  if (od->hook) {
    uint32_t ab = od->hook(od->ctx, en, data, n, 0);
    if (ab) return ab;
  }
  if (en->type == PRS_OD_STR) {
    memset(en->ptr, 0, en->size);
    memcpy(en->ptr, data, n);
  } else
    memcpy(en->ptr, data, n);
  if (od->hook) od->hook(od->ctx, en, data, n, 1);
  return 0;
}

uint32_t prs_od_write(prs_od *od, uint16_t index, uint8_t sub, const uint8_t *data, size_t n) {
  int ix;
  const prs_od_entry *en = prs_od_find(od, index, sub, &ix);
  if (!en) return ix ? PRS_SDO_AB_NO_SUB : PRS_SDO_AB_NO_OBJECT;
  if (!(en->access & PRS_OD_W)) return PRS_SDO_AB_READ_ONLY;
  return prs_od_write_internal(od, en, data, n);
}

/* ---- SDO server -------------------------------------------------------- */
static void mux(prs_can_frame *f, uint8_t node, uint8_t cs, uint16_t index, uint8_t sub) {
  memset(f, 0, sizeof *f);
  f->id = prs_cob_sdo_tx(node);
  f->len = 8;
  f->data[0] = cs;
  f->data[1] = (uint8_t)index;
  f->data[2] = (uint8_t)(index >> 8);
  f->data[3] = sub;
}

static int abort_rsp(prs_sdo_server *s, prs_can_frame *rsp, uint8_t node, uint16_t index, uint8_t sub, uint32_t code) {
  s->active = 0;
  mux(rsp, node, 0x80, index, sub);
  for (int i = 0; i < 4; i++) rsp->data[4 + i] = (uint8_t)(code >> (8 * i));
  return 1;
}

int prs_sdo_server_rx(prs_sdo_server *s, prs_od *od, uint8_t node, const prs_can_frame *req, prs_can_frame *rsp) {
  if (req->id != prs_cob_sdo_rx(node)) return 0;
  if (req->len != 8) { /* a malformed request still gets an answer, so the client does not wait */
    uint16_t ix = req->len >= 3 ? (uint16_t)(req->data[1] | req->data[2] << 8) : 0;
    return abort_rsp(s, rsp, node, ix, req->len >= 4 ? req->data[3] : 0, PRS_SDO_AB_CS);
  }
  const uint8_t *d = req->data;
  uint8_t cs = d[0];
  uint16_t index = (uint16_t)(d[1] | d[2] << 8);
  uint8_t sub = d[3];
  switch (cs >> 5) {
  case 1: { /* initiate download */
    s->active = 0;
    if (cs & 0x02) { /* expedited */
      size_t n = 4;
      if (cs & 0x01) n = 4 - ((cs >> 2) & 3);
      else {
        /* size not indicated: take the object's size when it is an integer */
        const prs_od_entry *en = prs_od_find(od, index, sub, NULL);
        if (en && en->type != PRS_OD_STR && en->size <= 4) n = en->size;
      }
      uint32_t ab = prs_od_write(od, index, sub, d + 4, n);
      if (ab) return abort_rsp(s, rsp, node, index, sub, ab);
      mux(rsp, node, 0x60, index, sub);
      return 1;
    }
    int ix;
    const prs_od_entry *en = prs_od_find(od, index, sub, &ix);
    if (!en) return abort_rsp(s, rsp, node, index, sub, ix ? PRS_SDO_AB_NO_SUB : PRS_SDO_AB_NO_OBJECT);
    if (!(en->access & PRS_OD_W)) return abort_rsp(s, rsp, node, index, sub, PRS_SDO_AB_READ_ONLY);
    size_t size = (cs & 0x01) ? (size_t)(d[4] | d[5] << 8 | d[6] << 16 | (uint32_t)d[7] << 24) : 0;
    if ((cs & 0x01) && size > en->size) return abort_rsp(s, rsp, node, index, sub, PRS_SDO_AB_TYPE_HIGH);
    if ((cs & 0x01) && en->type != PRS_OD_STR && size < en->size) return abort_rsp(s, rsp, node, index, sub, PRS_SDO_AB_TYPE_LOW);
    s->active = 1;
    s->upload = 0;
    s->toggle = 0;
    s->index = index;
    s->sub = sub;
    s->len = 0;
    s->size_indicated = (cs & 0x01) ? size : 0;
    mux(rsp, node, 0x60, index, sub);
    return 1;
  }
  case 0: { /* download segment */
    if (!s->active || s->upload) return abort_rsp(s, rsp, node, s->index, s->sub, PRS_SDO_AB_CS);
    if (((cs >> 4) & 1) != s->toggle) return abort_rsp(s, rsp, node, s->index, s->sub, PRS_SDO_AB_TOGGLE);
    size_t n = 7 - ((cs >> 1) & 7);
    if (s->len + n > sizeof s->buf) return abort_rsp(s, rsp, node, s->index, s->sub, PRS_SDO_AB_NOMEM);
    memcpy(s->buf + s->len, d + 1, n);
    s->len += n;
    if (cs & 1) {
      if (s->size_indicated && s->len != s->size_indicated)
        return abort_rsp(s, rsp, node, s->index, s->sub, s->len > s->size_indicated ? PRS_SDO_AB_TYPE_HIGH : PRS_SDO_AB_TYPE_LOW);
      uint32_t ab = prs_od_write(od, s->index, s->sub, s->buf, s->len);
      if (ab) return abort_rsp(s, rsp, node, s->index, s->sub, ab);
      s->active = 0;
    }
    memset(rsp, 0, sizeof *rsp);
    rsp->id = prs_cob_sdo_tx(node);
    rsp->len = 8;
    rsp->data[0] = (uint8_t)(0x20 | s->toggle << 4);
    s->toggle ^= 1;
    return 1;
  }
  case 2: { /* initiate upload */
    s->active = 0;
    if (cs != 0x40) return abort_rsp(s, rsp, node, index, sub, PRS_SDO_AB_CS);
    size_t n = 0;
    uint32_t ab = prs_od_read(od, index, sub, s->buf, sizeof s->buf, &n);
    if (ab) return abort_rsp(s, rsp, node, index, sub, ab);
    if (n >= 1 && n <= 4) {
      mux(rsp, node, (uint8_t)(0x43 | (4 - n) << 2), index, sub);
      memcpy(rsp->data + 4, s->buf, n);
      return 1;
    }
    s->active = 1;
    s->upload = 1;
    s->toggle = 0;
    s->index = index;
    s->sub = sub;
    s->len = n;
    s->pos = 0;
    mux(rsp, node, 0x41, index, sub);
    for (int i = 0; i < 4; i++) rsp->data[4 + i] = (uint8_t)(n >> (8 * i));
    return 1;
  }
  case 3: { /* upload segment */
    if (!s->active || !s->upload || (cs & 0x0F)) return abort_rsp(s, rsp, node, s->index, s->sub, PRS_SDO_AB_CS);
    if (((cs >> 4) & 1) != s->toggle) return abort_rsp(s, rsp, node, s->index, s->sub, PRS_SDO_AB_TOGGLE);
    size_t k = s->len - s->pos;
    if (k > 7) k = 7;
    int last = s->pos + k == s->len;
    memset(rsp, 0, sizeof *rsp);
    rsp->id = prs_cob_sdo_tx(node);
    rsp->len = 8;
    rsp->data[0] = (uint8_t)(s->toggle << 4 | (7 - k) << 1 | (last ? 1 : 0));
    memcpy(rsp->data + 1, s->buf + s->pos, k);
    s->pos += k;
    s->toggle ^= 1;
    if (last) s->active = 0;
    return 1;
  }
  case 4: /* abort from the client: drop the transfer, no answer */
    s->active = 0;
    return 0;
  default: /* block transfers (5, 6) and the rest are not supported */
    return abort_rsp(s, rsp, node, index, sub, PRS_SDO_AB_CS);
  }
}
