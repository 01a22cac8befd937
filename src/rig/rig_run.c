/* rig_run.c — a run, from the main thread: the profile checked with the
 * model before anything moves (the virtual move), its start checked against
 * where the machine stands, then setpoints streamed into the loop's ring
 * and samples drained into the log until the last setpoint or a stop. Also
 * rig:check (the virtual move alone) and rig:move_to (a quintic move from
 * the measured pose, run the same way). */
#include "rig_internal.h"

#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

prs_status prs_rig_run(prs_rig *r, const prs_profile *p, int (*poll)(void *), void *ud, prs_log **out,
                       prs_error *err) {
  *out = NULL;
  if (!r->enabled || !r->th_running || !atomic_load(&r->loop_alive))
    return prs_fail(err, PRS_EINVAL, "the rig is not enabled%s%s", *prs_rig_fault(r) ? " (stopped: " : "",
                    *prs_rig_fault(r) ? prs_rig_fault(r) : "");
  if (*prs_rig_fault(r)) return prs_fail(err, PRS_EINVAL, "stopped by a fault: %s (rig:enable() again)", prs_rig_fault(r));
  /* 1. the virtual move: every pose of the profile against the model's limits */
  prs_violation v[16];
  int nv = prs_check_profile(&r->model, &r->cfg.limits, p, 0, v, 16);
  if (nv < 0) return prs_fail(err, PRS_EINVAL, "refused: the profile cannot be checked (bad arguments)");
  if (nv > 0) {
    /* the first reason in full, then every other kind of limit by name
     * (rig:check lists them all) */
    char kinds[80] = "";
    int n = 0, seen[PRS_LIM_NKINDS] = {0};
    seen[v[0].kind] = 1;
    for (int i = 1; i < (nv < 16 ? nv : 16); i++)
      if (!seen[v[i].kind]++)
        n += snprintf(kinds + n, sizeof kinds - (size_t)n, "%s%s", n ? ", " : "", prs_limit_names[v[i].kind]);
    return prs_fail(err, PRS_EINVAL, "refused, nothing moved (%d reason%s): %.110s%s%s%s", nv, nv == 1 ? "" : "s",
                    v[0].msg, n ? "; also " : "", kinds, n ? " (rig:check lists all)" : "");
  }
  /* 2. it must start where the machine stands */
  const double T = r->cfg.period, dur = prs_profile_duration(p);
  const int ws = prs_profile_space(p) == PRS_WORKSPACE;
  double q[3], s0[3];
  prs_status rc = prs_profile_eval(p, 0, q, err);
  if (rc) return rc;
  if (ws) {
    if ((rc = prs_ik(&r->model, q[0], q[1], q[2], s0, err))) return rc;
  } else {
    memcpy(s0, q, sizeof s0);
  }
  /* the command must not jump (compared with the setpoint the loop holds),
   * and the machine must be within the following-error window of it */
  prs_rig_sample now;
  if (!rig_snapshot(r, &now)) return prs_fail(err, PRS_EINVAL, "no measurement from the drives yet");
  for (int ax = 0; ax < 3; ax++) {
    double d = s0[ax] - now.s_cmd[ax], dm = s0[ax] * r->iR - now.motor[ax];
    if (fabs(d) > 20e-6)
      return prs_fail(err, PRS_EINVAL,
                      "refused: the profile starts %.3f mm away from the position axis %d holds (s = %.4f mm); "
                      "rig:move_to the start pose first",
                      d * 1e3, ax + 1, now.s_cmd[ax] * 1e3);
    if (fabs(dm) > 0.5 * r->cfg.fe_window)
      return prs_fail(err, PRS_EINVAL,
                      "refused: axis %d is %.3f rad (motor) from the profile's start, more than half the "
                      "following-error window; let it settle or rig:move_to first",
                      ax + 1, dm);
  }
  /* 3. stream and record */
  long nsp = (long)floor(dur / T + 1e-9) + 1;
  prs_log *lg = rig_log_new(r, p);
  if (!lg || prs_log_reserve(lg, (size_t)nsp + 8)) {
    prs_log_free(lg);
    return prs_fail(err, PRS_ENOMEM, "out of memory for a log of %ld rows", nsp);
  }
  *out = lg;
  prs_rig_sample junk;
  while (prs_ring_pop(&r->smp, &junk)) {
  }
  atomic_store(&r->run_done, 0);
  long k = 0;
  double s_prev[3];
  memcpy(s_prev, s0, sizeof s_prev);
  prs_pose guess = {0, 0, r->model.pz_home, 0, 0, 0};
  prs_status result = PRS_OK;
  char stop_msg[sizeof err->msg] = "";
  int started = 0;
  for (;;) {
    /* keep the setpoint ring full */
    while (k < nsp && prs_ring_space(&r->sp) > 0) {
      rig_setpoint sp;
      memset(&sp, 0, sizeof sp);
      double t = k * T;
      prs_error pe;
      if (prs_profile_eval(p, t, q, &pe) ||
          (ws && prs_ik(&r->model, q[0], q[1], q[2], sp.s_cmd, &pe))) {
        snprintf(stop_msg, sizeof stop_msg, "profile failed at t = %.4f s: %.180s", t, pe.msg);
        prs_rig_halt(r);
        k = nsp;
        break;
      }
      if (!ws) memcpy(sp.s_cmd, q, sizeof sp.s_cmd);
      for (int ax = 0; ax < 3; ax++) {
        sp.q_cmd[ax] = ws ? q[ax] : NAN;
        sp.w_ff[ax] = k ? r->iR * (sp.s_cmd[ax] - s_prev[ax]) / T : 0;
        s_prev[ax] = sp.s_cmd[ax];
      }
      if (++k == nsp) sp.flags = SP_LAST;
      prs_ring_push(&r->sp, &sp);
    }
    if (!started) {
      atomic_store_explicit(&r->run_active, 1, memory_order_release);
      started = 1;
    }
    prs_rig_sample s;
    int got = 0;
    while (prs_ring_pop(&r->smp, &s)) {
      rig_log_append(r, lg, &s, &guess);
      got++;
    }
    int alive = atomic_load(&r->loop_alive);
    if (atomic_load_explicit(&r->run_done, memory_order_acquire) || !alive) {
      while (prs_ring_pop(&r->smp, &s)) rig_log_append(r, lg, &s, &guess);
      break;
    }
    if (poll && poll(ud)) {
      if (!stop_msg[0]) snprintf(stop_msg, sizeof stop_msg, "interrupted");
      prs_rig_halt(r);
    }
    if (!got) {
      /* in lockstep the loop runs as fast as it can: look again soon */
      struct timespec ts = {0, r->bus.pace == RIG_PACE_LOCKSTEP ? 50000 : 1000000};
      nanosleep(&ts, NULL);
    }
  }
  /* drop setpoints never used */
  rig_setpoint sp;
  while (prs_ring_pop(&r->sp, &sp)) {
  }
  rig_log_stats(r, lg);
  const char *fault = prs_rig_fault(r);
  if (*fault || stop_msg[0]) {
    /* the loop quick-stopped the drives and ended; leave them disabled */
    rig_rt_join(r);
    prs_rig_disable(r, NULL);
    size_t rows = prs_log_rows(lg);
    const double *tc = prs_log_col(lg, 0);
    result = prs_fail(err, PRS_EINVAL, "stopped at t = %.3f s: %s%s%s; quick stop on all axes, the log holds the %zu samples up to the stop",
                      rows ? tc[rows - 1] : 0.0, stop_msg[0] ? stop_msg : fault, stop_msg[0] && *fault ? " / " : "",
                      stop_msg[0] && *fault ? fault : "", rows);
    prs_log_set_meta(lg, "stopped", err ? err->msg : "yes");
  }
  return result;
}

int prs_rig_check(prs_rig *r, const prs_profile *p, prs_violation *v, int max) {
  return prs_check_profile(&r->model, &r->cfg.limits, p, 0, v, max);
}

prs_status prs_rig_move_to(prs_rig *r, const double q1[3], double time, int (*poll)(void *), void *ud, prs_log **out,
                           prs_error *err) {
  *out = NULL;
  if (!(time > 0)) return prs_fail(err, PRS_EINVAL, "time = %g s must be positive", time);
  prs_pose now;
  prs_status rc = prs_rig_pose(r, &now, err);
  if (rc) return rc;
  double q0[3] = {now.pz, now.psi, now.theta}, z[3] = {0, 0, 0};
  prs_profile *p = prs_profile_move(PRS_WORKSPACE, q0, q1, PRS_MOVE_QUINTIC, z, z, z, time, err);
  if (!p) return err ? err->code : PRS_EINVAL;
  rc = prs_rig_run(r, p, poll, ud, out, err);
  prs_profile_free(p);
  return rc;
}
