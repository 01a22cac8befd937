/* co_master_internal.h — the master's state, shared by master.c (the
 * engine: dispatch, deadlines, NMT, SYNC, heartbeat, EMCY, PDO) and
 * sdo_master.c (the SDO client calls). Private to src/can. */
#ifndef PRS_CO_MASTER_INTERNAL_H
#define PRS_CO_MASTER_INTERNAL_H

#include "prs_canopen.h"

typedef struct {
  prs_sdo_xfer sdo;
  double sdo_deadline;
  int sdo_tries;
  uint8_t nmt;
  uint8_t hb_watched, hb_alive;
  double hb_last, hb_timeout;
  uint32_t bootups;
  uint8_t known, unknown_reported;
  prs_emcy emcy[PRS_CO_EMCY_HISTORY];
  int emcy_n, emcy_head; /* head: index of the next write */
} co_node;

typedef struct {
  uint32_t cob;
  uint32_t count;
  prs_can_frame f;
} co_slot;

struct prs_co_master {
  prs_can_transport *t;
  int (*cancel)(void *ctx);
  void *cancel_ctx;
  prs_co_event_fn fn;
  void *ctx;
  double sdo_timeout;
  int sdo_retries;
  int sync_overflow, sync_counter;
  uint8_t hb_id;
  double hb_period, hb_next;
  int nslots;
  co_slot slot[PRS_CO_TPDO_SLOTS];
  uint8_t watched[128];
  int nwatched;
  co_node node[128];
  prs_co_stats stats;
  uint8_t scanbuf[128][8];      /* prs_co_scan's parallel uploads write here */
  uint8_t own[2048 / 8];        /* COB-IDs only this master produces (bitmap) */
  uint32_t foreign_n[2048];     /* frames of each own COB-ID from another sender */
  double foreign_ev[2048];      /* bus time of the last FOREIGN event of each */
};

/* what a download timeout adds to its message; a read-back replaces it */
#define CO_UNCONFIRMED_TEXT " The write is not confirmed: it may have been applied."

int co_node_ok(uint8_t node, prs_can_err *e);
/* Wait for a frame, end, or the master's own next deadline, whichever is first. */
void co_wait_until(prs_co_master *m, double end);

#endif
