/* prs_co_slave.h — the services of a CiA 301 slave, one object each, as
 * CANopenNode splits them: NMT slave with its heartbeat producer (0x1017),
 * heartbeat consumer (0x1016), EMCY producer with the error register
 * (0x1001) and the pre-defined error field (0x1003), and the PDOs (RPDO
 * receive/apply, TPDO on SYNC or event timer). The SDO server is the one of
 * src/can (prs_sdo_server over prs_od).
 *
 * Why objects and not one node struct: each service is a small state
 * machine a reader can check against its section of CiA 301 on its own,
 * and a different device (an I/O module, a second drive type) reuses them.
 * None of them sends: a function that has something to transmit fills a
 * frame and returns 1, so the owner decides (the drive simulator drops it
 * when a fault injection silences the node). None reads a clock: times are
 * passed in (seconds on the transport clock).
 *
 * Not modelled: inhibit times (0x1400:3/0x1800:3 are stored, not
 * enforced), PDO RTR, SYNC counter, node guarding, LSS, the SDO client
 * side. */
#ifndef PRS_CO_SLAVE_H
#define PRS_CO_SLAVE_H

#include "prs_canopen.h"
#include "prs_od.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- NMT slave + heartbeat producer (co_nmt.c) ------------------------ */
typedef struct {
  uint8_t id;      /* node id 1..127 */
  uint8_t state;   /* PRS_NMT_S_* */
  uint16_t hb_ms;  /* 0x1017, 0 = no heartbeat */
  double next_hb;  /* when the next heartbeat is due */
  uint8_t err_n;   /* 0x1029:0 (highest sub-index, 1) */
  uint8_t err_comm; /* 0x1029:1 error behaviour on a communication error */
} prs_nmt_slave;

/* 0x1029:1 values (CiA 301) */
enum { PRS_ERRBEH_PREOP = 0, PRS_ERRBEH_NO_CHANGE = 1, PRS_ERRBEH_STOPPED = 2 };

/* Enters pre-operational and fills the boot-up frame (0x700 + id, 0x00). */
void prs_nmt_slave_boot(prs_nmt_slave *n, double now, prs_can_frame *bootup);
/* An NMT command frame (COB-ID 0): returns the command byte when it
 * addresses this node (0 = all), else 0. Start/stop/pre-op change the
 * state here; reset node/communication are the owner's (defaults, then
 * prs_nmt_slave_boot). */
int prs_nmt_slave_rx(prs_nmt_slave *n, const prs_can_frame *f);
/* 0x1017 written: the period restarts now. */
void prs_nmt_slave_hb_set(prs_nmt_slave *n, double now);
/* 1 when a heartbeat is due at now: *hb is it (reschedules, also when the
 * owner then drops the frame). */
int prs_nmt_slave_heartbeat(prs_nmt_slave *n, double now, prs_can_frame *hb);
/* Next heartbeat time, INFINITY when none. */
double prs_nmt_slave_next(const prs_nmt_slave *n);
/* A communication error (heartbeat consumer timeout, bus-off): the NMT
 * state change 0x1029:1 asks for (pre-operational only from operational,
 * no change, stopped). Returns 1 when the state changed. */
int prs_nmt_slave_comm_error(prs_nmt_slave *n);

/* ---- heartbeat consumer, 0x1016 (co_hbconsumer.c) --------------------- */
#define PRS_HBC_MAX 2
typedef struct {
  uint8_t n;                  /* 0x1016:0 */
  uint32_t entry[PRS_HBC_MAX]; /* node << 16 | time ms; 0 = unused */
  double last[PRS_HBC_MAX];   /* last heartbeat seen; < 0 not monitored (yet) */
} prs_hb_consumer;

void prs_hb_consumer_init(prs_hb_consumer *c);
/* Validates a write of entry sub before it is stored: 0 or the abort code
 * (0x06040043 when another entry with a time already watches that node,
 * as CiA 301 asks). */
uint32_t prs_hb_consumer_check_entry(const prs_hb_consumer *c, int sub, uint32_t v);
/* An entry was written: monitoring starts with that node's first heartbeat. */
void prs_hb_consumer_written(prs_hb_consumer *c, int sub);
/* Any frame: a heartbeat of a monitored node refreshes its entry. */
void prs_hb_consumer_rx(prs_hb_consumer *c, const prs_can_frame *f, double now);
/* How many monitored nodes timed out at now; each is reported once, and
 * its monitoring resumes with its next heartbeat. */
int prs_hb_consumer_check(prs_hb_consumer *c, double now);
/* When the next timeout would be detected, INFINITY when none. */
double prs_hb_consumer_next(const prs_hb_consumer *c);

/* ---- EMCY producer, error register (co_emcy.c) ------------------------ */
typedef struct {
  uint8_t id;
  uint8_t reg;        /* 0x1001 */
  uint8_t n;          /* 0x1003:0 */
  uint32_t field[8];  /* 0x1003:1..8, newest first */
} prs_emcy_producer;

void prs_emcy_producer_init(prs_emcy_producer *p, uint8_t id);
/* The 0x1001 bits a code sets (generic always, then its class). */
uint8_t prs_emcy_register_bits(uint16_t code);
/* Records an error (register, history) and fills its EMCY frame. */
void prs_emcy_raise(prs_emcy_producer *p, uint16_t code, prs_can_frame *f);
/* The EMCY frame of code with the current register, recording nothing
 * (a repeated report, or the 0x0000 "error reset"). */
void prs_emcy_frame(const prs_emcy_producer *p, uint16_t code, prs_can_frame *f);
/* Errors cleared (fault reset): register 0, fills the error-reset frame. */
void prs_emcy_reset(prs_emcy_producer *p, prs_can_frame *f);

/* ---- PDOs (co_pdo.c) -------------------------------------------------- */
#define PRS_SLAVE_PDOS 4
typedef struct {
  uint32_t cob;       /* 0x1400/0x1800:1, bit 31 = not valid */
  uint8_t nsub;       /* highest sub-index of the communication record */
  uint8_t trans;      /* :2 transmission type */
  uint16_t inhibit;   /* :3 (stored only) */
  uint16_t event;     /* :5 event timer, ms (RPDO: receive deadline) */
  uint8_t nmap;       /* 0x1600/0x1A00:0 */
  uint32_t map[8];    /* index << 16 | sub << 8 | bits */
  uint8_t count;      /* SYNCs since the last TPDO */
  int has_pending;    /* RPDO received, applied at the next SYNC */
  prs_can_frame pending;
  double next_t;      /* TPDO event timer deadline */
  double deadline;    /* RPDO: next reception due by (INFINITY: not monitored) */
} prs_slave_pdo;

/* The default of PDO k (0..3) of node id: COB-ID of the predefined
 * connection set (only PDO 1 valid), transmission type 1, the mapping
 * given (nmap words). */
void prs_slave_pdo_default(prs_slave_pdo *p, int k, int tx, uint8_t id, const uint32_t *map, int nmap);
/* Validates an SDO write before it is stored: 0 or an SDO abort code.
 * comm: 1 for the communication record (sub 1 COB-ID, sub 2 type), 0 for
 * the mapping record (sub 0 count, sub 1..8 entries checked against od). */
uint32_t prs_slave_pdo_check(const prs_slave_pdo *p, const prs_od *od, int tx, int comm, uint8_t sub, uint32_t v);
int prs_slave_pdo_valid(const prs_slave_pdo *p);
/* TPDO: the frame from the mapped objects; 0 when a mapping cannot be read. */
int prs_tpdo_build(const prs_slave_pdo *p, const prs_od *od, prs_can_frame *f);
/* TPDO on a SYNC: 1 when this SYNC is the n-th of its transmission type. */
int prs_tpdo_sync_due(prs_slave_pdo *p);
/* TPDO with an event timer (type 254/255): 1 when due at now (rearms). */
int prs_tpdo_timer_due(prs_slave_pdo *p, double now);
double prs_tpdo_timer_next(const prs_slave_pdo *p); /* INFINITY when none */
/* The event timer 0x1800:5 written: it runs from now. */
void prs_tpdo_timer_arm(prs_slave_pdo *p, double now);
/* RPDO: does frame f belong to it? 0 no, 1 buffered until the next SYNC
 * (synchronous types), 2 to be applied now (event-driven types). */
int prs_rpdo_rx(prs_slave_pdo *p, const prs_can_frame *f);
/* Writes the mapped objects from f; -1 when f is shorter than the mapping
 * (the owner raises EMCY 0x8210, PDO length error). */
int prs_rpdo_apply(const prs_slave_pdo *p, prs_od *od, const prs_can_frame *f);
/* RPDO deadline monitoring (CiA 301: the event timer of an RPDO):
 * monitoring starts with a reception (prs_rpdo_deadline_rx) and lapses
 * when the next one is later than the event time; a lapse is reported
 * once (1 from _check, the owner raises EMCY 0x8250) and monitoring
 * resumes with the next reception. _stop ends it (the node left
 * operational, or the timer was rewritten). */
void prs_rpdo_deadline_rx(prs_slave_pdo *p, double now);
int prs_rpdo_deadline_check(prs_slave_pdo *p, double now);
void prs_rpdo_deadline_stop(prs_slave_pdo *p);
double prs_rpdo_deadline_next(const prs_slave_pdo *p); /* INFINITY when none */

#ifdef __cplusplus
}
#endif
#endif
