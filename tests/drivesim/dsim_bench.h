/* dsim_bench.h — the bench of the drive simulator's tests: a virtual bus
 * with a master endpoint (prs_co_master, CiA 402 drives 1-3, an event log)
 * and the simulated drives on their own endpoint, in lockstep. Shared by
 * test_drivesim.c (the drive as a CiA 402 device) and test_protection.c
 * (its own protection, issue 11). */
#ifndef PRS_TEST_DSIM_BENCH_H
#define PRS_TEST_DSIM_BENCH_H

#include "../check.h"
#include "../can/co_evlog.h"
#include "prs_cia402.h"
#include "prs_drivesim.h"

#include <string.h>


typedef struct {
  prs_vbus *b;
  prs_can_transport *tm, *ts;
  prs_co_master *m;
  prs_dsim *s;
  evlog log;
  prs_402_drive d[3];
} bench_t;

static inline int setup_cfg(bench_t *x, const prs_dsim_config *c) {
  prs_can_err e;
  memset(x, 0, sizeof *x);
  x->b = prs_vbus_new();
  x->tm = prs_vbus_endpoint(x->b, &e);
  x->ts = prs_vbus_endpoint(x->b, &e);
  x->s = prs_dsim_new(c, x->ts, &e);
  CHECK(x->s != NULL, "%s", e.msg);
  if (!x->s) return -1;
  prs_dsim_attach_vbus(x->s, &e);
  x->m = prs_co_new(x->tm, &e);
  prs_co_set_event_fn(x->m, on_ev, &x->log);
  for (int i = 0; i < 3; i++) prs_402_drive_init(&x->d[i], x->m, (uint8_t)(i + 1));
  prs_co_sleep(x->m, 0.001, &e); /* power on: boot-up messages */
  return 0;
}
static inline int setup(bench_t *x) {
  prs_dsim_config c;
  prs_dsim_config_default(&c);
  return setup_cfg(x, &c);
}
static inline void teardown(bench_t *x) {
  prs_co_free(x->m);
  prs_dsim_free(x->s);
  prs_can_close(x->tm);
  prs_can_close(x->ts);
  prs_vbus_free(x->b);
}

#endif
