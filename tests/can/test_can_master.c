/* test_can_master.c — the CiA 301 master against scripted peers on the
 * virtual bus: what it puts on the wire (NMT, SYNC, SDO timeouts with abort
 * and retry, the PDO remap sequence) compared byte for byte with CiA 301,
 * and how it reacts to what it hears (heartbeat loss and return, boot-up,
 * EMCY history, TPDO slots, error frames, 0x1003). */
#include "../check.h"
#include "can_test_util.h"
#include "co_evlog.h"
#include "prs_canopen.h"

#include <stdio.h>
#include <string.h>

/* a scripted node: records what it hears, answers SDO downloads with 0x60,
 * uploads from a small table, and aborts one chosen object */
typedef struct {
  prs_can_transport *t;
  uint8_t node;
  int answer; /* 0: silent */
  prs_can_frame seen[64];
  int nseen;
  uint16_t abort_index;
  uint8_t abort_sub;
  uint32_t abort_code;
  struct { uint16_t index; uint8_t sub; uint32_t v; int n; } up[8];
  int nup;
} peer_t;

static void peer_step(void *c, double now) {
  (void)now;
  peer_t *p = c;
  prs_can_frame f;
  while (prs_can_recv(p->t, &f, NULL) == 1) {
    if (p->nseen < 64) p->seen[p->nseen++] = f;
    if (!p->answer || f.id != 0x600u + p->node) continue;
    uint16_t ix = (uint16_t)(f.data[1] | f.data[2] << 8);
    uint8_t sb = f.data[3];
    prs_can_frame r = {0};
    r.id = 0x580u + p->node;
    r.len = 8;
    memcpy(r.data + 1, f.data + 1, 3);
    if (p->abort_code && ix == p->abort_index && sb == p->abort_sub) {
      r.data[0] = 0x80;
      for (int i = 0; i < 4; i++) r.data[4 + i] = (uint8_t)(p->abort_code >> (8 * i));
    } else if ((f.data[0] & 0xE0) == 0x20)
      r.data[0] = 0x60;
    else if (f.data[0] == 0x40) {
      int k = 0;
      while (k < p->nup && !(p->up[k].index == ix && p->up[k].sub == sb)) k++;
      if (k == p->nup) {
        r.data[0] = 0x80;
        r.data[4] = 0x00, r.data[5] = 0x00, r.data[6] = 0x02, r.data[7] = 0x06;
      } else {
        r.data[0] = (uint8_t)(0x43 | (4 - p->up[k].n) << 2);
        for (int i = 0; i < 4; i++) r.data[4 + i] = (uint8_t)(p->up[k].v >> (8 * i));
      }
    } else
      continue;
    prs_can_send(p->t, &r, NULL);
  }
}
static double peer_next(void *c, double now) {
  (void)c;
  (void)now;
  return 1e300;
}


typedef struct {
  prs_vbus *b;
  prs_can_transport *tm, *tp;
  prs_co_master *m;
  peer_t p;
  evlog log;
} rig_t;

static void setup(rig_t *r, uint8_t node, int answer) {
  prs_can_err e;
  memset(r, 0, sizeof *r);
  r->b = prs_vbus_new();
  r->tm = prs_vbus_endpoint(r->b, &e);
  r->tp = prs_vbus_endpoint(r->b, &e);
  r->p.t = r->tp;
  r->p.node = node;
  r->p.answer = answer;
  prs_vbus_agent a = {peer_step, peer_next, &r->p};
  prs_vbus_add_agent(r->b, &a, &e);
  r->m = prs_co_new(r->tm, &e);
  prs_co_set_event_fn(r->m, on_ev, &r->log);
  prs_co_node_declare(r->m, node, 1); /* the peer is a node the master knows: no unknown_node event */
}

static void teardown(rig_t *r) {
  prs_co_free(r->m);
  prs_can_close(r->tm);
  prs_can_close(r->tp);
  prs_vbus_free(r->b);
}

static void test_nmt_sync_frames(void) {
  rig_t r;
  setup(&r, 5, 0);
  prs_can_err e;
  prs_co_nmt(r.m, 5, PRS_NMT_START, &e);
  prs_co_nmt(r.m, 0, PRS_NMT_RESET, &e);
  prs_co_nmt(r.m, 5, PRS_NMT_PREOP, &e);
  prs_co_nmt(r.m, 5, PRS_NMT_STOP, &e);
  prs_co_nmt(r.m, 5, PRS_NMT_RESET_COMM, &e);
  CHECK(prs_co_nmt(r.m, 5, 0x33, &e) == PRS_CAN_EINVAL && strstr(e.msg, "0x33"), "%s", e.msg);
  prs_co_sync(r.m, &e);
  prs_co_set_sync_overflow(r.m, 3);
  for (int i = 0; i < 4; i++) prs_co_sync(r.m, &e);
  prs_vbus_pump(r.b);
  const char *want[] = {"000#0105", "000#8100", "000#8005", "000#0205", "000#8205", "080#", "080#01", "080#02", "080#03", "080#01"};
  CHECK(r.p.nseen == 10, "seen %d", r.p.nseen);
  for (int i = 0; i < r.p.nseen && i < 10; i++) {
    prs_can_frame w;
    prs_can_parse(want[i], &w, NULL);
    CHECK_FRAME(r.p.seen[i], w);
  }
  teardown(&r);
}

static void test_sdo_timeout_retries(void) {
  rig_t r;
  setup(&r, 7, 0); /* the peer hears but never answers */
  prs_can_err e;
  prs_co_set_sdo_timing(r.m, 0.05, 2);
  uint8_t buf[8];
  size_t n;
  double t0 = prs_co_now(r.m);
  int rc = prs_co_sdo_read(r.m, 7, 0x6041, 0, buf, sizeof buf, &n, &e);
  CHECK(rc == PRS_CAN_ETIMEOUT, "rc %d", rc);
  CHECK(strstr(e.msg, "node 7") && strstr(e.msg, "0x6041:00") && strstr(e.msg, "no answer within 50 ms") && strstr(e.msg, "3 tries") &&
            strstr(e.msg, "0x05040000"), "%s", e.msg);
  /* on the wire: request, abort, request, abort, request, abort */
  prs_vbus_pump(r.b);
  prs_can_frame req = fr(0x607, "40 41 60 00 00 00 00 00"), ab = fr(0x607, "80 41 60 00 00 00 04 05");
  CHECK(r.p.nseen == 6, "frames %d", r.p.nseen);
  for (int i = 0; i < r.p.nseen && i < 6; i++) {
    if (i % 2 == 0) CHECK_FRAME(r.p.seen[i], req);
    else CHECK_FRAME(r.p.seen[i], ab);
  }
  /* each try waited one timeout of bus time */
  CHECK_NEAR(prs_co_now(r.m) - t0, 0.15, 1e-9);
  /* the client is idle again: a new request can start */
  CHECK(prs_co_sdo_upload_start(r.m, 7, 0x1000, 0, buf, sizeof buf, &e) == 0, "%s", e.msg);
  CHECK(prs_co_sdo_upload_start(r.m, 7, 0x1001, 0, buf, sizeof buf, &e) == PRS_CAN_ESTATE && strstr(e.msg, "still in progress"), "%s", e.msg);
  teardown(&r);
}

static void test_sdo_parallel_and_abort(void) {
  rig_t r;
  setup(&r, 2, 1);
  r.p.up[0].index = 0x1000, r.p.up[0].sub = 0, r.p.up[0].v = 0x00020192, r.p.up[0].n = 4;
  r.p.nup = 1;
  prs_can_err e;
  uint32_t v;
  CHECK(prs_co_sdo_read_uint(r.m, 2, 0x1000, 0, 4, &v, &e) == 0 && v == 0x00020192, "%s", e.msg);
  CHECK(prs_co_sdo_read_uint(r.m, 2, 0x1000, 0, 2, &v, &e) == PRS_CAN_EPROTO && strstr(e.msg, "expected 2"), "%s", e.msg);
  CHECK(prs_co_sdo_read_uint(r.m, 2, 0x1234, 0, 4, &v, &e) == PRS_CAN_EABORT && e.detail == 0x06020000u &&
            strstr(e.msg, "object does not exist"), "%s", e.msg);
  CHECK(prs_co_sdo_read_uint(r.m, 0, 0x1000, 0, 4, &v, &e) == PRS_CAN_EINVAL && strstr(e.msg, "1..127"), "%s", e.msg);
  teardown(&r);
}

static void test_remap_sequence(void) {
  rig_t r;
  setup(&r, 1, 1);
  prs_can_err e;
  prs_pdo_map map = {0x181, 1, 0, 2, {{0x6041, 0, 16, 0}, {0x6064, 0, 32, 1}}};
  CHECK(prs_co_pdo_configure(r.m, 1, 1, 1, &map, &e) == 0, "%s", e.msg);
  /* CiA 301: invalidate, transmission type, count 0, entries, count, validate */
  const char *want[] = {"23 00 18 01 81 01 00 80", "2F 00 18 02 01 00 00 00", "2F 00 1A 00 00 00 00 00", "23 00 1A 01 10 00 41 60",
                        "23 00 1A 02 20 00 64 60", "2F 00 1A 00 02 00 00 00", "23 00 18 01 81 01 00 00"};
  CHECK(r.p.nseen == 7, "frames %d", r.p.nseen);
  for (int i = 0; i < 7 && i < r.p.nseen; i++) {
    prs_can_frame w = fr(0x601, want[i]);
    CHECK_FRAME(r.p.seen[i], w);
  }
  /* RPDO2 uses 0x1401 / 0x1601 */
  r.p.nseen = 0;
  prs_pdo_map rm = {0x301, 1, 0, 1, {{0x60FF, 0, 32, 1}}};
  CHECK(prs_co_pdo_configure(r.m, 1, 0, 2, &rm, &e) == 0, "%s", e.msg);
  prs_can_frame w = fr(0x601, "23 01 14 01 01 03 00 80");
  CHECK(r.p.nseen == 6, "rpdo frames %d", r.p.nseen);
  CHECK_FRAME(r.p.seen[0], w);
  w = fr(0x601, "23 01 16 01 20 00 FF 60");
  CHECK_FRAME(r.p.seen[3], w);
  /* an abort at an entry names the step and the abort */
  r.p.abort_index = 0x1A00, r.p.abort_sub = 2, r.p.abort_code = 0x06040041u;
  int rc = prs_co_pdo_configure(r.m, 1, 1, 1, &map, &e);
  CHECK(rc == PRS_CAN_EABORT && e.detail == 0x06040041u, "rc %d abort %08X", rc, e.detail);
  CHECK(strstr(e.msg, "TPDO1 remap") && strstr(e.msg, "mapping entry 2 = 0x60640020") && strstr(e.msg, "cannot be mapped"), "%s", e.msg);
  /* disabling: COB-ID invalid and count 0 only */
  r.p.abort_code = 0;
  r.p.nseen = 0;
  prs_pdo_map off = {0x181, 1, 0, 0, {{0}}};
  CHECK(prs_co_pdo_configure(r.m, 1, 1, 1, &off, &e) == 0 && r.p.nseen == 2, "disable: %d frames", r.p.nseen);
  CHECK(prs_co_pdo_configure(r.m, 1, 1, 5, &map, &e) == PRS_CAN_EINVAL, "PDO 5 accepted");
  teardown(&r);
}

static void test_heartbeat_consumer(void) {
  rig_t r;
  setup(&r, 5, 0);
  prs_can_err e;
  prs_co_heartbeat_watch(r.m, 5, 0.15, &e);
  prs_can_frame hb = fr(0x705, "05");
  prs_co_sleep(r.m, 0.1, &e);
  prs_can_send(r.tp, &hb, &e);
  prs_co_sleep(r.m, 0.1, &e); /* t = 0.2: 0.1 since the last heartbeat */
  CHECK(prs_co_node_alive(r.m, 5) && prs_co_node_state(r.m, 5, NULL) == PRS_NMT_S_OPERATIONAL, "alive at 0.2");
  CHECK(r.log.n == 0, "events %d", r.log.n);
  prs_co_sleep(r.m, 0.1, &e); /* t = 0.3: 0.2 > 0.15 */
  CHECK(!prs_co_node_alive(r.m, 5), "not lost");
  CHECK(r.log.n == 1 && r.log.ev[0].type == PRS_CO_EV_HB_LOST && r.log.ev[0].node == 5, "events %d", r.log.n);
  CHECK(r.log.n && r.log.ev[0].t > 0.25 && r.log.ev[0].t <= 0.3 + 1e-9, "lost at %g", r.log.n ? r.log.ev[0].t : -1);
  prs_co_sleep(r.m, 0.1, &e);
  CHECK(r.log.n == 1, "lost reported twice");
  prs_can_send(r.tp, &hb, &e);
  prs_co_process(r.m, &e);
  CHECK(r.log.n == 2 && r.log.ev[1].type == PRS_CO_EV_HB_BACK && prs_co_node_alive(r.m, 5), "back");
  prs_can_frame boot = fr(0x705, "00");
  prs_can_send(r.tp, &boot, &e);
  prs_co_process(r.m, &e);
  CHECK(r.log.n == 3 && r.log.ev[2].type == PRS_CO_EV_BOOTUP && prs_co_bootups(r.m, 5) == 1, "boot-up");
  prs_can_frame pre = fr(0x705, "7F");
  prs_can_send(r.tp, &pre, &e);
  prs_co_process(r.m, &e);
  CHECK(prs_co_node_state(r.m, 5, NULL) == PRS_NMT_S_PREOP, "preop");
  teardown(&r);
}

static void test_emcy_history_and_slots(void) {
  rig_t r;
  setup(&r, 3, 0);
  prs_can_err e;
  for (int i = 0; i < 20; i++) {
    prs_can_frame em = fr(0x083, "10 23 03 00 00 00 00 00");
    em.data[3] = (uint8_t)i;
    prs_can_send(r.tp, &em, &e);
  }
  prs_co_process(r.m, &e);
  CHECK(prs_co_emcy_count(r.m, 3) == PRS_CO_EMCY_HISTORY, "count %d", prs_co_emcy_count(r.m, 3));
  const prs_emcy *n0 = prs_co_emcy_get(r.m, 3, 0), *n15 = prs_co_emcy_get(r.m, 3, 15);
  CHECK(n0 && n0->code == 0x2310 && n0->reg == 0x03 && n0->msef[0] == 19, "newest");
  CHECK(n15 && n15->msef[0] == 4, "oldest kept %d", n15 ? n15->msef[0] : -1);
  CHECK(prs_co_emcy_get(r.m, 3, 16) == NULL && prs_co_emcy_count(r.m, 4) == 0, "bounds");
  CHECK(r.log.n == 20 && r.log.ev[0].type == PRS_CO_EV_EMCY, "emcy events %d", r.log.n);
  /* TPDO slot */
  int slot = prs_co_tpdo_watch(r.m, 0x183, &e);
  prs_can_frame t1 = fr(0x183, "37 16 10 00 00 00"), t2 = fr(0x183, "37 16 20 00 00 00"), got;
  CHECK(prs_co_tpdo_get(r.m, slot, &got) == 0, "count before");
  prs_can_send(r.tp, &t1, &e);
  prs_can_send(r.tp, &t2, &e);
  prs_co_process(r.m, &e);
  CHECK(prs_co_tpdo_get(r.m, slot, &got) == 2 && same(&got, &t2), "newest TPDO");
  /* an error frame becomes a bus-error event */
  prs_can_frame ef = {0};
  ef.id = PRS_CAN_ERR | PRS_CAN_ERR_BUSOFF;
  ef.len = 8;
  prs_can_send(r.tp, &ef, &e);
  prs_co_process(r.m, &e);
  CHECK(r.log.ev[r.log.n - 1].type == PRS_CO_EV_BUS_ERROR && r.log.ev[r.log.n - 1].err_class == PRS_CAN_ERR_BUSOFF, "bus error");
  teardown(&r);
}

static void test_error_field(void) {
  rig_t r;
  setup(&r, 4, 1);
  r.p.up[0].index = 0x1003, r.p.up[0].sub = 0, r.p.up[0].v = 2, r.p.up[0].n = 1;
  r.p.up[1].index = 0x1003, r.p.up[1].sub = 1, r.p.up[1].v = 0x00008611, r.p.up[1].n = 4;
  r.p.up[2].index = 0x1003, r.p.up[2].sub = 2, r.p.up[2].v = 0x00012310, r.p.up[2].n = 4;
  r.p.nup = 3;
  uint32_t codes[8];
  int n;
  prs_can_err e;
  CHECK(prs_co_read_error_field(r.m, 4, codes, 8, &n, &e) == 0 && n == 2 && codes[0] == 0x8611 && codes[1] == 0x12310, "%s", e.msg);
  teardown(&r);
}

int main(void) {
  RUN(test_nmt_sync_frames);
  RUN(test_sdo_timeout_retries);
  RUN(test_sdo_parallel_and_abort);
  RUN(test_remap_sequence);
  RUN(test_heartbeat_consumer);
  RUN(test_emcy_history_and_slots);
  RUN(test_error_field);
  return CHECK_DONE();
}
