/* prs_drivesim.h — simulated CiA 402 servo drives (EPOS4-like slaves) for
 * the three axes of one manipulator.
 *
 * One prs_dsim is up to three CANopen nodes sharing one plant: the three
 * actuators (60) of the simulation layer driving one prs_model, so each
 * drive feels the coupled load of the others. Each node has its own object
 * dictionary, NMT state, heartbeat producer, SDO server, PDO mapping,
 * CiA 402 state machine, modes (PP, PV, HM, CSP, CSV, CST) and the
 * drive-side loops of prs_controller.h (velocity PI + current limit, and
 * the position P in CSP/PP/HM). Axes without a node hold their position.
 * The nodes are built from the CiA 301 slave objects of prs_co_slave.h and
 * the SDO server of src/can; this library (prs_drivesim, src/drivesim)
 * links the protocol (prs_can) and the physics (prs_sim).
 *
 * Time: the simulator integrates its plant lazily, in fixed steps h, up to
 * the time of each frame it handles and of each call of prs_dsim_step; it
 * never reads a clock itself. On the virtual bus it is an agent (lockstep:
 * simulated time jumps from event to event); standalone (prsh-drivesim)
 * the caller passes the monotonic clock.
 *
 * Protection, as a real drive has it (issue 11): the heartbeat consumer
 * 0x1016 with the error behaviour 0x1029:1 and the abort connection option
 * 0x6007, RPDO deadline monitoring (0x1400+n:5), the 0x6007 reaction to an
 * NMT command out of operational while enabled, and the software position
 * limits 0x607D (see drivesim.c and cia402_drive.c for what each does).
 *
 * Perturbations (off by default, seeded when on) make the simulated
 * prototype differ from the nominal model the way the paper's did
 * (Section 6): Coulomb friction, belt stiffness depending on the direction
 * of motion, encoder quantisation in the drive's loops, torque noise. */
#ifndef PRS_DRIVESIM_H
#define PRS_DRIVESIM_H

#include "prs_actuator.h"
#include "prs_can.h"
#include "prs_controller.h"
#include "prs_model.h"
#include "prs_plant.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
  int nodes[3];        /* node id of axis 1..3; 0 = no drive on that axis */
  const prs_model *model; /* NULL: Table 1 defaults (copied either way) */
  const prs_model *plant; /* the as-built mechanism the physics integrates (forces, true pose, hard
                           * stops about its home); NULL = model. Copied. */
  const prs_plant_desc *plant_desc; /* the whole simulated machine (prs_plant.h: geometry, actuators,
                           * effects); NULL = plant (or model) with act and no effect. Copied. When
                           * given, plant and act are not used; an effect the plant leaves off
                           * (coulomb, kt_neg, stroke, torque_noise, quantise below) takes the
                           * simulator's option, so the stops stay unless stroke is set. */
  prs_actuator_params act;
  prs_controller_params ctl; /* kV used by CSP/PP/HM inside the drive */
  double h;            /* s: plant step (default 0.25 ms; T_vel must be a multiple) */
  double counts_per_rev;   /* encoder increments per motor turn (default 4096) */
  uint32_t rated_torque;   /* 0x6076, mN m (default 177, RE-40) */
  uint32_t rated_current;  /* 0x6075, mA (default 5860) */
  double stroke;       /* m: hard stops at the plant's s_rest -/+ stroke (default 5 mm) */
  uint16_t heartbeat_ms;   /* 0x1017 at power-on (default 0, as EPOS4) */
  /* perturbations: spellings of the plant's effects (prs_plant.h) for a plant without them */
  double coulomb;      /* N m at the motor, Coulomb friction (0 = off) */
  double kt_neg;       /* belt stiffness factor when the slider moves in -s (1 = off) */
  int quantise;        /* drive loops see the encoder in whole increments */
  double torque_noise; /* N m, standard deviation of the reported torque (0 = off) */
  uint64_t seed;
} prs_dsim_config;

void prs_dsim_config_default(prs_dsim_config *c);
/* The drive simulator's options by name, with their ranges: h,
 * counts_per_rev, rated_torque, rated_current, stroke, heartbeat_ms,
 * coulomb, kt_neg, torque_noise, quantise. One table for every spelling
 * (prs.drivesim.attach{...}, prs.rig.open{sim = {...}}, prsh-drivesim). The
 * actuator and controller parts go through their own tables. */
extern const prs_param_info prs_dsim_param_table[]; /* NULL-terminated */

typedef struct prs_dsim prs_dsim;

/* t: the endpoint the drives talk on (not owned: close it after freeing
 * the simulator). */
prs_dsim *prs_dsim_new(const prs_dsim_config *c, prs_can_transport *t, prs_can_err *e);
void prs_dsim_free(prs_dsim *s);
/* Registers the simulator as an agent of t's virtual bus (lockstep). */
int prs_dsim_attach_vbus(prs_dsim *s, prs_can_err *e);
/* Handle every received frame and integrate up to now. */
void prs_dsim_step(prs_dsim *s, double now);
/* When the simulator next needs to run (heartbeat, timers), >= now. */
double prs_dsim_next_event(prs_dsim *s, double now);

typedef enum {
  PRS_DSIM_NO_HEARTBEAT = 1, /* stop producing heartbeats */
  PRS_DSIM_NO_SDO,           /* ignore SDO requests */
  PRS_DSIM_SILENT,           /* transmit nothing at all */
  PRS_DSIM_EMCY,             /* raise EMCY `code` and fault */
  PRS_DSIM_FOLLOWING_ERROR,  /* following error: EMCY 0x8611 and fault */
  PRS_DSIM_STUCK_FAULT,      /* fault whose cause stays: fault reset cannot clear it */
  PRS_DSIM_CLEAR,            /* undo every injection (a stuck fault's cause too) */
  PRS_DSIM_SDO_LATE          /* answer SDO requests `code` ms late (default 200), applying
                              * writes when they arrive, as a busy device does */
} prs_dsim_fault;
int prs_dsim_inject(prs_dsim *s, int node, prs_dsim_fault f, uint16_t code, prs_can_err *e);
/* Schedules a fault at bus time t (the transport's clock, prs_can_now):
 * the simulator applies it in the step that reaches t, so an injection is
 * part of the drive's behaviour, not of whoever drives the bus. Any number
 * may be pending (up to PRS_DSIM_MAX_SCHEDULED, then EINVAL); they apply in
 * time order, ties in call order. prs_dsim_unschedule drops all pending. */
#define PRS_DSIM_MAX_SCHEDULED 64
int prs_dsim_inject_at(prs_dsim *s, double t, int node, prs_dsim_fault f, uint16_t code, prs_can_err *e);
void prs_dsim_unschedule(prs_dsim *s);
int prs_dsim_pending(const prs_dsim *s); /* how many scheduled faults wait */
int prs_dsim_fault_parse(const char *name); /* "no_heartbeat", ... ; -1 unknown */
const char *prs_dsim_fault_name(int f);      /* the name of a prs_dsim_fault, "?" if none */
#define PRS_DSIM_FAULT_NAMES "no_heartbeat, no_sdo, silent, emcy, following_error, stuck_fault, clear, sdo_late"

typedef struct {
  double s, sd;        /* slider, m, m/s */
  double th1, w1;      /* motor angle, rad/s */
  double torque;       /* motor torque applied, N m */
  double force;        /* slider force from the manipulator, N */
  int state;           /* prs_402_state */
  int mode;            /* 0x6061 */
  uint8_t nmt;
} prs_dsim_axis;
/* axis 0..2 */
int prs_dsim_axis_get(const prs_dsim *s, int axis, prs_dsim_axis *out);
double prs_dsim_time(const prs_dsim *s); /* plant time */
const prs_model *prs_dsim_model(const prs_dsim *s); /* the controller's model (config.model) */
const prs_model *prs_dsim_plant(const prs_dsim *s); /* the plant's (config.plant, or the model) */
const prs_plant_desc *prs_dsim_plant_desc(const prs_dsim *s); /* the whole plant it steps, effects folded in */
/* The true platform pose: the plant geometry's direct kinematics at the
 * true slider positions (not the encoders', not the controller's model):
 * what a virtual instrument measures. 0, or -1 when the plant has no
 * valid state (its direct kinematics failed: *out untouched). */
int prs_dsim_plant_pose(const prs_dsim *s, prs_pose *out);
/* The last error that stopped the plant (empty if none). */
const char *prs_dsim_error(const prs_dsim *s);

#ifdef __cplusplus
}
#endif
#endif
