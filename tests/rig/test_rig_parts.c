/* test_rig_parts.c — the rig's building blocks against independent truths:
 * the bus-load figures of CANOPEN.md (1270 bits per cycle for SYNC + three
 * drives with one 8-byte RPDO and two 8-byte TPDOs: 127% at 1 kHz, 64% at
 * 500 Hz, 25% at 200 Hz), the SPSC ring passing a numbered sequence between
 * two threads without loss, reordering or duplication, and histogram
 * percentiles of a known distribution. */
#include "../check.h"
#include "prs_busload.h"
#include "prs_histo.h"
#include "prs_ring.h"

#include <pthread.h>
#include <stdint.h>
#include <string.h>

static void test_frame_bits(void) {
  const int want[] = {55, 65, 75, 85, 95, 105, 115, 125, 135}; /* CANOPEN.md: 55, 65, 75, 95 (4), 115 (6), 135 (8) */
  for (int n = 0; n <= 8; n++) CHECK(prs_can_frame_bits(n) == want[n], "n = %d: %d bits", n, prs_can_frame_bits(n));
}

static prs_busload_cfg three_drives(double period) {
  prs_busload_cfg c = {.bitrate = 1e6, .period = period, .sync_bytes = 0, .nframes = 9};
  for (int i = 0; i < 9; i++) c.bytes[i] = 8;
  return c;
}

static void test_busload(void) {
  prs_busload_cfg c = three_drives(1e-3);
  CHECK(prs_busload_bits(&c) == 1270, "bits per cycle %d", prs_busload_bits(&c));
  CHECK_NEAR(prs_busload(&c), 1.27, 1e-12);
  c.period = 2e-3;
  CHECK(fabs(prs_busload(&c) - 0.635) < 1e-12, "500 Hz: %g", prs_busload(&c));
  c.period = 5e-3;
  CHECK(fabs(prs_busload(&c) - 0.254) < 1e-12, "200 Hz: %g", prs_busload(&c));
  char msg[300];
  CHECK(prs_busload_check(&c, 0.7, msg, sizeof msg) == 0, "5 ms fits");
  c.period = 1e-3;
  CHECK(prs_busload_check(&c, 0.7, msg, sizeof msg) == -1, "1 ms refused");
  /* 1270 bits / (0.7 * 1e6) = 1.8143 ms, rounded up: 1.815 ms, 551 Hz */
  CHECK(strstr(msg, "127%") && strstr(msg, "1.815 ms") && strstr(msg, "551 Hz"), "message: %s", msg);
  c.hb_period = 0.1;
  c.hb_nodes = 3;
  c.period = 5e-3;
  CHECK_NEAR(prs_busload(&c), 0.254 + 3 * 65 / 0.1 / 1e6, 1e-12);
}

#define NITEMS 200000
static prs_ring ring;
static void *producer(void *arg) {
  (void)arg;
  for (uint64_t i = 0; i < NITEMS;) {
    uint64_t v[2] = {i, i * 2654435761u};
    if (prs_ring_push(&ring, v)) i++;
  }
  return NULL;
}

static void test_ring_threads(void) {
  CHECK(prs_ring_init(&ring, 100, 2 * sizeof(uint64_t)) == 0, "init");
  CHECK(prs_ring_capacity(&ring) == 128, "rounded to a power of two");
  pthread_t th;
  pthread_create(&th, NULL, producer, NULL);
  uint64_t expect = 0, bad = 0;
  while (expect < NITEMS) {
    uint64_t v[2];
    if (prs_ring_pop(&ring, v)) {
      if (v[0] != expect || v[1] != expect * 2654435761u) bad++;
      expect++;
    }
  }
  pthread_join(th, NULL);
  CHECK(bad == 0, "%llu items out of order or corrupt", (unsigned long long)bad);
  uint64_t v[2];
  CHECK(prs_ring_pop(&ring, v) == 0, "empty at the end");
  for (int i = 0; i < 128; i++) CHECK(prs_ring_push(&ring, v) == 1, "fill");
  CHECK(prs_ring_push(&ring, v) == 0 && prs_ring_space(&ring) == 0, "full ring refuses");
  prs_ring_free(&ring);
}

static void test_histo(void) {
  static prs_histo h;
  prs_histo_reset(&h);
  for (int i = 1; i <= 1000; i++) prs_histo_add(&h, i * 1e-6 - 0.5e-6); /* 0.5, 1.5, ... 999.5 us */
  CHECK_NEAR(prs_histo_quantile(&h, 0.5), 500e-6, 1e-12);
  CHECK_NEAR(prs_histo_quantile(&h, 0.99), 990e-6, 1e-12);
  CHECK_NEAR(h.max, 999.5e-6, 1e-15);
  prs_histo_add(&h, 1.0); /* overflow lands in the last bin, max exact */
  CHECK_NEAR(h.max, 1.0, 0);
}

int main(void) {
  RUN(test_frame_bits);
  RUN(test_busload);
  RUN(test_ring_threads);
  RUN(test_histo);
  return CHECK_DONE();
}
