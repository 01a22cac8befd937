/* prs_can.h — CAN frames and the transports they travel on.
 *
 * One small vtable (send / recv / wait / now / close) hides whether frames go
 * through the kernel (socketcan:<ifname>) or through an in-process bus
 * (virtual). Everything above it — the CANopen master, the CiA 402 layer, the
 * drive simulator, the rig's real-time loop — is written against this
 * interface only, non-blocking: recv never blocks, send never blocks (a full
 * kernel queue is counted and reported, not waited on), and wait() is the one
 * place that may sleep.
 *
 * Time is a double in seconds from a monotonic clock the transport owns. On
 * the virtual bus that clock is simulated: wait() runs the in-process agents
 * (drive simulators) and jumps the clock to their next event or to the
 * deadline, which is what makes a whole experiment run in lockstep, faster
 * than real time and deterministically. Nothing here allocates after open. */
#ifndef PRS_CAN_H
#define PRS_CAN_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "prs_error.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- errors ------------------------------------------------------------ */
/* CAN errors are prs_errors (prs_error.h) in domain PRS_DOM_CAN; the
 * PRS_CAN_ names are the shared codes under the names this layer used first.
 * An SDO abort code is in e->detail. */
typedef prs_status prs_can_code;
typedef prs_error prs_can_err;
#define PRS_CAN_OK PRS_OK
#define PRS_CAN_EINVAL PRS_EINVAL
#define PRS_CAN_ENODEV PRS_ENODEV
#define PRS_CAN_EIO PRS_EIO
#define PRS_CAN_EAGAIN PRS_EAGAIN
#define PRS_CAN_ETIMEOUT PRS_ETIMEOUT
#define PRS_CAN_EABORT PRS_EABORT
#define PRS_CAN_EPROTO PRS_EPROTO
#define PRS_CAN_ESTATE PRS_ESTATE
#define PRS_CAN_EBUSOFF PRS_EBUSOFF
#define PRS_CAN_EINTR PRS_EINTR
#define PRS_CAN_ENOMEM PRS_ENOMEM

/* Sets e (may be NULL), returns code. */
int prs_can_fail(prs_can_err *e, prs_can_code code, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* ---- frames ------------------------------------------------------------ */
#define PRS_CAN_EFF 0x80000000u /* same bit values as <linux/can.h> */
#define PRS_CAN_RTR 0x40000000u
#define PRS_CAN_ERR 0x20000000u
#define PRS_CAN_SFF_MASK 0x000007FFu
#define PRS_CAN_EFF_MASK 0x1FFFFFFFu

typedef struct {
  uint32_t id;     /* identifier | PRS_CAN_EFF/RTR/ERR flags */
  uint8_t len;     /* 0..8 */
  uint8_t data[8];
  double t;        /* receive time (transport clock), 0 when sending */
} prs_can_frame;

/* The frame text of candump/cansend: "123#DEADBEEF", "123#R", "12345678#01".
 * Returns characters written (< cap) or -1. */
int prs_can_format(const prs_can_frame *f, char *buf, size_t cap);
/* Parses the same text; strict (hex digits, even length, <= 8 bytes). */
int prs_can_parse(const char *text, prs_can_frame *f, prs_can_err *e);

/* ---- bus error frames (class in id, detail in data, as <linux/can/error.h>) */
#define PRS_CAN_ERR_TX_TIMEOUT 0x001u
#define PRS_CAN_ERR_LOSTARB 0x002u
#define PRS_CAN_ERR_CRTL 0x004u
#define PRS_CAN_ERR_PROT 0x008u
#define PRS_CAN_ERR_TRX 0x010u
#define PRS_CAN_ERR_ACK 0x020u
#define PRS_CAN_ERR_BUSOFF 0x040u
#define PRS_CAN_ERR_BUSERROR 0x080u
#define PRS_CAN_ERR_RESTARTED 0x100u
/* Human text of an error frame: "bus-off", "controller: RX overflow, error
 * passive", "no ACK (no other node on the bus?)". */
int prs_can_errframe_text(const prs_can_frame *f, char *buf, size_t cap);

/* ---- transports -------------------------------------------------------- */
typedef struct prs_can_transport prs_can_transport;

typedef struct {
  uint64_t tx, rx;         /* frames sent / received */
  uint64_t tx_dropped;     /* ENOBUFS: kernel TX queue full, frame dropped */
  uint64_t rx_dropped;     /* receive queue overflow (kernel SO_RXQ_OVFL or virtual ring full) */
  uint64_t err_frames;     /* error frames received */
  uint64_t tx_echo;        /* own frames echoed back by the kernel (SocketCAN with CAN_RAW_RECV_OWN_MSGS): their
                              kernel time is the time recorded for a sent frame */
  uint32_t last_err_class; /* class bits of the last error frame */
  int bus_off;             /* set by a bus-off error frame, cleared by RESTARTED */
} prs_can_stats;

typedef struct {
  /* 0 sent, PRS_CAN_EAGAIN when the queue is full (frame dropped, counted), other codes on error */
  int (*send)(prs_can_transport *t, const prs_can_frame *f, prs_can_err *e);
  /* 1 a frame was taken, 0 none pending, <0 error (negated prs_can_code).
   * Only frames from other senders are returned: an endpoint never hears
   * itself (the virtual bus does not deliver a frame to its sender; on
   * SocketCAN the echoes of own frames, marked MSG_CONFIRM by the kernel,
   * are taken by the transport for the record and not returned). */
  int (*recv)(prs_can_transport *t, prs_can_frame *f, prs_can_err *e);
  /* Sleep until a frame may be pending or the transport clock reaches
   * deadline. Returns 1 if something may be pending, 0 on deadline. */
  int (*wait)(prs_can_transport *t, double deadline);
  double (*now)(prs_can_transport *t);
  /* Accept only these identifiers (n == 0: accept everything). */
  int (*set_filter)(prs_can_transport *t, const uint32_t *ids, int n, prs_can_err *e);
  void (*close)(prs_can_transport *t);
} prs_can_ops;

struct prs_can_transport {
  const prs_can_ops *ops;
  prs_can_stats stats;
  char name[64]; /* "virtual", "socketcan:can0" */
  FILE *trace;   /* when set, every frame sent and received goes here in candump log format; a sent frame
                    carries the time it was on the bus (SocketCAN: the kernel's timestamp of its echo,
                    written when the echo is read; virtual: the bus time), so a record is causal */
  double epoch;  /* transport clock + epoch = wall time (s since 1970) for logs; 0 on virtual */
};
/* Writes f to t->trace (if set) as a candump line; used by the transports. */
void prs_can_trace(prs_can_transport *t, const prs_can_frame *f);

/* "virtual" (a fresh private bus, one endpoint), "socketcan:<ifname>". */
prs_can_transport *prs_can_open(const char *spec, prs_can_err *e);
void prs_can_close(prs_can_transport *t);
static inline int prs_can_send(prs_can_transport *t, const prs_can_frame *f, prs_can_err *e) {
  return t->ops->send(t, f, e);
}
static inline int prs_can_recv(prs_can_transport *t, prs_can_frame *f, prs_can_err *e) {
  return t->ops->recv(t, f, e);
}
static inline int prs_can_wait(prs_can_transport *t, double deadline) { return t->ops->wait(t, deadline); }
static inline double prs_can_now(prs_can_transport *t) { return t->ops->now(t); }

/* ---- SocketCAN --------------------------------------------------------- */
prs_can_transport *prs_socketcan_open(const char *ifname, prs_can_err *e);
/* The file descriptor (for an outer poll loop), -1 if t is not socketcan. */
int prs_socketcan_fd(prs_can_transport *t);

/* ---- the virtual bus --------------------------------------------------- */
typedef struct prs_vbus prs_vbus;

/* An in-process participant (a simulated drive set): step() drains its
 * endpoint and reacts at bus time now; next_event() says when it next wants
 * to run (heartbeat due, physics step); return a huge value for "never". */
typedef struct {
  void (*step)(void *ctx, double now);
  double (*next_event)(void *ctx, double now);
  void *ctx;
} prs_vbus_agent;

#define PRS_VBUS_MAX_ENDPOINTS 16
#define PRS_VBUS_MAX_AGENTS 8
#define PRS_VBUS_QUEUE 1024 /* frames per endpoint */

prs_vbus *prs_vbus_new(void);
/* Frees the bus; every endpoint must have been closed. */
void prs_vbus_free(prs_vbus *b);
/* A new endpoint: sees every frame sent by every other endpoint, in send order. */
prs_can_transport *prs_vbus_endpoint(prs_vbus *b, prs_can_err *e);
prs_vbus *prs_vbus_of(prs_can_transport *t); /* NULL if t is not virtual */
int prs_vbus_add_agent(prs_vbus *b, const prs_vbus_agent *a, prs_can_err *e);
void prs_vbus_remove_agent(prs_vbus *b, void *ctx);
double prs_vbus_now(const prs_vbus *b);
/* Runs every agent once at the current time (used by recv so that a frame
 * sent to a simulated drive is answered before the sender looks). */
void prs_vbus_pump(prs_vbus *b);
/* Advances the clock to t, running agents at each of their events on the way. */
void prs_vbus_advance_to(prs_vbus *b, double t);

/* ---- candump log ------------------------------------------------------- */
/* "(1436509052.249713) can0 123#DEADBEEF\n". Returns 0, or -1 with e (may
 * be NULL) saying why: a frame of more than 8 bytes (PRS_EINVAL), a failed
 * write (PRS_EIO, errno in detail). */
int prs_candump_write(FILE *f, double t, const char *ifname, const prs_can_frame *fr, prs_can_err *e);
/* Parses one line. Returns 1 frame, 0 line to ignore (not starting with '('
 * — canplayer's rule), -1 malformed (e says what and at which column). */
int prs_candump_parse(const char *line, double *t, char *ifname, size_t ifcap, prs_can_frame *fr,
                      prs_can_err *e);

#ifdef __cplusplus
}
#endif
#endif
