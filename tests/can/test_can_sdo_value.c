/* test_can_sdo_value.c — the SDO value codec on its own: every type's size,
 * sign extension at the edges, range checks at both ends of every integer
 * type, f32 bytes (IEEE 754 little-endian), str/bytes lengths. Expected
 * bytes are written by hand from CiA 301, not produced by the code. */
#include "../check.h"
#include "prs_sdo_value.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

static void test_types(void) {
  static const struct { const char *n; int size, sgn; prs_sdo_kind k; } t[] = {
      {"u8", 1, 0, PRS_SDO_INT},  {"i8", 1, 1, PRS_SDO_INT},  {"u16", 2, 0, PRS_SDO_INT}, {"i16", 2, 1, PRS_SDO_INT},
      {"u32", 4, 0, PRS_SDO_INT}, {"i32", 4, 1, PRS_SDO_INT}, {"u64", 8, 0, PRS_SDO_INT}, {"i64", 8, 1, PRS_SDO_INT},
      {"f32", 4, 1, PRS_SDO_FLOAT}, {"str", 0, 0, PRS_SDO_STR}, {"bytes", 0, 0, PRS_SDO_BYTES}};
  for (size_t i = 0; i < sizeof t / sizeof t[0]; i++) {
    const prs_sdo_type *ty = prs_sdo_type_find(t[i].n);
    CHECK(ty && ty->size == t[i].size && ty->is_signed == t[i].sgn && ty->kind == t[i].k, "type %s", t[i].n);
    CHECK(strstr(PRS_SDO_TYPE_NAMES, t[i].n) != NULL, "%s listed", t[i].n);
  }
  CHECK(prs_sdo_type_find("u24") == NULL && prs_sdo_type_find("") == NULL && prs_sdo_type_find(NULL) == NULL, "unknown");
}

static void test_decode_int(void) {
  prs_error e;
  int64_t v = 0;
  const uint8_t ff[8] = {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF};
  CHECK(!prs_sdo_decode_int(prs_sdo_type_find("u8"), ff, 1, &v, &e) && v == 255, "u8 %lld", (long long)v);
  CHECK(!prs_sdo_decode_int(prs_sdo_type_find("i8"), ff, 1, &v, &e) && v == -1, "i8 %lld", (long long)v);
  CHECK(!prs_sdo_decode_int(prs_sdo_type_find("u16"), ff, 2, &v, &e) && v == 65535, "u16");
  CHECK(!prs_sdo_decode_int(prs_sdo_type_find("i16"), ff, 2, &v, &e) && v == -1, "i16");
  CHECK(!prs_sdo_decode_int(prs_sdo_type_find("u32"), ff, 4, &v, &e) && v == 4294967295LL, "u32");
  CHECK(!prs_sdo_decode_int(prs_sdo_type_find("i32"), ff, 4, &v, &e) && v == -1, "i32");
  CHECK(!prs_sdo_decode_int(prs_sdo_type_find("i64"), ff, 8, &v, &e) && v == -1, "i64");
  CHECK(!prs_sdo_decode_int(prs_sdo_type_find("u64"), ff, 8, &v, &e) && (uint64_t)v == UINT64_MAX, "u64 keeps its bits");
  const uint8_t sw[2] = {0x37, 0x06}; /* 0x0637, little-endian */
  CHECK(!prs_sdo_decode_int(prs_sdo_type_find("u16"), sw, 2, &v, &e) && v == 0x0637, "u16 0x%llX", (long long)v);
  const uint8_t m80[1] = {0x80};
  CHECK(!prs_sdo_decode_int(prs_sdo_type_find("i8"), m80, 1, &v, &e) && v == -128, "i8 -128");
  const uint8_t i32min[4] = {0, 0, 0, 0x80};
  CHECK(!prs_sdo_decode_int(prs_sdo_type_find("i32"), i32min, 4, &v, &e) && v == INT32_MIN, "i32 min");
  CHECK(prs_sdo_decode_int(prs_sdo_type_find("u32"), ff, 3, &v, &e) == PRS_EPROTO &&
            !strcmp(e.msg, "3 bytes received, type u32 has 4"), "size mismatch: %s", e.msg);
  CHECK(prs_sdo_decode_int(prs_sdo_type_find("str"), ff, 3, &v, &e) == PRS_EINVAL, "str is no integer");
  CHECK(prs_sdo_le(sw, 2) == 0x0637 && prs_sdo_le(ff, 0) == 0, "untyped");
}

static void test_encode_int(void) {
  static const struct { const char *n; long long lo, hi; } t[] = {
      {"u8", 0, 255}, {"i8", -128, 127}, {"u16", 0, 65535}, {"i16", -32768, 32767},
      {"u32", 0, 4294967295LL}, {"i32", -2147483648LL, 2147483647LL}};
  prs_error e;
  uint8_t b[8];
  size_t n;
  for (size_t i = 0; i < sizeof t / sizeof t[0]; i++) {
    const prs_sdo_type *ty = prs_sdo_type_find(t[i].n);
    CHECK(!prs_sdo_encode_int(ty, t[i].lo, b, &n, &e) && n == (size_t)ty->size, "%s lo", t[i].n);
    CHECK(!prs_sdo_encode_int(ty, t[i].hi, b, &n, &e), "%s hi", t[i].n);
    CHECK(prs_sdo_encode_int(ty, t[i].lo - 1, b, &n, &e) == PRS_EINVAL && strstr(e.msg, "does not fit type"), "%s lo-1: %s", t[i].n, e.msg);
    CHECK(prs_sdo_encode_int(ty, t[i].hi + 1, b, &n, &e) == PRS_EINVAL, "%s hi+1", t[i].n);
  }
  CHECK(prs_sdo_encode_int(prs_sdo_type_find("u8"), 300, b, &n, &e) == PRS_EINVAL && !strcmp(e.msg, "value 300 does not fit type u8"), "%s", e.msg);
  CHECK(!prs_sdo_encode_int(prs_sdo_type_find("i16"), -2, b, &n, &e) && n == 2 && b[0] == 0xFE && b[1] == 0xFF, "i16 -2");
  CHECK(!prs_sdo_encode_int(prs_sdo_type_find("u32"), 0x01020304, b, &n, &e) && b[0] == 4 && b[1] == 3 && b[2] == 2 && b[3] == 1, "LE");
  CHECK(!prs_sdo_encode_int(prs_sdo_type_find("i64"), INT64_MIN, b, &n, &e) && n == 8 && b[7] == 0x80 && b[0] == 0, "i64 min");
  CHECK(!prs_sdo_encode_int(prs_sdo_type_find("u64"), -1, b, &n, &e) && b[7] == 0xFF, "u64: all 64 bits pass");
  CHECK(prs_sdo_encode_int(prs_sdo_type_find("f32"), 1, b, &n, &e) == PRS_EINVAL, "f32 is no integer");
}

static void test_f32(void) {
  prs_error e;
  uint8_t b[8];
  size_t n;
  double v;
  CHECK(!prs_sdo_encode_f32(1.5, b, &n, &e) && n == 4 && b[0] == 0 && b[1] == 0 && b[2] == 0xC0 && b[3] == 0x3F, "1.5 = 3FC00000");
  CHECK(!prs_sdo_decode_f32(b, 4, &v, &e) && v == 1.5, "round trip");
  const uint8_t m2[4] = {0, 0, 0, 0xC0};
  CHECK(!prs_sdo_decode_f32(m2, 4, &v, &e) && v == -2.0, "-2");
  CHECK(prs_sdo_encode_f32(NAN, b, &n, &e) == PRS_EINVAL && strstr(e.msg, "not finite"), "nan: %s", e.msg);
  CHECK(prs_sdo_encode_f32(INFINITY, b, &n, &e) == PRS_EINVAL, "inf");
  CHECK(prs_sdo_decode_f32(m2, 2, &v, &e) == PRS_EPROTO, "f32 of 2 bytes");
}

static void test_strings(void) {
  const uint8_t s[6] = {'E', 'P', 'O', 'S', 0, 0};
  CHECK(prs_sdo_decode_len(prs_sdo_type_find("str"), s, 6) == 4, "str drops trailing NULs");
  CHECK(prs_sdo_decode_len(prs_sdo_type_find("bytes"), s, 6) == 6, "bytes as is");
  CHECK(prs_sdo_decode_len(prs_sdo_type_find("str"), s + 4, 2) == 0, "all NULs");
}

int main(void) {
  RUN(test_types);
  RUN(test_decode_int);
  RUN(test_encode_int);
  RUN(test_f32);
  RUN(test_strings);
  return CHECK_DONE();
}
