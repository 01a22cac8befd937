/* test_rig_nmt.c — the rig's "nmt" stop on the virtual bus, judged from the
 * drives' side: a drive taken out of NMT operational during a run (an NMT
 * stop of node 2, a reset of node 2: its boot-up) stops the run with kind
 * nmt and names that node; afterwards the simulator itself says no axis is
 * still operation enabled, node 2 is in the NMT state it was sent to, and
 * nothing moves any more.
 *
 * The NMT command goes out through the rig's own master before the run
 * (the loop idles in lockstep and does not touch the bus; the frame is
 * delivered once the run starts stepping the bus), so it is not a foreign
 * master's frame: only the drive's reaction is under test. */
#include "../check.h"
#include "prs_rig.h"

#include <math.h>
#include <string.h>

static prs_model M;

static void nmt_stop(const char *what, uint8_t cmd, int want_nmt) {
  prs_rig_cfg c;
  prs_rig_cfg_default(&c);
  /* a stopped node sends no TPDO either: with the default max_missed (3
   * cycles) the missed TPDOs stop the run before the drive's next heartbeat
   * says why; 60 cycles (0.3 s) leave room for its heartbeat (0.1 s) */
  c.max_missed = 60;
  prs_error e;
  prs_rig *r = prs_rig_open(&c, &M, &e);
  CHECK(r != NULL, "open: %s", e.msg);
  if (!r) return;
  CHECK(prs_rig_enable(r, &e) == PRS_OK, "%s: enable: %s", what, e.msg);
  double amp[3] = {1e-3, 0, 0}, off[3] = {M.pz_home, 0, 0}, ph[3] = {0, 0, 0}, f[3] = {0.5, 0, 0};
  prs_profile *p = prs_profile_sine(PRS_WORKSPACE, amp, off, ph, f, 1.0, &e);
  CHECK(p != NULL, "profile: %s", e.msg);
  prs_can_err ce;
  CHECK(prs_co_nmt(prs_rig_master(r), 2, cmd, &ce) == 0, "%s: NMT: %s", what, ce.msg);
  prs_log *lg = NULL;
  prs_status rc = prs_rig_run(r, p, NULL, NULL, &lg, &e);
  CHECK(rc != PRS_OK, "%s: the run must stop", what);
  CHECK(prs_rig_stop_kind_get(r) == PRS_RIG_STOP_NMT, "%s: kind %s, message %s", what, prs_rig_stop_kind_name(prs_rig_stop_kind_get(r)),
        prs_rig_stop_message(r));
  CHECK(strstr(prs_rig_stop_message(r), "node 2 (axis 2)") && !strstr(prs_rig_stop_message(r), "node 1 (axis 1)"),
        "%s: names node 2 only: %s", what, prs_rig_stop_message(r));
  /* 200 rows = 1 s at 5 ms; the drive's heartbeat says it at once */
  CHECK(lg && prs_log_rows(lg) < 100, "%s: stopped soon (%zu rows)", what, lg ? prs_log_rows(lg) : 0);
  /* right after the stop, before the rig does anything more */
  for (int ax = 0; ax < 3; ax++) {
    prs_dsim_axis a;
    CHECK(prs_dsim_axis_get(prs_rig_sim(r), ax, &a) == 0, "axis %d", ax + 1);
    CHECK(a.state != PRS_402_OPERATION_ENABLED, "%s: axis %d still operation enabled in the simulator", what, ax + 1);
    if (ax == 1)
      CHECK(want_nmt < 0 ? a.nmt != PRS_NMT_S_OPERATIONAL : a.nmt == want_nmt, "%s: node 2 in NMT state %s in the simulator, want %s",
            what, prs_nmt_state_name(a.nmt), want_nmt < 0 ? "not operational" : prs_nmt_state_name(want_nmt));
    else
      CHECK(a.nmt == PRS_NMT_S_OPERATIONAL, "%s: node %d in NMT state %s", what, ax + 1, prs_nmt_state_name(a.nmt));
  }
  /* the rig settles (status joins the loop) and the bus runs on for 0.5 s:
   * the quick-stop ramps are over. What still moves is the creep of a
   * disabled axis under gravity (node 2 after its reset: the simulator
   * models no brake), far below the run's 3 mm/s */
  prs_rig_axis_status st[3];
  prs_rig_status(r, st, &e);
  prs_co_sleep(prs_rig_master(r), 0.5, &ce);
  for (int ax = 0; ax < 3; ax++) {
    prs_dsim_axis a;
    prs_dsim_axis_get(prs_rig_sim(r), ax, &a);
    CHECK(a.state != PRS_402_OPERATION_ENABLED, "%s: axis %d operation enabled after the rig settled", what, ax + 1);
    CHECK(fabs(a.sd) < 1e-4, "%s: axis %d still moving: slider %.3g m/s, motor %.3g rad/s", what, ax + 1, a.sd, a.w1);
    if (ax == 1) CHECK(a.nmt != PRS_NMT_S_OPERATIONAL, "%s: node 2 operational again", what);
  }
  prs_log_free(lg);
  prs_profile_free(p);
  prs_rig_close(r);
}

int main(void) {
  prs_params pp;
  prs_params_default(&pp);
  prs_model_init(&M, &pp, NULL);
  /* stopped: no RPDO, no SDO reach it; its own 0x6007 reaction stops it,
   * and the rig's stop takes it to pre-operational to confirm by SDO */
  nmt_stop("NMT stop of node 2", PRS_NMT_STOP, -1);
  /* reset: boot-up, then pre-operational with its defaults, disabled */
  nmt_stop("NMT reset of node 2", PRS_NMT_RESET, PRS_NMT_S_PREOP);
  return CHECK_DONE();
}
