/* pdo.c — packing and unpacking mapped objects into PDO frames.
 *
 * CiA 301 packs the mapped objects back to back, least significant bit
 * first, in mapping order; widths need not be multiples of 8, so this is
 * a bit-level packer. Fixed loops over at most 64 bits: cheap enough for
 * the cyclic path and allocation-free. */
#include "prs_canopen.h"

#include <stddef.h>
#include <string.h>

const prs_param_info prs_pdo_map_table[] = {
    {.name = "trans", .offset = offsetof(prs_pdo_map, trans), .unit = "", .doc = "transmission type: 0..240 every n-th SYNC, 254/255 event", .type = PRS_PT_U8, .lo = 0, .hi = 255},
    {.name = "event_ms", .offset = offsetof(prs_pdo_map, event_ms), .unit = "ms", .doc = "event timer (TPDO, trans 254/255), 0 = none", .type = PRS_PT_U16, .lo = 0, .hi = 65535},
    {.name = "cob", .offset = offsetof(prs_pdo_map, cob), .unit = "", .doc = "COB-ID (default: the predefined connection set)", .type = PRS_PT_U32, .lo = 0, .hi = 0x7FF},
    {.name = NULL}};

int prs_pdo_bits(const prs_pdo_map *m, prs_can_err *e) {
  if (m->n < 0 || m->n > PRS_PDO_MAX_ENTRIES)
    return -prs_can_fail(e, PRS_CAN_EINVAL, "PDO %03X: %d mapped objects (0..%d allowed)", (unsigned)m->cob, m->n, PRS_PDO_MAX_ENTRIES);
  int bits = 0;
  for (int i = 0; i < m->n; i++) {
    if (m->e[i].bits < 1 || m->e[i].bits > 64)
      return -prs_can_fail(e, PRS_CAN_EINVAL, "PDO %03X entry %d (0x%04X:%02X): width %u bits (1..64 allowed)", (unsigned)m->cob, i + 1,
                           m->e[i].index, m->e[i].sub, m->e[i].bits);
    bits += m->e[i].bits;
  }
  if (bits > 64)
    return -prs_can_fail(e, PRS_CAN_EINVAL, "PDO %03X: mapping of %d bits exceeds the 64 bits of a CAN frame", (unsigned)m->cob, bits);
  return bits;
}

int prs_pdo_pack(const prs_pdo_map *m, const int64_t *vals, prs_can_frame *f, prs_can_err *e) {
  int bits = prs_pdo_bits(m, e);
  if (bits < 0) return PRS_CAN_EINVAL;
  memset(f, 0, sizeof *f);
  f->id = m->cob;
  f->len = (uint8_t)((bits + 7) / 8);
  int pos = 0;
  for (int i = 0; i < m->n; i++) {
    int w = m->e[i].bits;
    int64_t v = vals[i];
    int ok;
    if (w == 64) ok = 1;
    else if (m->e[i].is_signed) ok = v >= -((int64_t)1 << (w - 1)) && v < ((int64_t)1 << (w - 1));
    else ok = v >= 0 && v < ((int64_t)1 << w);
    if (!ok)
      return prs_can_fail(e, PRS_CAN_EINVAL, "PDO %03X entry %d (0x%04X:%02X): value %lld does not fit %s %d bits", (unsigned)m->cob, i + 1,
                          m->e[i].index, m->e[i].sub, (long long)v, m->e[i].is_signed ? "signed" : "unsigned", w);
    uint64_t u = (uint64_t)v;
    if (!(w & 7) && !(pos & 7)) { /* the usual case: whole bytes on byte boundaries */
      for (int b = 0; b < w; b += 8) f->data[(pos + b) >> 3] = (uint8_t)(u >> b);
      pos += w;
      continue;
    }
    for (int b = 0; b < w; b++, pos++)
      if ((u >> b) & 1) f->data[pos >> 3] |= (uint8_t)(1u << (pos & 7));
  }
  return 0;
}

int prs_pdo_unpack(const prs_pdo_map *m, const prs_can_frame *f, int64_t *vals, prs_can_err *e) {
  int bits = prs_pdo_bits(m, e);
  if (bits < 0) return PRS_CAN_EINVAL;
  if (f->len > 8 || f->len * 8 < bits)
    return prs_can_fail(e, PRS_CAN_EPROTO, "PDO %03X: %u bytes received, mapping needs %d (PDO length error)", (unsigned)(f->id & PRS_CAN_EFF_MASK),
                        f->len, (bits + 7) / 8);
  int pos = 0;
  for (int i = 0; i < m->n; i++) {
    int w = m->e[i].bits;
    uint64_t u = 0;
    if (!(w & 7) && !(pos & 7)) {
      for (int b = 0; b < w; b += 8) u |= (uint64_t)f->data[(pos + b) >> 3] << b;
      pos += w;
    } else
      for (int b = 0; b < w; b++, pos++)
        if ((f->data[pos >> 3] >> (pos & 7)) & 1) u |= (uint64_t)1 << b;
    if (m->e[i].is_signed && w < 64 && ((u >> (w - 1)) & 1)) u |= ~(uint64_t)0 << w;
    vals[i] = (int64_t)u;
  }
  return 0;
}
