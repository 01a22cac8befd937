/* test_socketcan.c — the SocketCAN transport on a real kernel.
 *
 *   test_socketcan <ifname>            full test on an existing (v)can interface
 *   test_socketcan --missing <ifname>  opening must fail, naming the interface
 *                                      and the cause (no AF_CAN, or no such
 *                                      interface): what this machine can check
 *
 * The full mode is run by the qemu harness (tests/vm) on vcan0: two sockets
 * on one interface see each other's frames (not their own), exact-ID
 * filters hold, kernel receive timestamps fall between send and receive on
 * the monotonic clock, a flood never blocks the sender and every frame is
 * accounted for as received or counted as dropped (ENOBUFS on send,
 * SO_RXQ_OVFL on receive). Exit status 0 = pass. */
#include "../check.h"
#include "prs_can.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static const char *ifn;

static double mono(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int recv_wait(prs_can_transport *t, prs_can_frame *f, double timeout) {
  double end = prs_can_now(t) + timeout;
  for (;;) {
    int r = prs_can_recv(t, f, NULL);
    if (r) return r;
    if (prs_can_now(t) >= end) return 0;
    prs_can_wait(t, end);
  }
}

static void test_missing(void) {
  prs_can_err e;
  char spec[64];
  snprintf(spec, sizeof spec, "socketcan:%s", ifn);
  prs_can_transport *t = prs_can_open(spec, &e);
  CHECK(t == NULL, "%s opened", spec);
  if (t) {
    prs_can_close(t);
    return;
  }
  CHECK(e.code == PRS_CAN_ENODEV, "code %d: %s", e.code, e.msg);
  CHECK(strstr(e.msg, spec) != NULL, "message does not name %s: %s", spec, e.msg);
  CHECK(strstr(e.msg, "no SocketCAN") || strstr(e.msg, "no such interface"), "cause: %s", e.msg);
  fprintf(stderr, "  (%s)\n", e.msg);
}

static void test_send_receive(void) {
  prs_can_err e;
  char spec[64];
  snprintf(spec, sizeof spec, "socketcan:%s", ifn);
  prs_can_transport *a = prs_can_open(spec, &e), *b = a ? prs_can_open(spec, &e) : NULL;
  CHECK(a && b, "open %s: %s", spec, e.msg);
  if (!a || !b) {
    if (a) prs_can_close(a);
    return;
  }
  prs_can_frame f = {0}, g, g2;
  f.id = 0x123;
  f.len = 4;
  memcpy(f.data, "\xDE\xAD\xBE\xEF", 4);
  double t0 = mono();
  CHECK(prs_can_send(a, &f, &e) == 0, "%s", e.msg);
  CHECK(recv_wait(b, &g, 1.0) == 1, "nothing received");
  double t1 = mono();
  CHECK(g.id == 0x123 && g.len == 4 && !memcmp(g.data, f.data, 4), "frame differs");
  CHECK(g.t >= t0 - 1e-3 && g.t <= t1 + 1e-3, "timestamp %.6f outside [%.6f, %.6f]", g.t, t0, t1);
  CHECK(recv_wait(a, &g, 0.05) == 0, "sender received its own frame");
  /* ... but the kernel echoed it (CAN_RAW_RECV_OWN_MSGS, MSG_CONFIRM): the
   * echo is what the record writes, with the kernel's time, which is not
   * after the receiver's copy — a recorded answer cannot precede it */
  CHECK(a->stats.tx_echo == 1, "echoes %llu", (unsigned long long)a->stats.tx_echo);
  {
    char *tb = NULL;
    size_t tl = 0;
    a->trace = open_memstream(&tb, &tl);
    prs_can_send(a, &f, &e);
    CHECK(recv_wait(b, &g, 1.0) == 1, "nothing received");
    recv_wait(a, &g2, 0.05); /* takes the echo */
    fclose(a->trace);
    a->trace = NULL;
    double tr = 0;
    CHECK(tb && sscanf(tb, "(%lf)", &tr) == 1, "trace '%s'", tb ? tb : "");
    tr -= a->epoch;
    CHECK(tr <= g.t + 1e-4 && tr >= g.t - 0.05, "sent frame recorded at %.6f, received at %.6f", tr, g.t);
    free(tb);
  }
  /* extended and RTR frames */
  f.id = 0x1ABCDE01u | PRS_CAN_EFF;
  prs_can_send(a, &f, &e);
  CHECK(recv_wait(b, &g, 1.0) == 1 && g.id == f.id, "extended id %08X", g.id);
  /* exact-ID filters */
  uint32_t ids[2] = {0x181, 0x701};
  CHECK(b->ops->set_filter(b, ids, 2, &e) == 0, "%s", e.msg);
  uint32_t send_ids[5] = {0x180, 0x181, 0x281, 0x181 | PRS_CAN_EFF, 0x701};
  for (int i = 0; i < 5; i++) {
    f.id = send_ids[i];
    prs_can_send(a, &f, &e);
  }
  CHECK(recv_wait(b, &g, 1.0) == 1 && g.id == 0x181, "first filtered %X", g.id);
  CHECK(recv_wait(b, &g, 1.0) == 1 && g.id == 0x701, "second filtered %X", g.id);
  CHECK(recv_wait(b, &g, 0.05) == 0, "filter let %X through", g.id);
  b->ops->set_filter(b, NULL, 0, &e);
  /* flood: the sender never blocks; every frame is received or counted dropped */
  const int N = 20000;
  double s0 = mono();
  int sent = 0, eagain = 0;
  f.id = 0x555;
  for (int i = 0; i < N; i++) {
    f.data[0] = (uint8_t)i;
    int r = prs_can_send(a, &f, &e);
    if (r == 0) sent++;
    else if (r == PRS_CAN_EAGAIN) eagain++;
    else {
      CHECK(0, "send error %s", e.msg);
      break;
    }
  }
  double s1 = mono();
  CHECK(s1 - s0 < 5.0, "%d sends took %.2f s: blocking?", N, s1 - s0);
  CHECK((uint64_t)eagain == a->stats.tx_dropped, "ENOBUFS %d, counted %llu", eagain, (unsigned long long)a->stats.tx_dropped);
  int got = 0;
  while (recv_wait(b, &g, 0.2) == 1) got++;
  /* the kernel reports its drop count (SO_RXQ_OVFL) on the frames queued after
   * the drops: one more frame carries the total */
  f.id = 0x556;
  if (prs_can_send(a, &f, &e) == 0) sent++;
  while (recv_wait(b, &g, 0.2) == 1) got++;
  fprintf(stderr, "  flood: %d sent, %d ENOBUFS, %d received, %llu dropped by the kernel (SO_RXQ_OVFL)\n", sent, eagain, got,
          (unsigned long long)b->stats.rx_dropped);
  CHECK((uint64_t)got + b->stats.rx_dropped == (uint64_t)sent, "unaccounted frames: sent %d, got %d, dropped %llu", sent, got,
        (unsigned long long)b->stats.rx_dropped);
  prs_can_close(a);
  prs_can_close(b);
  /* a missing interface next to a working one: the other error path */
  prs_can_transport *t = prs_can_open("socketcan:prsnocan9", &e);
  CHECK(!t && strstr(e.msg, "no such interface") && strstr(e.msg, "prsnocan9"), "%s", e.msg);
  if (t) prs_can_close(t);
}

int main(int argc, char **argv) {
  if (argc == 3 && !strcmp(argv[1], "--missing")) {
    ifn = argv[2];
    RUN(test_missing);
  } else if (argc == 2 && argv[1][0] != '-') {
    ifn = argv[1];
    RUN(test_send_receive);
  } else {
    fprintf(stderr, "usage: test_socketcan <ifname> | test_socketcan --missing <ifname>\n");
    return 2;
  }
  return CHECK_DONE();
}
