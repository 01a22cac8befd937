/* drivesim.c — simulated CiA 402 drives on a shared manipulator plant:
 * the life cycle, the dispatch of received frames to each node's CiA 301
 * services, their timers, and the lockstep agent of the virtual bus.
 *
 * Why it is built this way:
 *  - A node is assembled from parts a reader can check one at a time: the
 *    CiA 301 slave objects (prs_co_slave.h: NMT + heartbeat, heartbeat
 *    consumer, EMCY, PDOs) and the SDO server over prs_od of src/can, its
 *    object dictionary (drive_od.c), the CiA 402 drive (cia402_drive.c),
 *    the plant (physics.c), fault injection (inject.c). This file only
 *    routes frames and time between them.
 *  - The plant is integrated lazily up to the time of each frame, so on
 *    the virtual bus nothing happens between events and a 10 s experiment
 *    costs only its physics. The simulator never reads a clock itself.
 *  - The plant and the loops are the simulation layer's (prs_actuator.h,
 *    prs_controller.h), not a copy: the drives see the same mechanism as
 *    prs.sim, coupled through M(s). The plant's model may differ from the
 *    controller's (config.plant: the as-built machine), so a virtual
 *    instrument (prs_dsim_plant_pose) sees a pose the controller's model
 *    does not predict.
 *  - A communication error (the host's heartbeat lost, 0x1016) is
 *    announced (EMCY 0x8130), handled by the CiA 402 drive as 0x6007 says,
 *    then by NMT as 0x1029:1 says, in that order: the EMCY still goes out
 *    before a change to stopped silences the node. An RPDO deadline lapse
 *    (0x1400+n:5) is EMCY 0x8250 and the 0x6007 reaction, without an NMT
 *    change (as CANopenNode: 0x1029 covers heartbeat and bus-off). An NMT
 *    command out of operational while enabled gets the 0x6007 reaction,
 *    no EMCY (the master asked for it). */
#include "dsim.h"

#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

void dsim_send(dnode *n, const prs_can_frame *f) {
  if (n->inj_silent) return;
  /* a stopped node sends only heartbeats (CiA 301): its errors are recorded in 0x1001/0x1003, not announced */
  if (n->nmt.state == PRS_NMT_S_STOPPED && f->id == prs_cob_emcy(n->id)) return;
  prs_can_send(n->sim->t, f, NULL);
}

dnode *dsim_find_node(prs_dsim *s, int node) {
  for (int i = 0; i < 3; i++)
    if (s->has[i] && s->node[i].id == node) return &s->node[i];
  return NULL;
}

/* ---- frames and timers --------------------------------------------------- */
static void bootup(dnode *n, double now) {
  prs_can_frame f;
  prs_nmt_slave_boot(&n->nmt, now, &f);
  dsim_send(n, &f);
}

/* The node leaves operational: no more PDOs, so nothing watches their deadlines. */
static void left_operational(dnode *n) {
  for (int k = 0; k < PRS_SLAVE_PDOS; k++) prs_rpdo_deadline_stop(&n->rpdo[k]);
}

static void comm_error(dnode *n, uint16_t code, int nmt_too) {
  prs_can_frame f;
  if (n->abort_opt == 1 && n->state != PRS_402_FAULT) dsim_enter_fault(n, code); /* EMCY and fault */
  else {
    prs_emcy_raise(&n->emcy, code, &f);
    dsim_send(n, &f);
    dsim_abort_connection(n, code);
  }
  if (nmt_too && prs_nmt_slave_comm_error(&n->nmt) && n->nmt.state != PRS_NMT_S_OPERATIONAL) left_operational(n);
}

static void on_nmt(dnode *n, const prs_can_frame *f, double now) {
  uint8_t was = n->nmt.state;
  int cmd = prs_nmt_slave_rx(&n->nmt, f);
  if (!cmd) return;
  if (was == PRS_NMT_S_OPERATIONAL && (n->nmt.state != PRS_NMT_S_OPERATIONAL || cmd == PRS_NMT_RESET_COMM)) {
    left_operational(n);
    if (n->state == PRS_402_OPERATION_ENABLED) dsim_abort_connection(n, DSIM_EMCY_NMT_LEFT_OP);
  }
  if (cmd != PRS_NMT_RESET && cmd != PRS_NMT_RESET_COMM) return;
  dsim_node_defaults(n, cmd == PRS_NMT_RESET_COMM); /* reset node: the whole dictionary; reset communication: 0x1000-0x1FFF */
  n->sdo.active = 0;
  bootup(n, now);
  if (cmd == PRS_NMT_RESET) dsim_update_sw(n);
}

static void on_sync(dnode *n) {
  if (n->nmt.state != PRS_NMT_S_OPERATIONAL) return;
  prs_can_frame f;
  for (int k = 0; k < PRS_SLAVE_PDOS; k++)
    if (prs_tpdo_sync_due(&n->tpdo[k]) && prs_tpdo_build(&n->tpdo[k], &n->od, &f)) dsim_send(n, &f);
  for (int k = 0; k < PRS_SLAVE_PDOS; k++) {
    prs_slave_pdo *p = &n->rpdo[k];
    if (p->has_pending) {
      p->has_pending = 0;
      if (prs_rpdo_apply(p, &n->od, &p->pending)) dsim_enter_fault(n, 0x8210); /* PDO not processed due to length error */
    }
  }
  dsim_update_sw(n);
}

static void handle(prs_dsim *s, const prs_can_frame *f, double now) {
  if (f->id & (PRS_CAN_EFF | PRS_CAN_RTR | PRS_CAN_ERR)) return;
  for (int i = 0; i < 3; i++) {
    if (!s->has[i]) continue;
    dnode *n = &s->node[i];
    prs_hb_consumer_rx(&n->hbc, f, now);
    if (f->id == PRS_CO_NMT) on_nmt(n, f, now);
    else if (f->id == PRS_CO_SYNC) on_sync(n);
    else if (f->id == prs_cob_sdo_rx(n->id)) {
      if (n->nmt.state == PRS_NMT_S_STOPPED || n->inj_nosdo) continue;
      prs_can_frame rsp;
      if (prs_sdo_server_rx(&n->sdo, &n->od, n->id, f, &rsp)) dsim_sdo_answer(n, &rsp, now);
      dsim_update_sw(n);
    } else if (n->nmt.state == PRS_NMT_S_OPERATIONAL)
      for (int k = 0; k < PRS_SLAVE_PDOS; k++) {
        prs_slave_pdo *p = &n->rpdo[k];
        int how = prs_rpdo_rx(p, f);
        if (!how) continue;
        prs_rpdo_deadline_rx(p, now);
        if (how != 2) continue;
        if (prs_rpdo_apply(p, &n->od, f)) dsim_enter_fault(n, 0x8210);
        dsim_update_sw(n);
      }
  }
}

static void timers(prs_dsim *s, double now) {
  for (int i = 0; i < 3; i++) {
    if (!s->has[i]) continue;
    dnode *n = &s->node[i];
    prs_can_frame f;
    if (prs_nmt_slave_heartbeat(&n->nmt, now, &f) && !n->inj_nohb) dsim_send(n, &f);
    dsim_sdo_late_flush(n, now);
    /* the consumer runs in pre-operational and operational (as CANopenNode's) */
    if (n->nmt.state == PRS_NMT_S_PREOP || n->nmt.state == PRS_NMT_S_OPERATIONAL)
      for (int lost = prs_hb_consumer_check(&n->hbc, now); lost > 0; lost--) comm_error(n, DSIM_EMCY_HEARTBEAT, 1);
    if (n->nmt.state != PRS_NMT_S_OPERATIONAL) continue;
    for (int k = 0; k < PRS_SLAVE_PDOS; k++)
      if (prs_rpdo_deadline_check(&n->rpdo[k], now)) comm_error(n, DSIM_EMCY_RPDO_TIMEOUT, 0);
    for (int k = 0; k < PRS_SLAVE_PDOS; k++)
      if (prs_tpdo_timer_due(&n->tpdo[k], now) && prs_tpdo_build(&n->tpdo[k], &n->od, &f)) dsim_send(n, &f);
  }
}

void prs_dsim_step(prs_dsim *s, double now) {
  if (!s->started) {
    s->started = 1;
    s->t0 = s->tphys = now;
    for (int i = 0; i < 3; i++)
      if (s->has[i]) bootup(&s->node[i], now);
  }
  prs_can_frame f;
  while (prs_can_recv(s->t, &f, NULL) > 0) {
    double ft = f.t < now ? f.t : now;
    dsim_advance(s, ft);
    handle(s, &f, ft);
  }
  dsim_advance(s, now);
  dsim_apply_scheduled(s, now);
  timers(s, now);
}

double prs_dsim_next_event(prs_dsim *s, double now) {
  double t = s->nsched ? s->sched[0].t : INFINITY;
  if (!s->started) return now;
  for (int i = 0; i < 3; i++) {
    if (!s->has[i]) continue;
    dnode *n = &s->node[i];
    t = fmin(t, prs_nmt_slave_next(&n->nmt));
    if (n->mode_pending && n->mode_t < t) t = n->mode_t;
    t = fmin(t, prs_hb_consumer_next(&n->hbc));
    t = fmin(t, dsim_sdo_late_next(n));
    if (n->nmt.state == PRS_NMT_S_OPERATIONAL)
      for (int k = 0; k < PRS_SLAVE_PDOS; k++) t = fmin(t, fmin(prs_tpdo_timer_next(&n->tpdo[k]), prs_rpdo_deadline_next(&n->rpdo[k])));
    /* an enabled drive can fault (following error) between frames: look every ms */
    if (!s->dead && (n->state == PRS_402_OPERATION_ENABLED || n->state == PRS_402_QUICK_STOP) && s->tphys + 1e-3 < t) t = s->tphys + 1e-3;
  }
  return t < now ? now : t;
}

static void agent_step(void *ctx, double now) { prs_dsim_step(ctx, now); }
static double agent_next(void *ctx, double now) { return prs_dsim_next_event(ctx, now); }

int prs_dsim_attach_vbus(prs_dsim *s, prs_can_err *e) {
  prs_vbus *b = prs_vbus_of(s->t);
  if (!b) return prs_can_fail(e, PRS_CAN_EINVAL, "%s is not a virtual bus (lockstep needs one)", s->t->name);
  prs_vbus_agent a = {agent_step, agent_next, s};
  int rc = prs_vbus_add_agent(b, &a, e);
  if (rc) return rc;
  s->vbus = b;
  return 0;
}

/* ---- life cycle ----------------------------------------------------------- */
#define D(field, ty, lo_, hi_, u_, d_) \
  {.name = #field, .offset = offsetof(prs_dsim_config, field), .unit = u_, .doc = d_, .type = ty, .lo = lo_, .hi = hi_}
const prs_param_info prs_dsim_param_table[] = {
    D(h, PRS_PT_DOUBLE, 1e-6, 1e-3, "s", "plant integration step (T_vel must be a multiple)"),
    D(counts_per_rev, PRS_PT_DOUBLE, 4, 1e9, "increments", "encoder increments per motor turn"),
    D(rated_torque, PRS_PT_U32, 1, 1e9, "mN m", "0x6076 motor rated torque"),
    D(rated_current, PRS_PT_U32, 1, 1e9, "mA", "0x6075 motor rated current"),
    D(stroke, PRS_PT_DOUBLE, 1e-4, 0.05, "m", "hard stops at the plant's s_rest -/+ stroke"),
    D(heartbeat_ms, PRS_PT_U16, 0, 65535, "ms", "0x1017 producer heartbeat time at power-on"),
    D(coulomb, PRS_PT_DOUBLE, 0, 10, "N m", "Coulomb friction at the motor"),
    D(kt_neg, PRS_PT_DOUBLE, 0.01, 10, "-", "belt stiffness factor moving in -s"),
    D(torque_noise, PRS_PT_DOUBLE, 0, 10, "N m", "reported torque noise (standard deviation)"),
    D(quantise, PRS_PT_BOOL, 0, 1, "", "drive loops see the encoder in whole increments"),
    {.name = NULL}};
#undef D

void prs_dsim_config_default(prs_dsim_config *c) {
  memset(c, 0, sizeof *c);
  c->nodes[0] = 1;
  c->nodes[1] = 2;
  c->nodes[2] = 3;
  prs_actuator_params_default(&c->act);
  prs_controller_params_default(&c->ctl);
  c->h = 2.5e-4;
  c->counts_per_rev = 4096;
  c->rated_torque = 177;
  c->rated_current = 5860;
  c->stroke = 5e-3;
  c->heartbeat_ms = 0;
  c->kt_neg = 1;
  c->seed = 1;
}

prs_dsim *prs_dsim_new(const prs_dsim_config *c, prs_can_transport *t, prs_can_err *e) {
  if (!(c->h > 0 && c->h <= 1e-3)) {
    prs_can_fail(e, PRS_CAN_EINVAL, "step h = %g s must be in (0, 1 ms]", c->h);
    return NULL;
  }
  if (!(c->counts_per_rev >= 4 && c->counts_per_rev <= 1e9)) {
    prs_can_fail(e, PRS_CAN_EINVAL, "counts_per_rev = %g must be in [4, 1e9]", c->counts_per_rev);
    return NULL;
  }
  if (!(c->stroke > 0 && c->stroke < 0.05) || !(c->kt_neg > 0 && c->kt_neg <= 10) || !(c->coulomb >= 0) || !(c->torque_noise >= 0) ||
      !c->rated_torque || !c->rated_current) {
    prs_can_fail(e, PRS_CAN_EINVAL, "stroke (0..50 mm), kt_neg (0..10], coulomb >= 0, torque_noise >= 0, rated torque/current > 0 required");
    return NULL;
  }
  int any = 0;
  for (int i = 0; i < 3; i++) {
    if (c->nodes[i] < 0 || c->nodes[i] > 127) {
      prs_can_fail(e, PRS_CAN_EINVAL, "node id %d of axis %d (1..127, 0 = none)", c->nodes[i], i + 1);
      return NULL;
    }
    for (int j = 0; j < i; j++)
      if (c->nodes[i] && c->nodes[i] == c->nodes[j]) {
        prs_can_fail(e, PRS_CAN_EINVAL, "node id %d given twice", c->nodes[i]);
        return NULL;
      }
    any |= c->nodes[i] != 0;
  }
  if (!any) {
    prs_can_fail(e, PRS_CAN_EINVAL, "no node ids");
    return NULL;
  }
  prs_error pe;
  long nvel = 1;
  if ((c->ctl.T_vel > 0 && prs_ctl_ratio(c->ctl.T_vel, c->h, "velocity loop T_vel / step h", &nvel, &pe)) ||
      prs_controller_params_validate(&c->ctl, &pe)) {
    if (e) *e = pe; /* the simulation layer's code and words, unchanged */
    return NULL;
  }
  prs_dsim *s = calloc(1, sizeof *s);
  if (!s) {
    prs_can_fail(e, PRS_CAN_ENOMEM, "out of memory");
    return NULL;
  }
  s->c = *c;
  s->t = t;
  s->nvel = nvel;
  s->rng = c->seed ? c->seed * 0x9E3779B97F4A7C15ull : 0x9E3779B97F4A7C15ull;
  prs_params p;
  if (c->model) s->model = *c->model;
  else {
    prs_params_default(&p);
    if (prs_model_init(&s->model, &p, &pe)) goto fail_pe;
  }
  {
    /* one plant: the description given, or the model with the options */
    static prs_plant_desc zero_desc;
    prs_plant_desc d = zero_desc;
    if (c->plant_desc) d = *c->plant_desc;
    else {
      const prs_actuator_params act[3] = {c->act, c->act, c->act};
      prs_plant_desc_from_model(&d, c->plant ? c->plant : &s->model, act);
    }
    for (int i = 0; i < 3; i++) {
      prs_plant_effects *fx = &d.fx[i];
      if (c->coulomb > 0 && fx->motor.coulomb == 0 && fx->motor.stribeck == 0) fx->motor.coulomb = c->coulomb;
      if (fx->kt_neg == 1) fx->kt_neg = c->kt_neg;
      if (fx->stroke == 0) fx->stroke = c->stroke;
    }
    if (d.torque_noise == 0) d.torque_noise = c->torque_noise;
    if (d.encoder_counts == 0 && c->quantise) d.encoder_counts = c->counts_per_rev;
    if (prs_plant_model_init(&s->pm, &d, PRS_COUPLED, c->h, NULL, &pe)) goto fail_pe;
  }
  double tau0[3];
  if (prs_plant_model_reset(&s->pm, &s->ws, NULL, tau0, &pe)) goto fail_pe;
  for (int i = 0; i < 3; i++) {
    s->has[i] = c->nodes[i] != 0;
    s->hold_th[i] = s->ws.x[i][PRS_TH1];
    prs_ctl_reset(&c->ctl, &s->hold_ctl[i], tau0[i] / c->ctl.kT);
    s->tau[i] = s->has[i] ? 0 : tau0[i];
    if (!s->has[i]) continue;
    dnode *n = &s->node[i];
    n->sim = s;
    n->axis = i;
    n->id = (uint8_t)c->nodes[i];
    dsim_node_defaults(n, 0);
    n->thq_prev = dsim_meas_th(s, i);
    if (dsim_build_od(n, e)) {
      free(s);
      return NULL;
    }
    dsim_update_sw(n);
  }
  for (int i = 0; i < 3; i++)
    if (s->has[i]) dsim_update_actuals(s, &s->node[i], s->pm.d.torque_noise > 0 ? s->pm.d.torque_noise * dsim_nrand(s) : 0);
  return s;
fail_pe:
  if (e) *e = pe;
  free(s);
  return NULL;
}

void prs_dsim_free(prs_dsim *s) {
  if (!s) return;
  if (s->vbus) prs_vbus_remove_agent(s->vbus, s);
  free(s);
}

int prs_dsim_axis_get(const prs_dsim *s, int axis, prs_dsim_axis *o) {
  if (axis < 0 || axis > 2) return -1;
  o->s = s->ws.s[axis];
  o->sd = s->ws.sd[axis];
  o->th1 = s->ws.x[axis][PRS_TH1];
  o->w1 = s->ws.x[axis][PRS_W1];
  o->torque = s->tau[axis];
  o->force = s->ws.F[axis];
  o->state = s->has[axis] ? (int)s->node[axis].state : -1;
  o->mode = s->has[axis] ? s->node[axis].mode_disp : 0;
  o->nmt = s->has[axis] ? s->node[axis].nmt.state : 0;
  return 0;
}

double prs_dsim_time(const prs_dsim *s) { return s->tphys; }
const prs_model *prs_dsim_model(const prs_dsim *s) { return &s->model; }
const prs_model *prs_dsim_plant(const prs_dsim *s) { return &s->pm.d.model; }
const prs_plant_desc *prs_dsim_plant_desc(const prs_dsim *s) { return &s->pm.d; }

int prs_dsim_plant_pose(const prs_dsim *s, prs_pose *out) {
  /* the plant's state holds the direct kinematics of its own geometry at the reached sliders,
   * updated every step (prs_plant_step) */
  if (!s->ws.st.valid) return -1;
  *out = s->ws.st.pose;
  return 0;
}
const char *prs_dsim_error(const prs_dsim *s) { return s->err; }
