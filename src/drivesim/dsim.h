/* dsim.h — the drive simulator's insides, shared by its files (not an API:
 * nothing outside src/drivesim includes it).
 *
 * One prs_dsim holds up to three dnodes and one plant. A dnode is a CiA 402
 * drive built from the CiA 301 slave objects (prs_co_slave.h) and the SDO
 * server of src/can, its object dictionary (drive_od.c), its CiA 402
 * state machine and loops (cia402_drive.c); the plant and the
 * perturbations are physics.c; the fault injection inject.c; the life
 * cycle, frame dispatch and timers drivesim.c. */
#ifndef PRS_DSIM_INTERNAL_H
#define PRS_DSIM_INTERNAL_H

#include "prs_co_slave.h"
#include "prs_cia402.h"
#include "prs_drivesim.h"

#define DSIM_NENT 200 /* object dictionary entries per node */
#define DSIM_MAX_LATE 32 /* SDO answers held back by sdo_late (more: the oldest request is answered at once) */

/* EMCY codes the simulated drive raises besides the injected ones */
#define DSIM_EMCY_HEARTBEAT 0x8130 /* CiA 301: life guard / heartbeat error */
#define DSIM_EMCY_RPDO_TIMEOUT 0x8250 /* CiA 301: RPDO timeout */
#define DSIM_EMCY_NMT_LEFT_OP 0x8100 /* CiA 301 communication, generic: an NMT command took the node out of operational while enabled (fault reaction 1) */
#define DSIM_EMCY_SW_LIMIT 0x8612 /* CiA 402 class 0x86xx: software position limit (0x607D) reached */

typedef struct dnode {
  struct prs_dsim *sim;
  int axis;
  uint8_t id;
  /* CiA 301 services */
  prs_nmt_slave nmt;
  prs_hb_consumer hbc;
  prs_emcy_producer emcy;
  prs_slave_pdo rpdo[PRS_SLAVE_PDOS], tpdo[PRS_SLAVE_PDOS];
  prs_sdo_server sdo;
  prs_od od;
  prs_od_entry ent[DSIM_NENT];
  /* CiA 301 objects without behaviour */
  uint32_t device_type;
  char name[32], hw[16], swv[24];
  uint32_t sync_cob, emcy_cob, cycle_us;
  uint8_t id_n;
  uint32_t vendor, product, revision, serial;
  /* CiA 402 objects */
  uint16_t cw, cw_prev, sw;
  int8_t mode, mode_disp;
  int32_t pos_act, vel_act, target_pos, target_vel, fe_act, pos_demand;
  int16_t target_torque, torque_act, current_act;
  int32_t current_avg_ma;
  uint16_t max_torque;
  uint32_t rated_torque, rated_current;
  uint32_t fe_window;
  uint16_t fe_timeout;
  uint8_t lim_n, hs_n, ip_n, avg_n;
  int32_t sw_lim[2];
  int8_t hm_method;
  uint32_t hm_speed[2], hm_acc, cur_threshold, prof_vel, prof_acc;
  int32_t home_offset;
  int16_t qs_option;
  int16_t abort_opt;  /* 0x6007 abort connection option code */
  uint8_t ip_period;
  int8_t ip_exp;
  uint16_t err_code;
  /* drive internals */
  prs_402_state state;
  double mode_t; /* when the pending mode shows in 0x6061 */
  int mode_pending;
  double zero_th1; /* motor angle at position 0 */
  double th_demand;
  prs_ctl_state ctl;
  double fe_since;
  int fe_flag;
  int hm_phase; /* 0 idle, 1 search, 2 move off, 3 done, 4 error */
  double hm_t0, hm_goal;
  double pp_goal;
  double thq_prev;
  int lim_active; /* a software position limit (0x607D) holds the demand or stopped the axis: statusword bit 11 */
  int lim_reported; /* the EMCY of this excursion was sent */
  /* injected faults */
  int inj_nohb, inj_nosdo, inj_silent, stuck;
  uint16_t sdo_late_ms; /* sdo_late: answers go out this much after the request was handled */
  int nlate;
  struct {
    double t;
    prs_can_frame f;
  } late[DSIM_MAX_LATE]; /* answers waiting, in time order */
} dnode;

typedef struct {
  double t;
  int node, fault;
  uint16_t code;
} dsim_sched;

struct prs_dsim {
  prs_dsim_config c;
  prs_model model;    /* the controller's model (what prs_dsim_model returns) */
  prs_plant_model pm; /* the simulated machine (prs_plant.h): c->plant_desc, or c->plant (default the
                       * model) with c->act, the perturbation options folded in as its effects */
  prs_plant_ws ws;
  prs_can_transport *t;
  prs_vbus *vbus;
  dnode node[3];
  int has[3];
  double hold_th[3];
  prs_ctl_state hold_ctl[3];
  double tau[3];      /* commanded motor torque */
  double t0, tphys;   /* plant time = t0 + k h */
  long k, nvel;
  int started, dead;
  char err[240];
  uint64_t rng;
  double noise_spare;
  int have_spare;
  dsim_sched sched[PRS_DSIM_MAX_SCHEDULED]; /* sorted by t, stable */
  int nsched;
};

/* drivesim.c */
void dsim_send(dnode *n, const prs_can_frame *f); /* unless silenced */
dnode *dsim_find_node(prs_dsim *s, int node);
/* drive_od.c */
void dsim_node_defaults(dnode *n, int comm_only);
int dsim_build_od(dnode *n, prs_can_err *e);
/* cia402_drive.c */
double dsim_cnt2rad(const dnode *n);
void dsim_enter_fault(dnode *n, uint16_t code);
void dsim_cw_changed(dnode *n);
void dsim_update_sw(dnode *n);
void dsim_mode_written(dnode *n);
void dsim_target_pos_written(dnode *n);
void dsim_drive_loop(prs_dsim *s, int i, double th, double w, double dt);
void dsim_check_following(prs_dsim *s, dnode *n);
void dsim_abort_connection(dnode *n, uint16_t code);
void dsim_check_limits(prs_dsim *s, dnode *n, double th, double w);
void dsim_update_actuals(prs_dsim *s, dnode *n, double torque_noise);
/* physics.c */
double dsim_meas_th(prs_dsim *s, int i);
double dsim_nrand(prs_dsim *s);
void dsim_advance(prs_dsim *s, double t);
/* inject.c */
void dsim_apply_scheduled(prs_dsim *s, double now);
void dsim_sdo_answer(dnode *n, const prs_can_frame *rsp, double now); /* at once, or held back by sdo_late */
void dsim_sdo_late_flush(dnode *n, double now);
double dsim_sdo_late_next(const dnode *n);

#endif
