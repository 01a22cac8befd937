/* test_can_robust.c — the master against a bus that misbehaves, on the
 * virtual bus: a server that answers late (after timeout x tries) and
 * applies the write anyway, late answers of another kind landing in the next
 * transfer, transfers abandoned by their caller, a second master producing
 * this master's COB-IDs (SYNC, RPDO, NMT; a SYNC flood), nodes nobody
 * declared. Each check can fail on a master that aborts on a late answer,
 * reports an applied write as failed, leaves a transfer pending or takes a
 * foreign frame for its own. */
#include "../check.h"
#include "can_test_util.h"
#include "co_evlog.h"
#include "prs_canopen.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* A slow SDO server for one node: every request is answered `delay` s after
 * it arrived (the first `nslow` requests; later ones after `fast`), and a
 * download is applied when it arrives, answered or not, as a busy device
 * does. Objects are a small table of 32-bit values; `wo` marks one
 * write-only (uploads of it abort 0x06010001); `clobber` makes the device
 * store clobber instead of the value written (a write that did not take). */
#define MAXQ 64
typedef struct {
  prs_can_transport *t;
  uint8_t node;
  double delay, fast;
  int nslow, nreq;
  int silent_uploads; /* uploads are never answered */
  int inorder;        /* answers in the order of the requests, as a CiA 301 server does */
  struct { prs_can_frame f; double at; } q[MAXQ];
  int nq;
  struct { uint16_t index; uint8_t sub; uint32_t v; } obj[8];
  int nobj;
  uint16_t wo_index;
  int clobber;
  uint32_t clobber_v;
  prs_can_frame seen[256];
  int nseen;
} slow_t;

static uint32_t *slot(slow_t *p, uint16_t ix, uint8_t sb) {
  for (int i = 0; i < p->nobj; i++)
    if (p->obj[i].index == ix && p->obj[i].sub == sb) return &p->obj[i].v;
  p->obj[p->nobj].index = ix, p->obj[p->nobj].sub = sb, p->obj[p->nobj].v = 0;
  return &p->obj[p->nobj++].v;
}

static void slow_step(void *c, double now) {
  slow_t *p = c;
  prs_can_frame f;
  while (prs_can_recv(p->t, &f, NULL) == 1) {
    if (p->nseen < 256) p->seen[p->nseen++] = f;
    if (f.id != 0x600u + p->node || f.data[0] == 0x80) continue; /* client aborts change nothing here */
    uint16_t ix = (uint16_t)(f.data[1] | f.data[2] << 8);
    uint8_t sb = f.data[3];
    prs_can_frame r = {0};
    r.id = 0x580u + p->node;
    r.len = 8;
    memcpy(r.data + 1, f.data + 1, 3);
    if ((f.data[0] & 0xE3) == 0x23) { /* expedited download: applied on arrival */
      uint32_t v = (uint32_t)f.data[4] | (uint32_t)f.data[5] << 8 | (uint32_t)f.data[6] << 16 | (uint32_t)f.data[7] << 24;
      int n = 4 - ((f.data[0] >> 2) & 3);
      if (n < 4) v &= (1u << (8 * n)) - 1;
      *slot(p, ix, sb) = p->clobber ? p->clobber_v : v;
      r.data[0] = 0x60;
    } else if (f.data[0] == 0x40) {
      if (p->silent_uploads) continue;
      if (ix == p->wo_index) {
        r.data[0] = 0x80;
        r.data[4] = 0x01, r.data[5] = 0x00, r.data[6] = 0x01, r.data[7] = 0x06;
      } else {
        uint32_t v = *slot(p, ix, sb);
        r.data[0] = 0x43;
        for (int i = 0; i < 4; i++) r.data[4 + i] = (uint8_t)(v >> (8 * i));
      }
    } else
      continue;
    double d = p->nreq++ < p->nslow ? p->delay : p->fast;
    if (p->nq < MAXQ) {
      p->q[p->nq].f = r;
      p->q[p->nq].at = now + d;
      if (p->inorder && p->nq && p->q[p->nq].at < p->q[p->nq - 1].at) p->q[p->nq].at = p->q[p->nq - 1].at;
      p->nq++;
    }
  }
  for (int i = 0; i < p->nq;) {
    if (p->q[i].at <= now + 1e-12) {
      prs_can_send(p->t, &p->q[i].f, NULL);
      memmove(&p->q[i], &p->q[i + 1], (size_t)(p->nq - i - 1) * sizeof p->q[0]);
      p->nq--;
    } else
      i++;
  }
}

static double slow_next(void *c, double now) {
  (void)now;
  slow_t *p = c;
  double t = 1e300;
  for (int i = 0; i < p->nq; i++)
    if (p->q[i].at < t) t = p->q[i].at;
  return t;
}


typedef struct {
  prs_vbus *b;
  prs_can_transport *tm, *tp, *tx; /* master, slow server, a second sender */
  prs_co_master *m;
  slow_t p;
  evlog log;
} bench_t;

static void setup(bench_t *r, uint8_t node) {
  prs_can_err e;
  memset(r, 0, sizeof *r);
  r->b = prs_vbus_new();
  r->tm = prs_vbus_endpoint(r->b, &e);
  r->tp = prs_vbus_endpoint(r->b, &e);
  r->tx = prs_vbus_endpoint(r->b, &e);
  r->p.t = r->tp;
  r->p.node = node;
  prs_vbus_agent a = {slow_step, slow_next, &r->p};
  prs_vbus_add_agent(r->b, &a, &e);
  r->m = prs_co_new(r->tm, &e);
  prs_co_set_event_fn(r->m, on_ev, &r->log);
  prs_co_set_sdo_timing(r->m, 0.1, 2);
}

static void teardown(bench_t *r) {
  prs_co_free(r->m);
  prs_can_close(r->tm);
  prs_can_close(r->tp);
  prs_can_close(r->tx);
  prs_vbus_free(r->b);
}

/* the device is busy past timeout x tries (0.35 s > 3 x 0.1 s) but applies
 * the write: the master must not say the write failed */
static void test_late_write_applied(void) {
  bench_t r;
  setup(&r, 2);
  r.p.delay = 0.35, r.p.nslow = 3, r.p.fast = 0.001;
  prs_can_err e;
  memset(&e, 0, sizeof e);
  int rc = prs_co_sdo_write_uint(r.m, 2, 0x6060, 0, 1, 3, &e);
  const prs_co_stats *s = prs_co_get_stats(r.m);
  CHECK(rc == 0, "applied write reported failed: %s", e.msg);
  CHECK(*slot(&r.p, 0x6060, 0) == 3, "device holds %u", *slot(&r.p, 0x6060, 0));
  CHECK(s->sdo_unconfirmed == 1 && s->sdo_readback_ok == 1, "unconfirmed %llu readback_ok %llu",
        (unsigned long long)s->sdo_unconfirmed, (unsigned long long)s->sdo_readback_ok);
  /* the three late 0x60 answers came during the read-back (an upload): ignored, counted */
  prs_co_sleep(r.m, 0.5, &e);
  CHECK(s->sdo_late >= 3, "late answers counted: %llu", (unsigned long long)s->sdo_late);
  /* and the next transfer works */
  uint32_t v = 0;
  CHECK(prs_co_sdo_read_uint(r.m, 2, 0x6060, 0, 4, &v, &e) == 0 && v == 3, "%s", e.msg);
  teardown(&r);
}

/* the device did not take the value: the read-back says what it holds */
static void test_late_write_not_applied(void) {
  bench_t r;
  setup(&r, 2);
  r.p.delay = 0.35, r.p.nslow = 3, r.p.fast = 0.001;
  r.p.clobber = 1, r.p.clobber_v = 0x0006;
  prs_can_err e;
  int rc = prs_co_sdo_write_uint(r.m, 2, 0x6040, 0, 2, 0x000F, &e);
  CHECK(rc == PRS_CAN_ETIMEOUT && e.detail == PRS_CO_SDO_NOT_APPLIED, "rc %d detail %u: %s", rc, e.detail, e.msg);
  CHECK(strstr(e.msg, "0x6040:00") && strstr(e.msg, "the device holds 0x00000006") && strstr(e.msg, "not the value written 0x000F"),
        "%s", e.msg);
  CHECK(!strstr(e.msg, "may have been applied"), "contradicts the read-back: %s", e.msg);
  teardown(&r);
}

/* write-only object, and a device that no longer answers: "may have been applied" */
static void test_late_write_unconfirmed(void) {
  bench_t r;
  setup(&r, 2);
  r.p.delay = 0.35, r.p.nslow = 3, r.p.fast = 0.001;
  r.p.wo_index = 0x1010;
  prs_can_err e;
  int rc = prs_co_sdo_write_uint(r.m, 2, 0x1010, 1, 4, 0x65766173, &e);
  CHECK(rc == PRS_CAN_ETIMEOUT && e.detail == PRS_CO_SDO_UNCONFIRMED, "rc %d detail %u: %s", rc, e.detail, e.msg);
  CHECK(strstr(e.msg, "may have been applied") && strstr(e.msg, "Read-back failed") && strstr(e.msg, "write-only"), "%s", e.msg);
  teardown(&r);
  setup(&r, 2);
  r.p.delay = 0.35, r.p.nslow = 3, r.p.silent_uploads = 1;
  rc = prs_co_sdo_write_uint(r.m, 2, 0x6071, 0, 2, 100, &e);
  CHECK(rc == PRS_CAN_ETIMEOUT && e.detail == PRS_CO_SDO_UNCONFIRMED && strstr(e.msg, "no answer either"), "rc %d: %s", rc, e.msg);
  /* the non-blocking API says it too */
  r.p.nslow = 1000, r.p.delay = 1;
  CHECK(prs_co_sdo_download_start(r.m, 2, 0x6071, 0, (const uint8_t *)"\x01\x00", 2, &e) == 0, "%s", e.msg);
  prs_sdo_state st;
  while ((st = prs_co_sdo_poll(r.m, 2, NULL, &e)) == PRS_SDO_BUSY) prs_co_sleep(r.m, 0.01, NULL);
  CHECK(st == PRS_SDO_FAILED && e.code == PRS_CAN_ETIMEOUT && e.detail == PRS_CO_SDO_UNCONFIRMED && strstr(e.msg, "may have been applied"),
        "%s", e.msg);
  teardown(&r);
}

/* the sequence: a read of 0x6040 times out, the write of 0x6040
 * that follows receives the read's late upload answer (0x4B): ignored, the
 * write completes — never "unexpected server command specifier" */
static void test_late_answer_other_kind(void) {
  bench_t r;
  setup(&r, 2);
  r.p.delay = 0.35, r.p.nslow = 3, r.p.fast = 0.2; /* the write's answer comes after the read's late answers */
  *slot(&r.p, 0x6040, 0) = 0x0006;
  prs_can_err e;
  uint32_t v;
  prs_co_set_sdo_timing(r.m, 0.1, 2);
  CHECK(prs_co_sdo_read_uint(r.m, 2, 0x6040, 0, 2, &v, &e) == PRS_CAN_ETIMEOUT, "the read should time out: %s", e.msg);
  prs_co_set_sdo_timing(r.m, 0.5, 0);
  uint64_t late0 = prs_co_get_stats(r.m)->sdo_late;
  int rc = prs_co_sdo_write_uint(r.m, 2, 0x6040, 0, 2, 0x000F, &e);
  CHECK(rc == 0, "second transfer aborted by the first one's late answer: %s", e.msg);
  CHECK(prs_co_get_stats(r.m)->sdo_late - late0 >= 1, "late upload answers not counted");
  /* no abort frame from the client among what the server saw */
  int aborts_cs = 0;
  for (int i = 0; i < r.p.nseen; i++)
    if (r.p.seen[i].data[0] == 0x80 && r.p.seen[i].data[4] == 0x01 && r.p.seen[i].data[7] == 0x05) aborts_cs++;
  CHECK(aborts_cs == 0, "%d aborts 0x05040001 sent", aborts_cs);
  teardown(&r);
}

/* what the server saw from frame k on, against CiA 301 frames written by hand */
static int saw(const slow_t *p, int k, const char *const *want, int n) {
  int ok = 1;
  for (int i = 0; i < n; i++) {
    prs_can_frame w = fr(0x600u + p->node, want[i]);
    if (k + i >= p->nseen) {
      CHECK(0, "request %d: none, expected %s", k + i, ftxt(&w));
      return 0;
    }
    if (!same(&p->seen[k + i], &w)) ok = 0;
    CHECK_FRAME(p->seen[k + i], w);
  }
  return ok;
}

/* issue 11, as vm_faults stages it against prsh-drivesim: every answer
 * comes 0.4 s late and in order, the master gives up after 2 x 0.1 s. A
 * read of 0x6081 times out, the write of 1234 that follows too; its
 * read-back must not take the read's held answer (100) for what the
 * device holds: it fences with an upload of 0x1000:00, whose answer would
 * come after the held ones, and says the write is not confirmed. */
static void test_late_readback_not_earlier_read(void) {
  bench_t r;
  setup(&r, 1);
  r.p.delay = 0.4, r.p.nslow = 1000, r.p.inorder = 1;
  *slot(&r.p, 0x6081, 0) = 100;
  prs_co_set_sdo_timing(r.m, 0.1, 1);
  prs_can_err e;
  uint32_t v = 0;
  CHECK(prs_co_sdo_read_uint(r.m, 1, 0x6081, 0, 4, &v, &e) == PRS_CAN_ETIMEOUT, "the read should time out: %s", e.msg);
  int rc = prs_co_sdo_write_uint(r.m, 1, 0x6081, 0, 4, 1234, &e);
  CHECK(rc == PRS_CAN_ETIMEOUT && e.detail == PRS_CO_SDO_UNCONFIRMED, "rc %d detail %u: %s", rc, e.detail, e.msg);
  CHECK(strstr(e.msg, "may have been applied") && strstr(e.msg, "Read-back failed"), "%s", e.msg);
  CHECK(!strstr(e.msg, "0x00000064") && !strstr(e.msg, "not the value written"), "an earlier read's answer taken as the read-back: %s", e.msg);
  CHECK(*slot(&r.p, 0x6081, 0) == 1234, "the device applied the write: holds %u", *slot(&r.p, 0x6081, 0));
  static const char *const want[] = {
      "40 81 60 00 00 00 00 00", "80 81 60 00 00 00 04 05", /* read, timed out: abort 0x05040000 */
      "40 81 60 00 00 00 00 00", "80 81 60 00 00 00 04 05", /* its retry */
      "23 81 60 00 D2 04 00 00", "80 81 60 00 00 00 04 05", /* write 1234 */
      "23 81 60 00 D2 04 00 00", "80 81 60 00 00 00 04 05", /* its retry */
      "40 00 10 00 00 00 00 00", "80 00 10 00 00 00 04 05", /* the read-back's fence: 0x1000:00 */
      "40 00 10 00 00 00 00 00",                            /* its retry; the read's two answers come, */
      "80 00 10 00 00 00 00 08",                            /* so nothing of 0x6081 is owed: cancelled */
      "40 81 60 00 00 00 00 00", "80 81 60 00 00 00 04 05", /* the read-back, answered after the */
      "40 81 60 00 00 00 00 00",                            /* write's and the fence's held answers: */
  };
  int nwant = (int)(sizeof want / sizeof want[0]);
  saw(&r.p, 0, want, nwant);
  for (int i = nwant; i < r.p.nseen; i++) /* nothing after but the read-back's last abort */
    CHECK(r.p.seen[i].data[0] == 0x80, "request %d after the read-back: %s", i, ftxt(&r.p.seen[i]));
  CHECK(prs_co_get_stats(r.m)->sdo_fences == 1, "fences %llu", (unsigned long long)prs_co_get_stats(r.m)->sdo_fences);
  /* the held answers drain (0x4B 100, 100, 0x60, 0x60, then the fences'),
   * each ignored as late; then the device is asked afresh, answering fast */
  r.p.fast = 0.001, r.p.nslow = 0;
  prs_co_sleep(r.m, 3.0, &e);
  CHECK(prs_co_get_stats(r.m)->sdo_late >= 6, "late answers counted: %llu", (unsigned long long)prs_co_get_stats(r.m)->sdo_late);
  v = 0;
  CHECK(prs_co_sdo_read_uint(r.m, 1, 0x6081, 0, 4, &v, &e) == 0 && v == 1234, "read after the drain: %u (%s)", v, e.msg);
  teardown(&r);
}

/* the same with the answers still coming while the next read of the object
 * waits: the fence is answered after the held answers, so the value read
 * is the one asked for (200, written behind the master's back between) */
static void test_late_answer_same_object_fenced(void) {
  bench_t r;
  setup(&r, 1);
  r.p.delay = 0.25, r.p.nslow = 2, r.p.fast = 0.001, r.p.inorder = 1;
  *slot(&r.p, 0x6064, 0) = 100;
  prs_co_set_sdo_timing(r.m, 0.1, 0);
  prs_can_err e;
  uint32_t v = 0;
  CHECK(prs_co_sdo_read_uint(r.m, 1, 0x6064, 0, 4, &v, &e) == PRS_CAN_ETIMEOUT, "the read should time out: %s", e.msg);
  *slot(&r.p, 0x6064, 0) = 200; /* the device moved; its answer of 100 is still held */
  prs_co_set_sdo_timing(r.m, 0.5, 0);
  CHECK(prs_co_sdo_read_uint(r.m, 1, 0x6064, 0, 4, &v, &e) == 0, "%s", e.msg);
  CHECK(v == 200, "the read took the earlier read's held answer: %u, want 200", v);
  static const char *const want[] = {"40 64 60 00 00 00 00 00", "80 64 60 00 00 00 04 05", /* timed out */
                                     "40 00 10 00 00 00 00 00",                            /* fence */
                                     "80 00 10 00 00 00 00 08", /* cancelled when the held answer came */
                                     "40 64 60 00 00 00 00 00"};
  saw(&r.p, 0, want, 5);
  teardown(&r);
}

/* a node that dropped requests (silent, then back): the owed answers never
 * come, the fence's does, and the next read of the same object works at
 * its first try instead of taking a phantom's place */
static void test_dropped_requests_fenced(void) {
  bench_t r;
  setup(&r, 1);
  r.p.silent_uploads = 1, r.p.fast = 0.001;
  *slot(&r.p, 0x6041, 0) = 0x0237;
  prs_can_err e;
  uint32_t v = 0;
  CHECK(prs_co_sdo_read_uint(r.m, 1, 0x6041, 0, 2, &v, &e) == PRS_CAN_ETIMEOUT, "silent: %s", e.msg);
  r.p.silent_uploads = 0;
  uint64_t ret0 = prs_co_get_stats(r.m)->sdo_retries;
  CHECK(prs_co_sdo_read_uint(r.m, 1, 0x6041, 0, 4, &v, &e) == 0 && v == 0x0237, "after the node came back: %s", e.msg);
  CHECK(prs_co_get_stats(r.m)->sdo_retries == ret0, "%llu retries", (unsigned long long)(prs_co_get_stats(r.m)->sdo_retries - ret0));
  CHECK(prs_co_get_stats(r.m)->sdo_fences == 1, "fences %llu", (unsigned long long)prs_co_get_stats(r.m)->sdo_fences);
  /* NMT reset forgets what was owed: no fence after it */
  r.p.silent_uploads = 1;
  CHECK(prs_co_sdo_read_uint(r.m, 1, 0x6041, 0, 2, &v, &e) == PRS_CAN_ETIMEOUT, "silent: %s", e.msg);
  r.p.silent_uploads = 0;
  CHECK(prs_co_nmt(r.m, 1, PRS_NMT_RESET_COMM, &e) == 0, "%s", e.msg);
  CHECK(prs_co_sdo_read_uint(r.m, 1, 0x6041, 0, 4, &v, &e) == 0, "%s", e.msg);
  CHECK(prs_co_get_stats(r.m)->sdo_fences == 1, "fence after NMT reset communication: %llu", (unsigned long long)prs_co_get_stats(r.m)->sdo_fences);
  teardown(&r);
}

/* codec level: each kind of late answer, byte for byte */
static void test_codec_late_kinds(void) {
  prs_sdo_xfer x;
  prs_can_frame req, out;
  uint8_t buf[16];
  /* download 0x6040 in progress: an upload answer for it, an abort naming
   * another object, a segment answer — all ignored */
  prs_sdo_download_begin(&x, 2, 0x6040, 0, (const uint8_t *)"\x0F\x00", 2, &req, NULL);
  prs_can_frame up = fr(0x582, "4B 40 60 00 06 00 00 00"), ab = fr(0x582, "80 41 60 00 00 00 04 05"),
                seg = fr(0x582, "20 00 00 00 00 00 00 00"), ok = fr(0x582, "60 40 60 00 00 00 00 00");
  CHECK(prs_sdo_client_rx(&x, &up, &out) == 0 && x.state == PRS_SDO_BUSY && x.ignored == 1, "upload answer during a download");
  CHECK(prs_sdo_client_rx(&x, &ab, &out) == 0 && x.state == PRS_SDO_BUSY && x.ignored == 2, "abort for 0x6041 during 0x6040");
  CHECK(prs_sdo_client_rx(&x, &seg, &out) == 0 && x.state == PRS_SDO_BUSY && x.ignored == 3, "segment answer before initiate");
  CHECK(prs_sdo_client_rx(&x, &ok, &out) == 0 && x.state == PRS_SDO_DONE, "the real answer");
  /* upload in progress: a download answer, ignored; an abort for it, taken */
  prs_sdo_upload_begin(&x, 2, 0x6041, 0, buf, sizeof buf, &req, NULL);
  prs_can_frame dn = fr(0x582, "60 41 60 00 00 00 00 00"), ab2 = fr(0x582, "80 41 60 00 00 00 02 06");
  CHECK(prs_sdo_client_rx(&x, &dn, &out) == 0 && x.state == PRS_SDO_BUSY && x.ignored == 1, "download answer during an upload");
  CHECK(prs_sdo_client_rx(&x, &ab2, &out) == 0 && x.state == PRS_SDO_FAILED && x.err.detail == 0x06020000, "own abort");
  /* segmented upload: a repeated initiate answer between segments is late */
  prs_sdo_upload_begin(&x, 2, 0x1008, 0, buf, sizeof buf, &req, NULL);
  prs_can_frame ini = fr(0x582, "41 08 10 00 09 00 00 00"), s1 = fr(0x582, "00 41 42 43 44 45 46 47"),
                s2 = fr(0x582, "1B 48 49 00 00 00 00 00");
  CHECK(prs_sdo_client_rx(&x, &ini, &out) == 1, "initiate");
  CHECK(prs_sdo_client_rx(&x, &ini, &out) == 0 && x.state == PRS_SDO_BUSY && x.ignored == 1, "repeated initiate answer");
  CHECK(prs_sdo_client_rx(&x, &s1, &out) == 1 && prs_sdo_client_rx(&x, &s2, &out) == 0 && x.state == PRS_SDO_DONE && x.len == 9 &&
            !memcmp(buf, "ABCDEFGHI", 9), "segments after the late answer: state %d len %zu", x.state, x.len);
  /* a zero-length segmented download still completes */
  prs_sdo_download_begin(&x, 2, 0x2000, 0, (const uint8_t *)"", 0, &req, NULL);
  prs_can_frame i0 = fr(0x582, "60 00 20 00 00 00 00 00"), g0 = fr(0x582, "20 00 00 00 00 00 00 00");
  CHECK(prs_sdo_client_rx(&x, &i0, &out) == 1 && prs_sdo_client_rx(&x, &g0, &out) == 0 && x.state == PRS_SDO_DONE, "empty download");
}

/* an abandoned transfer: cancel sends the abort, the next SDO works as soon
 * as the node answers, and a blocking call takes over a forgotten one */
static void test_cancel(void) {
  bench_t r;
  setup(&r, 3);
  r.p.delay = 10, r.p.nslow = 1, r.p.fast = 0.001; /* the quick stop's write is answered much later */
  prs_can_err e;
  const uint8_t qs[2] = {0x02, 0x00};
  CHECK(prs_co_sdo_download_start(r.m, 3, 0x6040, 0, qs, 2, &e) == 0, "%s", e.msg);
  prs_co_sleep(r.m, 0.05, &e); /* the caller's own deadline passes */
  CHECK(prs_co_sdo_poll(r.m, 3, NULL, &e) == PRS_SDO_BUSY, "still in progress");
  CHECK(prs_co_sdo_upload_start(r.m, 3, 0x6041, 0, (uint8_t[8]){0}, 8, &e) == PRS_CAN_ESTATE, "one at a time");
  int before = r.p.nseen;
  CHECK(prs_co_sdo_cancel(r.m, 3) == 1, "nothing cancelled");
  CHECK(prs_co_sdo_cancel(r.m, 3) == 0, "cancelled twice");
  prs_vbus_pump(r.b);
  prs_can_frame ab = fr(0x603, "80 40 60 00 00 00 00 08");
  CHECK(r.p.nseen == before + 1, "frames after cancel %d", r.p.nseen - before);
  if (r.p.nseen > before) CHECK_FRAME(r.p.seen[before], ab);
  CHECK(prs_co_get_stats(r.m)->sdo_cancelled == 1, "counted");
  uint32_t v;
  CHECK(prs_co_sdo_read_uint(r.m, 3, 0x6040, 0, 4, &v, &e) == 0 && v == 2, "next SDO after cancel: %s", e.msg);
  /* a transfer forgotten by its caller, then a blocking call: it works */
  r.p.nreq = 0, r.p.nslow = 1;
  CHECK(prs_co_sdo_download_start(r.m, 3, 0x6040, 0, qs, 2, &e) == 0, "%s", e.msg);
  CHECK(prs_co_sdo_read_uint(r.m, 3, 0x6040, 0, 4, &v, &e) == 0 && v == 2, "blocking after a forgotten transfer: %s", e.msg);
  /* both abandoned writes are answered 10 s later: counted late, harmless */
  uint64_t late0 = prs_co_get_stats(r.m)->sdo_late;
  prs_co_sleep(r.m, 11, &e);
  CHECK(prs_co_get_stats(r.m)->sdo_late == late0 + 2, "late after cancel %llu", (unsigned long long)(prs_co_get_stats(r.m)->sdo_late - late0));
  CHECK(prs_co_sdo_read_uint(r.m, 3, 0x6040, 0, 4, &v, &e) == 0, "%s", e.msg);
  teardown(&r);
}

/* a second master: SYNC, an RPDO, NMT from another endpoint */
static void test_foreign(void) {
  bench_t r;
  setup(&r, 1);
  prs_can_err e;
  /* before the master produces anything, a SYNC from elsewhere is legitimate */
  prs_can_frame sync = fr(0x080, "");
  prs_can_send(r.tx, &sync, &e);
  prs_co_process(r.m, &e);
  CHECK(count_ev(&r.log, PRS_CO_EV_FOREIGN, -1) == 0, "SYNC of a bus without our SYNC");
  /* the master's own SYNC and NMT do not come back as foreign */
  prs_co_sync(r.m, &e);
  prs_co_nmt(r.m, 0, PRS_NMT_START, &e);
  prs_co_sleep(r.m, 0.01, &e);
  CHECK(count_ev(&r.log, PRS_CO_EV_FOREIGN, -1) == 0, "own frames taken for foreign");
  CHECK(prs_co_is_own_cob(r.m, 0x080) && prs_co_is_own_cob(r.m, 0x000), "claimed");
  /* now another sender's SYNC is a second master */
  prs_can_send(r.tx, &sync, &e);
  prs_co_process(r.m, &e);
  CHECK(count_ev(&r.log, PRS_CO_EV_FOREIGN, -1) == 1 && r.log.ev[r.log.n - 1].cob == 0x080 && r.log.ev[r.log.n - 1].count == 1, "foreign SYNC");
  /* NMT stop all from elsewhere */
  prs_can_frame stop = fr(0x000, "02 00");
  prs_can_send(r.tx, &stop, &e);
  prs_co_process(r.m, &e);
  CHECK(count_ev(&r.log, PRS_CO_EV_FOREIGN, -1) == 2 && r.log.ev[r.log.n - 1].cob == 0x000, "foreign NMT");
  /* an RPDO the master sends (as the rig's loop does) */
  prs_can_frame rp = fr(0x201, "0F 00 00 10 00 00");
  prs_co_send(r.m, &rp, &e);
  prs_co_process(r.m, &e);
  CHECK(count_ev(&r.log, PRS_CO_EV_FOREIGN, -1) == 2, "own RPDO");
  prs_can_send(r.tx, &rp, &e);
  prs_co_process(r.m, &e);
  CHECK(count_ev(&r.log, PRS_CO_EV_FOREIGN, -1) == 3 && r.log.ev[r.log.n - 1].cob == 0x201 && r.log.ev[r.log.n - 1].node == 1, "foreign RPDO");
  /* an RPDO only configured (claimed before the remap) */
  prs_co_own_cob(r.m, 0x202, 1);
  prs_can_frame rp2 = fr(0x202, "00");
  prs_can_send(r.tx, &rp2, &e);
  prs_co_process(r.m, &e);
  CHECK(count_ev(&r.log, PRS_CO_EV_FOREIGN, -1) == 4, "configured RPDO");
  CHECK(prs_co_get_stats(r.m)->foreign == 4, "foreign %llu", (unsigned long long)prs_co_get_stats(r.m)->foreign);
  /* SDO requests of another client are not claimed */
  prs_can_frame sdo = fr(0x601, "40 00 10 00 00 00 00 00");
  prs_can_send(r.tx, &sdo, &e);
  prs_co_process(r.m, &e);
  CHECK(count_ev(&r.log, PRS_CO_EV_FOREIGN, -1) == 4, "SDO request taken for foreign");
  teardown(&r);
}

/* a flood of 0x080 is a second SYNC producer, reported at once and then
 * once a second, not a heartbeat loss; process() is bounded per call */
static void test_sync_flood(void) {
  bench_t r;
  setup(&r, 1);
  prs_can_err e;
  prs_co_node_declare(r.m, 1, 1);
  prs_co_heartbeat_watch(r.m, 1, 0.1, &e);
  prs_co_sync(r.m, &e);
  prs_can_frame hb = fr(0x701, "05"), sync = fr(0x080, "");
  prs_can_send(r.tp, &hb, &e);
  prs_co_process(r.m, &e);
  int first_foreign = -1, first_lost = -1;
  for (int k = 0; k < 200; k++) { /* 2 s: a burst of 500 SYNCs every 10 ms, heartbeats every 50 ms */
    for (int i = 0; i < 500; i++) prs_can_send(r.tx, &sync, &e);
    if (k % 5 == 0) prs_can_send(r.tp, &hb, &e);
    prs_co_process(r.m, &e);
    if (first_foreign < 0 && count_ev(&r.log, PRS_CO_EV_FOREIGN, -1)) first_foreign = k;
    if (first_lost < 0 && count_ev(&r.log, PRS_CO_EV_HB_LOST, -1)) first_lost = k;
    prs_co_sleep(r.m, 0.01, &e);
  }
  CHECK(first_foreign == 0, "second SYNC producer seen at cycle %d", first_foreign);
  CHECK(first_lost < 0, "heartbeat loss at cycle %d", first_lost);
  int nf = count_ev(&r.log, PRS_CO_EV_FOREIGN, -1);
  CHECK(nf >= 2 && nf <= 3, "%d foreign events in 2 s of flood (once a second)", nf);
  CHECK(prs_co_get_stats(r.m)->foreign == 100000, "counted %llu", (unsigned long long)prs_co_get_stats(r.m)->foreign);
  teardown(&r);
}

/* a transport that always has one more SYNC: an endless flood */
static int flood_recv(prs_can_transport *t, prs_can_frame *f, prs_can_err *e) {
  (void)t, (void)e;
  memset(f, 0, sizeof *f);
  f->id = 0x080;
  return 1;
}
static int flood_send(prs_can_transport *t, const prs_can_frame *f, prs_can_err *e) { (void)t, (void)f, (void)e; return 0; }
static int flood_wait(prs_can_transport *t, double d) { (void)t, (void)d; return 1; }
static double flood_now(prs_can_transport *t) { (void)t; return 0; }

static void test_process_bounded(void) {
  static const prs_can_ops ops = {flood_send, flood_recv, flood_wait, flood_now, NULL, NULL};
  prs_can_transport t;
  memset(&t, 0, sizeof t);
  t.ops = &ops;
  prs_can_err e;
  prs_co_master *m = prs_co_new(&t, &e);
  prs_co_sync(m, &e);
  CHECK(prs_co_process(m, &e) == PRS_CO_PROCESS_MAX, "an endless flood must not hold process()");
  CHECK(prs_co_get_stats(m)->rx_bounded == 1 && prs_co_get_stats(m)->foreign == PRS_CO_PROCESS_MAX, "counted");
  prs_co_free(m);
}

/* heartbeat / EMCY / late SDO answers from nodes nobody declared */
static void test_unknown_node(void) {
  bench_t r;
  setup(&r, 4);
  prs_can_err e;
  prs_co_node_declare(r.m, 5, 1);
  prs_can_frame hb9 = fr(0x709, "7F"), em10 = fr(0x08A, "10 23 03 00 00 00 00 00"), hb5 = fr(0x705, "05");
  prs_can_send(r.tx, &hb9, &e);
  prs_can_send(r.tx, &hb9, &e);
  prs_can_send(r.tx, &em10, &e);
  prs_can_send(r.tx, &hb5, &e);
  prs_co_process(r.m, &e);
  CHECK(count_ev(&r.log, PRS_CO_EV_UNKNOWN_NODE, -1) == 2, "unknown events %d", count_ev(&r.log, PRS_CO_EV_UNKNOWN_NODE, -1));
  CHECK(r.log.ev[0].type == PRS_CO_EV_UNKNOWN_NODE && r.log.ev[0].node == 9 && r.log.ev[0].cob == 0x709, "first: node %d", r.log.ev[0].node);
  CHECK(count_ev(&r.log, PRS_CO_EV_EMCY, -1) == 1, "the EMCY is still an EMCY");
  CHECK(prs_co_get_stats(r.m)->unknown_node == 3, "%llu", (unsigned long long)prs_co_get_stats(r.m)->unknown_node);
  /* a node that answers an SDO late is reported when it answers */
  r.p.delay = 0.5, r.p.nslow = 10;
  uint32_t v;
  prs_co_set_sdo_timing(r.m, 0.05, 0);
  CHECK(prs_co_sdo_read_uint(r.m, 4, 0x1000, 0, 4, &v, &e) == PRS_CAN_ETIMEOUT, "%s", e.msg);
  int before = count_ev(&r.log, PRS_CO_EV_UNKNOWN_NODE, -1);
  prs_co_sleep(r.m, 1, &e);
  CHECK(count_ev(&r.log, PRS_CO_EV_UNKNOWN_NODE, -1) == before + 1 && r.log.ev[r.log.n - 1].node == 4 && r.log.ev[r.log.n - 1].cob == 0x584,
        "late answer of an unknown node");
  /* an answering node becomes known */
  r.p.delay = 0.001;
  CHECK(prs_co_sdo_read_uint(r.m, 4, 0x1000, 0, 4, &v, &e) == 0 && prs_co_node_known(r.m, 4), "%s", e.msg);
  teardown(&r);
}

/* bus:scan's engine: the first request answered late is found by a retry;
 * a node that answers after the scan is reported, not missed silently */
static void test_scan_late(void) {
  bench_t r;
  setup(&r, 6);
  *slot(&r.p, 0x1000, 0) = 0x00020192;
  r.p.delay = 0.15, r.p.nslow = 1, r.p.fast = 0.001; /* the first answer after one timeout and a half */
  uint8_t want[128] = {0}, found[128];
  uint32_t type[128];
  for (int n = 1; n <= 127; n++) want[n] = 1;
  prs_can_err e;
  double t0 = prs_co_now(r.m);
  CHECK(prs_co_scan(r.m, want, PRS_CO_SCAN_TIMEOUT, PRS_CO_SCAN_RETRIES, found, type, &e) == 0, "%s", e.msg);
  double took = prs_co_now(r.m) - t0;
  int nfound = 0;
  for (int n = 1; n <= 127; n++) nfound += found[n];
  CHECK(nfound == 1 && found[6] && type[6] == 0x00020192, "found %d nodes, node 6: %d", nfound, found[6]);
  CHECK(took <= (PRS_CO_SCAN_RETRIES + 1) * PRS_CO_SCAN_TIMEOUT + 1e-3, "scan took %.3f s", took);
  CHECK(prs_co_node_known(r.m, 6), "found node becomes known");
  /* nothing left in progress: a transfer to every node starts at once */
  for (int n = 1; n <= 127; n++)
    if (prs_co_sdo_poll(r.m, (uint8_t)n, NULL, NULL) == PRS_SDO_BUSY) CHECK(0, "node %d left in progress", n);
  teardown(&r);
  /* a drive busier than the whole scan: not found, but reported when it answers */
  setup(&r, 7);
  r.p.delay = 0.5, r.p.nslow = 3, r.p.fast = 0.001;
  memset(want, 0, sizeof want);
  want[7] = 1;
  CHECK(prs_co_scan(r.m, want, 0.1, 2, found, type, &e) == 0 && !found[7], "found too early");
  CHECK(count_ev(&r.log, PRS_CO_EV_UNKNOWN_NODE, -1) == 0, "reported before it answered");
  prs_co_sleep(r.m, 1, &e);
  CHECK(count_ev(&r.log, PRS_CO_EV_UNKNOWN_NODE, -1) == 1 && r.log.ev[0].node == 7 && r.log.ev[0].cob == 0x587, "late scan answer reported");
  teardown(&r);
}

int main(void) {
  RUN(test_scan_late);
  RUN(test_late_write_applied);
  RUN(test_late_write_not_applied);
  RUN(test_late_write_unconfirmed);
  RUN(test_late_answer_other_kind);
  RUN(test_late_readback_not_earlier_read);
  RUN(test_late_answer_same_object_fenced);
  RUN(test_dropped_requests_fenced);
  RUN(test_codec_late_kinds);
  RUN(test_cancel);
  RUN(test_foreign);
  RUN(test_sync_flood);
  RUN(test_process_bounded);
  RUN(test_unknown_node);
  return CHECK_DONE();
}
