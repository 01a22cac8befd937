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
 * time the next run's first cycle will be. */
#include "rig_internal.h"

#include <math.h>
#include <string.h>
#include <time.h>

prs_status prs_rig_status(prs_rig *r, prs_rig_axis_status st[3], prs_error *err) {
  memset(st, 0, 3 * sizeof *st);
  prs_rig_sample s;
  int have = 0;
  if (r->th_running && atomic_load(&r->loop_alive)) {
    have = rig_snapshot(r, &s);
  } else {
    rig_rt_join(r);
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

prs_status prs_rig_pose(prs_rig *r, prs_pose *pose, prs_error *err) {
  prs_rig_axis_status st[3];
  prs_status rc = prs_rig_status(r, st, err);
  if (rc) return rc;
  double s[3] = {st[0].s, st[1].s, st[2].s};
  return prs_fk(&r->model, s, NULL, pose, NULL, err);
}

void prs_rig_stats_get(prs_rig *r, prs_rig_stats *st) { *st = r->stats; }

void prs_rig_halt(prs_rig *r) { atomic_store(&r->halt, 1); }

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

prs_status prs_rig_stop(prs_rig *r, prs_error *err) {
  if (r->th_running) {
    prs_rig_halt(r);
    while (atomic_load(&r->loop_alive)) {
      struct timespec ts = {0, 200000};
      nanosleep(&ts, NULL);
    }
    rig_rt_join(r);
  } else if (r->enabled) {
    prs_can_err ce;
    for (int ax = 0; ax < 3; ax++) prs_402_write_cw(&r->drv[ax], PRS_402_CW_QUICK_STOP, &ce);
  }
  r->enabled = 0;
  (void)err;
  return PRS_OK;
}
