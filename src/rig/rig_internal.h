/* rig_internal.h — the rig's private state, shared by the files that
 * implement prs_rig.h (rig.c, rt_loop.c, rig_enable.c, rig_status.c,
 * rig_run.c, rig_log.c, rig_virtual.c) and by nobody else.
 *
 * Ownership of the CANopen master is the one rule that keeps the rig
 * correct: the real-time thread owns it (and the transport, and whatever
 * runs inside the transport's wait) from rt_start() to rt_join(), the main
 * thread at every other time. Every main-thread operation that needs SDO
 * (enable, disable, home, status while stopped) stops the loop first or
 * runs before it starts. The loop publishes a snapshot of its latest sample
 * under a seqlock and its faults through an atomic flag plus a message
 * written before the flag is released. */
#ifndef PRS_RIG_INTERNAL_H
#define PRS_RIG_INTERNAL_H

#include "prs_rig.h"
#include "prs_ring.h"

#include <pthread.h>
#include <stdatomic.h>

#define SP_LAST 1u /* setpoint flag: the last one of the run */
#define SMP_FAULT 1u

typedef struct {
  double s_cmd[3], w_ff[3], q_cmd[3];
  uint32_t flags;
} rig_setpoint;

enum { FAULT_NONE = 0, FAULT_WRITING = 1, FAULT_SET = 2 };

/* How the loop's time passes. RIG_PACE_WALL: the transport's clock is the
 * wall clock (or is paced by it): the loop cycles every period, on absolute
 * deadlines, at real-time priority. RIG_PACE_LOCKSTEP: the transport's clock
 * moves only when someone waits on it (a simulated bus): a cycle happens
 * only when a setpoint is there, so between runs time stands still. */
typedef enum { RIG_PACE_WALL = 0, RIG_PACE_LOCKSTEP = 1 } rig_pace;

/* What the transport wiring (rig_virtual.c) hands the rig. */
typedef struct {
  prs_can_transport *t; /* the master's transport */
  prs_dsim *sim;        /* simulated drives, for fault injection; NULL on a real bus */
  rig_pace pace;
  const char *source;   /* the log's "source" metadata */
  /* Called once the master exists, before anything else talks to the
   * drives (NULL: nothing to do). */
  prs_status (*power_on)(void *priv, prs_co_master *co, const prs_rig_cfg *c, prs_error *err);
  void (*close)(void *priv); /* frees t, sim and whatever priv holds */
  /* The host's heartbeat, produced on its own from hb_start to close: a
   * thread with a socket of its own on a real bus (rig_heartbeat.c), the
   * bus's own time on the virtual one. NULL: the rig uses rig_hb_thread. */
  prs_status (*hb_start)(void *priv, int node, double period, prs_error *err);
  void *priv;
} rig_bus;

/* rig_virtual.c: the transport named by c->bus; for "virtual", a private
 * virtual bus with the drive simulator attached on it, running m as plant. */
prs_status rig_bus_open(rig_bus *b, const prs_rig_cfg *c, const prs_model *m, prs_error *err);
void rig_bus_close(rig_bus *b);

/* A growing string for messages that must never be cut (rig.c). */
typedef struct {
  char *s;
  size_t n, cap;
} rig_str;

typedef struct rig_hb_thread rig_hb_thread;

struct prs_rig {
  prs_rig_cfg cfg;
  prs_model model;
  double iR;
  prs_402_units units[3]; /* cfg.units with the home convention applied (prs_rig.h) */
  /* bus */
  rig_bus bus;
  prs_can_transport *t; /* bus.t */
  prs_co_master *co;
  prs_402_drive drv[3];
  int slot1[3], slot2[3]; /* TPDO slots (status+position, velocity+torque) */
  prs_pdo_map rpdo[3], tpdo1[3], tpdo2[3]; /* what enable mapped; the loop packs and unpacks with them */
  int enabled;
  char ident[3][80];
  /* the real-time loop */
  pthread_t th;
  int th_running;
  atomic_int stop_req;   /* main asks the loop to end (not a fault) */
  atomic_int halt;       /* quick stop requested (signal-safe) */
  atomic_int fault;      /* FAULT_* */
  char fault_msg[1024];
  int fault_kind;        /* prs_rig_stop_kind, written with fault_msg */
  /* the last stop, as the main thread composed it (heap: never truncated) */
  char *stop_msg;
  prs_rig_stop_kind stop_kind;
  /* stop confirmation (written by the loop before loop_alive drops) */
  unsigned confirmed;    /* bit ax: the axis confirmed an end state */
  unsigned unconfirmed;  /* bit ax: still to be confirmed (main thread retries) */
  uint16_t stop_sw[3];
  const char *unconfirmed_why[3];
  int link_down;         /* a send failed on the transport (loop) */
  /* protection */
  prs_rig_protection prot[3]; /* as read back at enable */
  rig_str warn;          /* the warnings of the last enable */
  rig_hb_thread *hb;     /* the host heartbeat (real bus) */
  int hb_started;
  _Atomic uint32_t unknown[4]; /* bit n: EMCY / heartbeat / SDO seen from node n the rig does not drive */
  uint16_t unknown_cob[128];
  int recovering;
  uint64_t meas_rng;     /* rig:measure's noise generator (splitmix64 state) */        /* recover: setpoints outside the stroke allowed toward it */
  atomic_int run_active; /* the loop consumes setpoints */
  atomic_int run_done;   /* it consumed the last one */
  atomic_int loop_alive;
  prs_ring sp, smp;
  double hold_s[3];      /* setpoint held when no run is active */
  prs_ctl_state ctl[3];  /* CST host loops */
  prs_rig_stats stats;
  /* seqlock'd snapshot of the latest measurement */
  atomic_uint seq;
  prs_rig_sample latest;
  int have_latest;
  /* the bus time at which the next run's first cycle happens (lockstep,
   * written by the loop before it idles; read by prs_rig_inject_at) */
  _Atomic double next_cycle;
  double rt_wall0, rt_bus0; /* wall pacing: the wall clock mapped onto bus time */
  /* last events seen (main thread or loop; read for status) */
  prs_emcy last_emcy[3];
  atomic_int emcy_count[3];
};

/* rig_heartbeat.c: the host heartbeat producer thread of a real bus: its
 * own socket (prs_can_open of spec), 0x700 + node = 0x05 every period on
 * absolute deadlines, from start to stop. */
rig_hb_thread *rig_hb_thread_start(const char *spec, int node, double period, int priority, prs_error *err);
void rig_hb_thread_stop(rig_hb_thread *h);
uint64_t rig_hb_thread_sent(const rig_hb_thread *h);

/* rig.c */
int rig_axis_of(const prs_rig *r, int node);
prs_status rig_fail_axis(const prs_rig *r, prs_error *err, int ax, const prs_can_err *ce, const char *what);
void rig_set_fault(prs_rig *r, prs_rig_stop_kind kind, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
/* main thread: the stop message (heap, grows as needed) */
void rig_stop_msg_set(prs_rig *r, prs_rig_stop_kind kind, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
/* rig_status.c: wait until no SDO transfer is left pending on any drive
 * (each is bounded by the SDO timeout and retries), then retry the quick
 * stop of unconfirmed axes. Main thread, loop stopped. */
void rig_settle(prs_rig *r);
void rig_str_printf(rig_str *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* "axis 2 (node 2): no answer; still protected by ..." for every bit of mask */
void rig_describe_unconfirmed(const prs_rig *r, unsigned mask, rig_str *b);
/* rig_enable.c: what still stops axis ax on its own, in words */
void rig_describe_protection(const prs_rig *r, int ax, rig_str *b);
/* rt_loop.c */
prs_status rig_rt_start(prs_rig *r, prs_error *err);
void rig_rt_join(prs_rig *r);
void rig_publish(prs_rig *r, const prs_rig_sample *s);
int rig_snapshot(prs_rig *r, prs_rig_sample *out);
/* rig_log.c */
prs_log *rig_log_new(const prs_rig *r, const prs_profile *p);
void rig_log_append(const prs_rig *r, prs_log *lg, const prs_rig_sample *s, prs_pose *guess);
void rig_log_stats(const prs_rig *r, prs_log *lg);
#endif
