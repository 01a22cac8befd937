/* prs_sdo_value.h — the SDO value codec: CiA 301 basic types to and from
 * the little-endian bytes an SDO transfer carries.
 *
 * Pure C (no bus, no Lua) so that the range checks and sign extension are
 * unit-tested on their own and shared by every caller that types an object
 * by name (bus:sdo_read/sdo_write, bus:pdo_map). Types by their Lua names:
 * u8 i8 u16 i16 u32 i32 u64 i64 f32 (REAL32), str (VISIBLE_STRING, trailing
 * NULs dropped on decode) and bytes (DOMAIN / OCTET_STRING, as is). */
#ifndef PRS_SDO_VALUE_H
#define PRS_SDO_VALUE_H

#include <stddef.h>
#include <stdint.h>

#include "prs_error.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum { PRS_SDO_INT = 0, PRS_SDO_FLOAT, PRS_SDO_STR, PRS_SDO_BYTES } prs_sdo_kind;

typedef struct {
  const char *name; /* "u8", ... */
  prs_sdo_kind kind;
  int size;         /* bytes; 0 for str and bytes (any length) */
  int is_signed;
} prs_sdo_type;

/* The known type names, space-separated, for messages. */
#define PRS_SDO_TYPE_NAMES "u8 i8 u16 i16 u32 i32 u64 i64 f32 str bytes"

/* The type named name, NULL if there is none. */
const prs_sdo_type *prs_sdo_type_find(const char *name);

/* Untyped read: 1..8 bytes as an unsigned little-endian integer. */
uint64_t prs_sdo_le(const uint8_t *buf, size_t n);

/* Decode n received bytes as an integer type (sign-extended for i8..i64;
 * u64 keeps its bits in *v). Fails with PRS_EPROTO when n is not the type's
 * size: "3 bytes received, type u32 has 4". */
prs_status prs_sdo_decode_int(const prs_sdo_type *ty, const uint8_t *buf, size_t n, int64_t *v, prs_error *e);
/* f32 likewise. */
prs_status prs_sdo_decode_f32(const uint8_t *buf, size_t n, double *v, prs_error *e);
/* The length of a str or bytes value: str drops trailing NULs. */
size_t prs_sdo_decode_len(const prs_sdo_type *ty, const uint8_t *buf, size_t n);

/* Encode v into buf (at least 8 bytes), *n = the type's size. A value out
 * of the type's range is PRS_EINVAL: "value 300 does not fit type u8". */
prs_status prs_sdo_encode_int(const prs_sdo_type *ty, int64_t v, uint8_t *buf, size_t *n, prs_error *e);
/* A non-finite value is PRS_EINVAL; values beyond float round as C does. */
prs_status prs_sdo_encode_f32(double v, uint8_t *buf, size_t *n, prs_error *e);

#ifdef __cplusplus
}
#endif
#endif
