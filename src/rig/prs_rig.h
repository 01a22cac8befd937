/* prs_rig.h — the three-axis machine: CiA 402 drives on a CAN bus, driven
 * by a real-time loop, guarded by the model, recorded in the shared log.
 *
 * Threads. The Lua (main) thread configures the drives by SDO, checks every
 * profile with the model before anything moves, streams setpoints into a
 * ring and drains samples out of another. The real-time thread owns the
 * CANopen master while it runs: every period it sends SYNC, takes the
 * drives' TPDOs, computes the setpoints (in CSV mode it closes the position
 * loop k_V on the host, as the paper's NI PXIe did at 5 ms; in CSP it
 * streams positions; in CST it runs position and velocity loops itself),
 * sends the RPDOs and records a sample. It allocates nothing, takes no lock
 * and never calls Lua; the two threads share only the two SPSC rings, a
 * seqlock'd snapshot of the latest sample and atomic flags.
 *
 * Time. The rig does not know which transport it runs on: it waits through
 * the transport (prs_can_wait), and the wiring (rig_virtual.c) says how its
 * time passes. On a real bus the loop is paced by clock_nanosleep on
 * absolute CLOCK_MONOTONIC deadlines, with SCHED_FIFO and locked memory when
 * the process may have them (a warning otherwise). On the virtual bus the
 * transport's clock is simulated: waiting advances it in lockstep with the
 * drive simulator, a cycle happens only when a setpoint is there, and a
 * whole experiment runs faster than real time and deterministically.
 *
 * Home. The model's home pose (prs_model: psi = theta = 0, s_i = s_home,
 * 0.300 mm with Table 1; m:home() in Lua) is THE home of the rig, and the
 * drives' homing zero is defined to be that pose: the rig converts drive
 * position 0 to the motor angle i_R s_home (plus units.offset, the
 * encoder's offset from that zero, default 0), so that after rig:home()
 * (method 37 by default: zero where it stands) the rig's pose is m:home()
 * and a profile that starts at m:home() runs. The simulated drives of the
 * virtual rig power on at the home pose with their encoders zeroed there.
 *
 * Safety. Any of: following error beyond the window, a drive's fault or
 * following-error bit, heartbeat loss, an EMCY, bus-off, setpoint
 * underruns or missed cycles beyond a limit, an interrupt (Ctrl-C) or an
 * explicit stop quick-stops all three axes (controlword 0x0002 in the RPDO
 * and at once by SDO) and ends the run; the samples recorded up to that
 * moment stay in the log. The drives' own software position limits (0x607D)
 * and following-error window (0x6065) are written from the model's limits
 * at enable.
 *
 * Protection (the drives stop by themselves when the host goes). At enable
 * every drive gets a heartbeat consumer 0x1016 for the host's heartbeat
 * (host_node, drive_hb_timeout_ms), communication error behaviour 0x1029:01
 * = 0 (pre-operational: no PDO acts, SDO still works), the abort connection
 * option 0x6007 = stop_option (3, quick stop) and, where the drive has it,
 * an RPDO deadline (0x1400:05 = rpdo_timeout_ms); every value is read back
 * before the first motion. A drive that refuses one is named with the
 * protection then missing (a warning, prs_rig_warnings; an error unless
 * accept_unprotected). The host's heartbeat is produced from the first
 * enable to close by a thread of its own (rig_heartbeat.c; on the lockstep
 * virtual bus in the bus's own time by rig_virtual.c), so that a killed or
 * frozen prsh stops it and nothing else does.
 *
 * Stops are confirmed: after a quick stop the loop keeps reading the drives
 * (TPDO, else SDO) for up to stop_timeout until each statusword shows an
 * end state (quick stop active, switch on disabled, fault); the stop
 * message names the axes that did not confirm, why, and what still
 * protects them. Their quick stop is retried by the next rig call. */
#ifndef PRS_RIG_H
#define PRS_RIG_H

#include "prs_check.h"
#include "prs_cia402.h"
#include "prs_controller.h"
#include "prs_drivesim.h"
#include "prs_histo.h"
#include "prs_log.h"
#include "prs_model.h"
#include "prs_names.h"
#include "prs_profile.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum { PRS_RIG_CSV = 0, PRS_RIG_CSP = 1, PRS_RIG_CST = 2 } prs_rig_mode;
const char *prs_rig_mode_name(prs_rig_mode m);
int prs_rig_mode_parse(const char *name, prs_rig_mode *out);

typedef struct {
  char bus[80];          /* "virtual" (default: drive simulator attached) or "socketcan:<if>" */
  int nodes[3];          /* node ids of axes 1..3 */
  prs_rig_mode mode;
  double period;         /* s: SYNC period (default 5 ms) */
  double bitrate;        /* bit/s, for the bus-load check (default 1 Mbit/s) */
  double busload_max;    /* refused above this fraction (default 0.7) */
  prs_402_units units[3];/* counts per motor turn, velocity units, rated torque, sign, offset (rad,
                          * from the home zero: see Home above) */
  double gear, pitch;    /* i_R = 2 pi gear / pitch (default 14, 0.07 m) */
  prs_controller_params ctl; /* k_V and k_ff for the host loop (CSV), all of it in CST */
  prs_limits limits;     /* the model's limits: checked before motion, written to the drives */
  double fe_window;      /* rad at the motor: host following-error limit (default 3 rad) */
  uint16_t hb_ms;        /* heartbeat producer time set on the drives (default 20 ms) */
  double hb_timeout;     /* s: heartbeat loss after this (default 0.1 s) */
  int max_missed;        /* consecutive missed TPDOs / underruns / overruns before a stop (default 3) */
  double tpdo_window;    /* fraction of the period to wait for TPDOs after SYNC (default 0.5) */
  double sdo_timeout;    /* s per SDO request during set-up (default 0.3, as python-canopen) */
  int rt_priority;       /* SCHED_FIFO priority (default 80) */
  size_t ring;           /* samples the rings hold (default 65536) */
  int realtime;          /* virtual bus paced by the wall clock instead of lockstep (default 0) */
  prs_dsim_config sim;   /* the drive simulator on the virtual bus */
  /* the drives' own protection, configured at enable (see Protection above) */
  int host_node;         /* node id of the host's heartbeat (default 127) */
  uint16_t host_hb_ms;   /* host heartbeat producer period (default 20 ms) */
  uint16_t drive_hb_timeout_ms; /* consumer time 0x1016 on the drives (default 100 ms) */
  uint16_t rpdo_timeout_ms;     /* RPDO deadline 0x1400:05 (default 100 ms; 0 = not configured) */
  int stop_option;       /* 0x6007 abort connection option code (default 3 = quick stop) */
  int accept_unprotected;/* enable although a drive refused a protection object (default 0) */
  double stop_timeout;   /* s to wait for the drives to confirm a quick stop (default 0.5 s) */
  double max_duration;   /* s: longest run or move accepted (default 600 s) */
  /* virtual bus: the simulated machine the drives move (prs_plant.h: its
   * as-built geometry, whose true pose is what rig:measure's instrument
   * sees, its actuators and effects); has_plant = 0: the model */
  prs_plant_desc plant;
  int has_plant;
} prs_rig_cfg;

void prs_rig_cfg_default(prs_rig_cfg *c);
/* The scalar options of prs_rig_cfg by name, with ranges: period, bitrate,
 * busload_max, gear, pitch, kV, kff, fe_window, hb_ms, hb_timeout,
 * max_missed, tpdo_window, sdo_timeout, rt_priority, realtime. (nodes,
 * mode, bus, the per-axis units, limits and sim are not scalars: the
 * binding reads them, limits and sim through prs_limits_table and
 * prs_dsim_param_table.) */
extern const prs_param_info prs_rig_cfg_table[]; /* NULL-terminated */
double prs_rig_iR(const prs_rig_cfg *c);

typedef struct prs_rig prs_rig;

/* One cycle's record. Times are s from the start of the run (t: cycle
 * time, t_rx: the kernel receive time of axis 1's first TPDO). */
typedef struct {
  double t, t_rx;
  double s_cmd[3], motor_cmd[3];  /* commanded slider (m) and motor angle (rad) */
  double motor[3], motor_vel[3];  /* measured at the motor (rad, rad/s) */
  double torque[3];               /* measured motor torque (N m) */
  double target[3];               /* what was sent: rad/s (CSV), rad (CSP), N m (CST) */
  double q_cmd[3];                /* commanded (pz, psi, theta) when workspace, else NAN */
  uint16_t status[3];
  uint32_t flags;
} prs_rig_sample;

typedef struct {
  uint64_t cycles, missed_tpdo, underruns, overruns, samples_dropped;
  prs_histo jitter;   /* wake-up lateness, s */
  prs_histo compute;  /* from wake-up to RPDOs sent, s */
  int rt_fifo;        /* SCHED_FIFO obtained */
  int mem_locked;     /* mlockall obtained */
} prs_rig_stats;

prs_rig *prs_rig_open(const prs_rig_cfg *c, const prs_model *m, prs_error *err);
void prs_rig_close(prs_rig *r); /* disables the drives first */

const prs_rig_cfg *prs_rig_config(const prs_rig *r);
const prs_model *prs_rig_model(const prs_rig *r);
prs_dsim *prs_rig_sim(prs_rig *r);            /* NULL on a real bus */
prs_co_master *prs_rig_master(prs_rig *r);
double prs_rig_busload(const prs_rig *r);

prs_status prs_rig_enable(prs_rig *r, prs_error *err);
prs_status prs_rig_disable(prs_rig *r, prs_error *err);
prs_status prs_rig_home(prs_rig *r, const prs_402_homing *h, prs_error *err);

/* Why a run or the loop stopped (machine-readable; the message says more). */
typedef enum {
  PRS_RIG_STOP_NONE = 0,
  PRS_RIG_STOP_EMCY,
  PRS_RIG_STOP_HEARTBEAT,
  PRS_RIG_STOP_FOLLOWING_ERROR,
  PRS_RIG_STOP_DRIVE_FAULT,   /* statusword fault */
  PRS_RIG_STOP_DRIVE_STATE,   /* left operation enabled */
  PRS_RIG_STOP_NMT,           /* a drive's NMT state changed (stopped, pre-operational, boot-up) */
  PRS_RIG_STOP_LINK,          /* the bus: send failed, bus-off, link down */
  PRS_RIG_STOP_FOREIGN_MASTER,/* another master's SYNC / RPDO / NMT on the bus */
  PRS_RIG_STOP_MISSED,        /* TPDOs missing max_missed cycles */
  PRS_RIG_STOP_UNDERRUN,      /* setpoints late */
  PRS_RIG_STOP_OVERRUN,       /* the loop missed cycles */
  PRS_RIG_STOP_STROKE,        /* a setpoint outside the stroke */
  PRS_RIG_STOP_PROFILE,       /* the profile failed while streaming */
  PRS_RIG_STOP_INTERRUPTED,   /* Ctrl-C, a signal */
  PRS_RIG_STOP_REQUESTED,     /* rig:stop, prs_rig_halt */
  PRS_RIG_STOP_RANGE,         /* a command out of the drive's unit range */
  PRS_RIG_STOP_NKINDS
} prs_rig_stop_kind;
/* "emcy", "heartbeat", "following_error", "drive_fault", "drive_state",
 * "nmt", "link", "foreign_master", "missed_tpdo", "underrun", "overrun",
 * "stroke", "profile", "interrupted", "stop", "range" ("" for NONE). */
const char *prs_rig_stop_kind_name(prs_rig_stop_kind k);

/* The run: samples p once at the period (the check and the streaming use
 * the same samples: a stateful profile function is called once per
 * sample), checks the samples with the model (violations listed in err),
 * streams them and records. Longer than max_duration is refused. Returns PRS_OK when it completed. On a stop, returns
 * PRS_EINVAL with the reason in err; *out holds the log either way (NULL
 * only if the run never started). poll(ud) is called from the main thread
 * between batches (return nonzero to stop the run, e.g. on Ctrl-C). */
prs_status prs_rig_run(prs_rig *r, const prs_profile *p, int (*poll)(void *), void *ud, prs_log **out,
                       prs_error *err);
/* The pre-run check alone, with the rig's limits (prs_check_profile). */
int prs_rig_check(prs_rig *r, const prs_profile *p, prs_violation *v, int max);
/* Jerk-limited move from the measured pose to q (pz, psi, theta) in time s. */
prs_status prs_rig_move_to(prs_rig *r, const double q[3], double time, int (*poll)(void *), void *ud,
                           prs_log **out, prs_error *err);

/* Virtual rigs: schedule a prs_dsim_fault in the simulated drive of node
 * at run time t (s from the start of the next run), converted to bus time
 * and scheduled in the simulator (prs_dsim_inject_at): any number may be
 * pending. When the rig is not enabled there is no run to refer to: the
 * fault is scheduled at the current bus time (so at once). Refused
 * (PRS_ESTATE) while a loop paced in real time (realtime = true) drives the
 * simulated bus. */
prs_status prs_rig_inject_at(prs_rig *r, double t, int node, int fault, uint16_t code, prs_error *err);

/* Async-signal-safe: ask the real-time loop to quick-stop now (kind
 * PRS_RIG_STOP_REQUESTED; prs_rig_halt_kind names another, e.g.
 * PRS_RIG_STOP_INTERRUPTED from a signal handler). */
void prs_rig_halt(prs_rig *r);
void prs_rig_halt_kind(prs_rig *r, prs_rig_stop_kind k);
/* The last stop: its kind and its whole message (never truncated; "" and
 * NONE when there was none since enable). Valid until the next enable. */
prs_rig_stop_kind prs_rig_stop_kind_get(const prs_rig *r);
const char *prs_rig_stop_message(const prs_rig *r);
/* Warnings of the last enable (protection a drive refused), "" if none. */
const char *prs_rig_warnings(const prs_rig *r);
/* Quick stop from the main thread; waits until the loop has stopped. */
prs_status prs_rig_stop(prs_rig *r, prs_error *err);

typedef struct {
  int state;            /* prs_402_state */
  uint16_t status;
  int nmt;
  double s, motor, motor_vel, torque;
  int emcy_count;
  prs_emcy last_emcy;
} prs_rig_axis_status;
prs_status prs_rig_status(prs_rig *r, prs_rig_axis_status st[3], prs_error *err);
/* Axes (bit ax) whose last quick stop was not confirmed; the next status,
 * enable, disable or stop retries their quick stop first. */
unsigned prs_rig_unconfirmed(const prs_rig *r);
/* Nodes the rig does not drive that sent EMCY, heartbeat or SDO answers
 * (a stray device, a misconfigured node id): up to cap, ascending. */
int prs_rig_unknown_nodes(const prs_rig *r, int *nodes, int cap);

/* The protection objects of one drive as read back (prs_rig_check_drives):
 * ok = supported and set as the rig's configuration wants. */
typedef struct {
  int hb_ok, comm_ok, abort_ok, rpdo_ok;   /* 1 ok, 0 wrong value, -1 refused (object missing) */
  uint32_t hb_entry;   /* 0x1016:01 as read, (node << 16) | ms */
  int hb_node, hb_ms;  /* the host entry found (0 if none) */
  int comm_error;      /* 0x1029:01 (-1 unread) */
  int abort_option;    /* 0x6007 */
  int rpdo_ms;         /* 0x1400:05 */
  int producer_ms;     /* 0x1017 */
  int qs_option;       /* 0x605A (-1000 unread) */
  int32_t lim_min, lim_max; /* 0x607D:01/02 */
  int lim_ok;
  char missing[1024];  /* what protection is missing, in words; "" when none */
} prs_rig_protection;
/* Reads every drive's protection objects now (the loop, if it runs, is
 * not disturbed: the values read back at enable are returned then, and
 * *live = 0). */
prs_status prs_rig_check_drives(prs_rig *r, prs_rig_protection out[3], int *live, prs_error *err);
/* The platform pose measured by an instrument. On the virtual bus: the
 * drive simulator's TRUE plant pose (prs_dsim_plant_pose: the plant's
 * geometry at the true slider positions, not the encoders through the
 * model), plus Gaussian noise of sigma[k] per coordinate (pz, psi, theta,
 * px, py, phi; m and rad) from the rig's own generator (reseeded when
 * seed != 0). On a real bus: PRS_ESTATE, the measurements come from the
 * CMM's CSV. Refused while a wall-paced loop steps the simulator. */
prs_status prs_rig_measure(prs_rig *r, const double sigma[6], uint64_t seed, prs_pose *out, prs_error *err);

/* Enable for recovery of an axis outside its stroke: low current (0x6072
 * at recover_torque of rated), slow (speed m/s), moving every axis that is
 * outside back to margin inside its stroke, then the drives are disabled.
 * Motion away from the stroke is refused. */
prs_status prs_rig_recover(prs_rig *r, double speed, double margin, double torque_frac, int (*poll)(void *), void *ud,
                           prs_log **out, prs_error *err);
/* The options of rig:move_to, rig:recover, rig:inject and rig:measure's
 * sigma, with their name tables (prs_names.h) and defaults: time 1 s;
 * speed 1 mm/s, margin 0.1 mm, torque 0.3 of rated; at 0 s, code 0x1000;
 * sigma 0. The tables' ranges are the outer bounds; the calls check the
 * ones that depend on the configuration (max_duration, the stroke). */
typedef struct {
  double time; /* s */
} prs_rig_move_opts;
typedef struct {
  double speed, margin, torque; /* m/s, m, fraction of the rated torque */
} prs_rig_recover_opts;
typedef struct {
  double at;     /* s of the next run (now when not enabled) */
  uint16_t code; /* EMCY code, or the fault's parameter (sdo_late: ms) */
} prs_rig_inject_opts;
typedef struct {
  double pz, psi, theta, px, py, phi; /* m, rad: the instrument's noise */
} prs_rig_measure_sigma;
void prs_rig_move_opts_default(prs_rig_move_opts *o);
void prs_rig_recover_opts_default(prs_rig_recover_opts *o);
void prs_rig_inject_opts_default(prs_rig_inject_opts *o);
void prs_rig_measure_sigma_default(prs_rig_measure_sigma *o);
extern const prs_param_info prs_rig_move_table[], prs_rig_recover_table[], prs_rig_inject_table[],
    prs_rig_measure_sigma_table[];
/* The measured pose through the direct kinematics. */
prs_status prs_rig_pose(prs_rig *r, prs_pose *pose, prs_error *err);
void prs_rig_stats_get(prs_rig *r, prs_rig_stats *st);
int prs_rig_enabled(const prs_rig *r);
const char *prs_rig_fault(const prs_rig *r); /* "" when none */

#ifdef __cplusplus
}
#endif
#endif
