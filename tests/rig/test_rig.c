/* test_rig.c — the rig on the virtual bus with the simulated drives, end to
 * end: enable, move, run the paper's Fig. 8 profile, and every safety stop.
 *
 * Truths: the commanded motor angle of a 2 mm pz sine is i_R * ds (2.51 rad
 * amplitude, from the IK); the sample times are exactly k * period; a stop
 * leaves the axes quick-stopped (the simulated drives' own CiA 402 state and
 * velocity, read from the simulator, not from the rig) and keeps every
 * sample up to the stop; a refused profile moves nothing. */
#include "../check.h"
#include "prs_rig.h"

#include <stdlib.h>
#include <string.h>

static prs_model M;

static prs_rig *open_rig(prs_rig_cfg *c) {
  prs_error e;
  prs_rig *r = prs_rig_open(c, &M, &e);
  CHECK(r != NULL, "open: %s", e.msg);
  return r;
}

static prs_profile *fig8(double dur) {
  double amp[3] = {2e-3, 0, 0}, off[3] = {M.pz_home, 0, 0}, ph[3] = {0, 0, 0}, f[3] = {0.5, 0, 0};
  prs_error e;
  prs_profile *p = prs_profile_sine(PRS_WORKSPACE, amp, off, ph, f, dur, &e);
  CHECK(p != NULL, "profile: %s", e.msg);
  return p;
}

static void go_home(prs_rig *r) {
  double q[3] = {M.pz_home, 0, 0};
  prs_log *lg = NULL;
  prs_error e;
  CHECK(prs_rig_move_to(r, q, 0.5, NULL, NULL, &lg, &e) == PRS_OK, "move_to home: %s", e.msg);
  prs_log_free(lg);
}

static double tmax;
/* a rig with the default configuration, enabled, at home */
static prs_rig *ready_rig(void) {
  prs_rig_cfg c;
  prs_rig_cfg_default(&c);
  prs_rig *r = open_rig(&c);
  if (!r) return NULL;
  prs_error e;
  CHECK(prs_rig_enable(r, &e) == PRS_OK, "enable: %s", e.msg);
  go_home(r);
  return r;
}

static void sim_axis_states(prs_rig *r, int *enabled, double *wmax) {
  *enabled = 0;
  *wmax = 0;
  tmax = 0;
  for (int ax = 0; ax < 3; ax++) {
    prs_dsim_axis a;
    prs_dsim_axis_get(prs_rig_sim(r), ax, &a);
    if (getenv("RIG_DEBUG")) fprintf(stderr, "  axis %d: state %d w1 %.3f torque %.4f s %.4f mm\n", ax + 1, a.state, a.w1, a.torque, a.s * 1e3);
    if (a.state == PRS_402_OPERATION_ENABLED) (*enabled)++;
    if (fabs(a.w1) > *wmax) *wmax = fabs(a.w1);
    if (fabs(a.torque) > tmax) tmax = fabs(a.torque);
  }
}

static void test_run_fig8(void) {
  prs_rig_cfg c;
  prs_rig_cfg_default(&c);
  prs_rig *r = open_rig(&c);
  if (!r) return;
  prs_error e;
  CHECK(prs_rig_enable(r, &e) == PRS_OK, "enable: %s", e.msg);
  prs_rig_axis_status st[3];
  CHECK(prs_rig_status(r, st, &e) == PRS_OK, "status: %s", e.msg);
  for (int ax = 0; ax < 3; ax++) CHECK(st[ax].state == PRS_402_OPERATION_ENABLED, "axis %d state %d", ax + 1, st[ax].state);
  go_home(r);
  prs_profile *p = fig8(4.0);
  prs_log *lg = NULL;
  CHECK(prs_rig_run(r, p, NULL, NULL, &lg, &e) == PRS_OK, "run: %s", e.msg);
  CHECK(lg && prs_log_rows(lg) == 801, "801 samples at 5 ms over 4 s, got %zu", lg ? prs_log_rows(lg) : 0);
  if (lg && prs_log_rows(lg) == 801) {
    const double *t = prs_log_col(lg, prs_log_find(lg, "t"));
    for (size_t k = 0; k < 801; k++) CHECK(fabs(t[k] - k * 5e-3) < 1e-12, "t[%zu] = %.17g", k, t[k]);
    const double *mc = prs_log_col(lg, prs_log_find(lg, "motor_cmd_1"));
    const double *mm = prs_log_col(lg, prs_log_find(lg, "motor_1"));
    const double *pz = prs_log_col(lg, prs_log_find(lg, "pz_enc"));
    double lo = 1e9, hi = -1e9, mlo = 1e9, mhi = -1e9, emax = 0, pzlo = 1, pzhi = 0;
    for (size_t k = 0; k < 801; k++) {
      lo = fmin(lo, mc[k]);
      hi = fmax(hi, mc[k]);
      mlo = fmin(mlo, mm[k]);
      mhi = fmax(mhi, mm[k]);
      emax = fmax(emax, fabs(mc[k] - mm[k]));
      pzlo = fmin(pzlo, pz[k]);
      pzhi = fmax(pzhi, pz[k]);
    }
    /* independent: IK of pz_home +- 2 mm, times i_R */
    double sp[3], sm[3];
    prs_ik(&M, M.pz_home + 2e-3, 0, 0, sp, NULL);
    prs_ik(&M, M.pz_home - 2e-3, 0, 0, sm, NULL);
    double iR = prs_rig_iR(&c);
    CHECK(fabs((hi - lo) - iR * fabs(sp[0] - sm[0])) < 1e-3, "commanded motor swing %.4f rad vs IK %.4f rad", hi - lo,
          iR * fabs(sp[0] - sm[0]));
    CHECK(fabs((hi - lo) / 2 - 2.5) < 0.3, "about +-2.5 rad: %.3f", (hi - lo) / 2);
    CHECK(fabs((mhi - mlo) - (hi - lo)) < 0.1 * (hi - lo), "measured swing %.3f vs commanded %.3f", mhi - mlo, hi - lo);
    CHECK(emax < 0.5, "tracking error up to %.3f rad", emax);
    CHECK(pzhi - pzlo > 3.5e-3 && pzhi - pzlo < 4.5e-3, "pz swing %.3f mm", (pzhi - pzlo) * 1e3);
    fprintf(stderr, "  fig8 on the virtual rig: motor cmd swing %.3f rad, measured %.3f rad, max error %.3f rad\n",
            hi - lo, mhi - mlo, emax);
  }
  prs_log_free(lg);
  prs_rig_stats s;
  prs_rig_stats_get(r, &s);
  CHECK(s.missed_tpdo == 0 && s.underruns == 0, "missed %llu, underruns %llu", (unsigned long long)s.missed_tpdo,
        (unsigned long long)s.underruns);
  prs_profile_free(p);
  CHECK(prs_rig_disable(r, &e) == PRS_OK, "disable: %s", e.msg);
  int en;
  double w;
  sim_axis_states(r, &en, &w);
  CHECK(en == 0, "after disable no drive is enabled (%d)", en);
  prs_rig_close(r);
}

/* a fault mid-run: quick stop on all axes, log kept up to that moment */
static void stop_case(int fault, uint16_t code, const char *want) {
  prs_rig *r = ready_rig();
  if (!r) return;
  prs_error e;
  prs_profile *p = fig8(4.0);
  CHECK(prs_rig_inject_at(r, 1.0, 2, fault, code, &e) == PRS_OK, "inject: %s", e.msg);
  prs_log *lg = NULL;
  prs_status rc = prs_rig_run(r, p, NULL, NULL, &lg, &e);
  CHECK(rc != PRS_OK, "the run must stop (%s)", want);
  CHECK(strstr(e.msg, want) != NULL, "reason '%s' in: %s", want, e.msg);
  size_t rows = lg ? prs_log_rows(lg) : 0;
  CHECK(rows >= 195 && rows < 801, "log kept up to the stop: %zu rows", rows);
  if (rows) {
    const double *t = prs_log_col(lg, 0);
    CHECK(t[rows - 1] >= 0.99 && t[rows - 1] < 1.6, "last sample at %.3f s", t[rows - 1]);
  }
  /* the drives stopped: let simulated time pass, then ask the simulator */
  prs_co_sleep(prs_rig_master(r), 0.5, NULL);
  int en;
  double w;
  sim_axis_states(r, &en, &w);
  /* quick stop (0x605A = 2 on these drives) ends in switch on disabled: no
   * torque, the compliant mechanism settles by itself (run speed ~8 rad/s) */
  CHECK(en == 0, "%d drives still enabled after the stop", en);
  CHECK(tmax == 0, "a motor is still driven: %.4f N m", tmax);
  CHECK(w < 1.0, "motors still turning at %.3f rad/s", w);
  prs_log_free(lg);
  prs_profile_free(p);
  prs_rig_close(r);
}

static void test_stop_emcy(void) { stop_case(PRS_DSIM_EMCY, 0x2310, "EMCY from node 2"); }
static void test_stop_heartbeat(void) { stop_case(PRS_DSIM_NO_HEARTBEAT, 0, "heartbeat of node 2"); }
static void test_stop_following(void) { stop_case(PRS_DSIM_FOLLOWING_ERROR, 0, "node 2"); }
static void test_stop_silent(void) { stop_case(PRS_DSIM_SILENT, 0, "node 2"); }

static void test_refused(void) {
  prs_rig *r = ready_rig();
  if (!r) return;
  prs_error e;
  prs_rig_axis_status before[3], after[3];
  prs_rig_status(r, before, NULL);
  /* 20 mm swing: far beyond the stroke */
  double amp[3] = {20e-3, 0, 0}, off[3] = {M.pz_home, 0, 0}, z[3] = {0, 0, 0}, f[3] = {0.5, 0, 0};
  prs_profile *p = prs_profile_sine(PRS_WORKSPACE, amp, off, z, f, 2, &e);
  prs_log *lg = NULL;
  CHECK(prs_rig_run(r, p, NULL, NULL, &lg, &e) != PRS_OK && strstr(e.msg, "refused"), "refused: %s", e.msg);
  CHECK(lg == NULL, "no log: nothing ran");
  prs_rig_status(r, after, NULL);
  for (int ax = 0; ax < 3; ax++) CHECK(fabs(after[ax].motor - before[ax].motor) < 1e-9, "axis %d did not move", ax + 1);
  prs_profile_free(p);
  /* a profile that starts elsewhere */
  double amp2[3] = {1e-3, 0, 0}, off2[3] = {M.pz_home + 1e-3, 0, 0};
  p = prs_profile_sine(PRS_WORKSPACE, amp2, off2, z, f, 2, &e);
  CHECK(prs_rig_run(r, p, NULL, NULL, &lg, &e) != PRS_OK && strstr(e.msg, "move_to"), "start check: %s", e.msg);
  prs_profile_free(p);
  prs_rig_close(r);
}

static void test_busload_refused(void) {
  prs_rig_cfg c;
  prs_rig_cfg_default(&c);
  c.period = 1e-3;
  prs_error e;
  /* SYNC 55 + 3 x (RPDO 6 B + 2 TPDO 6 B) = 55 + 9 x 115 = 1090 bits/ms = 109 % of 1 Mbit/s, + heartbeats */
  prs_rig *r = prs_rig_open(&c, &M, &e);
  CHECK(r == NULL && strstr(e.msg, "bus load 11") && strstr(e.msg, "1090 bits"), "refused: %s", e.msg);
  prs_rig_close(r);
  c.period = 2e-3;
  r = prs_rig_open(&c, &M, &e);
  CHECK(r != NULL, "2 ms fits: %s", r ? "" : e.msg);
  prs_rig_close(r);
}

/* "Ctrl-C" once the loop has run 200 cycles of the run (the rig's own
 * counter, read racily but only ever growing) */
static prs_rig *poll_rig;
static uint64_t poll_cycles0;
static int interrupt_after(void *ud) {
  ++*(int *)ud;
  prs_rig_stats s;
  prs_rig_stats_get(poll_rig, &s);
  return s.cycles >= poll_cycles0 + 200;
}

static void test_interrupt(void) {
  prs_rig *r = ready_rig();
  if (!r) return;
  prs_error e;
  prs_profile *p = fig8(60.0);
  prs_log *lg = NULL;
  int calls = 0;
  prs_rig_stats s0;
  prs_rig_stats_get(r, &s0);
  poll_rig = r;
  poll_cycles0 = s0.cycles;
  CHECK(prs_rig_run(r, p, interrupt_after, &calls, &lg, &e) != PRS_OK && strstr(e.msg, "interrupted"), "%s", e.msg);
  CHECK(lg && prs_log_rows(lg) >= 200 && prs_log_rows(lg) < 12001, "partial log kept: %zu", lg ? prs_log_rows(lg) : 0);
  prs_log_free(lg);
  prs_profile_free(p);
  prs_rig_close(r);
}

/* Two injections are two faults, both scheduled in the simulator: the
 * earlier one stops the run at its time; the later one still happens at
 * its own bus time after the stop (the simulator applies it, not the loop). */
static void test_two_injections(void) {
  prs_rig *r = ready_rig();
  if (!r) return;
  prs_error e;
  prs_profile *p = fig8(4.0);
  CHECK(prs_rig_inject_at(r, 1.0, 2, PRS_DSIM_EMCY, 0x2310, &e) == PRS_OK, "inject 1: %s", e.msg);
  CHECK(prs_rig_inject_at(r, 0.5, 3, PRS_DSIM_EMCY, 0x4210, &e) == PRS_OK, "inject 2: %s", e.msg);
  CHECK(prs_dsim_pending(prs_rig_sim(r)) == 2, "two faults pending in the simulator, got %d", prs_dsim_pending(prs_rig_sim(r)));
  prs_log *lg = NULL;
  CHECK(prs_rig_run(r, p, NULL, NULL, &lg, &e) != PRS_OK && strstr(e.msg, "EMCY from node 3"), "first fault stops: %s", e.msg);
  size_t rows = lg ? prs_log_rows(lg) : 0;
  if (rows) {
    const double *t = prs_log_col(lg, 0);
    CHECK(t[rows - 1] >= 0.49 && t[rows - 1] < 0.6, "stopped at the first fault's time: %.3f s", t[rows - 1]);
  }
  CHECK(prs_dsim_pending(prs_rig_sim(r)) == 1, "the second is still pending: %d", prs_dsim_pending(prs_rig_sim(r)));
  prs_co_sleep(prs_rig_master(r), 1.0, NULL);
  prs_dsim_axis a;
  prs_dsim_axis_get(prs_rig_sim(r), 1, &a);
  CHECK(a.state == PRS_402_FAULT, "node 2 faulted at its own time: state %d", a.state);
  CHECK(prs_dsim_pending(prs_rig_sim(r)) == 0, "nothing pending: %d", prs_dsim_pending(prs_rig_sim(r)));
  prs_log_free(lg);
  prs_profile_free(p);
  prs_rig_close(r);
}

/* Home: the drives' homing zero is the model's home pose. After homing
 * (method 37, the default) every slider reads s_home within one encoder
 * count, and a profile built at the model's home runs without a move_to. */
static void test_home(void) {
  prs_rig_cfg c;
  prs_rig_cfg_default(&c);
  prs_rig *r = open_rig(&c);
  if (!r) return;
  prs_error e;
  prs_402_homing h;
  prs_402_homing_default(&h);
  CHECK(h.method == 37, "default method 37, got %d", h.method);
  CHECK(prs_rig_home(r, &h, &e) == PRS_OK, "home: %s", e.msg);
  double count = 2 * M_PI / c.units[0].counts_per_rev / prs_rig_iR(&c); /* m of slider per increment */
  prs_rig_axis_status st[3];
  CHECK(prs_rig_status(r, st, &e) == PRS_OK, "status: %s", e.msg);
  for (int ax = 0; ax < 3; ax++)
    CHECK(fabs(st[ax].s - M.s_home) <= count, "axis %d at s = %.6f mm, home %.6f mm", ax + 1, st[ax].s * 1e3, M.s_home * 1e3);
  prs_pose q;
  CHECK(prs_rig_pose(r, &q, &e) == PRS_OK, "pose: %s", e.msg);
  CHECK(fabs(q.pz - M.pz_home) < 2 * count && fabs(q.psi) < 1e-4 && fabs(q.theta) < 1e-4, "pose at home: pz %.6f mm (home %.6f), psi %g, theta %g",
        q.pz * 1e3, M.pz_home * 1e3, q.psi, q.theta);
  CHECK(prs_rig_enable(r, &e) == PRS_OK, "enable: %s", e.msg);
  prs_profile *p = fig8(1.0);
  prs_log *lg = NULL;
  CHECK(prs_rig_run(r, p, NULL, NULL, &lg, &e) == PRS_OK, "a profile at the model's home runs after homing: %s", e.msg);
  prs_log_free(lg);
  prs_profile_free(p);
  prs_rig_close(r);
}

/* A CAN error keeps its code through the rig and is told once, with the
 * axis: "axis 1 (node 1) does not answer: SDO read 0x1008:00: ..." */
static void test_error_code(void) {
  prs_rig_cfg c;
  prs_rig_cfg_default(&c);
  c.sdo_timeout = 0.05;
  prs_rig *r = open_rig(&c);
  if (!r) return;
  prs_error e;
  CHECK(prs_rig_inject_at(r, 0, 1, PRS_DSIM_NO_SDO, 0, &e) == PRS_OK, "inject: %s", e.msg);
  CHECK(prs_rig_enable(r, &e) == PRS_ETIMEOUT, "a silent SDO server is a timeout, got %s: %s", prs_status_name(e.code), e.msg);
  CHECK(strncmp(e.msg, "axis 1 (node 1) does not answer: SDO read 0x1008:00", 51) == 0, "message: %s", e.msg);
  CHECK(!strstr(e.msg, "node 1: ") && !strstr(e.msg, "rig"), "no stutter, no self-prefix: %s", e.msg);
  prs_rig_close(r);
}

int main(void) {
  prs_params pp;
  prs_params_default(&pp);
  prs_model_init(&M, &pp, NULL);
  RUN(test_busload_refused);
  RUN(test_run_fig8);
  RUN(test_refused);
  RUN(test_stop_emcy);
  RUN(test_stop_heartbeat);
  RUN(test_stop_following);
  RUN(test_stop_silent);
  RUN(test_interrupt);
  RUN(test_two_injections);
  RUN(test_home);
  RUN(test_error_code);
  return CHECK_DONE();
}
