/* co_evlog.h — the master's events as the C tests record them: on_ev is the
 * prs_co_set_event_fn callback filling an evlog (the first 64 events, which
 * is more than any test provokes), count_ev counts them by type and node.
 * One copy for tests/can and tests/drivesim, so that every test reads the
 * events the same way. */
#ifndef PRS_TEST_CO_EVLOG_H
#define PRS_TEST_CO_EVLOG_H

#include "prs_canopen.h"

typedef struct {
  prs_co_event ev[64];
  int n;
} evlog;

static inline void on_ev(void *c, const prs_co_event *ev) {
  evlog *l = c;
  if (l->n < 64) l->ev[l->n++] = *ev;
}

/* events of this type from node (node < 0: from any node) */
static inline int count_ev(const evlog *l, int type, int node) {
  int k = 0;
  for (int i = 0; i < l->n; i++) k += (int)l->ev[i].type == type && (node < 0 || l->ev[i].node == node);
  return k;
}

#endif
