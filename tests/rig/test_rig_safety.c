/* test_rig_safety.c — what only C can see of issue 11 on the virtual bus:
 * the host's heartbeat on the wire (counted by a tap endpoint of the same
 * bus, not by the rig), foreign traffic (a second SYNC producer, a stray
 * RPDO, NMT stop all from another sender) stopping the run with kind
 * foreign_master and the drives confirmed stopped (the simulator's own
 * CiA 402 state), and an EMCY from a node the rig does not drive reported.
 *
 * The tap sends only while the loop idles in lockstep (no setpoint: the
 * loop does not touch the bus), so the single-threaded virtual bus is never
 * used by two threads at once. */
#include "../check.h"
#include "prs_rig.h"

#include <string.h>

static prs_model M;

static prs_profile *sine(double dur) {
  double amp[3] = {1e-3, 0, 0}, off[3] = {M.pz_home, 0, 0}, ph[3] = {0, 0, 0}, f[3] = {0.5, 0, 0};
  prs_error e;
  prs_profile *p = prs_profile_sine(PRS_WORKSPACE, amp, off, ph, f, dur, &e);
  CHECK(p != NULL, "profile: %s", e.msg);
  return p;
}

static prs_can_transport *tap(prs_rig *r, uint32_t only) {
  prs_can_err ce;
  prs_vbus *b = prs_vbus_of(prs_co_transport(prs_rig_master(r)));
  CHECK(b != NULL, "virtual bus");
  prs_can_transport *t = prs_vbus_endpoint(b, &ce);
  CHECK(t != NULL, "tap: %s", ce.msg);
  if (only) t->ops->set_filter(t, &only, 1, NULL);
  return t;
}

static prs_rig *enabled_rig(void) {
  prs_rig_cfg c;
  prs_rig_cfg_default(&c);
  prs_error e;
  prs_rig *r = prs_rig_open(&c, &M, &e);
  CHECK(r != NULL, "open: %s", e.msg);
  CHECK(r && prs_rig_enable(r, &e) == PRS_OK, "enable: %s", e.msg);
  return r;
}

/* the host heartbeat: one 0x77F frame (state operational) every 20 ms of
 * bus time, during a run and during enable's SDO work alike */
static void test_host_heartbeat(void) {
  prs_rig *r = enabled_rig();
  if (!r) return;
  prs_can_transport *t = tap(r, 0x700 + 127);
  prs_can_frame f;
  double t0 = prs_can_now(t);
  prs_profile *p = sine(1.0);
  prs_log *lg = NULL;
  prs_error e;
  CHECK(prs_rig_run(r, p, NULL, NULL, &lg, &e) == PRS_OK, "run: %s", e.msg);
  double t1 = prs_can_now(t);
  int n = 0, bad = 0;
  while (prs_can_recv(t, &f, NULL) > 0) {
    if (f.id != 0x77F) continue;
    n++;
    if (f.len != 1 || f.data[0] != 0x05) bad++;
  }
  int want = (int)((t1 - t0) / 0.020);
  CHECK(n >= want - 2 && n <= want + 2, "%d host heartbeats in %.3f s of bus time, want %d (20 ms)", n, t1 - t0, want);
  CHECK(bad == 0, "%d heartbeats not 'operational'", bad);
  prs_log_free(lg);
  prs_profile_free(p);
  prs_can_close(t);
  prs_rig_close(r);
}

/* a frame only this master sends, from another sender, stops the run */
static void foreign(const char *what, prs_can_frame f) {
  prs_rig *r = enabled_rig();
  if (!r) return;
  prs_can_transport *t = tap(r, 0x7FF);
  prs_can_send(t, &f, NULL);
  prs_profile *p = sine(1.0);
  prs_log *lg = NULL;
  prs_error e;
  prs_status rc = prs_rig_run(r, p, NULL, NULL, &lg, &e);
  CHECK(rc != PRS_OK, "%s: the run must stop", what);
  CHECK(prs_rig_stop_kind_get(r) == PRS_RIG_STOP_FOREIGN_MASTER, "%s: kind %s, message %s", what,
        prs_rig_stop_kind_name(prs_rig_stop_kind_get(r)), prs_rig_stop_message(r));
  CHECK(strstr(prs_rig_stop_message(r), "quick stop confirmed on all axes") != NULL, "%s: %s", what,
        prs_rig_stop_message(r));
  CHECK(lg && prs_log_rows(lg) < 10, "%s: stopped at once (%zu rows)", what, lg ? prs_log_rows(lg) : 0);
  for (int ax = 0; ax < 3; ax++) {
    prs_dsim_axis a;
    prs_dsim_axis_get(prs_rig_sim(r), ax, &a);
    CHECK(a.state != PRS_402_OPERATION_ENABLED, "%s: axis %d still operation enabled in the simulator", what, ax + 1);
  }
  prs_log_free(lg);
  prs_profile_free(p);
  prs_can_close(t);
  prs_rig_close(r);
}

static void test_unknown_node(void) {
  prs_rig *r = enabled_rig();
  if (!r) return;
  prs_can_transport *t = tap(r, 0x7FF);
  prs_can_frame f = {.id = 0x080 + 9, .len = 8, .data = {0x10, 0x23, 0x01}}; /* EMCY 0x2310 from node 9 */
  prs_can_send(t, &f, NULL);
  prs_profile *p = sine(0.2);
  prs_log *lg = NULL;
  prs_error e;
  CHECK(prs_rig_run(r, p, NULL, NULL, &lg, &e) == PRS_OK, "an unknown node's EMCY is no stop: %s", e.msg);
  int nodes[8];
  int n = prs_rig_unknown_nodes(r, nodes, 8);
  CHECK(n == 1 && nodes[0] == 9, "node 9 reported (%d nodes)", n);
  prs_log_free(lg);
  prs_profile_free(p);
  prs_can_close(t);
  prs_rig_close(r);
}

int main(void) {
  prs_params pp;
  prs_params_default(&pp);
  prs_model_init(&M, &pp, NULL);
  test_host_heartbeat();
  foreign("a second SYNC producer", (prs_can_frame){.id = 0x080, .len = 0});
  foreign("a stray RPDO for node 1", (prs_can_frame){.id = 0x201, .len = 6, .data = {0x0F, 0, 0x10, 0x27, 0, 0}});
  foreign("NMT stop all from another sender", (prs_can_frame){.id = 0x000, .len = 2, .data = {0x02, 0x00}});
  test_unknown_node();
  return CHECK_DONE();
}
