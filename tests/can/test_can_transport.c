/* test_can_transport.c — frame text, candump lines, error frames, the
 * virtual bus, and the SocketCAN open error on this kernel.
 * Truths: the can-utils text syntax and log format (CANOPEN.md [CU]), the
 * error class bits of <linux/can/error.h>, and delivery rules of a CAN bus
 * (every other node hears a frame, the sender does not). */
#include "../check.h"
#include "can_test_util.h"
#include "prs_can.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static void test_frame_text(void) {
  prs_can_frame f;
  prs_can_err e;
  CHECK(prs_can_parse("123#DEADBEEF", &f, &e) == 0, "%s", e.msg);
  CHECK(f.id == 0x123 && f.len == 4 && f.data[0] == 0xDE && f.data[3] == 0xEF, "id %x len %d", f.id, f.len);
  char buf[40];
  prs_can_format(&f, buf, sizeof buf);
  CHECK(!strcmp(buf, "123#DEADBEEF"), "%s", buf);
  CHECK(prs_can_parse("12345678#01", &f, &e) == 0 && f.id == (0x12345678u | PRS_CAN_EFF) && f.len == 1, "ext %x", f.id);
  prs_can_format(&f, buf, sizeof buf);
  CHECK(!strcmp(buf, "12345678#01"), "%s", buf);
  CHECK(prs_can_parse("080#", &f, &e) == 0 && f.id == 0x80 && f.len == 0, "empty");
  prs_can_format(&f, buf, sizeof buf);
  CHECK(!strcmp(buf, "080#"), "%s", buf);
  CHECK(prs_can_parse("701#R", &f, &e) == 0 && (f.id & PRS_CAN_RTR) && (f.id & 0x7FF) == 0x701, "rtr");
  CHECK(prs_can_parse("11#22.33", &f, &e) == PRS_CAN_EINVAL, "2-digit id accepted"); /* ids are 3 or 8 digits */
  CHECK(prs_can_parse("011#22.33", &f, &e) == 0 && f.len == 2 && f.data[1] == 0x33, "dots");
  CHECK(prs_can_parse("800#00", &f, &e) == PRS_CAN_EINVAL && strstr(e.msg, "7FF"), "%s", e.msg);
  CHECK(prs_can_parse("123#0", &f, &e) == PRS_CAN_EINVAL && strstr(e.msg, "column 5"), "%s", e.msg);
  CHECK(prs_can_parse("123#00112233445566778", &f, &e) == PRS_CAN_EINVAL, "odd digits");
  CHECK(prs_can_parse("123#001122334455667788", &f, &e) == PRS_CAN_EINVAL && strstr(e.msg, "more than 8"), "%s", e.msg);
  CHECK(prs_can_parse("12G#00", &f, &e) == PRS_CAN_EINVAL && strstr(e.msg, "'G'"), "%s", e.msg);
  CHECK(prs_can_parse("123", &f, &e) == PRS_CAN_EINVAL && strstr(e.msg, "#"), "%s", e.msg);
}

static void test_candump(void) {
  double t;
  char ifn[16];
  prs_can_frame f;
  prs_can_err e;
  /* the example line of the can-utils log format */
  CHECK(prs_candump_parse("(1436509052.249713) can0 123#DEADBEEF\n", &t, ifn, sizeof ifn, &f, &e) == 1, "%s", e.msg);
  CHECK_NEAR(t, 1436509052.249713, 1e-6);
  CHECK(!strcmp(ifn, "can0") && f.id == 0x123 && f.len == 4, "%s %x", ifn, f.id);
  CHECK(prs_candump_parse("# comment\n", &t, ifn, sizeof ifn, &f, &e) == 0, "comment not ignored");
  CHECK(prs_candump_parse("", &t, ifn, sizeof ifn, &f, &e) == 0, "empty not ignored");
  CHECK(prs_candump_parse("(12.5) vcan0 080#", &t, ifn, sizeof ifn, &f, &e) == 1 && fabs(t - 12.5) < 1e-12, "short fraction");
  CHECK(prs_candump_parse("(1436509052.249713 can0 123#DE", &t, ifn, sizeof ifn, &f, &e) == -1 && strstr(e.msg, "')'"), "%s", e.msg);
  CHECK(prs_candump_parse("(1436509052.249713) can0", &t, ifn, sizeof ifn, &f, &e) == -1 && strstr(e.msg, "missing frame"), "%s", e.msg);
  CHECK(prs_candump_parse("(x) can0 123#", &t, ifn, sizeof ifn, &f, &e) == -1, "bad timestamp");
  CHECK(prs_candump_parse("(1.0) can0 123#GG", &t, ifn, sizeof ifn, &f, &e) == -1, "bad data");
  /* write: exactly "(%010ld.%06ld) <if> <frame>" */
  char *buf = NULL;
  size_t len = 0;
  FILE *m = open_memstream(&buf, &len);
  prs_can_frame w = fr(0x601, "40 00 10 00 00 00 00 00");
  prs_candump_write(m, 12.0000016, "vcan0", &w, NULL);
  w = fr(0x080, "");
  prs_candump_write(m, 1436509052.249713, "can0", &w, NULL);
  fclose(m);
  CHECK(!strcmp(buf, "(0000000012.000002) vcan0 601#4000100000000000\n(1436509052.249713) can0 080#\n"), "%s", buf);
  free(buf);
  /* a frame that cannot be written says why */
  m = open_memstream(&buf, &len);
  w.len = 9;
  CHECK(prs_candump_write(m, 1.0, "can0", &w, &e) == -1 && e.code == PRS_CAN_EINVAL && strstr(e.msg, "9 data bytes"), "%s", e.msg);
  /* nor what the reader could not take back: NaN or negative t, an
   * interface name with a blank, empty or too long */
  w.len = 1;
  CHECK(prs_candump_write(m, NAN, "can0", &w, &e) == -1 && strstr(e.msg, "time nan"), "NaN t: %s", e.msg);
  CHECK(prs_candump_write(m, -1, "can0", &w, &e) == -1, "negative t");
  CHECK(prs_candump_write(m, 1, "my can", &w, &e) == -1 && strstr(e.msg, "without blanks"), "blank ifname: %s", e.msg);
  CHECK(prs_candump_write(m, 1, "", &w, &e) == -1 && prs_candump_write(m, 1, "a23456789012345678", &w, &e) == -1, "ifname length");
  fclose(m);
  CHECK(len == 0, "refused frames wrote %zu bytes", len);
  free(buf);
  /* CAN FD lines say so, short or long */
  CHECK(prs_candump_parse("(1.0) can0 123##1DEADBEEF", &t, ifn, sizeof ifn, &f, &e) == -1 && strstr(e.msg, "CAN FD frames are not supported"),
        "%s", e.msg);
  char fd[300];
  snprintf(fd, sizeof fd, "(1.0) can0 123##1");
  for (int i = 0; i < 64; i++) strcat(fd, "AA");
  CHECK(prs_candump_parse(fd, &t, ifn, sizeof ifn, &f, &e) == -1 && strstr(e.msg, "CAN FD frames are not supported"), "%s", e.msg);
  CHECK(prs_can_parse("123##0AA", &f, &e) != 0 && strstr(e.msg, "CAN FD"), "%s", e.msg);
}

static void test_errframes(void) {
  prs_can_frame f = {0};
  char txt[200];
  f.id = PRS_CAN_ERR | PRS_CAN_ERR_BUSOFF;
  f.len = 8;
  prs_can_errframe_text(&f, txt, sizeof txt);
  CHECK(strstr(txt, "bus-off") != NULL, "%s", txt);
  f.id = PRS_CAN_ERR | PRS_CAN_ERR_ACK;
  prs_can_errframe_text(&f, txt, sizeof txt);
  CHECK(strstr(txt, "no ACK") != NULL, "%s", txt);
  f.id = PRS_CAN_ERR | PRS_CAN_ERR_CRTL;
  f.data[1] = 0x10 | 0x01; /* CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_RX_OVERFLOW */
  prs_can_errframe_text(&f, txt, sizeof txt);
  CHECK(strstr(txt, "RX overflow") && strstr(txt, "RX error passive"), "%s", txt);
}

static void test_vbus_delivery(void) {
  prs_can_err e;
  prs_vbus *b = prs_vbus_new();
  prs_can_transport *ep[4];
  for (int i = 0; i < 4; i++) ep[i] = prs_vbus_endpoint(b, &e);
  prs_can_frame a = fr(0x181, "01 02"), c = fr(0x281, "03"), g;
  prs_can_send(ep[0], &a, &e);
  prs_can_send(ep[1], &c, &e);
  /* ep0 hears only c, ep1 only a, ep2/ep3 both in send order */
  CHECK(prs_can_recv(ep[0], &g, &e) == 1 && same(&g, &c), "ep0 %s", ftxt(&g));
  CHECK(prs_can_recv(ep[0], &g, &e) == 0, "ep0 heard itself");
  CHECK(prs_can_recv(ep[1], &g, &e) == 1 && same(&g, &a), "ep1");
  for (int i = 2; i < 4; i++) {
    CHECK(prs_can_recv(ep[i], &g, &e) == 1 && same(&g, &a), "ep%d first", i);
    CHECK(prs_can_recv(ep[i], &g, &e) == 1 && same(&g, &c), "ep%d second", i);
    CHECK(prs_can_recv(ep[i], &g, &e) == 0, "ep%d extra", i);
  }
  /* exact-ID filter */
  uint32_t ids[1] = {0x281};
  CHECK(ep[2]->ops->set_filter(ep[2], ids, 1, &e) == 0, "%s", e.msg);
  prs_can_send(ep[0], &a, &e);
  prs_can_send(ep[0], &c, &e);
  CHECK(prs_can_recv(ep[2], &g, &e) == 1 && same(&g, &c), "filtered %s", ftxt(&g));
  CHECK(prs_can_recv(ep[2], &g, &e) == 0, "filter let 0x181 through");
  /* overflow is counted, never blocks */
  for (int i = 0; i < PRS_VBUS_QUEUE + 10; i++) prs_can_send(ep[0], &a, &e);
  CHECK(ep[3]->stats.rx_dropped >= 10, "dropped %llu", (unsigned long long)ep[3]->stats.rx_dropped);
  /* the clock only moves when someone waits; a wait with nothing pending jumps to the deadline */
  for (int i = 1; i < 4; i++)
    while (prs_can_recv(ep[i], &g, &e) == 1) {}
  CHECK(prs_can_now(ep[1]) == 0, "clock moved by itself");
  CHECK(prs_can_wait(ep[1], 0.25) == 0, "wait reported a frame");
  CHECK_NEAR(prs_can_now(ep[2]), 0.25, 0);
  prs_can_send(ep[0], &a, &e);
  CHECK(prs_can_recv(ep[1], &g, &e) == 1 && g.t == 0.25, "timestamp %g", g.t);
  CHECK(prs_can_wait(ep[3], 1.0) == 1 && prs_can_now(ep[3]) == 0.25, "pending frame did not end the wait");
  for (int i = 0; i < 4; i++) prs_can_close(ep[i]);
  prs_vbus_free(b);
}

typedef struct {
  int calls;
  double times[8];
  double period;
  double next;
} agent_t;
static void ag_step(void *c, double now) {
  agent_t *a = c;
  if (a->calls < 8 && now >= a->next) {
    a->times[a->calls++] = now;
    a->next += a->period;
  }
}
static double ag_next(void *c, double now) {
  (void)now;
  return ((agent_t *)c)->next;
}

static void test_vbus_agents(void) {
  prs_can_err e;
  prs_vbus *b = prs_vbus_new();
  prs_can_transport *t = prs_vbus_endpoint(b, &e);
  agent_t a = {0, {0}, 0.1, 0.1};
  prs_vbus_agent ag = {ag_step, ag_next, &a};
  prs_vbus_add_agent(b, &ag, &e);
  prs_can_wait(t, 0.35);
  /* the clock stopped at each of the agent's events on the way */
  CHECK(a.calls == 3, "calls %d", a.calls);
  CHECK_NEAR(a.times[0], 0.1, 1e-12);
  CHECK_NEAR(a.times[2], 0.3, 1e-12);
  CHECK_NEAR(prs_vbus_now(b), 0.35, 1e-12);
  prs_vbus_remove_agent(b, &a);
  prs_vbus_advance_to(b, 1.0);
  CHECK(a.calls == 3, "removed agent still runs");
  prs_can_close(t);
  prs_vbus_free(b);
}

static void test_open_errors(void) {
  prs_can_err e;
  CHECK(prs_can_open("serial:ttyS0", &e) == NULL && strstr(e.msg, "serial:ttyS0") && strstr(e.msg, "virtual"), "%s", e.msg);
  CHECK(prs_can_open("socketcan:", &e) == NULL && strstr(e.msg, "no interface"), "%s", e.msg);
  CHECK(prs_can_open("socketcan:averyveryverylongname0", &e) == NULL && strstr(e.msg, "longer"), "%s", e.msg);
  prs_can_transport *t = prs_can_open("socketcan:prsnocan0", &e);
  /* this machine's kernel has no AF_CAN; on one with CAN the interface does not exist: both name it */
  CHECK(t == NULL, "opened a missing interface");
  CHECK(strstr(e.msg, "socketcan:prsnocan0") != NULL, "%s", e.msg);
  CHECK(e.code == PRS_CAN_ENODEV, "code %d: %s", e.code, e.msg);
  CHECK(strstr(e.msg, "no SocketCAN") || strstr(e.msg, "no such interface"), "%s", e.msg);
  if (t) prs_can_close(t);
  t = prs_can_open("virtual", &e);
  CHECK(t && prs_vbus_of(t) && !strcmp(t->name, "virtual"), "virtual");
  prs_can_close(t); /* frees its private bus (ASan checks) */
}

int main(void) {
  RUN(test_frame_text);
  RUN(test_candump);
  RUN(test_errframes);
  RUN(test_vbus_delivery);
  RUN(test_vbus_agents);
  RUN(test_open_errors);
  return CHECK_DONE();
}
