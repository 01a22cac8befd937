/* rig_log.c — the log of a rig run: its columns, their units and its
 * metadata in one function (rig_log_new), one row per loop sample
 * (rig_log_append, with the direct kinematics of the encoders), and the
 * loop's statistics at the end (rig_log_stats).
 *
 * The columns are the shared log schema's (src/sim/prs_log_schema.h: one
 * name, unit and meaning per quantity for the simulation, the rig and
 * p:sample): a rig measures its motors, so its slider and pose are the
 * encoder's, s_enc_i and pz_enc .. phi_enc (the direct kinematics of
 * motor_i / i_R); a simulation logs the same columns beside its true s_i
 * and pz, so the two compare like with like.
 *
 * Encoder resolution in the metadata: drive.counts_per_rev is the rig's
 * conversion (counts per motor turn; drive<i>.counts_per_rev per axis when
 * the axes differ, as after prs.calib.rig_options), and on the virtual bus
 * drivesim.counts_per_rev is what the simulated drives count, the
 * machine's. On a real bus only the drive knows the latter. */
#include "prs_log_schema.h"
#include "rig_internal.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* The row layout rig_log_append writes: the schema's rig columns in the
 * schema's order (prs_log_schema_add by group). rig_log_new checks that the
 * schema gave exactly these, so a schema edit that moves a rig column fails
 * loudly at the first run instead of shifting values under other names. */
static const char *const row_names[] = {
    "t", "t_rx",
    "s_cmd_1", "s_cmd_2", "s_cmd_3", "motor_cmd_1", "motor_cmd_2", "motor_cmd_3",
    "s_enc_1", "s_enc_2", "s_enc_3",
    "motor_1", "motor_2", "motor_3", "motor_vel_1", "motor_vel_2", "motor_vel_3",
    "current_1", "current_2", "current_3", "torque_1", "torque_2", "torque_3",
    "status_1", "status_2", "status_3",
    "pz_cmd", "psi_cmd", "theta_cmd",
    "pz_enc", "psi_enc", "theta_enc", "px_enc", "py_enc", "phi_enc",
    "target_1", "target_2", "target_3"};
#define NROW (int)(sizeof row_names / sizeof row_names[0])

prs_log *rig_log_new(const prs_rig *r, const prs_profile *p) {
  prs_log *lg = prs_log_new();
  if (!lg) return NULL;
  for (int g = 0; g < PRS_LOG_NGROUPS; g++)
    if (prs_log_schema_add(lg, (prs_log_group)g, PRS_LOG_W_RIG) < 0) goto bad;
  if (prs_log_cols(lg) != NROW) goto bad;
  for (int c = 0; c < NROW; c++)
    if (strcmp(prs_log_name(lg, c), row_names[c])) goto bad;
  for (int ax = 0; ax < 3; ax++) {
    char name[16];
    snprintf(name, sizeof name, "target_%d", ax + 1);
    prs_log_set_unit(lg, prs_log_find(lg, name),
                     r->cfg.mode == PRS_RIG_CSV ? "rad/s" : r->cfg.mode == PRS_RIG_CSP ? "rad" : "N m");
  }
  char buf[256];
  prs_log_schema_stamp(lg, r->bus.source);
  prs_log_set_meta(lg, "bus", r->cfg.bus);
  prs_log_set_meta(lg, "mode", prs_rig_mode_name(r->cfg.mode));
  snprintf(buf, sizeof buf, "%.17g", r->cfg.period);
  prs_log_set_meta(lg, "period", buf);
  snprintf(buf, sizeof buf, "%d,%d,%d", r->cfg.nodes[0], r->cfg.nodes[1], r->cfg.nodes[2]);
  prs_log_set_meta(lg, "nodes", buf);
  snprintf(buf, sizeof buf, "%s | %s | %s", r->ident[0], r->ident[1], r->ident[2]);
  prs_log_set_meta(lg, "drives", buf);
  snprintf(buf, sizeof buf, "%.17g", r->cfg.ctl.kV);
  prs_log_set_meta(lg, "controller.kV", buf);
  snprintf(buf, sizeof buf, "%.17g", r->cfg.ctl.kff);
  prs_log_set_meta(lg, "controller.kff", buf);
  snprintf(buf, sizeof buf, "%.17g", r->cfg.ctl.kT);
  prs_log_set_meta(lg, "controller.kT", buf);
  for (int ax = 0; ax < 3; ax++) {
    char key[32];
    snprintf(key, sizeof key, "actuator%d.iR", ax + 1);
    snprintf(buf, sizeof buf, "%.17g", r->iR);
    prs_log_set_meta(lg, key, buf);
  }
  /* the counts per motor turn the rig converts with: one key when the axes
   * agree, one per axis when they do not (a calibration's scales applied) */
  const prs_402_units *u = r->cfg.units;
  if (u[0].counts_per_rev == u[1].counts_per_rev && u[0].counts_per_rev == u[2].counts_per_rev) {
    snprintf(buf, sizeof buf, "%.17g", u[0].counts_per_rev);
    prs_log_set_meta(lg, "drive.counts_per_rev", buf);
  } else {
    for (int ax = 0; ax < 3; ax++) {
      char key[32];
      snprintf(key, sizeof key, "drive%d.counts_per_rev", ax + 1);
      snprintf(buf, sizeof buf, "%.17g", u[ax].counts_per_rev);
      prs_log_set_meta(lg, key, buf);
    }
  }
  if (r->bus.sim) { /* what the simulated drives count: the machine's encoders */
    snprintf(buf, sizeof buf, "%.17g", r->cfg.sim.counts_per_rev);
    prs_log_set_meta(lg, "drivesim.counts_per_rev", buf);
  }
  snprintf(buf, sizeof buf, "%.17g", r->cfg.units[0].rated_torque);
  prs_log_set_meta(lg, "drive.rated_torque", buf);
  prs_profile_describe(p, buf, sizeof buf);
  prs_log_set_meta(lg, "profile", buf);
  prs_log_set_meta(lg, "prsh_version", prs_version());
  return lg;
bad:
  prs_log_free(lg);
  return NULL;
}

void rig_log_append(const prs_rig *r, prs_log *lg, const prs_rig_sample *s, prs_pose *guess) {
  double row[NROW];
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
  for (int ax = 0; ax < 3; ax++) row[k++] = s->torque[ax] / r->cfg.ctl.kT;
  for (int ax = 0; ax < 3; ax++) row[k++] = s->torque[ax];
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
