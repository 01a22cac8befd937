/* rig_log.c — the log of a rig run: its columns, their units and its
 * metadata in one function (rig_log_new), one row per loop sample
 * (rig_log_append, with the direct kinematics of the encoders), and the
 * loop's statistics at the end (rig_log_stats).
 *
 * One function defines the columns so that adopting the shared log schema
 * of src/sim (one name, unit and meaning per quantity for the simulation,
 * the rig and p:sample) changes this file only. Until then the names are
 * the rig's own: s_i, pz, psi, theta, px, py, phi here are the direct
 * kinematics of the motor encoders, not a true pose. */
#include "rig_internal.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static const char *const axis_cols[] = {"s_cmd", "motor_cmd", "s", "motor", "motor_vel", "torque", "current", "status"};
static const char *const axis_units[] = {"m", "rad", "m", "rad", "rad/s", "N m", "A", "-"};
#define NAXC 8
static const char *const pose_cols[] = {"pz_cmd", "psi_cmd", "theta_cmd", "pz", "psi", "theta", "px", "py", "phi"};
static const char *const pose_units[] = {"m", "rad", "rad", "m", "rad", "rad", "m", "m", "rad"};

prs_log *rig_log_new(const prs_rig *r, const prs_profile *p) {
  prs_log *lg = prs_log_new();
  if (!lg) return NULL;
  prs_log_add_column(lg, "t", "s");
  prs_log_add_column(lg, "t_rx", "s");
  char name[32];
  for (int c = 0; c < NAXC; c++)
    for (int ax = 0; ax < 3; ax++) {
      snprintf(name, sizeof name, "%s_%d", axis_cols[c], ax + 1);
      prs_log_add_column(lg, name, axis_units[c]);
    }
  for (int c = 0; c < 9; c++) prs_log_add_column(lg, pose_cols[c], pose_units[c]);
  for (int ax = 0; ax < 3; ax++) {
    snprintf(name, sizeof name, "target_%d", ax + 1);
    prs_log_add_column(lg, name, r->cfg.mode == PRS_RIG_CSV ? "rad/s" : r->cfg.mode == PRS_RIG_CSP ? "rad" : "N m");
  }
  char buf[256];
  prs_log_set_meta(lg, "source", r->bus.source);
  prs_log_set_meta(lg, "bus", r->cfg.bus);
  prs_log_set_meta(lg, "mode", prs_rig_mode_name(r->cfg.mode));
  snprintf(buf, sizeof buf, "%.17g", r->cfg.period);
  prs_log_set_meta(lg, "period", buf);
  snprintf(buf, sizeof buf, "%d,%d,%d", r->cfg.nodes[0], r->cfg.nodes[1], r->cfg.nodes[2]);
  prs_log_set_meta(lg, "nodes", buf);
  snprintf(buf, sizeof buf, "%s | %s | %s", r->ident[0], r->ident[1], r->ident[2]);
  prs_log_set_meta(lg, "drives", buf);
  snprintf(buf, sizeof buf, "kV=%g kff=%g counts_per_rev=%g iR=%.17g rated_torque=%g", r->cfg.ctl.kV, r->cfg.ctl.kff,
           r->cfg.units[0].counts_per_rev, r->iR, r->cfg.units[0].rated_torque);
  prs_log_set_meta(lg, "config", buf);
  prs_profile_describe(p, buf, sizeof buf);
  prs_log_set_meta(lg, "profile", buf);
  prs_log_set_meta(lg, "prsh_version", prs_version());
  return lg;
}

void rig_log_append(const prs_rig *r, prs_log *lg, const prs_rig_sample *s, prs_pose *guess) {
  double row[2 + NAXC * 3 + 9 + 3];
  int k = 0;
  row[k++] = s->t;
  row[k++] = s->t_rx;
  double sm[3];
  for (int ax = 0; ax < 3; ax++) sm[ax] = s->motor[ax] / r->iR;
  for (int ax = 0; ax < 3; ax++) row[k++] = s->s_cmd[ax];
  for (int ax = 0; ax < 3; ax++) row[k++] = s->motor_cmd[ax];
  for (int ax = 0; ax < 3; ax++) row[k++] = sm[ax];
  for (int ax = 0; ax < 3; ax++) row[k++] = s->motor[ax];
  for (int ax = 0; ax < 3; ax++) row[k++] = s->motor_vel[ax];
  for (int ax = 0; ax < 3; ax++) row[k++] = s->torque[ax];
  for (int ax = 0; ax < 3; ax++) row[k++] = s->torque[ax] / r->cfg.ctl.kT;
  for (int ax = 0; ax < 3; ax++) row[k++] = s->status[ax];
  prs_pose pc = {0}, pm = {0};
  if (isnan(s->q_cmd[0])) {
    if (prs_fk(&r->model, s->s_cmd, guess, &pc, NULL, NULL)) pc.pz = pc.psi = pc.theta = NAN;
  } else {
    pc.pz = s->q_cmd[0];
    pc.psi = s->q_cmd[1];
    pc.theta = s->q_cmd[2];
  }
  if (prs_fk(&r->model, sm, guess, &pm, NULL, NULL)) {
    pm.pz = pm.psi = pm.theta = pm.px = pm.py = pm.phi = NAN;
  } else {
    *guess = pm;
  }
  row[k++] = pc.pz;
  row[k++] = pc.psi;
  row[k++] = pc.theta;
  row[k++] = pm.pz;
  row[k++] = pm.psi;
  row[k++] = pm.theta;
  row[k++] = pm.px;
  row[k++] = pm.py;
  row[k++] = pm.phi;
  for (int ax = 0; ax < 3; ax++) row[k++] = s->target[ax];
  prs_log_append(lg, row);
}

void rig_log_stats(const prs_rig *r, prs_log *lg) {
  char buf[300];
  const prs_rig_stats *st = &r->stats;
  snprintf(buf, sizeof buf,
           "cycles=%llu missed_tpdo=%llu underruns=%llu overruns=%llu samples_dropped=%llu jitter_p50=%.3gus "
           "jitter_p99=%.3gus jitter_max=%.3gus compute_p50=%.3gus compute_max=%.3gus sched_fifo=%d mlock=%d",
           (unsigned long long)st->cycles, (unsigned long long)st->missed_tpdo, (unsigned long long)st->underruns,
           (unsigned long long)st->overruns, (unsigned long long)st->samples_dropped,
           prs_histo_quantile(&st->jitter, 0.5) * 1e6, prs_histo_quantile(&st->jitter, 0.99) * 1e6,
           st->jitter.n ? st->jitter.max * 1e6 : NAN, prs_histo_quantile(&st->compute, 0.5) * 1e6,
           st->compute.n ? st->compute.max * 1e6 : NAN, st->rt_fifo, st->mem_locked);
  prs_log_set_meta(lg, "stats", buf);
}
