/* sdo_value.c — CiA 301 basic types to and from SDO bytes (see
 * prs_sdo_value.h). Little-endian on the wire whatever the host. */
#include "prs_sdo_value.h"

#include <math.h>
#include <string.h>

static const prs_sdo_type types[] = {
    {"u8", PRS_SDO_INT, 1, 0},    {"i8", PRS_SDO_INT, 1, 1},   {"u16", PRS_SDO_INT, 2, 0}, {"i16", PRS_SDO_INT, 2, 1},
    {"u32", PRS_SDO_INT, 4, 0},   {"i32", PRS_SDO_INT, 4, 1},  {"u64", PRS_SDO_INT, 8, 0}, {"i64", PRS_SDO_INT, 8, 1},
    {"f32", PRS_SDO_FLOAT, 4, 1}, {"str", PRS_SDO_STR, 0, 0},  {"bytes", PRS_SDO_BYTES, 0, 0}};

const prs_sdo_type *prs_sdo_type_find(const char *name) {
  for (size_t i = 0; name && i < sizeof types / sizeof types[0]; i++)
    if (!strcmp(types[i].name, name)) return &types[i];
  return NULL;
}

uint64_t prs_sdo_le(const uint8_t *buf, size_t n) {
  uint64_t u = 0;
  for (size_t i = n > 8 ? 8 : n; i-- > 0;) u = u << 8 | buf[i];
  return u;
}

static prs_status check_size(const prs_sdo_type *ty, size_t n, prs_error *e) {
  if ((int)n == ty->size) return PRS_OK;
  return prs_error_set(e, PRS_DOM_CAN, PRS_EPROTO, "%d bytes received, type %s has %d", (int)n, ty->name, ty->size);
}

prs_status prs_sdo_decode_int(const prs_sdo_type *ty, const uint8_t *buf, size_t n, int64_t *v, prs_error *e) {
  if (ty->kind != PRS_SDO_INT) return prs_error_set(e, PRS_DOM_CAN, PRS_EINVAL, "type %s is not an integer type", ty->name);
  prs_status r = check_size(ty, n, e);
  if (r) return r;
  uint64_t u = prs_sdo_le(buf, n);
  if (ty->is_signed && ty->size < 8 && (u >> (8 * ty->size - 1)) & 1) u |= ~(uint64_t)0 << (8 * ty->size);
  *v = (int64_t)u;
  return PRS_OK;
}

prs_status prs_sdo_decode_f32(const uint8_t *buf, size_t n, double *v, prs_error *e) {
  prs_status r = check_size(prs_sdo_type_find("f32"), n, e);
  if (r) return r;
  uint32_t w = (uint32_t)prs_sdo_le(buf, 4);
  float f;
  memcpy(&f, &w, 4);
  *v = f;
  return PRS_OK;
}

size_t prs_sdo_decode_len(const prs_sdo_type *ty, const uint8_t *buf, size_t n) {
  if (ty->kind == PRS_SDO_STR)
    while (n && buf[n - 1] == 0) n--;
  return n;
}

prs_status prs_sdo_encode_int(const prs_sdo_type *ty, int64_t v, uint8_t *buf, size_t *n, prs_error *e) {
  if (ty->kind != PRS_SDO_INT) return prs_error_set(e, PRS_DOM_CAN, PRS_EINVAL, "type %s is not an integer type", ty->name);
  int bits = ty->size * 8;
  int ok = bits == 64 || (ty->is_signed ? v >= -((int64_t)1 << (bits - 1)) && v < ((int64_t)1 << (bits - 1))
                                        : v >= 0 && v < ((int64_t)1 << bits));
  if (!ok) return prs_error_set(e, PRS_DOM_CAN, PRS_EINVAL, "value %lld does not fit type %s", (long long)v, ty->name);
  for (int i = 0; i < ty->size; i++) buf[i] = (uint8_t)((uint64_t)v >> (8 * i));
  *n = (size_t)ty->size;
  return PRS_OK;
}

prs_status prs_sdo_encode_f32(double v, uint8_t *buf, size_t *n, prs_error *e) {
  if (!isfinite(v)) return prs_error_set(e, PRS_DOM_CAN, PRS_EINVAL, "value %f is not finite", v);
  float f = (float)v;
  uint32_t w;
  memcpy(&w, &f, 4);
  for (int i = 0; i < 4; i++) buf[i] = (uint8_t)(w >> (8 * i));
  *n = 4;
  return PRS_OK;
}
