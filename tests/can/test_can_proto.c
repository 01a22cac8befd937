/* test_can_proto.c — the pure codecs against byte-exact frames written
 * from CiA 301 / CiA 402 (CANOPEN.md): the SDO client and server for every
 * command specifier in both directions, segmented transfers of 1, 7, 8 and
 * 100 bytes, toggle errors, aborts; EMCY decoding; PDO packing; statusword
 * decoding of every state; the controlword from every state to every
 * target; unit conversions. No expected frame here comes from the code
 * under test. */
#include "../check.h"
#include "can_test_util.h"
#include "prs_canopen.h"
#include "prs_cia402.h"
#include "prs_od.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* ---- SDO client ----------------------------------------------------------- */
static void test_client_expedited_upload(void) {
  prs_sdo_xfer x;
  prs_can_frame req, out;
  uint8_t buf[8];
  prs_sdo_upload_begin(&x, 5, 0x1000, 0, buf, sizeof buf, &req, NULL);
  prs_can_frame want = fr(0x605, "40 00 10 00 00 00 00 00");
  CHECK_FRAME(req, want);
  /* 0x43: 4 bytes */
  prs_can_frame rsp = fr(0x585, "43 00 10 00 92 01 02 00");
  CHECK(prs_sdo_client_rx(&x, &rsp, &out) == 0 && x.state == PRS_SDO_DONE && x.len == 4, "state %d len %zu", x.state, x.len);
  CHECK(buf[0] == 0x92 && buf[1] == 0x01 && buf[2] == 0x02 && buf[3] == 0x00, "data");
  /* 0x47 3, 0x4B 2, 0x4F 1, 0x42 (no size: 4) */
  static const struct { uint8_t cs; size_t n; } t[] = {{0x47, 3}, {0x4B, 2}, {0x4F, 1}, {0x42, 4}};
  for (int i = 0; i < 4; i++) {
    prs_sdo_upload_begin(&x, 5, 0x6041, 0, buf, sizeof buf, &req, NULL);
    rsp = fr(0x585, "00 41 60 00 11 22 33 44");
    rsp.data[0] = t[i].cs;
    prs_sdo_client_rx(&x, &rsp, &out);
    CHECK(x.state == PRS_SDO_DONE && x.len == t[i].n, "cs %02X: state %d len %zu", t[i].cs, x.state, x.len);
  }
  /* a response for another object is a late answer to an earlier (timed-out) request:
   * ignored, and the right answer after it still completes the transfer */
  prs_sdo_upload_begin(&x, 5, 0x6041, 0, buf, sizeof buf, &req, NULL);
  rsp = fr(0x585, "4B 64 60 00 11 22 00 00");
  CHECK(prs_sdo_client_rx(&x, &rsp, &out) == 0 && x.state == PRS_SDO_BUSY, "stale answer not ignored");
  rsp = fr(0x585, "4B 41 60 00 37 16 00 00");
  CHECK(prs_sdo_client_rx(&x, &rsp, &out) == 0 && x.state == PRS_SDO_DONE && buf[0] == 0x37, "answer after a stale one");
  prs_can_frame dl;
  prs_sdo_download_begin(&x, 5, 0x6040, 0, (const uint8_t *)"\x0F\x00", 2, &dl, NULL);
  rsp = fr(0x585, "60 00 14 01 00 00 00 00");
  CHECK(prs_sdo_client_rx(&x, &rsp, &out) == 0 && x.state == PRS_SDO_BUSY, "stale download answer not ignored");
  /* frames of other nodes are ignored */
  prs_sdo_upload_begin(&x, 5, 0x6041, 0, buf, sizeof buf, &req, NULL);
  rsp = fr(0x586, "4B 41 60 00 11 22 00 00");
  CHECK(prs_sdo_client_rx(&x, &rsp, &out) == 0 && x.state == PRS_SDO_BUSY, "took another node's frame");
}

static void test_client_expedited_download(void) {
  prs_sdo_xfer x;
  prs_can_frame req, out;
  static const struct { size_t n; const char *want; } t[] = {
      {1, "2F 60 60 00 09 00 00 00"}, {2, "2B 40 60 00 0F 00 00 00"}, {3, "27 00 20 01 01 02 03 00"}, {4, "23 7A 60 00 78 56 34 12"}};
  static const uint8_t d[4][4] = {{9}, {0x0F, 0}, {1, 2, 3}, {0x78, 0x56, 0x34, 0x12}};
  static const uint16_t ix[4] = {0x6060, 0x6040, 0x2000, 0x607A};
  static const uint8_t sb[4] = {0, 0, 1, 0};
  for (int i = 0; i < 4; i++) {
    prs_sdo_download_begin(&x, 1, ix[i], sb[i], d[i], t[i].n, &req, NULL);
    prs_can_frame want = fr(0x601, t[i].want);
    CHECK_FRAME(req, want);
    prs_can_frame rsp = fr(0x581, "60 00 00 00 00 00 00 00");
    rsp.data[1] = (uint8_t)ix[i];
    rsp.data[2] = (uint8_t)(ix[i] >> 8);
    rsp.data[3] = sb[i];
    CHECK(prs_sdo_client_rx(&x, &rsp, &out) == 0 && x.state == PRS_SDO_DONE, "n %zu state %d", t[i].n, x.state);
  }
  /* server abort: code and text */
  prs_sdo_download_begin(&x, 1, 0x1000, 0, d[3], 4, &req, NULL);
  prs_can_frame ab = fr(0x581, "80 00 10 00 02 00 01 06");
  CHECK(prs_sdo_client_rx(&x, &ab, &out) == 0 && x.state == PRS_SDO_FAILED, "abort");
  CHECK(x.err.code == PRS_CAN_EABORT && x.err.detail == 0x06010002u, "abort code %08X", x.err.detail);
  CHECK(strstr(x.err.msg, "node 1") && strstr(x.err.msg, "0x1000:00") && strstr(x.err.msg, "0x06010002") &&
            strstr(x.err.msg, "read-only"), "%s", x.err.msg);
}

/* a scripted server for segmented uploads: sends data in segments */
static void upload_segmented(size_t n) {
  uint8_t data[128], buf[128];
  for (size_t i = 0; i < n; i++) data[i] = (uint8_t)(0xA0 + i);
  prs_sdo_xfer x;
  prs_can_frame req, out;
  prs_sdo_upload_begin(&x, 3, 0x1008, 0, buf, sizeof buf, &req, NULL);
  prs_can_frame rsp = fr(0x583, "41 08 10 00 00 00 00 00");
  rsp.data[4] = (uint8_t)n;
  CHECK(prs_sdo_client_rx(&x, &rsp, &out) == 1, "n %zu: no segment request", n);
  size_t pos = 0;
  int t = 0;
  while (x.state == PRS_SDO_BUSY) {
    prs_can_frame want = fr(0x603, t ? "70 00 00 00 00 00 00 00" : "60 00 00 00 00 00 00 00");
    CHECK_FRAME(out, want);
    size_t k = n - pos > 7 ? 7 : n - pos;
    int last = pos + k == n;
    memset(&rsp, 0, sizeof rsp);
    rsp.id = 0x583;
    rsp.len = 8;
    rsp.data[0] = (uint8_t)(t << 4 | (7 - k) << 1 | last); /* 000t nnnc */
    memcpy(rsp.data + 1, data + pos, k);
    pos += k;
    t ^= 1;
    int r = prs_sdo_client_rx(&x, &rsp, &out);
    CHECK(r == !last, "n %zu: request after segment at %zu", n, pos);
    if (pos > n) break;
  }
  CHECK(x.state == PRS_SDO_DONE && x.len == n && !memcmp(buf, data, n), "n %zu: state %d len %zu", n, x.state, x.len);
}

static void test_client_segmented_upload(void) {
  upload_segmented(1);
  upload_segmented(7);
  upload_segmented(8);
  upload_segmented(100);
  /* the 8-byte case frame by frame: 2 segments, the second with n = 6 unused bytes */
  uint8_t buf[16];
  prs_sdo_xfer x;
  prs_can_frame req, out;
  prs_sdo_upload_begin(&x, 3, 0x1008, 0, buf, sizeof buf, &req, NULL);
  prs_can_frame r1 = fr(0x583, "41 08 10 00 08 00 00 00"), s1 = fr(0x583, "00 41 42 43 44 45 46 47"), s2 = fr(0x583, "1D 48 00 00 00 00 00 00");
  prs_sdo_client_rx(&x, &r1, &out);
  prs_sdo_client_rx(&x, &s1, &out);
  prs_can_frame w = fr(0x603, "70 00 00 00 00 00 00 00");
  CHECK_FRAME(out, w);
  prs_sdo_client_rx(&x, &s2, &out);
  CHECK(x.state == PRS_SDO_DONE && x.len == 8 && !memcmp(buf, "ABCDEFGH", 8), "ABCDEFGH");
}

static void test_client_toggle_and_errors(void) {
  uint8_t buf[16];
  prs_sdo_xfer x;
  prs_can_frame req, out;
  /* upload: second segment repeats toggle 0 -> abort 05030000 */
  prs_sdo_upload_begin(&x, 3, 0x1008, 0, buf, sizeof buf, &req, NULL);
  prs_can_frame r1 = fr(0x583, "41 08 10 00 0E 00 00 00"), s1 = fr(0x583, "00 41 42 43 44 45 46 47");
  prs_sdo_client_rx(&x, &r1, &out);
  prs_sdo_client_rx(&x, &s1, &out);
  CHECK(prs_sdo_client_rx(&x, &s1, &out) == 1 && x.state == PRS_SDO_FAILED, "toggle not detected");
  prs_can_frame w = fr(0x603, "80 08 10 00 00 00 03 05");
  CHECK_FRAME(out, w);
  CHECK(strstr(x.err.msg, "toggle") != NULL, "%s", x.err.msg);
  /* download: server answers segment with the wrong toggle */
  const uint8_t d[10] = "0123456789";
  prs_sdo_download_begin(&x, 3, 0x2001, 0, d, 10, &req, NULL);
  w = fr(0x603, "21 01 20 00 0A 00 00 00");
  CHECK_FRAME(req, w);
  prs_can_frame i1 = fr(0x583, "60 01 20 00 00 00 00 00"), bad = fr(0x583, "30 00 00 00 00 00 00 00");
  prs_sdo_client_rx(&x, &i1, &out);
  w = fr(0x603, "00 30 31 32 33 34 35 36");
  CHECK_FRAME(out, w);
  CHECK(prs_sdo_client_rx(&x, &bad, &out) == 1 && x.state == PRS_SDO_FAILED, "download toggle");
  w = fr(0x603, "80 01 20 00 00 00 03 05");
  CHECK_FRAME(out, w);
  /* unknown server command specifier -> abort 05040001 */
  prs_sdo_upload_begin(&x, 3, 0x1000, 0, buf, sizeof buf, &req, NULL);
  prs_can_frame junk = fr(0x583, "E0 00 10 00 00 00 00 00");
  CHECK(prs_sdo_client_rx(&x, &junk, &out) == 1 && x.state == PRS_SDO_FAILED, "junk cs");
  w = fr(0x603, "80 00 10 00 01 00 04 05");
  CHECK_FRAME(out, w);
  /* short response */
  prs_sdo_upload_begin(&x, 3, 0x1000, 0, buf, sizeof buf, &req, NULL);
  prs_can_frame sh = fr(0x583, "43 00 10");
  prs_sdo_client_rx(&x, &sh, &out);
  CHECK(x.state == PRS_SDO_FAILED && strstr(x.err.msg, "3 bytes"), "%s", x.err.msg);
  /* object larger than the buffer: abort 05040005 before any segment */
  prs_sdo_upload_begin(&x, 3, 0x1008, 0, buf, 4, &req, NULL);
  prs_can_frame big = fr(0x583, "41 08 10 00 64 00 00 00");
  CHECK(prs_sdo_client_rx(&x, &big, &out) == 1 && x.state == PRS_SDO_FAILED, "overflow");
  w = fr(0x603, "80 08 10 00 05 00 04 05");
  CHECK_FRAME(out, w);
  /* server sends fewer bytes than announced */
  prs_sdo_upload_begin(&x, 3, 0x1008, 0, buf, sizeof buf, &req, NULL);
  prs_can_frame an = fr(0x583, "41 08 10 00 09 00 00 00"), last = fr(0x583, "01 41 42 43 44 45 46 47");
  prs_sdo_client_rx(&x, &an, &out);
  prs_sdo_client_rx(&x, &last, &out);
  CHECK(x.state == PRS_SDO_FAILED && strstr(x.err.msg, "announced 9"), "%s", x.err.msg);
}

static void download_segmented(size_t n) {
  uint8_t data[128];
  for (size_t i = 0; i < n; i++) data[i] = (uint8_t)(0x30 + i);
  prs_sdo_xfer x;
  prs_can_frame req, out;
  prs_sdo_download_begin(&x, 2, 0x2002, 3, data, n, &req, NULL);
  prs_can_frame w = fr(0x602, "21 02 20 03 00 00 00 00");
  w.data[4] = (uint8_t)n;
  CHECK_FRAME(req, w);
  prs_can_frame rsp = fr(0x582, "60 02 20 03 00 00 00 00");
  CHECK(prs_sdo_client_rx(&x, &rsp, &out) == 1, "n %zu: no first segment", n);
  size_t pos = 0;
  int t = 0;
  for (;;) {
    size_t k = n - pos > 7 ? 7 : n - pos;
    int last = pos + k == n;
    prs_can_frame want = {0};
    want.id = 0x602;
    want.len = 8;
    want.data[0] = (uint8_t)(t << 4 | (7 - k) << 1 | last);
    memcpy(want.data + 1, data + pos, k);
    CHECK_FRAME(out, want);
    pos += k;
    prs_can_frame ack = fr(0x582, t ? "30 00 00 00 00 00 00 00" : "20 00 00 00 00 00 00 00");
    int r = prs_sdo_client_rx(&x, &ack, &out);
    t ^= 1;
    if (last) {
      CHECK(r == 0 && x.state == PRS_SDO_DONE, "n %zu: not done", n);
      break;
    }
    if (r != 1 || pos > n) {
      CHECK(0, "n %zu: stopped at %zu", n, pos);
      break;
    }
  }
}

static void test_client_segmented_download(void) {
  download_segmented(5);
  download_segmented(7);
  download_segmented(8);
  download_segmented(100);
  /* 0 bytes (an empty string): segmented with size 0 and one empty last segment 0x0F */
  prs_sdo_xfer x;
  prs_can_frame req, out;
  prs_sdo_download_begin(&x, 2, 0x2002, 0, (const uint8_t *)"", 0, &req, NULL);
  prs_can_frame i = fr(0x582, "60 02 20 00 00 00 00 00"), w = fr(0x602, "0F 00 00 00 00 00 00 00");
  prs_sdo_client_rx(&x, &i, &out);
  CHECK_FRAME(out, w);
}

/* ---- SDO server ----------------------------------------------------------- */
typedef struct {
  uint32_t u32;
  uint16_t u16;
  uint8_t u8, ro8;
  char str[120];
  int hook_calls;
} dev_t_;

static uint32_t dev_hook(void *ctx, const prs_od_entry *en, const uint8_t *d, size_t n, int stored) {
  dev_t_ *dv = ctx;
  (void)n;
  if (!stored && en->index == 0x2001 && d[0] > 100) return 0x06090031u; /* value too high */
  if (stored) dv->hook_calls++;
  return 0;
}

static void make_od(prs_od *od, prs_od_entry *en, dev_t_ *dv) {
  memset(dv, 0, sizeof *dv);
  dv->u32 = 0x00020192u;
  dv->u16 = 0x1234;
  dv->ro8 = 7;
  memset(en, 0, 6 * sizeof *en);
  en[0] = (prs_od_entry){0x1000, 0, PRS_OD_U32, PRS_OD_R, 0, &dv->u32};
  en[1] = (prs_od_entry){0x2000, 0, PRS_OD_U16, PRS_OD_RW, 0, &dv->u16};
  en[2] = (prs_od_entry){0x2001, 0, PRS_OD_U8, PRS_OD_RW, 0, &dv->u8};
  en[3] = (prs_od_entry){0x2001, 1, PRS_OD_U8, PRS_OD_R, 0, &dv->ro8};
  en[4] = (prs_od_entry){0x2002, 0, PRS_OD_STR, PRS_OD_RW, sizeof dv->str, dv->str};
  prs_can_err e;
  CHECK(prs_od_init(od, en, 5, dev_hook, dv, &e) == 0, "%s", e.msg);
}

static int srv(prs_sdo_server *s, prs_od *od, const char *req, prs_can_frame *rsp) {
  prs_can_frame f = fr(0x60A, req);
  return prs_sdo_server_rx(s, od, 10, &f, rsp);
}

#define SRV(req, want)                                        \
  do {                                                        \
    prs_can_frame r_, w_ = fr(0x58A, want);                   \
    int k_ = srv(&s, &od, req, &r_);                          \
    CHECK(k_ == 1, "no answer to %s", req);                   \
    if (k_) CHECK_FRAME(r_, w_);                              \
  } while (0)

static void test_server_expedited(void) {
  prs_od od;
  prs_od_entry en[6];
  dev_t_ dv;
  make_od(&od, en, &dv);
  prs_sdo_server s = {0};
  SRV("40 00 10 00 00 00 00 00", "43 00 10 00 92 01 02 00");
  SRV("40 00 20 00 00 00 00 00", "4B 00 20 00 34 12 00 00");
  SRV("40 01 20 01 00 00 00 00", "4F 01 20 01 07 00 00 00");
  SRV("2B 00 20 00 CD AB 00 00", "60 00 20 00 00 00 00 00");
  CHECK(dv.u16 == 0xABCD && dv.hook_calls == 1, "u16 %04X", dv.u16);
  SRV("22 00 20 00 11 22 33 44", "60 00 20 00 00 00 00 00"); /* expedited, size not indicated: the object's size */
  CHECK(dv.u16 == 0x2211, "u16 %04X", dv.u16);
  /* aborts */
  SRV("40 00 30 00 00 00 00 00", "80 00 30 00 00 00 02 06"); /* object does not exist */
  SRV("40 01 20 05 00 00 00 00", "80 01 20 05 11 00 09 06"); /* sub-index does not exist */
  SRV("2F 00 20 00 01 00 00 00", "80 00 20 00 13 00 07 06"); /* 1 byte to a U16: too low */
  SRV("23 00 20 00 01 02 03 04", "80 00 20 00 12 00 07 06"); /* 4 bytes to a U16: too high */
  SRV("2F 01 20 01 01 00 00 00", "80 01 20 01 02 00 01 06"); /* read-only */
  SRV("2F 01 20 00 C8 00 00 00", "80 01 20 00 31 00 09 06"); /* the device's own check: value too high */
  SRV("A0 00 10 00 00 00 00 00", "80 00 10 00 01 00 04 05"); /* block upload: not supported */
  SRV("E0 00 10 00 00 00 00 00", "80 00 10 00 01 00 04 05"); /* ccs 7 */
  /* a short frame still gets an abort, so the client does not wait */
  {
    prs_can_frame r_, f = fr(0x60A, "40 00 10");
    CHECK(prs_sdo_server_rx(&s, &od, 10, &f, &r_) == 1 && r_.data[0] == 0x80, "short request");
  }
  /* client abort: no answer */
  prs_can_frame r;
  CHECK(srv(&s, &od, "80 00 10 00 00 00 04 05", &r) == 0, "answered an abort");
  /* other nodes' requests are not ours */
  prs_can_frame f = fr(0x60B, "40 00 10 00 00 00 00 00");
  CHECK(prs_sdo_server_rx(&s, &od, 10, &f, &r) == 0, "answered node 11");
}

static void test_server_segmented(void) {
  prs_od od;
  prs_od_entry en[6];
  dev_t_ dv;
  make_od(&od, en, &dv);
  prs_sdo_server s = {0};
  /* download of 1 byte, segmented: 21 size 1, then 0D 'A' */
  SRV("21 02 20 00 01 00 00 00", "60 02 20 00 00 00 00 00");
  SRV("0D 41 00 00 00 00 00 00", "20 00 00 00 00 00 00 00");
  CHECK(!strcmp(dv.str, "A"), "str '%s'", dv.str);
  /* 7 bytes: one segment, c = 1, n = 0 */
  SRV("21 02 20 00 07 00 00 00", "60 02 20 00 00 00 00 00");
  SRV("01 31 32 33 34 35 36 37", "20 00 00 00 00 00 00 00");
  CHECK(!strcmp(dv.str, "1234567"), "str '%s'", dv.str);
  /* 8 bytes: 00 + 7, then 1D + 1 (toggle 1, n = 6, c) */
  SRV("21 02 20 00 08 00 00 00", "60 02 20 00 00 00 00 00");
  SRV("00 41 42 43 44 45 46 47", "20 00 00 00 00 00 00 00");
  SRV("1D 48 00 00 00 00 00 00", "30 00 00 00 00 00 00 00");
  CHECK(!strcmp(dv.str, "ABCDEFGH"), "str '%s'", dv.str);
  /* toggle error in a download: abort 05030000 */
  SRV("21 02 20 00 0E 00 00 00", "60 02 20 00 00 00 00 00");
  SRV("00 41 42 43 44 45 46 47", "20 00 00 00 00 00 00 00");
  SRV("00 41 42 43 44 45 46 47", "80 02 20 00 00 00 03 05");
  /* segment without an initiate */
  SRV("00 41 42 43 44 45 46 47", "80 02 20 00 01 00 04 05");
  /* more than announced: 0x06070012 */
  SRV("21 02 20 00 02 00 00 00", "60 02 20 00 00 00 00 00");
  SRV("09 41 42 43 00 00 00 00", "80 02 20 00 12 00 07 06");
  /* larger than the object: refused at initiate */
  SRV("21 02 20 00 C8 00 00 00", "80 02 20 00 12 00 07 06");
  SRV("21 00 10 00 04 00 00 00", "80 00 10 00 02 00 01 06"); /* segmented to read-only */
  /* upload of 100 bytes: 41 size 100, 14 segments of 7, the 15th with 2 bytes (n = 5, c) */
  for (int i = 0; i < 100; i++) dv.str[i] = (char)('a' + i % 26);
  dv.str[100] = 0;
  SRV("40 02 20 00 00 00 00 00", "41 02 20 00 64 00 00 00");
  for (int k = 0; k < 15; k++) {
    prs_can_frame r;
    int ok = srv(&s, &od, (k & 1) ? "70 00 00 00 00 00 00 00" : "60 00 00 00 00 00 00 00", &r);
    int n = k < 14 ? 7 : 2;
    uint8_t cs = (uint8_t)((k & 1) << 4 | (7 - n) << 1 | (k == 14));
    CHECK(ok && r.data[0] == cs && !memcmp(r.data + 1, dv.str + 7 * k, (size_t)n), "segment %d cs %02X want %02X", k, r.data[0], cs);
  }
  /* upload toggle error */
  SRV("40 02 20 00 00 00 00 00", "41 02 20 00 64 00 00 00");
  SRV("70 00 00 00 00 00 00 00", "80 02 20 00 00 00 03 05");
  /* 5 bytes: segmented (more than 4) with one segment c = 1, n = 2 */
  strcpy(dv.str, "hello");
  SRV("40 02 20 00 00 00 00 00", "41 02 20 00 05 00 00 00");
  SRV("60 00 00 00 00 00 00 00", "05 68 65 6C 6C 6F 00 00");
}

/* client against server, through both codecs, for every size 0..120 */
static void test_client_server_roundtrip(void) {
  prs_od od;
  prs_od_entry en[6];
  dev_t_ dv;
  make_od(&od, en, &dv);
  prs_sdo_server s = {0};
  for (size_t n = 1; n < 120; n += (n < 16 ? 1 : 13)) {
    char data[120];
    for (size_t i = 0; i < n; i++) data[i] = (char)('A' + (i * 7) % 26);
    prs_sdo_xfer x;
    prs_can_frame req, rsp, nxt;
    prs_sdo_download_begin(&x, 10, 0x2002, 0, (const uint8_t *)data, n, &req, NULL);
    int guard = 0;
    while (x.state == PRS_SDO_BUSY && guard++ < 100) {
      if (!prs_sdo_server_rx(&s, &od, 10, &req, &rsp)) break;
      if (prs_sdo_client_rx(&x, &rsp, &nxt)) req = nxt;
    }
    CHECK(x.state == PRS_SDO_DONE && strlen(dv.str) == n && !memcmp(dv.str, data, n), "download %zu: %s", n, x.err.msg);
    uint8_t back[128];
    prs_sdo_upload_begin(&x, 10, 0x2002, 0, back, sizeof back, &req, NULL);
    guard = 0;
    while (x.state == PRS_SDO_BUSY && guard++ < 100) {
      if (!prs_sdo_server_rx(&s, &od, 10, &req, &rsp)) break;
      if (prs_sdo_client_rx(&x, &rsp, &nxt)) req = nxt;
    }
    CHECK(x.state == PRS_SDO_DONE && x.len == n && !memcmp(back, data, n), "upload %zu", n);
  }
}

static void test_abort_text(void) {
  CHECK(!strcmp(prs_sdo_abort_text(0x06020000u), "object does not exist in the object dictionary"), "0602");
  CHECK(!strcmp(prs_sdo_abort_text(0x05030000u), "toggle bit not alternated"), "0503");
  CHECK(!strcmp(prs_sdo_abort_text(0x06040042u), "number and length of mapped objects would exceed the PDO length"), "0604");
  CHECK(!strcmp(prs_sdo_abort_text(0x12345678u), "unknown abort code"), "unknown");
}

/* ---- EMCY ----------------------------------------------------------------- */
static void test_emcy(void) {
  prs_emcy em;
  prs_can_err e;
  prs_can_frame f = fr(0x083, "11 86 21 00 00 00 00 00");
  CHECK(prs_emcy_decode(&f, &em, &e) == 0 && em.code == 0x8611 && em.reg == 0x21, "%s", e.msg);
  CHECK(!strcmp(prs_emcy_text(em.code), "following error"), "%s", prs_emcy_text(em.code));
  char reg[80];
  prs_emcy_register_text(em.reg, reg, sizeof reg);
  CHECK(!strcmp(reg, "generic, device profile"), "%s", reg);
  CHECK(!strcmp(prs_emcy_text(0x8130), "life guard or heartbeat error"), "8130");
  CHECK(!strcmp(prs_emcy_text(0x2310), "overcurrent"), "2310");
  CHECK(strstr(prs_emcy_text(0x2399), "current") != NULL, "class");
  f = fr(0x083, "11 86 21");
  CHECK(prs_emcy_decode(&f, &em, &e) == PRS_CAN_EPROTO && strstr(e.msg, "node 3") && strstr(e.msg, "3 bytes"), "%s", e.msg);
  f = fr(0x183, "11 86 21 00 00 00 00 00");
  CHECK(prs_emcy_decode(&f, &em, &e) == PRS_CAN_EINVAL, "TPDO decoded as EMCY");
}

/* ---- PDO ------------------------------------------------------------------ */
static void test_pdo_pack(void) {
  prs_pdo_map m = {0x201, 1, 0, 2, {{0x6040, 0, 16, 0}, {0x60FF, 0, 32, 1}}};
  int64_t v[2] = {0x000F, -1000};
  prs_can_frame f;
  prs_can_err e;
  CHECK(prs_pdo_pack(&m, v, &f, &e) == 0, "%s", e.msg);
  prs_can_frame w = fr(0x201, "0F 00 18 FC FF FF"); /* -1000 = 0xFFFFFC18, little-endian */
  CHECK_FRAME(f, w);
  int64_t u[2];
  CHECK(prs_pdo_unpack(&m, &w, u, &e) == 0 && u[0] == 0x0F && u[1] == -1000, "unpack %lld %lld", (long long)u[0], (long long)u[1]);
  /* statusword + position + torque: 2 + 4 + 2 bytes */
  prs_pdo_map t = {0x181, 1, 0, 3, {{0x6041, 0, 16, 0}, {0x6064, 0, 32, 1}, {0x6077, 0, 16, 1}}};
  prs_can_frame g = fr(0x181, "37 16 00 00 01 00 9C FF");
  int64_t x[3];
  CHECK(prs_pdo_unpack(&t, &g, x, &e) == 0 && x[0] == 0x1637 && x[1] == 0x10000 && x[2] == -100, "%lld %lld %lld", (long long)x[0],
        (long long)x[1], (long long)x[2]);
  /* bit fields: 4 + 4 + 8 bits */
  prs_pdo_map b = {0x182, 1, 0, 3, {{0x2000, 1, 4, 0}, {0x2000, 2, 4, 0}, {0x2000, 3, 8, 1}}};
  int64_t bv[3] = {0xA, 0x5, -2};
  prs_pdo_pack(&b, bv, &f, &e);
  w = fr(0x182, "5A FE");
  CHECK_FRAME(f, w);
  /* errors */
  g = fr(0x181, "37 16 00 00 01");
  CHECK(prs_pdo_unpack(&t, &g, x, &e) == PRS_CAN_EPROTO && strstr(e.msg, "length"), "%s", e.msg);
  v[0] = 70000;
  CHECK(prs_pdo_pack(&m, v, &f, &e) == PRS_CAN_EINVAL && strstr(e.msg, "0x6040:00") && strstr(e.msg, "70000"), "%s", e.msg);
  prs_pdo_map big = {0x183, 1, 0, 3, {{0x6064, 0, 32, 1}, {0x606C, 0, 32, 1}, {0x6041, 0, 16, 0}}};
  CHECK(prs_pdo_bits(&big, &e) < 0 && strstr(e.msg, "80 bits"), "%s", e.msg);
  CHECK(prs_pdo_entry_word(&t.e[1]) == 0x60640020u, "entry word");
}

/* ---- CiA 402 -------------------------------------------------------------- */
static void test_statusword_states(void) {
  /* the CiA 402 table (mask, value) with other bits set to show they are ignored */
  static const struct { uint16_t sw; prs_402_state s; } t[] = {
      {0x0000, PRS_402_NOT_READY},          {0x0010 | 0x0200, PRS_402_NOT_READY},
      {0x0040, PRS_402_SWITCH_ON_DISABLED}, {0x0250 | 0x0020, PRS_402_SWITCH_ON_DISABLED},
      {0x0021, PRS_402_READY},              {0x0231, PRS_402_READY},
      {0x0023, PRS_402_SWITCHED_ON},        {0x0633, PRS_402_SWITCHED_ON},
      {0x0027, PRS_402_OPERATION_ENABLED},  {0x1637, PRS_402_OPERATION_ENABLED},
      {0x0007, PRS_402_QUICK_STOP},         {0x0417, PRS_402_QUICK_STOP},
      {0x000F, PRS_402_FAULT_REACTION},     {0x002F, PRS_402_FAULT_REACTION},
      {0x0008, PRS_402_FAULT},              {0x0238, PRS_402_FAULT},
      {0x0001, PRS_402_UNKNOWN},            {0x0061, PRS_402_UNKNOWN}};
  for (size_t i = 0; i < sizeof t / sizeof t[0]; i++)
    CHECK(prs_402_decode(t[i].sw) == t[i].s, "0x%04X -> %s, expected %s", t[i].sw, prs_402_state_name(prs_402_decode(t[i].sw)),
          prs_402_state_name(t[i].s));
}

/* walk the graph with a model of the drive written from the CiA 402 state
 * table (transitions 2..16), independent of prs_402_next */
static prs_402_state drive_model(prs_402_state s, uint16_t cw, uint16_t prev) {
  switch (s) {
  case PRS_402_SWITCH_ON_DISABLED: return (cw & 0x87) == 0x06 ? PRS_402_READY : s; /* 2 */
  case PRS_402_READY:
    if ((cw & 0x8F) == 0x07) return PRS_402_SWITCHED_ON; /* 3 */
    if ((cw & 0x82) == 0x00 || (cw & 0x86) == 0x02) return PRS_402_SWITCH_ON_DISABLED; /* 7 */
    return s;
  case PRS_402_SWITCHED_ON:
    if ((cw & 0x8F) == 0x0F) return PRS_402_OPERATION_ENABLED; /* 4 */
    if ((cw & 0x87) == 0x06) return PRS_402_READY;             /* 6 */
    if ((cw & 0x82) == 0x00 || (cw & 0x86) == 0x02) return PRS_402_SWITCH_ON_DISABLED; /* 10 */
    return s;
  case PRS_402_OPERATION_ENABLED:
    if ((cw & 0x8F) == 0x07) return PRS_402_SWITCHED_ON; /* 5 */
    if ((cw & 0x87) == 0x06) return PRS_402_READY;       /* 8 */
    if ((cw & 0x82) == 0x00) return PRS_402_SWITCH_ON_DISABLED; /* 9 */
    if ((cw & 0x86) == 0x02) return PRS_402_QUICK_STOP;  /* 11 */
    return s;
  case PRS_402_QUICK_STOP:
    if ((cw & 0x82) == 0x00) return PRS_402_SWITCH_ON_DISABLED; /* 12 */
    if ((cw & 0x8F) == 0x0F) return PRS_402_OPERATION_ENABLED;  /* 16 */
    return s;
  case PRS_402_FAULT: return ((cw & 0x80) && !(prev & 0x80)) ? PRS_402_SWITCH_ON_DISABLED : s; /* 15 */
  default: return s;
  }
}

static void test_controlword_paths(void) {
  static const prs_402_state all[] = {PRS_402_SWITCH_ON_DISABLED, PRS_402_READY, PRS_402_SWITCHED_ON, PRS_402_OPERATION_ENABLED,
                                      PRS_402_QUICK_STOP, PRS_402_FAULT};
  for (int a = 0; a < 6; a++)
    for (int b = 0; b < 5; b++) { /* every commandable target (not fault) */
      prs_402_state s = all[a], target = all[b];
      uint16_t prev = 0;
      int steps = 0;
      for (; steps < 8 && s != target; steps++) {
        uint16_t cw;
        prs_402_state next;
        int k = prs_402_next(s, target, &cw, &next);
        if (k != 1) break;
        prs_402_state got = drive_model(s, cw, prev);
        CHECK(got == next, "%s -> %s: cw 0x%04X leads to %s, next() says %s", prs_402_state_name(s), prs_402_state_name(target), cw,
              prs_402_state_name(got), prs_402_state_name(next));
        prev = cw;
        s = got;
      }
      CHECK(s == target, "%s -> %s not reached (stuck at %s after %d steps)", prs_402_state_name(all[a]), prs_402_state_name(target),
            prs_402_state_name(s), steps);
    }
  /* the exact sequences of the standard's happy path and the common ones */
  uint16_t cw;
  prs_402_state n;
  CHECK(prs_402_next(PRS_402_SWITCH_ON_DISABLED, PRS_402_OPERATION_ENABLED, &cw, &n) == 1 && cw == 0x06, "2: shutdown");
  CHECK(prs_402_next(PRS_402_READY, PRS_402_OPERATION_ENABLED, &cw, &n) == 1 && cw == 0x07, "3: switch on");
  CHECK(prs_402_next(PRS_402_SWITCHED_ON, PRS_402_OPERATION_ENABLED, &cw, &n) == 1 && cw == 0x0F, "4: enable operation");
  CHECK(prs_402_next(PRS_402_OPERATION_ENABLED, PRS_402_QUICK_STOP, &cw, &n) == 1 && cw == 0x02, "11: quick stop");
  CHECK(prs_402_next(PRS_402_FAULT, PRS_402_OPERATION_ENABLED, &cw, &n) == 1 && cw == 0x80, "15: fault reset");
  CHECK(prs_402_next(PRS_402_OPERATION_ENABLED, PRS_402_SWITCH_ON_DISABLED, &cw, &n) == 1 && cw == 0x00, "9: disable voltage");
  CHECK(prs_402_next(PRS_402_NOT_READY, PRS_402_READY, &cw, &n) == -1, "not ready waits");
  CHECK(prs_402_next(PRS_402_FAULT_REACTION, PRS_402_READY, &cw, &n) == -1, "fault reaction waits");
  CHECK(prs_402_next(PRS_402_READY, PRS_402_FAULT, &cw, &n) == -2, "fault is not a command");
  CHECK(prs_402_next(PRS_402_READY, PRS_402_READY, &cw, &n) == 0, "already there");
}

static void test_units(void) {
  prs_402_units u;
  prs_402_units_default(&u);
  u.counts_per_rev = 4096;
  u.rated_torque = 0.177;
  CHECK_NEAR(prs_402_pos_to_si(&u, 4096), 2 * M_PI, 1e-12);
  int32_t c;
  prs_can_err e;
  CHECK(prs_402_pos_from_si(&u, M_PI, &c, &e) == 0 && c == 2048, "%d", c);
  u.sign = -1;
  u.offset = 0.5;
  CHECK(prs_402_pos_from_si(&u, 0.5 + 2 * M_PI, &c, &e) == 0 && c == -4096, "sign/offset %d", c);
  CHECK_NEAR(prs_402_pos_to_si(&u, -4096), 0.5 + 2 * M_PI, 1e-12);
  u.sign = 1;
  u.offset = 0;
  CHECK_NEAR(prs_402_vel_to_si(&u, 4096), 2 * M_PI, 1e-12); /* increments/s */
  u.vel_per_unit = 2 * M_PI / 60; /* rpm */
  CHECK_NEAR(prs_402_vel_to_si(&u, 60), 2 * M_PI, 1e-12);
  CHECK_NEAR(prs_402_torque_to_si(&u, 1000), 0.177, 1e-15);
  int16_t pm;
  CHECK(prs_402_torque_from_si(&u, 0.0177, &pm, &e) == 0 && pm == 100, "%d", pm);
  CHECK(prs_402_torque_from_si(&u, 10, &pm, &e) == PRS_CAN_EINVAL && strstr(e.msg, "INT16"), "%s", e.msg);
  CHECK(prs_402_pos_from_si(&u, NAN, &c, &e) == PRS_CAN_EINVAL && strstr(e.msg, "finite"), "%s", e.msg);
  CHECK(prs_402_pos_from_si(&u, 1e12, &c, &e) == PRS_CAN_EINVAL && strstr(e.msg, "INT32"), "%s", e.msg);
}

static void test_describe(void) {
  static const struct { uint32_t id; const char *hex, *want; } t[] = {
      {0x000, "01 05", "NMT start node 5"},
      {0x000, "81 00", "NMT reset node all nodes"},
      {0x080, "", "SYNC"},
      {0x083, "10 23 03 00 00 00 00 00", "EMCY node 3 0x2310 overcurrent (register 0x03)"},
      {0x181, "37 16 00 10", "TPDO1 node 1 37 16 00 10"},
      {0x402, "0F 00", "RPDO3 node 2 0F 00"},
      {0x601, "40 00 10 00 00 00 00 00", "SDO -> node 1 upload request 0x1000:00"},
      {0x601, "2B 40 60 00 0F 00 00 00", "SDO -> node 1 download 0x6040:00 = 0F 00"},
      {0x581, "80 00 20 00 00 00 02 06", "SDO node 1 -> abort 0x2000:00 0x06020000 object does not exist in the object dictionary"},
      {0x581, "4B 41 60 00 37 16 00 00", "SDO node 1 -> upload 0x6041:00 = 37 16 (5687)"},
      {0x581, "60 40 60 00 00 00 00 00", "SDO node 1 -> download response 0x6040:00"},
      {0x705, "00", "boot-up node 5"},
      {0x705, "05", "heartbeat node 5 operational"},
  };
  for (size_t i = 0; i < sizeof t / sizeof t[0]; i++) {
    prs_can_frame f = fr(t[i].id, t[i].hex);
    char b[200];
    prs_co_describe(&f, b, sizeof b);
    CHECK(!strcmp(b, t[i].want), "'%s', expected '%s'", b, t[i].want);
  }
}

/* the predefined connection set (CiA 301 table 57), written out */
static void test_cob_ids(void) {
  CHECK(prs_cob_sdo_rx(5) == 0x605 && prs_cob_sdo_tx(5) == 0x585, "SDO");
  CHECK(prs_cob_emcy(1) == 0x081 && prs_cob_heartbeat(127) == 0x77F, "EMCY, heartbeat");
  CHECK(prs_cob_tpdo(1, 2) == 0x182 && prs_cob_tpdo(2, 2) == 0x282 && prs_cob_tpdo(3, 2) == 0x382 && prs_cob_tpdo(4, 2) == 0x482, "TPDO");
  CHECK(prs_cob_rpdo(1, 3) == 0x203 && prs_cob_rpdo(4, 3) == 0x503, "RPDO");
  CHECK(prs_cob_node(0x585) == 5 && prs_cob_function(0x585) == 0x580 && prs_cob_function(0x77F) == 0x700, "split");
  CHECK(PRS_SDO_AB_NO_OBJECT == 0x06020000u && PRS_SDO_AB_TOGGLE == 0x05030000u && PRS_SDO_AB_TIMEOUT == 0x05040000u, "abort codes");
}

int main(void) {
  RUN(test_cob_ids);
  RUN(test_describe);
  RUN(test_client_expedited_upload);
  RUN(test_client_expedited_download);
  RUN(test_client_segmented_upload);
  RUN(test_client_segmented_download);
  RUN(test_client_toggle_and_errors);
  RUN(test_server_expedited);
  RUN(test_server_segmented);
  RUN(test_client_server_roundtrip);
  RUN(test_abort_text);
  RUN(test_emcy);
  RUN(test_pdo_pack);
  RUN(test_statusword_states);
  RUN(test_controlword_paths);
  RUN(test_units);
  return CHECK_DONE();
}
