/* rig_status.c — what the main thread asks of a rig at the prompt: its
 * status and measured pose (from the loop's snapshot while it runs, by SDO
 * otherwise), the loop's statistics, a quick stop, and fault injection into
 * the simulated drives of a virtual rig.
 *
 * Injection is the simulator's business (prs_dsim_inject_at schedules any
 * number of faults on the bus clock); the rig only converts the run-relative
 * time to bus time. It may touch the simulator only when the loop does not
 * (the ownership rule of rig_internal.h): with the loop stopped, or idle in
 * lockstep between runs, where the loop has said (next_cycle) at which bus
 * time the next run's first cycle will be.
 *
 * Recovery after a stop (rig_settle): SDO transfers the loop left pending
 * (a quick stop a drive did not answer) are cancelled (prs_co_sdo_cancel),
 * so that the next status, enable or disable finds every node's SDO client
 * idle and works as soon as the drive answers; axes whose quick stop was not confirmed get it again,
 * and a confirmation that comes late (the link returned) is reported. */
#include "rig_internal.h"

#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

void rig_settle(prs_rig *r) {
  prs_can_err ce;
  /* a transfer left in progress (the loop's quick stop to a silent drive)
   * is abandoned: CiA 301 abort sent, a late answer ignored */
  prs_co_process(r->co, &ce);
  for (int ax = 0; ax < 3; ax++) prs_co_sdo_cancel(r->co, (uint8_t)r->cfg.nodes[ax]);
  if (!r->unconfirmed) return;
  /* the quick stop again on the axes that never confirmed it */
  for (int ax = 0; ax < 3; ax++) {
    if (!(r->unconfirmed & 1u << ax)) continue;
    uint8_t node = (uint8_t)r->cfg.nodes[ax];
    uint32_t sw;
    if (prs_co_node_state(r->co, node, NULL) == PRS_NMT_S_STOPPED) prs_co_nmt(r->co, node, PRS_NMT_PREOP, &ce);
    if (prs_co_sdo_read_uint(r->co, node, 0x6041, 0, 2, &sw, &ce)) continue; /* still no answer */
    prs_402_state st = prs_402_decode((uint16_t)sw);
    if (st == PRS_402_OPERATION_ENABLED) {
      prs_co_sdo_write_uint(r->co, node, 0x6040, 0, 2, PRS_402_CW_QUICK_STOP, &ce);
      if (prs_co_sdo_read_uint(r->co, node, 0x6041, 0, 2, &sw, &ce)) continue;
      st = prs_402_decode((uint16_t)sw);
    }
    if (st == PRS_402_QUICK_STOP || st == PRS_402_SWITCH_ON_DISABLED || st == PRS_402_FAULT) {
      r->unconfirmed &= ~(1u << ax);
      r->stop_sw[ax] = (uint16_t)sw;
      fprintf(stderr, "prsh rig: axis %d (node %d) answers again: quick stop confirmed now (%s, statusword 0x%04X)\n",
              ax + 1, node, prs_402_state_name(st), (unsigned)sw);
    }
  }
}

void rig_describe_unconfirmed(const prs_rig *r, unsigned mask, rig_str *b) {
  int n = 0;
  for (int ax = 0; ax < 3; ax++) {
    if (!(mask & 1u << ax)) continue;
    rig_str_printf(b, "%saxis %d (node %d): %s; what still stops it: ", n++ ? "; " : "", ax + 1, r->cfg.nodes[ax],
                   r->unconfirmed_why[ax] ? r->unconfirmed_why[ax] : "no answer");
    rig_describe_protection(r, ax, b);
  }
}

prs_status prs_rig_status(prs_rig *r, prs_rig_axis_status st[3], prs_error *err) {
  memset(st, 0, 3 * sizeof *st);
  prs_rig_sample s;
  int have = 0;
  if (r->th_running && atomic_load(&r->loop_alive)) {
    have = rig_snapshot(r, &s);
  } else {
    rig_rt_join(r);
    rig_settle(r);
    prs_can_err ce;
    for (int ax = 0; ax < 3; ax++) {
      uint32_t sw = 0, pos = 0, v = 0, tq = 0;
      uint8_t node = (uint8_t)r->cfg.nodes[ax];
      if (prs_co_sdo_read_uint(r->co, node, 0x6041, 0, 2, &sw, &ce) ||
          prs_co_sdo_read_uint(r->co, node, 0x6064, 0, 4, &pos, &ce) ||
          prs_co_sdo_read_uint(r->co, node, 0x606C, 0, 4, &v, &ce) ||
          prs_co_sdo_read_uint(r->co, node, 0x6077, 0, 2, &tq, &ce))
        return rig_fail_axis(r, err, ax, &ce, NULL);
      s.status[ax] = (uint16_t)sw;
      s.motor[ax] = prs_402_pos_to_si(&r->units[ax], (int32_t)pos);
      s.motor_vel[ax] = prs_402_vel_to_si(&r->units[ax], (int32_t)v);
      s.torque[ax] = prs_402_torque_to_si(&r->units[ax], (int16_t)tq);
    }
    have = 1;
  }
  if (!have) return prs_fail(err, PRS_EINVAL, "no measurement yet");
  for (int ax = 0; ax < 3; ax++) {
    st[ax].status = s.status[ax];
    st[ax].state = prs_402_decode(s.status[ax]);
    st[ax].motor = s.motor[ax];
    st[ax].s = s.motor[ax] / r->iR;
    st[ax].motor_vel = s.motor_vel[ax];
    st[ax].torque = s.torque[ax];
    st[ax].emcy_count = atomic_load(&r->emcy_count[ax]);
    st[ax].last_emcy = r->last_emcy[ax];
    /* the master belongs to the loop while it runs */
    st[ax].nmt = r->th_running ? -1 : prs_co_node_state(r->co, (uint8_t)r->cfg.nodes[ax], NULL);
  }
  return PRS_OK;
}

int prs_rig_unknown_nodes(const prs_rig *r, int *nodes, int cap) {
  int n = 0;
  for (int node = 1; node < 128 && n < cap; node++)
    if (atomic_load(&((prs_rig *)r)->unknown[node / 32]) & 1u << (node % 32)) nodes[n++] = node;
  return n;
}

prs_status prs_rig_pose(prs_rig *r, prs_pose *pose, prs_error *err) {
  prs_rig_axis_status st[3];
  prs_status rc = prs_rig_status(r, st, err);
  if (rc) return rc;
  double s[3] = {st[0].s, st[1].s, st[2].s};
  return prs_fk(&r->model, s, NULL, pose, NULL, err);
}

void prs_rig_stats_get(prs_rig *r, prs_rig_stats *st) { *st = r->stats; }

void prs_rig_halt(prs_rig *r) { prs_rig_halt_kind(r, PRS_RIG_STOP_REQUESTED); }

void prs_rig_halt_kind(prs_rig *r, prs_rig_stop_kind k) {
  int expect = 0; /* the first reason stays */
  atomic_compare_exchange_strong(&r->halt, &expect, (int)k);
}

const prs_param_info prs_rig_inject_table[] = {
    PRS_PARAM(prs_rig_inject_opts, at, PRS_PT_DOUBLE, 0, 1e9, "s", "when, in the next run's time"),
    PRS_PARAM(prs_rig_inject_opts, code, PRS_PT_U16, 0, 65535, "", "EMCY error code (sdo_late: answer delay in ms)"),
    {.name = NULL}};
#define S(field, u) PRS_PARAM(prs_rig_measure_sigma, field, PRS_PT_DOUBLE, 0, 1, u, "standard deviation of " #field)
const prs_param_info prs_rig_measure_sigma_table[] = {S(pz, "m"), S(psi, "rad"), S(theta, "rad"), S(px, "m"),
                                                      S(py, "m"), S(phi, "rad"), {.name = NULL}};
#undef S

void prs_rig_inject_opts_default(prs_rig_inject_opts *o) {
  o->at = 0;
  o->code = 0x1000;
}

void prs_rig_measure_sigma_default(prs_rig_measure_sigma *o) { *o = (prs_rig_measure_sigma){0, 0, 0, 0, 0, 0}; }

prs_status prs_rig_inject_at(prs_rig *r, double t, int node, int fault, uint16_t code, prs_error *err) {
  prs_dsim *sim = r->bus.sim;
  if (!sim) return prs_fail(err, PRS_EINVAL, "only the simulated drives of a virtual rig take faults");
  if (rig_axis_of(r, node) < 0) return prs_fail(err, PRS_EINVAL, "node %d is not one of the rig's", node);
  if (!(t >= 0)) return prs_fail(err, PRS_EINVAL, "time %g s must be >= 0", t);
  prs_can_err ce;
  double t_bus;
  if (!(r->th_running && atomic_load(&r->loop_alive))) {
    t_bus = prs_can_now(r->t); /* no run to be relative to: now */
  } else if (r->bus.pace == RIG_PACE_LOCKSTEP && !atomic_load(&r->run_active)) {
    t_bus = atomic_load(&r->next_cycle) + t; /* the loop is idle: time stands still until the run */
  } else {
    return prs_fail(err, PRS_ESTATE,
                    "the loop drives the simulated bus in real time: inject before rig:enable (or without realtime)");
  }
  if (prs_dsim_inject_at(sim, t_bus, node, (prs_dsim_fault)fault, code, &ce)) {
    if (err) *err = ce;
    return ce.code ? ce.code : PRS_EINVAL;
  }
  /* with the loop stopped nothing steps the simulator: apply a due fault now */
  if (!r->th_running) prs_dsim_step(sim, prs_can_now(r->t));
  return PRS_OK;
}

/* Returns PRS_OK when every axis confirmed the quick stop; PRS_ETIMEOUT
 * with the unconfirmed axes named otherwise (the drives are stopped as far
 * as prsh can tell them to be either way). */
prs_status prs_rig_stop(prs_rig *r, prs_error *err) {
  if (r->th_running) {
    prs_rig_halt(r);
    while (atomic_load(&r->loop_alive)) {
      struct timespec ts = {0, 200000};
      nanosleep(&ts, NULL);
    }
    rig_rt_join(r);
    rig_settle(r);
  } else if (r->enabled) {
    rig_settle(r);
    prs_can_err ce;
    r->unconfirmed = 0;
    for (int ax = 0; ax < 3; ax++) {
      prs_402_state st = PRS_402_UNKNOWN;
      if (prs_402_write_cw(&r->drv[ax], PRS_402_CW_QUICK_STOP, &ce) || prs_402_read_state(&r->drv[ax], &st, &ce) ||
          !(st == PRS_402_QUICK_STOP || st == PRS_402_SWITCH_ON_DISABLED || st == PRS_402_FAULT)) {
        r->unconfirmed |= 1u << ax;
        r->unconfirmed_why[ax] = "no answer by SDO";
      }
    }
  } else {
    rig_settle(r);
  }
  r->enabled = 0;
  if (r->unconfirmed) {
    rig_str b = {0};
    rig_describe_unconfirmed(r, r->unconfirmed, &b);
    rig_stop_msg_set(r, PRS_RIG_STOP_REQUESTED, "quick stop not confirmed on %s", b.s ? b.s : "");
    prs_fail(err, PRS_ETIMEOUT, "%s", r->stop_msg ? r->stop_msg : "quick stop not confirmed");
    free(b.s);
    return PRS_ETIMEOUT;
  }
  return PRS_OK;
}

/* ---- the virtual instrument (rig:measure) --------------------------------- */

static uint64_t splitmix(uint64_t *x) {
  uint64_t z = (*x += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

static double gauss(uint64_t *x) {
  double u1 = ((splitmix(x) >> 11) + 0.5) * 0x1p-53, u2 = ((splitmix(x) >> 11) + 0.5) * 0x1p-53;
  return sqrt(-2 * log(u1)) * cos(2 * M_PI * u2);
}

prs_status prs_rig_measure(prs_rig *r, const double sigma[6], uint64_t seed, prs_pose *out, prs_error *err) {
  for (int k = 0; k < 6; k++)
    if (!(sigma[k] >= 0) || !isfinite(sigma[k]))
      return prs_fail(err, PRS_EINVAL, "sigma[%d] = %g must be finite and >= 0", k + 1, sigma[k]);
  if (!r->bus.sim)
    return prs_fail(err, PRS_ESTATE,
                    "a real rig has no built-in instrument: measure the platform with the CMM and supply its CSV "
                    "(prs.log.load) to the calibration");
  if (r->th_running && atomic_load(&r->loop_alive) && r->bus.pace == RIG_PACE_WALL)
    return prs_fail(err, PRS_ESTATE, "the loop steps the simulated drives in real time: measure with the rig disabled "
                                     "or without realtime");
  if (!r->th_running) prs_dsim_step(r->bus.sim, prs_can_now(r->t)); /* integrated up to now */
  prs_pose p;
  if (prs_dsim_plant_pose(r->bus.sim, &p))
    return prs_fail(err, PRS_ENOCONV, "the plant's direct kinematics failed at its present slider positions");
  if (seed) r->meas_rng = seed;
  double *c[6] = {&p.pz, &p.psi, &p.theta, &p.px, &p.py, &p.phi};
  for (int k = 0; k < 6; k++)
    if (sigma[k] > 0) *c[k] += sigma[k] * gauss(&r->meas_rng);
  *out = p;
  return PRS_OK;
}
