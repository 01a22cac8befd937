/* prs_canopen.h — CiA 301 on top of a prs_can_transport: the master (NMT,
 * heartbeat consumer, SYNC producer, SDO client, PDO configuration, EMCY
 * consumer) and the pure frame codecs it is built from.
 *
 * Two layers, so that the protocol can be tested byte for byte and driven
 * by a real-time loop:
 *   codecs     pure functions from frames to frames (SDO client transfer
 *              machine, EMCY decode, PDO pack/unpack): no I/O, no clock, no
 *              allocation; what the unit tests and the fuzzer exercise.
 *   master     prs_co_master owns per-node state (SDO transfer, heartbeat,
 *              EMCY history, NMT state) and TPDO receive slots, and is
 *              driven by prs_co_process() — drain the transport, dispatch,
 *              check deadlines — which never blocks or allocates. The rig's
 *              real-time loop calls prs_co_sync / prs_co_process /
 *              prs_co_tpdo_get / prs_co_send each period.
 * Blocking conveniences (prs_co_sdo_read/write, prs_co_sleep) loop
 * process + transport wait with a deadline; they are for the shell and set-
 * up, never for the cyclic loop. Times are seconds on the transport clock. */
#ifndef PRS_CANOPEN_H
#define PRS_CANOPEN_H

#include "prs_can.h"
#include "prs_names.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- COB-IDs and commands (CiA 301) ------------------------------------
 * The predefined connection set, named once. Node ids are 1..127. */
#define PRS_CO_NMT 0x000u
#define PRS_CO_SYNC 0x080u
#define PRS_CO_EMCY 0x080u /* + node */
#define PRS_CO_TPDO(n) (0x180u + 0x100u * ((n) - 1)) /* + node, n = 1..4 */
#define PRS_CO_RPDO(n) (0x200u + 0x100u * ((n) - 1))
#define PRS_CO_SDO_TX 0x580u /* server -> client, + node */
#define PRS_CO_SDO_RX 0x600u /* client -> server, + node */
#define PRS_CO_HEARTBEAT 0x700u
static inline uint32_t prs_cob_emcy(unsigned node) { return PRS_CO_EMCY + node; }
static inline uint32_t prs_cob_tpdo(int n, unsigned node) { return PRS_CO_TPDO(n) + node; }
static inline uint32_t prs_cob_rpdo(int n, unsigned node) { return PRS_CO_RPDO(n) + node; }
static inline uint32_t prs_cob_sdo_tx(unsigned node) { return PRS_CO_SDO_TX + node; }
static inline uint32_t prs_cob_sdo_rx(unsigned node) { return PRS_CO_SDO_RX + node; }
static inline uint32_t prs_cob_heartbeat(unsigned node) { return PRS_CO_HEARTBEAT + node; }
/* The function code and node of an 11-bit COB-ID (0x7F & cob is the node
 * for every node-addressed service). */
static inline unsigned prs_cob_node(uint32_t cob) { return cob & 0x7Fu; }
static inline uint32_t prs_cob_function(uint32_t cob) { return cob & 0x780u; }
#define PRS_CO_COB_INVALID 0x80000000u /* bit 31 of a PDO's COB-ID entry: PDO not valid */

enum { PRS_NMT_START = 0x01, PRS_NMT_STOP = 0x02, PRS_NMT_PREOP = 0x80, PRS_NMT_RESET = 0x81, PRS_NMT_RESET_COMM = 0x82 };
/* heartbeat states */
enum { PRS_NMT_S_BOOTUP = 0x00, PRS_NMT_S_STOPPED = 0x04, PRS_NMT_S_OPERATIONAL = 0x05, PRS_NMT_S_PREOP = 0x7F,
       PRS_NMT_S_UNKNOWN = 0xFF };
const char *prs_nmt_state_name(int state);
/* "start" "stop" "preop" "reset" "reset_comm" -> command byte, -1 if unknown */
int prs_nmt_command_parse(const char *name);

/* ---- SDO --------------------------------------------------------------- */
/* SDO abort codes (CiA 301 table 22), named once; prs_sdo_abort_text has
 * their words. */
enum {
  PRS_SDO_AB_TOGGLE = 0x05030000u,        /* toggle bit not alternated */
  PRS_SDO_AB_TIMEOUT = 0x05040000u,       /* SDO protocol timed out */
  PRS_SDO_AB_CS = 0x05040001u,            /* command specifier not valid or unknown */
  PRS_SDO_AB_BLKSIZE = 0x05040002u,       /* invalid block size */
  PRS_SDO_AB_SEQNO = 0x05040003u,         /* invalid sequence number */
  PRS_SDO_AB_CRC = 0x05040004u,           /* CRC error */
  PRS_SDO_AB_NOMEM = 0x05040005u,         /* out of memory */
  PRS_SDO_AB_ACCESS = 0x06010000u,        /* unsupported access to an object */
  PRS_SDO_AB_WRITE_ONLY = 0x06010001u,    /* attempt to read a write-only object */
  PRS_SDO_AB_READ_ONLY = 0x06010002u,     /* attempt to write a read-only object */
  PRS_SDO_AB_NO_OBJECT = 0x06020000u,     /* object does not exist */
  PRS_SDO_AB_NO_MAP = 0x06040041u,        /* object cannot be mapped to the PDO */
  PRS_SDO_AB_MAP_LEN = 0x06040042u,       /* mapped objects would exceed the PDO length */
  PRS_SDO_AB_PARAM_INCOMPAT = 0x06040043u,/* general parameter incompatibility */
  PRS_SDO_AB_DEV_INCOMPAT = 0x06040047u,  /* general internal incompatibility in the device */
  PRS_SDO_AB_HW = 0x06060000u,            /* access failed due to a hardware error */
  PRS_SDO_AB_TYPE_LEN = 0x06070010u,      /* data type / length does not match */
  PRS_SDO_AB_TYPE_HIGH = 0x06070012u,     /* length of service parameter too high */
  PRS_SDO_AB_TYPE_LOW = 0x06070013u,      /* length of service parameter too low */
  PRS_SDO_AB_NO_SUB = 0x06090011u,        /* sub-index does not exist */
  PRS_SDO_AB_VALUE = 0x06090030u,         /* invalid value for parameter */
  PRS_SDO_AB_VALUE_HIGH = 0x06090031u,    /* value written too high */
  PRS_SDO_AB_VALUE_LOW = 0x06090032u,     /* value written too low */
  PRS_SDO_AB_MAX_LT_MIN = 0x06090036u,    /* maximum value is less than minimum value */
  PRS_SDO_AB_NO_RESOURCE = 0x060A0023u,   /* resource not available: SDO connection */
  PRS_SDO_AB_GENERAL = 0x08000000u,       /* general error */
  PRS_SDO_AB_STORE = 0x08000020u,         /* data cannot be transferred or stored */
  PRS_SDO_AB_LOCAL = 0x08000021u,         /* ... because of local control */
  PRS_SDO_AB_STATE = 0x08000022u,         /* ... because of the present device state */
  PRS_SDO_AB_NO_OD = 0x08000023u,         /* object dictionary generation fails */
  PRS_SDO_AB_NO_DATA = 0x08000024u        /* no data available */
};
/* Abort code -> text from CiA 301 ("object does not exist in the object
 * dictionary"); "unknown abort code" for anything else. */
const char *prs_sdo_abort_text(uint32_t code);

typedef enum { PRS_SDO_IDLE = 0, PRS_SDO_BUSY, PRS_SDO_DONE, PRS_SDO_FAILED } prs_sdo_state;

/* One SDO transfer, client side. The caller owns buf (upload: receive
 * buffer of cap bytes; download: the data, len bytes) until it finishes. */
typedef struct {
  uint8_t node;
  uint16_t index;
  uint8_t sub;
  uint8_t upload; /* 1: read from the server, 0: write */
  uint8_t toggle;
  uint8_t segmented;
  prs_sdo_state state;
  uint8_t *buf;
  size_t cap, len, pos; /* len: download size / upload bytes received */
  size_t size_indicated; /* upload: size announced by the server (0 = none) */
  prs_can_frame req;     /* the request last sent (what a retry re-sends) */
  prs_can_err err;       /* why it failed */
  uint32_t ignored;      /* server frames ignored as not this transfer's (late answers) */
} prs_sdo_xfer;

/* Start a transfer: fills *req with the first request frame. */
int prs_sdo_upload_begin(prs_sdo_xfer *x, uint8_t node, uint16_t index, uint8_t sub, uint8_t *buf, size_t cap,
                         prs_can_frame *req, prs_can_err *e);
int prs_sdo_download_begin(prs_sdo_xfer *x, uint8_t node, uint16_t index, uint8_t sub, const uint8_t *data,
                           size_t len, prs_can_frame *req, prs_can_err *e);
/* Feed a frame from the server (0x580 + node). Returns 1 when *out holds a
 * frame to send (the next request, or an abort when the server broke the
 * protocol), 0 when nothing is to be sent. x->state tells DONE / FAILED /
 * still BUSY. Frames that are not this node's SDO responses are ignored.
 * A response that does not belong to this transfer — a valid server command
 * of another kind (an upload answer while a download is in progress, a
 * download answer during an upload, an initiate answer during segments) or
 * an initiate answer or abort naming another object — is a late answer to
 * an earlier, timed-out request: it is ignored (x->ignored counts it), never
 * an abort of this transfer. CiA 301 has no transaction number, so a late
 * answer identical to the awaited one (same service, same object) cannot
 * be told from it. Invalid command specifiers (block transfer, reserved)
 * and short frames still abort with 0x05040001. */
int prs_sdo_client_rx(prs_sdo_xfer *x, const prs_can_frame *rsp, prs_can_frame *out);
/* The abort request frame for this transfer with code. */
void prs_sdo_abort_frame(const prs_sdo_xfer *x, uint32_t code, prs_can_frame *out);

/* One frame in words by the predefined connection set: "SDO -> node 1
 * upload request 0x1000:00", "EMCY node 2 0x2310 overcurrent (register 0x03)".
 * Returns the length written (truncated to cap). */
int prs_co_describe(const prs_can_frame *f, char *buf, size_t cap);

/* ---- EMCY -------------------------------------------------------------- */
typedef struct {
  uint16_t code;
  uint8_t reg;     /* error register 0x1001 */
  uint8_t msef[5]; /* manufacturer-specific */
  double t;
} prs_emcy;
/* Decodes an EMCY frame (8 bytes). */
int prs_emcy_decode(const prs_can_frame *f, prs_emcy *out, prs_can_err *e);
/* "overcurrent", "heartbeat / life guard error", ...; class text for codes
 * not in the table ("current, device output side (0x2300 class)"). */
const char *prs_emcy_text(uint16_t code);
/* "generic, current, device profile" from an error register value. */
int prs_emcy_register_text(uint8_t reg, char *buf, size_t cap);

/* ---- PDO mapping ------------------------------------------------------- */
typedef struct {
  uint16_t index;
  uint8_t sub;
  uint8_t bits;      /* 1..64 */
  uint8_t is_signed; /* sign-extend on unpack */
} prs_pdo_entry;

#define PRS_PDO_MAX_ENTRIES 8
typedef struct {
  uint32_t cob;       /* COB-ID (11-bit) */
  uint8_t trans;      /* transmission type: 1..240 every n-th SYNC, 254/255 event */
  uint16_t event_ms;  /* event timer (TPDO, trans 254/255), 0 = none */
  int n;
  prs_pdo_entry e[PRS_PDO_MAX_ENTRIES];
} prs_pdo_map;

/* trans, event_ms and cob by name with their ranges, for bus:pdo_map's
 * options. */
extern const prs_param_info prs_pdo_map_table[]; /* NULL-terminated */
/* Total bits of the mapping; fails over 64. */
int prs_pdo_bits(const prs_pdo_map *m, prs_can_err *e);
/* Little-endian, entries in order, as CiA 301. Values out of range of their
 * width are an error naming the entry. */
int prs_pdo_pack(const prs_pdo_map *m, const int64_t *vals, prs_can_frame *f, prs_can_err *e);
/* Fails when the frame is shorter than the mapping (CiA 301: PDO length error). */
int prs_pdo_unpack(const prs_pdo_map *m, const prs_can_frame *f, int64_t *vals, prs_can_err *e);
/* The mapping entry value index<<16 | sub<<8 | bits. */
static inline uint32_t prs_pdo_entry_word(const prs_pdo_entry *x) {
  return (uint32_t)x->index << 16 | (uint32_t)x->sub << 8 | x->bits;
}

/* ---- the master -------------------------------------------------------- */
typedef enum {
  PRS_CO_EV_BOOTUP = 1, /* boot-up message (node reset or powered) */
  PRS_CO_EV_HB_LOST,    /* no heartbeat within the node's timeout */
  PRS_CO_EV_HB_BACK,    /* heartbeat seen again after a loss */
  PRS_CO_EV_NMT_STATE,  /* heartbeat reports a different NMT state */
  PRS_CO_EV_EMCY,       /* emergency received (ev.emcy) */
  PRS_CO_EV_BUS_ERROR,  /* error frame from the controller (ev.err_class) */
  /* A frame whose COB-ID only this master produces (its NMT, its SYNC, its
   * heartbeat, an RPDO it configured or sent: see prs_co_own_cob) came from
   * another sender: a second master on the bus. ev.cob, ev.count = frames
   * of that COB-ID from elsewhere so far. Emitted for the first such frame
   * and then at most once per PRS_CO_FOREIGN_EVERY s of bus time per COB-ID
   * (a flood of 0x080 is one event per second, not thousands). The
   * transport tells own frames from foreign ones (SocketCAN by the socket's
   * MSG_CONFIRM flag, the virtual bus by the sending endpoint), never the
   * COB-ID. */
  PRS_CO_EV_FOREIGN,
  /* Heartbeat, EMCY or SDO answer from a node the master does not know
   * (not declared, watched, configured, found by a scan or answering an SDO
   * yet): ev.node, ev.cob = the frame's COB-ID. Once per node until it
   * becomes known. A node that answers a scan late is reported this way. */
  PRS_CO_EV_UNKNOWN_NODE
} prs_co_event_type;

#define PRS_CO_FOREIGN_EVERY 1.0 /* s between two FOREIGN events of one COB-ID */

typedef struct {
  prs_co_event_type type;
  uint8_t node;
  uint8_t nmt;        /* current NMT state for heartbeat events */
  uint32_t err_class; /* error frame class bits */
  prs_emcy emcy;
  double t;
  uint32_t cob;   /* FOREIGN, UNKNOWN_NODE: the frame's COB-ID */
  uint32_t count; /* FOREIGN: frames of cob from another sender so far */
} prs_co_event;

/* Counters of the master (the transport's are in prs_can_stats). */
typedef struct {
  uint64_t sdo_late;        /* SDO answers ignored: not for the transfer in progress, or none in progress */
  uint64_t sdo_timeouts;    /* transfers failed for no answer after all tries */
  uint64_t sdo_retries;     /* requests re-sent after a timeout */
  uint64_t sdo_cancelled;   /* transfers abandoned by prs_co_sdo_cancel (or taken over by a blocking call) */
  uint64_t sdo_unconfirmed; /* downloads that timed out: may have been applied */
  uint64_t sdo_readback_ok; /* of those, read back holding the value written (reported done) */
  uint64_t sdo_fences;      /* fence reads before a blocking transfer of an object with answers still owed */
  uint64_t foreign;         /* frames with one of this master's own COB-IDs from another sender */
  uint64_t unknown_node;    /* heartbeat / EMCY / SDO frames from nodes the master does not know */
  uint64_t rx_bounded;      /* prs_co_process calls that stopped at PRS_CO_PROCESS_MAX frames */
} prs_co_stats;

/* Called from prs_co_process (so from whatever thread drives the master);
 * must not call back into the master. */
typedef void (*prs_co_event_fn)(void *ctx, const prs_co_event *ev);

typedef struct prs_co_master prs_co_master;

#define PRS_CO_EMCY_HISTORY 16
#define PRS_CO_TPDO_SLOTS 32

/* The master uses t; it does not own it. */
prs_co_master *prs_co_new(prs_can_transport *t, prs_can_err *e);
void prs_co_free(prs_co_master *m);
prs_can_transport *prs_co_transport(prs_co_master *m);
void prs_co_set_event_fn(prs_co_master *m, prs_co_event_fn fn, void *ctx);
/* SDO timing: timeout per request (default 0.1 s) and retries of the whole
 * transfer after a timeout (default 2). */
void prs_co_set_sdo_timing(prs_co_master *m, double timeout, int retries);
void prs_co_get_sdo_timing(const prs_co_master *m, double *timeout, int *retries);

/* Drain received frames (at most PRS_CO_PROCESS_MAX per call, so that a
 * flood cannot hold the caller), dispatch them, check SDO and heartbeat
 * deadlines. Never blocks, never allocates. Returns frames handled, or <0
 * on a transport error (e filled). */
#define PRS_CO_PROCESS_MAX 4096
int prs_co_process(prs_co_master *m, prs_can_err *e);
const prs_co_stats *prs_co_get_stats(const prs_co_master *m);

/* Declare a COB-ID (11-bit) that only this master produces: the same
 * COB-ID from another sender is a FOREIGN event. The master declares by
 * itself the NMT (0x000) and SYNC (0x080) once it sent them, its heartbeat
 * COB-ID while producing, every COB-ID sent with prs_co_send and every
 * RPDO COB-ID configured with prs_co_pdo_configure. own = 0 withdraws. */
void prs_co_own_cob(prs_co_master *m, uint32_t cob, int own);
int prs_co_is_own_cob(const prs_co_master *m, uint32_t cob);
/* Declare a node the master knows (1..127): its heartbeat and EMCY are no
 * UNKNOWN_NODE event. Watching its heartbeat, configuring its PDOs, a scan
 * that finds it and any SDO answer from it declare it too. */
void prs_co_node_declare(prs_co_master *m, uint8_t node, int known);
int prs_co_node_known(const prs_co_master *m, uint8_t node);

int prs_co_nmt(prs_co_master *m, uint8_t node, uint8_t cmd, prs_can_err *e);
/* SYNC producer: one SYNC frame now. With a counter overflow (0x1019) of
 * 2..240 set by prs_co_set_sync_overflow, the frame carries the counter. */
int prs_co_sync(prs_co_master *m, prs_can_err *e);
void prs_co_set_sync_overflow(prs_co_master *m, int overflow);
int prs_co_send(prs_co_master *m, const prs_can_frame *f, prs_can_err *e);

/* Heartbeat producer of the master itself (as node id, every period s;
 * 0 stops), sent from prs_co_process: drives that consume it (0x1016)
 * stop on their own when the host dies. */
int prs_co_heartbeat_produce(prs_co_master *m, uint8_t id, double period, prs_can_err *e);

/* Heartbeat consumer: expect node's heartbeat at least every timeout s
 * (0 stops watching). The timer starts now. */
int prs_co_heartbeat_watch(prs_co_master *m, uint8_t node, double timeout, prs_can_err *e);
/* Last NMT state seen (PRS_NMT_S_UNKNOWN if never), and heartbeat time. */
int prs_co_node_state(const prs_co_master *m, uint8_t node, double *last_seen);
int prs_co_node_alive(const prs_co_master *m, uint8_t node); /* watched and within timeout */
uint32_t prs_co_bootups(const prs_co_master *m, uint8_t node);

/* EMCY history, newest first: k = 0 .. count-1. */
int prs_co_emcy_count(const prs_co_master *m, uint8_t node);
const prs_emcy *prs_co_emcy_get(const prs_co_master *m, uint8_t node, int k);
void prs_co_emcy_clear(prs_co_master *m, uint8_t node);

/* SDO, non-blocking: start, then poll after prs_co_process. One transfer
 * per node at a time. */
int prs_co_sdo_upload_start(prs_co_master *m, uint8_t node, uint16_t index, uint8_t sub, uint8_t *buf, size_t cap,
                            prs_can_err *e);
int prs_co_sdo_download_start(prs_co_master *m, uint8_t node, uint16_t index, uint8_t sub, const uint8_t *data,
                              size_t len, prs_can_err *e);
/* BUSY, DONE (len = bytes transferred) or FAILED (e says why, naming the
 * node and object). After DONE/FAILED the node's client is idle again.
 * A download that got no answer after all tries fails with PRS_ETIMEOUT and
 * e->detail = PRS_CO_SDO_UNCONFIRMED: the write was not confirmed and may
 * have been applied (the request may have arrived; its answer did not). */
prs_sdo_state prs_co_sdo_poll(prs_co_master *m, uint8_t node, size_t *len, prs_can_err *e);
/* Abandon the node's transfer, whatever its state: when one is in progress
 * the CiA 301 abort (0x08000000 general error) is sent, and an answer that
 * still comes is counted as late and ignored. The node's client is idle
 * afterwards, so the next SDO to it works as soon as it answers. Returns 1
 * if a transfer in progress was cancelled, 0 if there was none. For
 * callers of the non-blocking API that stop waiting (a quick stop's
 * controlword write with a deadline of its own). */
int prs_co_sdo_cancel(prs_co_master *m, uint8_t node);

/* e->detail of a PRS_ETIMEOUT download (never an SDO abort code, which are
 * >= 0x05000000): */
#define PRS_CO_SDO_UNCONFIRMED 1u /* not confirmed, may have been applied */
#define PRS_CO_SDO_NOT_APPLIED 2u /* not confirmed, and the read-back holds another value */

/* Blocking: process + wait until done or failed. A transfer that was left
 * in progress on the node (a non-blocking caller that stopped polling) is
 * cancelled first (prs_co_sdo_cancel), so a blocking call never fails for
 * "a transfer still in progress".
 * A download that timed out is read back when it is at most 256 bytes:
 * when the device holds exactly the value written, the write is reported
 * done (its confirmation was lost; stats sdo_readback_ok); otherwise it
 * fails with PRS_ETIMEOUT, detail PRS_CO_SDO_NOT_APPLIED and the value the
 * device holds in the message, or detail PRS_CO_SDO_UNCONFIRMED ("may have
 * been applied") when the object cannot be read back (write-only, no
 * answer either). The read-back uses the same timeout and retries, so a
 * silent node costs twice the SDO timeout x tries on a write.
 * A late answer is never taken for a later transfer's: requests given up
 * on are remembered as owed (per node, up to 16, for 10 x timeout x tries,
 * at least 1 s), their answers ignored when they come; before a blocking
 * transfer of a service and object the node still owes an answer of, a
 * fence upload of an object nobody owes (0x1000:00 first) is sent, and
 * the transfer fails with PRS_ETIMEOUT, unsent, when neither the fence's
 * answer nor the owed ones come (stats sdo_fences). See sdo_master.c. */
int prs_co_sdo_read(prs_co_master *m, uint8_t node, uint16_t index, uint8_t sub, uint8_t *buf, size_t cap,
                    size_t *len, prs_can_err *e);
int prs_co_sdo_write(prs_co_master *m, uint8_t node, uint16_t index, uint8_t sub, const uint8_t *data, size_t len,
                     prs_can_err *e);
/* Integer helpers: little-endian, size 1, 2 or 4 bytes; reads check that
 * the server sent exactly size bytes. */
int prs_co_sdo_read_uint(prs_co_master *m, uint8_t node, uint16_t index, uint8_t sub, int size, uint32_t *v,
                         prs_can_err *e);
int prs_co_sdo_write_uint(prs_co_master *m, uint8_t node, uint16_t index, uint8_t sub, int size, uint32_t v,
                          prs_can_err *e);
/* Process frames until the transport clock reaches now + dt. Fails with
 * PRS_CAN_EINTR when the cancel check (below) says so. */
int prs_co_sleep(prs_co_master *m, double dt, prs_can_err *e);
/* A check the waiting loops (prs_co_sleep, and so every CiA 402 wait) call
 * each time round: nonzero cancels the wait (the shell's Ctrl-C). SDO
 * transfers are not cancelled, they are bounded by their timeouts, so that
 * clean-up writes after a cancel still work. */
void prs_co_set_cancel(prs_co_master *m, int (*cancel)(void *ctx), void *ctx);
double prs_co_now(prs_co_master *m);
/* The master's next own deadline (heartbeat expiry, SDO timeout), INFINITY
 * if none: a loop that sleeps should not sleep past it. */
double prs_co_next_deadline(const prs_co_master *m);

/* Who is on the bus: 0x1000 (device type) uploads to every node of want
 * (want[n] != 0, n = 1..127) at once, each with timeout s per try and
 * retries more tries (each try aborts and re-sends the request, as any
 * SDO), so one late answer on a busy host does not lose a drive. found[n]
 * is set for the nodes that answered (an abort is an answer: type[n] = 0),
 * which become nodes the master knows. Takes at most (retries + 1) x
 * timeout; what is unanswered then is cancelled, and an answer after that
 * is an UNKNOWN_NODE event (and counted sdo_late), never silence. The
 * master's SDO timing is restored afterwards. */
#define PRS_CO_SCAN_TIMEOUT 0.1 /* s per try */
#define PRS_CO_SCAN_RETRIES 2
int prs_co_scan(prs_co_master *m, const uint8_t want[128], double timeout, int retries, uint8_t found[128], uint32_t type[128],
                prs_can_err *e);

/* Reads 0x1003 (pre-defined error field): up to cap entries, newest first. */
int prs_co_read_error_field(prs_co_master *m, uint8_t node, uint32_t *codes, int cap, int *n, prs_can_err *e);

/* PDO configuration by SDO with the CiA 301 remap sequence: COB-ID invalid
 * (bit 31), transmission type, mapping count 0, entries, count n, COB-ID
 * valid. tx = 1 for a TPDO (drive -> host), 0 for an RPDO; num = 1..4.
 * map->n == 0 disables the PDO (COB-ID left invalid). */
int prs_co_pdo_configure(prs_co_master *m, uint8_t node, int tx, int num, const prs_pdo_map *map, prs_can_err *e);

/* TPDO receive slots: the latest frame of a COB-ID with its receive time
 * and a counter, overwritten by each new frame (the cyclic loop reads the
 * newest). */
int prs_co_tpdo_watch(prs_co_master *m, uint32_t cob, prs_can_err *e); /* slot index */
/* Returns the number of frames received on the slot so far (0 = none yet). */
uint32_t prs_co_tpdo_get(const prs_co_master *m, int slot, prs_can_frame *f);
int prs_co_tpdo_find(const prs_co_master *m, uint32_t cob); /* slot or -1 */

#ifdef __cplusplus
}
#endif
#endif
