/* co_master_internal.h — the master's state, shared by master.c (the
 * engine: dispatch, deadlines, NMT, SYNC, heartbeat, EMCY, PDO) and
 * sdo_master.c (the SDO client calls). Private to src/can. */
#ifndef PRS_CO_MASTER_INTERNAL_H
#define PRS_CO_MASTER_INTERNAL_H

#include "prs_canopen.h"

/* A request whose answer is still owed: sent, then given up on (timed out,
 * retried, cancelled) without an answer. A CiA 301 SDO server answers its
 * requests one at a time, in order, and an expedited answer carries no
 * transaction number, so the only way to tell a late answer from the one
 * awaited is to count: an answer is first matched to the oldest owed
 * request of the same service (command specifier) and object (or toggle
 * for a segment), see sdo_master.c. */
typedef struct {
  uint8_t kind; /* CO_OWED_*: which server answer it waits for */
  uint8_t toggle, sub;
  uint16_t index;
  uint32_t xfer;  /* the transfer (co_node.xfer) that sent it */
  double expire;  /* bus time after which it is forgotten */
} co_owed;
enum { CO_OWED_DL_INIT = 1, CO_OWED_UL_INIT, CO_OWED_DL_SEG, CO_OWED_UL_SEG };
#define CO_OWED_MAX 16

typedef struct {
  prs_sdo_xfer sdo;
  double sdo_deadline;
  int sdo_tries;
  uint32_t xfer, xfer_seq; /* the transfer in progress (or last), numbered per node */
  co_owed owed[CO_OWED_MAX];
  int nowed;
  uint8_t nmt_stopped; /* this master sent it NMT stop (a stopped node drops SDO requests) */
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
/* The request last sent on n's transfer goes unanswered (timeout, retry,
 * cancel): its answer is owed, and will be ignored when it comes. */
void co_sdo_owe(prs_co_master *m, co_node *n);
/* Match an answer from n's server to an owed request: returns the number
 * of the transfer it answers (the owed entry and every older one are
 * removed: the server is past them), or -1 when it answers none. */
int64_t co_sdo_owed_take(prs_co_master *m, co_node *n, const prs_can_frame *f);
/* Wait for a frame, end, or the master's own next deadline, whichever is first. */
void co_wait_until(prs_co_master *m, double end);

#endif
