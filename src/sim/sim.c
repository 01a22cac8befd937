/* sim.c — the time loop of the mechatronic simulation (see prs_sim.h).
 *
 * Why the loop looks like this: sampling instants come from integer step
 * counts (k % n == 0), never from accumulated float time, so a 5 ms loop
 * samples at exactly 0, 5, 10 ms for hours; the log is reserved before the
 * loop so that the loop allocates nothing; the start is the static
 * equilibrium a settled machine would be in, so the first seconds of a log
 * show the profile's response and not a start-up transient. With
 * cia402_timing the position loop's output waits in w_rpdo for the next
 * SYNC, as a synchronous RPDO does on the drive, and the logged torque is
 * the one before the step, as a TPDO samples it (prs_sim.h). */
#include "prs_sim.h"

#include "prs_log_schema.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

void prs_sim_opts_default(prs_sim_opts *o) {
  memset(o, 0, sizeof *o);
  o->coupling = PRS_COUPLED;
  o->h = 0.5e-3;
  o->control = 1;
  o->check = 1;
  prs_limits_default(&o->limits);
  o->seed = 1;
  o->max_steps = PRS_SIM_MAX_STEPS;
  o->max_rows = PRS_SIM_MAX_ROWS;
}

const prs_param_info prs_sim_opts_table[] = {
    {"h", offsetof(prs_sim_opts, h), "s", "simulation step (divides T_vel and T_pos)", PRS_PT_DOUBLE, 0, 0},
    {"t_end", offsetof(prs_sim_opts, t_end), "s", "end of the run (0 = the profile's duration)", PRS_PT_DOUBLE, 0, 1e9},
    {"log_dt", offsetof(prs_sim_opts, log_dt), "s", "log period, a multiple of h (0 = every step)", PRS_PT_DOUBLE, 0,
     1e9},
    {"control", offsetof(prs_sim_opts, control), "", "cascaded control on (false: motor torque zero)", PRS_PT_BOOL, 0, 0},
    {"check", offsetof(prs_sim_opts, check), "", "refuse a profile that fails p:check", PRS_PT_BOOL, 0, 0},
    {"current_noise", offsetof(prs_sim_opts, current_noise), "A", "rms noise on the logged current (at most 1e3 A)",
     PRS_PT_DOUBLE, 0, PRS_SIM_MAX_NOISE},
    {"encoder_counts", offsetof(prs_sim_opts, encoder_counts), "", "encoder counts per motor turn (0 = ideal)",
     PRS_PT_DOUBLE, 0, 4294967296.0},
    {"cia402_timing", offsetof(prs_sim_opts, cia402_timing), "",
     "CiA 402 timing of the rig in CSV: the velocity set-point from SYNC k's feedback acts from SYNC k+1; torque "
     "logged as sampled at the SYNC (the value before t)", PRS_PT_BOOL, 0, 0},
    {"sync_period", offsetof(prs_sim_opts, sync_period), "s",
     "SYNC period with cia402_timing (0 = T_pos; a multiple of h that divides T_pos)", PRS_PT_DOUBLE, 0, 1},
    {"max_steps", offsetof(prs_sim_opts, max_steps), "",
     "refuse a run of more steps t_end/h (default 1e7 = 5000 s at h = 0.5 ms)", PRS_PT_DOUBLE, 1, 9e15},
    {"max_rows", offsetof(prs_sim_opts, max_rows), "",
     "refuse a run whose log has more rows (default 2e6, ~0.74 GB; set log_dt to log less)", PRS_PT_DOUBLE, 1, 9e15},
    {"fast", offsetof(prs_sim_opts, fast), "",
     "fast mode: the manipulator evaluated every manipulator_every steps and held between, poses from its "
     "Jacobians (error stated in the guide, 'Fast mode')", PRS_PT_BOOL, 0, 0},
    {"manipulator_every", offsetof(prs_sim_opts, manipulator_every), "",
     "fast mode: steps between evaluations of the manipulator (0 = T_pos/h; > 1 needs fast = true)", PRS_PT_DOUBLE,
     0, 1e6},
    {"metrics_only", offsetof(prs_sim_opts, metrics_only), "",
     "keep no log: return the run's metrics (tracking errors, peak torque and current) computed during the run",
     PRS_PT_BOOL, 0, 0},
    {NULL, 0, NULL, NULL, 0, 0, 0}};

/* splitmix64 + Box-Muller: a seeded, portable noise source */
static double gauss(unsigned long long *st) {
  double u[2];
  for (int k = 0; k < 2; k++) {
    unsigned long long z = (*st += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    u[k] = ((double)(z >> 11) + 0.5) / 9007199254740992.0;
  }
  return sqrt(-2 * log(u[0])) * cos((2 * M_PI) * u[1]);
}

/* where each quantity goes in a row: the log's columns come from the schema
 * (prs_log_schema.h), the indices are looked up once, before the loop */
typedef struct {
  int t, s_cmd, motor_cmd, s, load, force, s_enc, motor, motor_vel, current, torque, pose_cmd, pose, pose_enc, n;
} sim_cols;

static int make_columns(prs_log *lg, sim_cols *c) {
  for (int g = 0; g < PRS_LOG_NGROUPS; g++)
    if (prs_log_schema_add(lg, (prs_log_group)g, PRS_LOG_W_SIM) < 0) return -1;
  const struct {
    int *at;
    const char *name;
  } at[] = {{&c->t, "t"},           {&c->s_cmd, "s_cmd_1"}, {&c->motor_cmd, "motor_cmd_1"}, {&c->s, "s_1"},
            {&c->load, "load_1"},   {&c->force, "force_1"}, {&c->s_enc, "s_enc_1"},         {&c->motor, "motor_1"},
            {&c->motor_vel, "motor_vel_1"}, {&c->current, "current_1"}, {&c->torque, "torque_1"},
            {&c->pose_cmd, "pz_cmd"}, {&c->pose, "pz"}, {&c->pose_enc, "pz_enc"}};
  for (size_t k = 0; k < sizeof at / sizeof at[0]; k++)
    if ((*at[k].at = prs_log_find(lg, at[k].name)) < 0) return -1;
  c->n = prs_log_cols(lg);
  return 0;
}

static int meta_all(prs_log *lg, const prs_model *m, const prs_actuator_params act[3], const prs_controller_params *c,
                    const prs_profile *p, const prs_sim_opts *o, int every) {
  char buf[600];
  int rc = prs_log_schema_stamp(lg, "simulation");
  rc |= prs_log_set_meta(lg, "prsh_version", prs_version());
  rc |= prs_log_set_meta(lg, "coupling", prs_coupling_name(o->coupling));
  snprintf(buf, sizeof buf, "%.17g", o->h);
  rc |= prs_log_set_meta(lg, "sim.h", buf);
  snprintf(buf, sizeof buf, "%d", o->control);
  rc |= prs_log_set_meta(lg, "sim.control", buf);
  snprintf(buf, sizeof buf, "%llu", o->seed);
  rc |= prs_log_set_meta(lg, "sim.seed", buf);
  snprintf(buf, sizeof buf, "%.17g", o->current_noise);
  rc |= prs_log_set_meta(lg, "sim.current_noise", buf);
  snprintf(buf, sizeof buf, "%.17g", o->encoder_counts);
  rc |= prs_log_set_meta(lg, "sim.encoder_counts", buf);
  snprintf(buf, sizeof buf, "%d", o->cia402_timing);
  rc |= prs_log_set_meta(lg, "sim.cia402_timing", buf);
  if (o->cia402_timing) {
    snprintf(buf, sizeof buf, "%.17g", o->sync_period > 0 ? o->sync_period : c->T_pos);
    rc |= prs_log_set_meta(lg, "sim.sync_period", buf);
  }
  if (o->fast) {
    snprintf(buf, sizeof buf, "%d", every);
    rc |= prs_log_set_meta(lg, "sim.manipulator_every", buf);
  }
  rc |= prs_log_set_meta(lg, "profile", prs_profile_describe(p, buf, sizeof buf));
  rc |= prs_log_set_meta(lg, "model.elastic", prs_elastic_name(m->p.elastic));
  rc |= prs_log_schema_params(lg, "model.", prs_param_table, &m->p);
  for (int i = 0; i < 3; i++) {
    char pre[24];
    snprintf(pre, sizeof pre, "actuator%d.", i + 1);
    rc |= prs_log_schema_params(lg, pre, prs_actuator_param_table, &act[i]);
  }
  rc |= prs_log_schema_params(lg, "controller.", prs_controller_param_table, c);
  return rc ? -1 : 0;
}

/* Prefix err's message with the time (copy first: prs_fail formats into
 * err->msg, which must not also be an argument). */
static prs_status at_time(prs_error *err, prs_status rc, double t, const char *what) {
  char m[sizeof err->msg];
  snprintf(m, sizeof m, "%s", err ? err->msg : "");
  return prs_fail(err, rc, "t = %.6f s: %s%s", t, what, m);
}

/* the commanded slider positions for profile value q */
static prs_status command(const prs_model *m, const prs_profile *p, double t, double s_cmd[3], double pose_cmd[3],
                          prs_state *st_cmd, prs_error *err) {
  double q[3];
  prs_status rc = prs_profile_eval(p, t, q, err);
  if (rc) return rc;
  if (prs_profile_space(p) == PRS_WORKSPACE) {
    rc = prs_ik(m, q[0], q[1], q[2], s_cmd, err);
    if (rc) return at_time(err, rc, t, "");
    memcpy(pose_cmd, q, 3 * sizeof(double));
  } else {
    memcpy(s_cmd, q, 3 * sizeof(double));
    rc = prs_state_update(m, st_cmd, s_cmd, NULL, NULL, err);
    if (rc) return at_time(err, rc, t, "commanded s: ");
    pose_cmd[0] = st_cmd->pose.pz;
    pose_cmd[1] = st_cmd->pose.psi;
    pose_cmd[2] = st_cmd->pose.theta;
  }
  return PRS_OK;
}

/* the log's rows, reserved before the loop in doubling chunks so that a
 * large reservation (pre-faulted memory) can be cancelled */
static prs_status reserve(prs_log *lg, size_t rows, const prs_sim_opts *o, prs_error *err) {
  for (size_t r = 1 << 16;; r *= 2) {
    if (r > rows) r = rows;
    if (prs_log_reserve(lg, r))
      return prs_fail(err, PRS_ENOMEM, "cannot reserve the log's %zu rows (out of memory)", rows);
    if (r == rows) return PRS_OK;
    if (o->cancel && o->cancel(o->cancel_ud)) return prs_fail(err, PRS_EINTR, "interrupted before the run started");
  }
}

/* the first logged value that is not finite (the encoder pose may be NaN by
 * design, when its FK fails), -1 if none */
static int nonfinite(const double *row, const sim_cols *col) {
  /* the common case in one branch-free pass: the sum of the values is
   * finite when each one is (an Inf or a NaN makes it Inf or NaN), one
   * addition per value, in four sums that pipeline; a sum that is not (a
   * value that is not, or an overflow of finite ones) takes the search.
   * A third of a fast step's own work was this check. */
  double a0 = 0, a1 = 0, a2 = 0, a3 = 0;
  int k = 0, pe = col->pose_enc;
  for (; k + 3 < pe; k += 4) a0 += row[k], a1 += row[k + 1], a2 += row[k + 2], a3 += row[k + 3];
  for (; k < pe; k++) a0 += row[k];
  for (k = pe + 6; k < col->n; k++) a1 += row[k];
  if (isfinite((a0 + a1) + (a2 + a3))) return -1;
  for (int k = 0; k < col->n; k++)
    if (!isfinite(row[k]) && !(k >= col->pose_enc && k < col->pose_enc + 6)) return k;
  return -1;
}

/* the metrics' running sums, taken on the row a log would hold (finite:
 * after the divergence check); not fmax, which is a libm call per value */
static inline void peak(double *m, double v) {
  v = fabs(v);
  if (v > *m) *m = v;
}

static void metrics_add(prs_sim_metrics *mt, const double *row, const sim_cols *col) {
  for (int j = 0; j < 3; j++) {
    double e = row[col->pose + j] - row[col->pose_cmd + j];
    double em = row[col->motor + j] - row[col->motor_cmd + j];
    double tq = row[col->torque + j], cu = row[col->current + j];
    mt->err_rms[j] += e * e;
    peak(&mt->err_max[j], e);
    mt->motor_err_rms[j] += em * em;
    peak(&mt->motor_err_max[j], em);
    mt->torque_rms[j] += tq * tq;
    peak(&mt->torque_peak[j], tq);
    mt->current_rms[j] += cu * cu;
    peak(&mt->current_peak[j], cu);
    peak(&mt->force_peak[j], row[col->force + j]);
  }
  mt->t_end = row[col->t];
  mt->samples += 1;
}

static void metrics_end(prs_sim_metrics *mt) {
  double n = mt->samples > 0 ? mt->samples : 1;
  for (int j = 0; j < 3; j++) {
    mt->err_rms[j] = sqrt(mt->err_rms[j] / n);
    mt->motor_err_rms[j] = sqrt(mt->motor_err_rms[j] / n);
    mt->torque_rms[j] = sqrt(mt->torque_rms[j] / n);
    mt->current_rms[j] = sqrt(mt->current_rms[j] / n);
  }
}

/* 1 when lg has exactly the columns of ref, in order */
static int same_columns(const prs_log *lg, const prs_log *ref) {
  if (prs_log_cols(lg) != prs_log_cols(ref)) return 0;
  for (int k = 0; k < prs_log_cols(ref); k++)
    if (strcmp(prs_log_name(lg, k), prs_log_name(ref, k))) return 0;
  return 1;
}

prs_status prs_sim_run(const prs_model *m, const prs_actuator_params act[3], const prs_controller_params *c,
                       const prs_profile *p, const prs_sim_opts *o, prs_log **out, prs_violation *viol,
                       int max_viol, int *nviol, prs_error *err) {
  *out = NULL;
  if (nviol) *nviol = 0;
  if (!m || !act || !c || !p || !o) return prs_fail(err, PRS_EINVAL, "missing argument");
  prs_status rc = prs_controller_params_validate(c, err);
  if (rc) return rc;
  long n_pos, n_vel, n_log;
  if ((rc = prs_ctl_ratio(c->T_pos, o->h, "controller T_pos", &n_pos, err))) return rc;
  if ((rc = prs_ctl_ratio(c->T_vel, o->h, "controller T_vel", &n_vel, err))) return rc;
  if ((rc = prs_ctl_ratio(o->log_dt, o->h, "sim log_dt", &n_log, err))) return rc;
  long n_sync = n_pos; /* steps per SYNC with cia402_timing */
  if (!o->cia402_timing && o->sync_period != 0)
    return prs_fail(err, PRS_EINVAL, "sync_period = %g s is used only with cia402_timing (set it true, or drop "
                    "sync_period)", o->sync_period);
  if (o->cia402_timing && o->sync_period != 0) {
    if ((rc = prs_ctl_ratio(o->sync_period, o->h, "sim sync_period", &n_sync, err))) return rc;
    if (n_pos % n_sync)
      return prs_fail(err, PRS_EINVAL, "sync_period = %g s does not divide the position period T_pos = %g s (the host "
                      "computes a set-point at a SYNC)", o->sync_period, c->T_pos);
  }
  if (!(o->manipulator_every >= 0) || o->manipulator_every > 1e6 || o->manipulator_every != floor(o->manipulator_every))
    return prs_fail(err, PRS_EINVAL, "manipulator_every = %g must be a whole number of steps in [0, 1e6]",
                    o->manipulator_every);
  if (!o->fast && o->manipulator_every > 1)
    return prs_fail(err, PRS_EINVAL, "manipulator_every = %g is the fast mode's: set fast = true as well",
                    o->manipulator_every);
  if (o->metrics_only && o->into)
    return prs_fail(err, PRS_EINVAL, "into: a metrics-only run keeps no log to fill");
  int every = o->fast ? (o->manipulator_every > 0 ? (int)o->manipulator_every : (int)n_pos) : 1;
  if (!(o->t_end >= 0) || !isfinite(o->t_end))
    return prs_fail(err, PRS_EINVAL, "t_end = %g s must be finite and >= 0 (0 = the profile's duration)", o->t_end);
  double t_end = o->t_end > 0 ? o->t_end : prs_profile_duration(p);
  if (!isfinite(t_end) || !(t_end > 0))
    return prs_fail(err, PRS_EINVAL, "t_end = %g s must be > 0 (the profile lasts %g s)", t_end, prs_profile_duration(p));
  double max_steps = o->max_steps > 0 ? o->max_steps : PRS_SIM_MAX_STEPS;
  double max_rows = o->max_rows > 0 ? o->max_rows : PRS_SIM_MAX_ROWS;
  if (!isfinite(max_steps) || !isfinite(max_rows) || max_steps > 9e15 || max_rows > 9e15)
    return prs_fail(err, PRS_EINVAL, "max_steps = %g and max_rows = %g must be finite (at most 9e15)", max_steps, max_rows);
  double steps = floor(t_end / o->h + 0.5);
  if (!(steps <= max_steps))
    return prs_fail(err, PRS_ELIMIT, "t_end = %.6g s at h = %.6g s is %.4g steps, more than max_steps = %.4g (raise the "
                    "option max_steps, or shorten t_end)", t_end, o->h, steps, max_steps);
  double rows = floor(steps / (double)n_log) + 1;
  if (!o->metrics_only && !(rows <= max_rows))
    return prs_fail(err, PRS_ELIMIT, "the log would hold %.4g rows (t_end = %.6g s every %.6g s), more than max_rows = "
                    "%.4g (set log_dt to log less often, or raise the option max_rows)", rows, t_end,
                    (double)n_log * o->h, max_rows);
  if (!isfinite(o->current_noise) || o->current_noise < 0 || o->current_noise > PRS_SIM_MAX_NOISE)
    return prs_fail(err, PRS_EINVAL, "current_noise = %g A must be in [0, %g] A", o->current_noise, PRS_SIM_MAX_NOISE);
  if (!isfinite(o->encoder_counts) || o->encoder_counts < 0 || o->encoder_counts > 4294967296.0)
    return prs_fail(err, PRS_EINVAL, "encoder_counts = %g must be in [0, 2^32]", o->encoder_counts);
  if (o->check) {
    if ((rc = prs_limits_validate(&o->limits, err))) return rc;
    prs_violation v[16];
    /* the whole profile is checked, at 1 ms: as many samples as the run
     * may take steps, at least the profile's own limit */
    prs_check_opts co = {0, fmax(max_steps, PRS_PROFILE_MAX_SAMPLES), o->cancel, o->cancel_ud};
    int nv = prs_check_profile_opts(m, &o->limits, p, &co, v, 16, err);
    if (nv < 0) return prs_error_wrap(err, "profile check: ");
    if (nv > 0) {
      if (nviol) *nviol = nv;
      if (viol)
        for (int k = 0; k < nv && k < 16 && k < max_viol; k++) viol[k] = v[k];
      return prs_fail(err, PRS_EINVAL, "profile refused (%d reason%s): %s%s", nv, nv > 1 ? "s" : "", v[0].msg,
                      nv > 1 ? " ..." : "");
    }
  }

  /* the run's constants and workspace */
  prs_state st_cmd;
  memset(&st_cmd, 0, sizeof st_cmd);
  double s_cmd[3], pose_cmd[3];
  if ((rc = command(m, p, 0, s_cmd, pose_cmd, &st_cmd, err))) return rc;
  /* the simulated machine: o->plant, or the model with no effects */
  prs_plant_desc model_plant;
  prs_plant_model pl;
  static prs_plant_ws zero_ws;
  prs_plant_ws w = zero_ws;
  const prs_plant_desc *pd = o->plant;
  if (!pd) {
    prs_plant_desc_from_model(&model_plant, m, act);
    pd = &model_plant;
  }
  if ((rc = prs_plant_model_init(&pl, pd, o->coupling, o->h, s_cmd, err))) return rc;
  prs_plant_model_set_every(&pl, every);
  /* settled under position control on the motor angle: th1 = iR s_cmd and
   * the belt stretched by the static force, s0 = s_cmd - F0/(kt iR^2) */
  double s0[3] = {s_cmd[0], s_cmd[1], s_cmd[2]}, tau0[3];
  for (int it = 0; it < 50; it++) {
    if ((rc = prs_plant_model_reset(&pl, &w, s0, tau0, err))) return rc;
    double dmax = 0, sn[3];
    prs_plant_model_settle_step(&pl, s_cmd, tau0, sn);
    for (int i = 0; i < 3; i++) {
      dmax = fmax(dmax, fabs(sn[i] - s0[i]));
      s0[i] = sn[i];
    }
    if (!o->control || dmax < 1e-13) break;
  }
  if ((rc = prs_plant_model_reset(&pl, &w, o->control ? s0 : s_cmd, tau0, err))) return rc;
  prs_ctl_state cs[3];
  double tau[3] = {0, 0, 0};
  for (int i = 0; i < 3; i++) {
    prs_ctl_reset(c, &cs[i], o->control ? tau0[i] / c->kT : 0);
    if (o->control) tau[i] = prs_ctl_torque(c, &cs[i]);
  }

  /* the log: new, or into's memory; a metrics-only run builds the
   * columns only, to lay out its rows */
  prs_log *lg = prs_log_new(), *keep = NULL;
  long N = (long)steps;
  sim_cols col;
  if (!lg || make_columns(lg, &col)) {
    prs_log_free(lg);
    return prs_fail(err, PRS_ENOMEM, "cannot build the log (out of memory)");
  }
  if (o->into) {
    if (!same_columns(o->into, lg)) {
      prs_log_free(lg);
      return prs_fail(err, PRS_EINVAL, "into: the log has %d columns, not the simulation's %d (pass a log of an "
                      "earlier run)", prs_log_cols(o->into), col.n);
    }
    prs_log_free(lg);
    lg = keep = o->into;
    prs_log_clear(lg);
  }
  if (!o->metrics_only && meta_all(lg, m, act, c, p, o, every)) {
    if (lg != keep) prs_log_free(lg);
    return prs_fail(err, PRS_ENOMEM, "cannot build the log (out of memory)");
  }
  if (!o->metrics_only && (rc = reserve(lg, (size_t)rows, o, err))) {
    if (lg != keep) prs_log_free(lg);
    return rc;
  }
  prs_sim_metrics mt;
  memset(&mt, 0, sizeof mt);
  unsigned long long rng = o->seed;
  double q_enc = o->encoder_counts > 0 ? (2 * M_PI) / o->encoder_counts : 0;
  double s_prev[3] = {s_cmd[0], s_cmd[1], s_cmd[2]}, th_meas[3];
  double dt_vel = c->T_vel > 0 ? c->T_vel : o->h;
  double row[64];
  /* the row's constants in locals: a store into row could otherwise be a
   * store into *o, *c or act for the compiler, which reloads them */
  const double kT = c->kT, noise = o->current_noise, iR[3] = {act[0].iR, act[1].iR, act[2].iR};
  const int timing = o->cia402_timing;
  /* the exact mode: encoder-minus-true pose and slider offsets at the
   * previous row, the start of the next row's encoder kinematics */
  int have_off = 0;
  double off_ds[3] = {0, 0, 0};
  prs_pose off_dq;
  memset(&off_dq, 0, sizeof off_dq);
  /* the fast mode: encoder-minus-true pose and slider offsets at the last
   * direct kinematics of the encoder sliders (at an evaluation) */
  int have_enc = 0;
  double enc_ds[3] = {0, 0, 0};
  prs_pose enc_dq;
  memset(&enc_dq, 0, sizeof enc_dq);
  /* cia402_timing: the set-point sent in the RPDO, waiting for the next
   * SYNC, and the torque a TPDO samples at t (the one held before t) */
  double w_rpdo[3], tau_fb[3];
  for (int i = 0; i < 3; i++) w_rpdo[i] = cs[i].w_cmd;
  if (col.n > 64) {
    if (lg != keep) prs_log_free(lg);
    return prs_fail(err, PRS_ELIMIT, "%d log columns, at most 64", col.n);
  }
  for (long k = 0; k <= N; k++) {
    double t = (double)k * o->h;
    for (int i = 0; i < 3; i++) {
      double th = w.x[i][PRS_TH1];
      th_meas[i] = q_enc > 0 ? q_enc * floor(th / q_enc + 0.5) : th;
      tau_fb[i] = tau[i];
    }
    if (o->control && o->cia402_timing && k % n_sync == 0)
      for (int i = 0; i < 3; i++) cs[i].w_cmd = w_rpdo[i]; /* the synchronous RPDO takes effect at the SYNC */
    if (k % n_pos == 0) {
      if (o->cancel && o->cancel(o->cancel_ud)) {
        rc = prs_fail(err, PRS_EINTR, "interrupted at t = %.6f s of %.6g s", t, t_end);
        goto fail;
      }
      if (o->progress) o->progress(o->progress_ud, t, t_end);
      if ((rc = command(m, p, t, s_cmd, pose_cmd, &st_cmd, err))) goto fail;
      for (int i = 0; i < 3; i++) {
        if (o->control) {
          double in_force = cs[i].w_cmd;
          prs_ctl_position(c, &cs[i], iR[i] * s_cmd[i], iR[i] * (s_cmd[i] - s_prev[i]) / c->T_pos, th_meas[i]);
          if (o->cia402_timing) { /* sent now, applied at the next SYNC */
            w_rpdo[i] = cs[i].w_cmd;
            cs[i].w_cmd = in_force;
          }
        }
        s_prev[i] = s_cmd[i];
      }
    }
    if (o->control && k % n_vel == 0)
      for (int i = 0; i < 3; i++) {
        prs_ctl_velocity(c, &cs[i], w.x[i][PRS_W1], dt_vel);
        tau[i] = prs_ctl_torque(c, &cs[i]);
      }
    if (k % n_log == 0) {
      double s_enc[3];
      row[col.t] = t;
      for (int i = 0; i < 3; i++) {
        s_enc[i] = th_meas[i] / iR[i];
        row[col.s_cmd + i] = s_cmd[i];
        row[col.motor_cmd + i] = iR[i] * s_cmd[i];
        row[col.s + i] = w.s[i];
        row[col.load + i] = w.x[i][PRS_TH2];
        row[col.force + i] = w.F[i];
        row[col.s_enc + i] = s_enc[i];
        row[col.motor + i] = th_meas[i];
        row[col.motor_vel + i] = w.x[i][PRS_W1];
        double tq = timing ? tau_fb[i] : tau[i];
        row[col.current + i] = tq / kT + (noise > 0 ? noise * gauss(&rng) : 0);
        row[col.torque + i] = tq;
        row[col.pose_cmd + i] = pose_cmd[i];
      }
      prs_pose qf;
      const prs_pose *q = &w.st.pose;
      if (every > 1) { /* the fast mode: the state may be some steps old */
        prs_plant_pose(&w, &qf);
        q = &qf;
      }
      double *pt = row + col.pose, *pe = row + col.pose_enc;
      pt[0] = q->pz, pt[1] = q->psi, pt[2] = q->theta, pt[3] = q->px, pt[4] = q->py, pt[5] = q->phi;
      /* what a rig would log: the FK of the encoder sliders, a belt's
       * stretch beside the true ones. prs_fk_near iterates on the true
       * state's Jacobians (no Jacobian of its own), started from the true
       * pose plus the previous row's encoder-minus-true offset moved along
       * them by the change of the stretch: three steps to rounding, prs_fk's
       * result. The fast mode takes the first order of it between
       * evaluations (the belt stretches by micrometres); a metrics-only run
       * needs none. */
      prs_pose qe;
      if (o->metrics_only) {
        qe.pz = qe.psi = qe.theta = qe.px = qe.py = qe.phi = NAN;
      } else if (every > 1 && w.since > 0 && have_enc) {
        /* between evaluations: the offset of the last one, moved along the
         * Jacobians by the change of the belt's stretch since */
        double ds[3];
        for (int i = 0; i < 3; i++) ds[i] = w.st.s[i] + (s_enc[i] - w.s[i]) - enc_ds[i];
        prs_plant_pose_at(&w, ds, &qe);
        qe.pz += q->pz - w.st.pose.pz + enc_dq.pz, qe.psi += q->psi - w.st.pose.psi + enc_dq.psi;
        qe.theta += q->theta - w.st.pose.theta + enc_dq.theta, qe.px += q->px - w.st.pose.px + enc_dq.px;
        qe.py += q->py - w.st.pose.py + enc_dq.py, qe.phi += q->phi - w.st.pose.phi + enc_dq.phi;
      } else {
        prs_pose g = *q;
        if (have_off) {
          double d[3];
          for (int i = 0; i < 3; i++) d[i] = (s_enc[i] - w.s[i]) - off_ds[i];
          g.pz += off_dq.pz, g.psi += off_dq.psi, g.theta += off_dq.theta;
          g.px += off_dq.px, g.py += off_dq.py, g.phi += off_dq.phi;
          prs_state_move(&w.st, d, &g);
        }
        have_off = !prs_fk_near(m, &w.st, s_enc, have_off ? &g : NULL, &qe, NULL, NULL);
        if (!have_off) qe.pz = qe.psi = qe.theta = qe.px = qe.py = qe.phi = NAN;
        else {
          for (int i = 0; i < 3; i++) off_ds[i] = s_enc[i] - w.s[i];
          off_dq.pz = qe.pz - q->pz, off_dq.psi = qe.psi - q->psi, off_dq.theta = qe.theta - q->theta;
          off_dq.px = qe.px - q->px, off_dq.py = qe.py - q->py, off_dq.phi = qe.phi - q->phi;
          if (every > 1) { /* the fast mode's offset, until the next evaluation */
            have_enc = 1;
            memcpy(enc_ds, off_ds, sizeof enc_ds);
            enc_dq = off_dq;
          }
        }
      }
      pe[0] = qe.pz, pe[1] = qe.psi, pe[2] = qe.theta, pe[3] = qe.px, pe[4] = qe.py, pe[5] = qe.phi;
      int bad = nonfinite(row, &col);
      if (bad >= 0) {
        rc = prs_fail(err, PRS_EINVAL, "t = %.6f s: %s = %g: the simulation diverged (h = %g s may be too large for "
                      "the actuator's stiffness and the controller's gains, or a parameter is extreme)", t,
                      prs_log_name(lg, bad), row[bad], o->h);
        goto fail;
      }
      if (o->metrics) metrics_add(&mt, row, &col);
      if (!o->metrics_only && prs_log_append(lg, row)) {
        rc = prs_fail(err, PRS_ENOMEM, "log append failed at t = %g s (out of memory)", t);
        goto fail;
      }
    }
    if (k < N && (rc = prs_plant_model_step(&pl, &w, tau, err))) {
      at_time(err, rc, t, "");
      goto fail;
    }
  }
  if (o->metrics) {
    metrics_end(&mt);
    *o->metrics = mt;
  }
  if (o->metrics_only) {
    prs_log_free(lg);
    lg = NULL;
  }
  *out = lg;
  return PRS_OK;
fail:
  if (lg != keep) prs_log_free(lg);
  else prs_log_clear(lg);
  return rc;
}
