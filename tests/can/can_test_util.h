/* can_test_util.h — frames written as hex text in the tests, so each
 * expected frame reads like the CiA 301 tables it comes from. */
#ifndef CAN_TEST_UTIL_H
#define CAN_TEST_UTIL_H

#include "prs_can.h"

#include <stdlib.h>
#include <string.h>

/* fr(0x601, "40 00 10 00 00 00 00 00") */
static inline prs_can_frame fr(uint32_t id, const char *hex) {
  prs_can_frame f;
  memset(&f, 0, sizeof f);
  f.id = id;
  const char *p = hex;
  while (*p) {
    while (*p == ' ') p++;
    if (!*p) break;
    char b[3] = {p[0], p[1], 0};
    f.data[f.len++] = (uint8_t)strtoul(b, NULL, 16);
    p += 2;
  }
  return f;
}

static inline int same(const prs_can_frame *a, const prs_can_frame *b) {
  return a->id == b->id && a->len == b->len && !memcmp(a->data, b->data, a->len);
}

static inline const char *ftxt(const prs_can_frame *f) {
  static char buf[4][40];
  static int k;
  k = (k + 1) % 4;
  if (prs_can_format(f, buf[k], sizeof buf[k]) < 0) snprintf(buf[k], sizeof buf[k], "(bad frame)");
  return buf[k];
}

#define CHECK_FRAME(got, want) CHECK(same(&(got), &(want)), "frame %s, expected %s", ftxt(&(got)), ftxt(&(want)))

#endif
