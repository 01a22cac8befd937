/* rig_run.c — a run, from the main thread: the profile sampled once at
 * the period, the samples checked with the model before anything moves
 * (the virtual move; from outside a flexure limit only a retreat passes,
 * see is_retreat), its start checked against where the machine stands, then setpoints streamed into the loop's ring
 * and samples drained into the log until the last setpoint or a stop. Also
 * rig:check (the virtual move alone) and rig:move_to (a quintic move from
 * the measured pose, run the same way). */
#include "rig_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* The profile sampled once at the loop's period: t_k = k T, q (workspace
 * or joint) per sample. The check and the stream both read these, so a
 * profile function is called once per sample, in order, and what streams
 * is exactly what was checked. Interruptible (poll) every 1024 samples. */
typedef struct {
  long n;
  double *t, *q;
} samples;

static void samples_free(samples *S) {
  free(S->t);
  free(S->q);
  S->t = S->q = NULL;
}

static prs_status sample_profile(prs_rig *r, const prs_profile *p, samples *S, int (*poll)(void *), void *ud,
                                 prs_error *err) {
  const double T = r->cfg.period, dur = prs_profile_duration(p);
  memset(S, 0, sizeof *S);
  if (!(dur >= 0) || !isfinite(dur))
    return prs_fail(err, PRS_EINVAL, "refused, nothing moved: the profile's duration is %g s", dur);
  if (dur > r->cfg.max_duration)
    return prs_fail(err, PRS_ELIMIT,
                    "refused, nothing moved: the profile lasts %.6g s, longer than max_duration = %.6g s "
                    "(prs.rig.open{max_duration = ...} raises it; about 300 bytes of log per %g ms period)",
                    dur, r->cfg.max_duration, T * 1e3);
  S->n = (long)floor(dur / T + 1e-9) + 1;
  S->t = malloc((size_t)S->n * sizeof *S->t);
  S->q = malloc((size_t)S->n * 3 * sizeof *S->q);
  if (!S->t || !S->q) {
    samples_free(S);
    return prs_fail(err, PRS_ENOMEM, "out of memory for %ld samples of the profile", S->n);
  }
  for (long k = 0; k < S->n; k++) {
    S->t[k] = k * T;
    prs_error pe;
    if (prs_profile_eval(p, S->t[k], S->q + 3 * k, &pe)) {
      prs_status rc = prs_fail(err, pe.code ? pe.code : PRS_EINVAL, "refused, nothing moved: the profile failed at t = %.4f s: %s",
                               S->t[k], pe.msg);
      samples_free(S);
      return rc;
    }
    if ((k & 1023) == 1023 && poll && poll(ud)) {
      samples_free(S);
      return prs_fail(err, PRS_EINTR, "interrupted while sampling the profile, nothing moved");
    }
  }
  return PRS_OK;
}

/* A retreat: a profile that starts outside a flexure or singularity limit
 * (where the machine stands: a pose that settled 1e-4 deg past a bending
 * limit, a limit lowered since) and only ever comes back. Refusing every
 * move there, the one back included, would leave the machine stuck beyond
 * its limit; allowing anything would let it go further out. So, sample by
 * sample of what will be streamed: no other kind of limit is ever
 * exceeded, the start exceeds at least one, every exceedance (|value| -
 * limit per flexure and axis, cond - cond_max) never grows, and none
 * appears that was not there at the previous sample (once inside, the
 * profile stays inside). Stroke limits are not retreated here: the loop
 * stops any setpoint outside the stroke, and rig:recover() brings an axis
 * back into it. Returns 1 and the start's largest exceedance in words. */
enum { RET_SLOTS = PRS_LIM_NKINDS * 4 };

static int retreat_kind(prs_limit_kind k) {
  return k == PRS_LIM_REVOLUTE || k == PRS_LIM_SPH_BEND || k == PRS_LIM_SPH_TORSION || k == PRS_LIM_SINGULAR;
}

/* exceedance per (kind, axis) of one sample; -1 if a kind that cannot be
 * retreated is exceeded */
static int sample_excess(prs_rig *r, int ws, const double q[3], double ex[RET_SLOTS], prs_violation *first) {
  prs_violation v[16];
  int n = ws ? prs_check_pose(&r->model, &r->cfg.limits, q[0], q[1], q[2], v, 16)
             : prs_check_joint(&r->model, &r->cfg.limits, q, v, 16);
  if (n < 0 || n > 16) return -1;
  for (int i = 0; i < RET_SLOTS; i++) ex[i] = 0;
  for (int i = 0; i < n; i++) {
    if (!retreat_kind(v[i].kind) || v[i].axis < 0 || v[i].axis > 3) return -1;
    double e = v[i].kind == PRS_LIM_SINGULAR ? v[i].value - v[i].limit : fabs(v[i].value) - v[i].limit;
    ex[v[i].kind * 4 + v[i].axis] = fmax(e, 0);
    if (first && i == 0) *first = v[i];
  }
  return n;
}

static int is_retreat(prs_rig *r, const samples *S, int ws, const prs_violation *v, int nv, prs_violation *start) {
  if (nv > 16) return 0; /* the profile's check listed some of them only */
  for (int i = 0; i < nv; i++)
    if (!retreat_kind(v[i].kind)) return 0;
  double prev[RET_SLOTS], cur[RET_SLOTS];
  if (sample_excess(r, ws, S->q, prev, start) <= 0) return 0; /* it does not start outside: a plain refusal */
  for (long k = 1; k < S->n; k++) {
    if (sample_excess(r, ws, S->q + 3 * k, cur, NULL) < 0) return 0;
    for (int j = 0; j < RET_SLOTS; j++)
      if (cur[j] > prev[j] + 1e-12 * (1 + prev[j])) return 0;
    memcpy(prev, cur, sizeof prev);
  }
  return 1;
}

prs_status prs_rig_run(prs_rig *r, const prs_profile *p, int (*poll)(void *), void *ud, prs_log **out,
                       prs_error *err) {
  *out = NULL;
  if (!r->enabled || !r->th_running || !atomic_load(&r->loop_alive))
    return prs_fail(err, PRS_EINVAL, "the rig is not enabled%s%s", *prs_rig_fault(r) ? " (stopped: " : "",
                    *prs_rig_fault(r) ? prs_rig_fault(r) : "");
  if (*prs_rig_fault(r)) return prs_fail(err, PRS_EINVAL, "stopped by a fault: %s (rig:enable() again)", prs_rig_fault(r));
  const double T = r->cfg.period;
  const int ws = prs_profile_space(p) == PRS_WORKSPACE;
  /* 1. the profile, sampled once */
  samples S;
  prs_status rc = sample_profile(r, p, &S, poll, ud, err);
  if (rc) return rc;
  /* 2. the virtual move: every sample against the model's limits (not
   * when recovering: that profile is the rig's own, monotone from outside
   * the stroke toward it, and the loop allows nothing else) */
  prs_violation v[16], start;
  int retreat = 0;
  if (r->recovering) goto checked;
  prs_error te;
  prs_profile *tab = prs_profile_table(prs_profile_space(p), (int)S.n, S.t, S.q, &te);
  if (!tab) {
    samples_free(&S);
    if (err) *err = te;
    return prs_error_wrap(err, "refused, nothing moved: ");
  }
  int nv = prs_check_profile(&r->model, &r->cfg.limits, tab, T, v, 16);
  prs_profile_free(tab);
  if (nv < 0) {
    samples_free(&S);
    return prs_fail(err, PRS_EINVAL, "refused: the profile cannot be checked (bad arguments)");
  }
  retreat = nv > 0 && is_retreat(r, &S, ws, v, nv, &start);
  if (nv > 0 && !retreat) {
    /* the first reason in full, then every other kind of limit by name
     * (rig:check lists them all) */
    rig_str kinds = {0};
    int seen[PRS_LIM_NKINDS] = {0};
    seen[v[0].kind] = 1;
    for (int i = 1; i < (nv < 16 ? nv : 16); i++)
      if (!seen[v[i].kind]++) rig_str_printf(&kinds, "%s%s", kinds.n ? ", " : "", prs_limit_names[v[i].kind]);
    rc = prs_fail(err, PRS_EINVAL, "refused, nothing moved (%d reason%s): %s%s%s%s", nv, nv == 1 ? "" : "s", v[0].msg,
                  kinds.n ? "; also " : "", kinds.n ? kinds.s : "", kinds.n ? " (rig:check lists all)" : "");
    free(kinds.s);
    samples_free(&S);
    return rc;
  }
checked:;
  /* 3. it must start where the machine stands */
  double s0[3];
  if (ws) {
    if ((rc = prs_ik(&r->model, S.q[0], S.q[1], S.q[2], s0, err))) {
      samples_free(&S);
      return rc;
    }
  } else {
    memcpy(s0, S.q, sizeof s0);
  }
  /* the command must not jump (compared with the setpoint the loop holds),
   * and the machine must be within the following-error window of it */
  prs_rig_sample now;
  if (!rig_snapshot(r, &now)) {
    samples_free(&S);
    return prs_fail(err, PRS_EINVAL, "no measurement from the drives yet");
  }
  for (int ax = 0; ax < 3; ax++) {
    double d = s0[ax] - now.s_cmd[ax], dm = s0[ax] * r->iR - now.motor[ax];
    if (fabs(d) > 20e-6) {
      samples_free(&S);
      return prs_fail(err, PRS_EINVAL,
                      "refused: the profile starts %.3f mm away from the position axis %d holds (s = %.4f mm); "
                      "rig:move_to the start pose first",
                      d * 1e3, ax + 1, now.s_cmd[ax] * 1e3);
    }
    if (fabs(dm) > 0.5 * r->cfg.fe_window) {
      samples_free(&S);
      return prs_fail(err, PRS_EINVAL,
                      "refused: axis %d is %.3f rad (motor) from the profile's start, more than half the "
                      "following-error window; let it settle or rig:move_to first",
                      ax + 1, dm);
    }
  }
  /* 4. stream and record */
  const long nsp = S.n;
  prs_log *lg = rig_log_new(r, p);
  if (lg && retreat) { /* said where the run's record is read: it started outside a limit */
    char why[400];
    snprintf(why, sizeof why, "started outside a limit and only came back: %s", start.msg);
    prs_log_set_meta(lg, "rig.retreat", why);
  }
  if (!lg || prs_log_reserve(lg, (size_t)nsp + 8)) {
    prs_log_free(lg);
    samples_free(&S);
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
  const char *main_stop = NULL; /* a reason found on this side: interrupted, the profile failed */
  prs_rig_stop_kind main_kind = PRS_RIG_STOP_NONE;
  char ik_msg[PRS_ERROR_MSG + 64] = "";
  int started = 0;
  for (;;) {
    /* keep the setpoint ring full */
    while (k < nsp && prs_ring_space(&r->sp) > 0) {
      rig_setpoint sp;
      memset(&sp, 0, sizeof sp);
      const double *q = S.q + 3 * k;
      prs_error pe;
      if (ws && prs_ik(&r->model, q[0], q[1], q[2], sp.s_cmd, &pe)) {
        /* checked above: cannot happen unless the model and the check disagree */
        snprintf(ik_msg, sizeof ik_msg, "the inverse kinematics failed at t = %.4f s: %.*s", S.t[k],
                 PRS_ERROR_MSG - 1, pe.msg);
        main_stop = ik_msg;
        main_kind = PRS_RIG_STOP_PROFILE;
        prs_rig_halt_kind(r, PRS_RIG_STOP_PROFILE);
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
      if (!main_stop) {
        main_stop = "interrupted";
        main_kind = PRS_RIG_STOP_INTERRUPTED;
      }
      prs_rig_halt_kind(r, PRS_RIG_STOP_INTERRUPTED);
    }
    if (!got) {
      /* in lockstep the loop runs as fast as it can: look again soon */
      struct timespec ts = {0, r->bus.pace == RIG_PACE_LOCKSTEP ? 50000 : 1000000};
      nanosleep(&ts, NULL);
    }
  }
  samples_free(&S);
  /* drop setpoints never used */
  rig_setpoint sp;
  while (prs_ring_pop(&r->sp, &sp)) {
  }
  rig_log_stats(r, lg);
  const char *fault = prs_rig_fault(r);
  if (*fault || main_stop) {
    /* the loop quick-stopped the drives, confirmed what it could and ended;
     * leave them disabled */
    rig_rt_join(r);
    prs_rig_disable(r, NULL);
    size_t rows = prs_log_rows(lg);
    const double *tc = prs_log_col(lg, 0);
    prs_rig_stop_kind kind = main_kind ? main_kind : (prs_rig_stop_kind)r->fault_kind;
    const char *why = main_stop ? main_stop : fault;
    /* the loop's own fault says "interrupted" too when it is the same stop */
    int both = main_stop && *fault && r->fault_kind != (int)main_kind;
    rig_str b = {0};
    rig_str_printf(&b, "stopped at t = %.3f s: %s%s%s; ", rows ? tc[rows - 1] : 0.0, why, both ? " / " : "",
                   both ? fault : "");
    unsigned unc = r->unconfirmed;
    if (!unc) {
      rig_str_printf(&b, "quick stop confirmed on all axes");
    } else {
      int n = 0;
      if (unc != 7) {
        rig_str_printf(&b, "quick stop confirmed on axis");
        for (int ax = 0; ax < 3; ax++)
          if (!(unc & 1u << ax)) rig_str_printf(&b, "%s %d", n++ ? "," : "", ax + 1);
        rig_str_printf(&b, "; ");
      }
      rig_str_printf(&b, "quick stop NOT confirmed on ");
      rig_describe_unconfirmed(r, unc, &b);
      rig_str_printf(&b, " (the next rig call retries it)");
    }
    rig_str_printf(&b, "; the log holds the %zu samples up to the stop", rows);
    rig_stop_msg_set(r, kind, "%s", b.s ? b.s : why);
    free(b.s);
    result = prs_fail(err, PRS_EINVAL, "%s", prs_rig_stop_message(r));
    prs_log_set_meta(lg, "stopped", prs_rig_stop_message(r));
    prs_log_set_meta(lg, "stop_kind", prs_rig_stop_kind_name(kind));
  }
  return result;
}

int prs_rig_check(prs_rig *r, const prs_profile *p, prs_violation *v, int max) {
  return prs_check_profile(&r->model, &r->cfg.limits, p, 0, v, max);
}

const prs_param_info prs_rig_move_table[] = {
    PRS_PARAM(prs_rig_move_opts, time, PRS_PT_DOUBLE, 0, 0, "s", "duration of the move (> 0, <= max_duration)"),
    {.name = NULL}};
const prs_param_info prs_rig_recover_table[] = {
    PRS_PARAM(prs_rig_recover_opts, speed, PRS_PT_DOUBLE, 0, 0.01, "m/s", "slider speed (> 0)"),
    PRS_PARAM(prs_rig_recover_opts, margin, PRS_PT_DOUBLE, 0, 0.1, "m", "distance inside the stroke to stop at"),
    PRS_PARAM(prs_rig_recover_opts, torque, PRS_PT_DOUBLE, 0, 1, "", "current limit 0x6072, fraction of rated (> 0)"),
    {.name = NULL}};

void prs_rig_move_opts_default(prs_rig_move_opts *o) { o->time = 1.0; }

void prs_rig_recover_opts_default(prs_rig_recover_opts *o) {
  o->speed = 1e-3;
  o->margin = 0.1e-3;
  o->torque = 0.3;
}

prs_status prs_rig_move_to(prs_rig *r, const double q1[3], double time, int (*poll)(void *), void *ud, prs_log **out,
                           prs_error *err) {
  *out = NULL;
  if (!(time > 0) || !isfinite(time)) return prs_fail(err, PRS_EINVAL, "time = %g s must be positive", time);
  if (time > r->cfg.max_duration)
    return prs_fail(err, PRS_ELIMIT,
                    "refused, nothing moved: time = %.6g s is longer than max_duration = %.6g s "
                    "(prs.rig.open{max_duration = ...} raises it)",
                    time, r->cfg.max_duration);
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

/* rig:recover: an axis outside its stroke (enable refuses it) is brought
 * back slowly at reduced torque, only toward the stroke. */
prs_status prs_rig_recover(prs_rig *r, double speed, double margin, double torque_frac, int (*poll)(void *), void *ud,
                           prs_log **out, prs_error *err) {
  *out = NULL;
  const prs_rig_cfg *c = &r->cfg;
  if (!(speed > 0 && speed <= 0.01) || !(margin >= 0 && margin < 0.5 * (c->limits.s_max - c->limits.s_min)) ||
      !(torque_frac > 0 && torque_frac <= 1))
    return prs_fail(err, PRS_EINVAL, "speed = %g m/s (0 .. 10 mm/s), margin = %g m, torque = %g (0 .. 1 of rated)",
                    speed, margin, torque_frac);
  if (r->enabled && (prs_rig_disable(r, err))) return err ? err->code : PRS_EIO;
  prs_can_err ce;
  uint32_t max_t[3] = {0, 0, 0};
  int have_max[3] = {0, 0, 0};
  for (int ax = 0; ax < 3; ax++) {
    uint8_t node = (uint8_t)c->nodes[ax];
    if (prs_co_sdo_read_uint(r->co, node, 0x6072, 0, 2, &max_t[ax], &ce) == 0 &&
        prs_co_sdo_write_uint(r->co, node, 0x6072, 0, 2, (uint32_t)lround(torque_frac * 1000), &ce) == 0)
      have_max[ax] = 1;
  }
  r->recovering = 1;
  prs_status rc = prs_rig_enable(r, err);
  double s0[3], s1[3], d = 0;
  if (!rc) {
    for (int ax = 0; ax < 3; ax++) {
      s0[ax] = s1[ax] = r->hold_s[ax];
      if (s0[ax] < c->limits.s_min) s1[ax] = c->limits.s_min + margin;
      if (s0[ax] > c->limits.s_max) s1[ax] = c->limits.s_max - margin;
      d = fmax(d, fabs(s1[ax] - s0[ax]));
    }
    if (d == 0) {
      rc = PRS_OK; /* every axis inside: nothing to do */
    } else {
      double z[3] = {0, 0, 0};
      /* quintic: peak speed 1.875 d / time */
      prs_profile *p = prs_profile_move(PRS_JOINT, s0, s1, PRS_MOVE_QUINTIC, z, z, z, fmax(0.1, 1.875 * d / speed), err);
      if (!p) rc = err ? err->code : PRS_EINVAL;
      else {
        rc = prs_rig_run(r, p, poll, ud, out, err);
        prs_profile_free(p);
      }
    }
  }
  r->recovering = 0;
  prs_error de;
  if (r->enabled) prs_rig_disable(r, &de);
  rig_settle(r);
  for (int ax = 0; ax < 3; ax++)
    if (have_max[ax]) prs_co_sdo_write_uint(r->co, (uint8_t)c->nodes[ax], 0x6072, 0, 2, max_t[ax], &ce);
  return rc;
}
