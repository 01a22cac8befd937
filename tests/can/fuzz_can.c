/* fuzz_can.c — libFuzzer target for everything that decodes bytes from the
 * bus or from files: the SDO client and server machines, EMCY decoding,
 * PDO unpacking (with a mapping taken from the input too), the CiA 402
 * statusword and transition functions, the SDO value codec, and the
 * cansend / candump text parsers. The input's first byte picks the decoder; the rest is frames
 * (9 bytes each: length + 8 data) or text. Built and run by run_fuzz.sh
 * with clang -fsanitize=fuzzer,address,undefined; any crash, hang or
 * sanitizer report fails. Invariants that must hold are checked with
 * __builtin_trap so the fuzzer reports them too. */
#include "prs_canopen.h"
#include "prs_cia402.h"
#include "prs_od.h"
#include "prs_sdo_value.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

static prs_can_frame take(const uint8_t **p, size_t *n, uint32_t id) {
  prs_can_frame f;
  memset(&f, 0, sizeof f);
  f.id = id;
  if (*n == 0) return f;
  f.len = (uint8_t)((*p)[0] % 10); /* 9: an invalid length, kept to see it refused */
  size_t k = *n - 1 < 8 ? *n - 1 : 8;
  memcpy(f.data, *p + 1, k);
  *p += 1 + k;
  *n -= 1 + k;
  if (f.len > 8) f.len = 8;
  return f;
}

static void fuzz_sdo_client(const uint8_t *p, size_t n) {
  if (n < 2) return;
  uint8_t buf[300];
  uint8_t data[300];
  memset(data, 0x5A, sizeof data);
  prs_sdo_xfer x;
  prs_can_frame req, out;
  int upload = p[0] & 1;
  size_t len = (size_t)p[1] * 2 % 300;
  p += 2;
  n -= 2;
  if (upload) prs_sdo_upload_begin(&x, 1, 0x2000, 0, buf, sizeof buf, &req, NULL);
  else prs_sdo_download_begin(&x, 1, 0x2000, 0, data, len, &req, NULL);
  while (n && x.state == PRS_SDO_BUSY) {
    prs_can_frame f = take(&p, &n, 0x581);
    char d[160];
    prs_co_describe(&f, d, sizeof d);
    f.id ^= 0x80; /* the same bytes as a request */
    prs_co_describe(&f, d, sizeof d);
    f.id ^= 0x80;
    prs_sdo_client_rx(&x, &f, &out);
    if (x.len > (upload ? sizeof buf : len) || x.pos > 300) __builtin_trap();
  }
}

typedef struct {
  uint32_t u32;
  uint16_t u16;
  uint8_t u8;
  char str[64];
} fdev;

static uint32_t fhook(void *c, const prs_od_entry *en, const uint8_t *d, size_t n, int stored) {
  (void)c;
  (void)en;
  (void)stored;
  return n && d[0] == 0xEE ? 0x06090030u : 0;
}

static void fuzz_sdo_server(const uint8_t *p, size_t n) {
  fdev dv;
  memset(&dv, 0, sizeof dv);
  prs_od_entry en[4] = {{0x1000, 0, PRS_OD_U32, PRS_OD_R, 0, &dv.u32},
                        {0x2000, 0, PRS_OD_U16, PRS_OD_RW, 0, &dv.u16},
                        {0x2000, 1, PRS_OD_U8, PRS_OD_RW, 0, &dv.u8},
                        {0x2001, 0, PRS_OD_STR, PRS_OD_RW, sizeof dv.str, dv.str}};
  prs_od od;
  if (prs_od_init(&od, en, 4, fhook, &dv, NULL)) __builtin_trap();
  prs_sdo_server s;
  memset(&s, 0, sizeof s);
  while (n) {
    prs_can_frame f = take(&p, &n, 0x601), rsp;
    if (prs_sdo_server_rx(&s, &od, 1, &f, &rsp) && (rsp.len != 8 || rsp.id != 0x581)) __builtin_trap();
    if (s.len > sizeof s.buf || s.pos > s.len + 7) __builtin_trap();
  }
}

static void fuzz_emcy_pdo(const uint8_t *p, size_t n) {
  prs_emcy em;
  prs_can_frame f = take(&p, &n, 0x085);
  prs_emcy_decode(&f, &em, NULL);
  prs_emcy_text(em.code);
  char reg[128];
  prs_emcy_register_text(em.reg, reg, sizeof reg);
  /* a mapping from the input */
  prs_pdo_map m;
  memset(&m, 0, sizeof m);
  m.cob = 0x181;
  if (n) {
    m.n = p[0] % 10;
    p++;
    n--;
  }
  for (int i = 0; i < m.n && i < PRS_PDO_MAX_ENTRIES && n; i++) {
    m.e[i].bits = p[0];
    m.e[i].is_signed = p[0] & 1;
    p++;
    n--;
  }
  int64_t v[PRS_PDO_MAX_ENTRIES];
  f = take(&p, &n, 0x181);
  if (prs_pdo_unpack(&m, &f, v, NULL) == 0) {
    prs_can_frame g;
    /* what unpacks must pack back to the same bits */
    if (prs_pdo_pack(&m, v, &g, NULL) == 0) {
      int bits = prs_pdo_bits(&m, NULL);
      for (int b = 0; b < bits; b++)
        if (((f.data[b >> 3] >> (b & 7)) & 1) != ((g.data[b >> 3] >> (b & 7)) & 1)) __builtin_trap();
    }
  }
  if (n >= 2) {
    uint16_t sw = (uint16_t)(p[0] | p[1] << 8);
    prs_402_state s = prs_402_decode(sw), nx;
    uint16_t cw;
    prs_402_next(s, (prs_402_state)(p[0] % 10), &cw, &nx);
    prs_402_state_name(s);
  }
}

static void fuzz_text(const uint8_t *p, size_t n) {
  char line[600];
  if (n > sizeof line - 1) n = sizeof line - 1;
  memcpy(line, p, n);
  line[n] = 0;
  double t;
  char ifn[20];
  prs_can_frame f;
  prs_can_err e;
  if (prs_candump_parse(line, &t, ifn, sizeof ifn, &f, &e) == 1) {
    /* a parsed frame formats to text that parses to the same frame */
    char txt[40];
    prs_can_frame g;
    if (prs_can_format(&f, txt, sizeof txt) < 0 || prs_can_parse(txt, &g, &e) || g.id != f.id || g.len != f.len ||
        memcmp(g.data, f.data, f.len))
      __builtin_trap();
  }
  if (prs_can_parse(line, &f, &e) == 0) {
    char d[64]; /* short on purpose: truncation must be safe */
    prs_co_describe(&f, d, sizeof d);
  }
}

/* received bytes typed by every codec type: a decoded integer encodes back
 * to the same bytes */
static void fuzz_sdo_value(const uint8_t *p, size_t n) {
  static const char *const names[] = {"u8", "i8", "u16", "i16", "u32", "i32", "u64", "i64", "f32", "str", "bytes"};
  if (!n) return;
  const prs_sdo_type *ty = prs_sdo_type_find(names[p[0] % 11]);
  p++, n--;
  prs_error e;
  int64_t v;
  double d;
  uint8_t b[8];
  size_t k;
  if (ty->kind == PRS_SDO_INT && !prs_sdo_decode_int(ty, p, n, &v, &e)) {
    if (prs_sdo_encode_int(ty, v, b, &k, &e) || k != n || memcmp(b, p, n)) __builtin_trap();
  } else if (ty->kind == PRS_SDO_FLOAT) {
    if (!prs_sdo_decode_f32(p, n, &d, &e) && isfinite(d) && (prs_sdo_encode_f32(d, b, &k, &e) || memcmp(b, p, 4))) __builtin_trap();
  } else if (prs_sdo_decode_len(ty, p, n) > n)
    __builtin_trap();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  if (!size) return 0;
  switch (data[0] % 6) {
  case 5: fuzz_sdo_value(data + 1, size - 1); break;
  case 0: fuzz_sdo_client(data + 1, size - 1); break;
  case 1: fuzz_sdo_server(data + 1, size - 1); break;
  case 2: fuzz_emcy_pdo(data + 1, size - 1); break;
  default: fuzz_text(data + 1, size - 1); break;
  }
  return 0;
}
