/* test_rig_retreat.c — a machine that stands outside a flexure limit may
 * move back, and only back (src/rig/rig_run.c, is_retreat).
 *
 * The virtual rig is moved to a tilted pose A; then its bending limit is
 * lowered below A's bending (white box: the limit a user tightened, or a
 * pose that settled past it), so every profile starts outside. Judged by
 * the model's own check of the poses, not by the rule's code:
 *   - a move further out is refused and nothing moves;
 *   - a move back home runs, ends at home and says so in the log;
 *   - a profile that comes back inside and then goes out again is refused;
 *   - with the limit restored, the same move home is an ordinary run. */
#include "../check.h"
#include "prs_check.h"
#include "rig_internal.h"

#include <math.h>
#include <string.h>

static prs_model M;

/* the largest spherical bending of the pose (pz, psi, theta) */
static double bending(const double q[3]) {
  double s[3];
  prs_error e;
  prs_state st;
  memset(&st, 0, sizeof st);
  CHECK(prs_ik(&M, q[0], q[1], q[2], s, &e) == PRS_OK, "ik: %s", e.msg);
  CHECK(prs_state_update(&M, &st, s, NULL, NULL, &e) == PRS_OK, "state: %s", e.msg);
  double b = 0;
  for (int i = 0; i < 3; i++) b = fmax(b, fmax(fabs(st.beta[i][0]), fabs(st.beta[i][1])));
  return b;
}

/* where the machine stands (its measured pose) */
static void stands(prs_rig *r, double q[3]) {
  prs_rig_sample now;
  CHECK(rig_snapshot(r, &now), "a measurement");
  prs_pose p;
  prs_error e;
  double s[3];
  for (int i = 0; i < 3; i++) s[i] = now.motor[i] / r->iR; /* the encoders (drive 0 = home's sliders) */
  CHECK(prs_fk(&M, s, NULL, &p, NULL, &e) == PRS_OK, "fk: %s", e.msg);
  q[0] = p.pz, q[1] = p.psi, q[2] = p.theta;
}

int main(void) {
  prs_params pp;
  prs_params_default(&pp);
  prs_error e;
  CHECK(prs_model_init(&M, &pp, &e) == PRS_OK, "model: %s", e.msg);
  prs_rig_cfg c;
  prs_rig_cfg_default(&c);
  prs_rig *r = prs_rig_open(&c, &M, &e);
  CHECK(r != NULL, "open: %s", e.msg);
  if (!r) return CHECK_DONE();
  CHECK(prs_rig_enable(r, &e) == PRS_OK, "enable: %s", e.msg);
  const double deg = M_PI / 180, home[3] = {M.pz_home, 0, 0};
  double A[3] = {M.pz_home + 1e-3, 1.5 * deg, 0}, out[3] = {M.pz_home + 1e-3, 2.0 * deg, 0};
  prs_log *lg = NULL;
  CHECK(prs_rig_move_to(r, A, 1.0, NULL, NULL, &lg, &e) == PRS_OK, "move to A: %s", e.msg);
  prs_log_free(lg);
  const double bA = bending(A), saved = r->cfg.limits.beta_bend_max;
  CHECK(bA > 0.2 * deg && bA < saved, "A bends %.4f deg, inside the default %.4f deg", bA / deg, saved / deg);
  r->cfg.limits.beta_bend_max = 0.9 * bA; /* now A stands 10 % outside */
  double q0[3], q1[3];
  stands(r, q0);

  /* further out: refused, nothing moved */
  lg = NULL;
  prs_status rc = prs_rig_move_to(r, out, 1.0, NULL, NULL, &lg, &e);
  CHECK(rc == PRS_EINVAL && strstr(e.msg, "refused, nothing moved") && strstr(e.msg, "bending"),
        "a move further out is refused: %d %s", rc, e.msg);
  prs_log_free(lg);
  stands(r, q1);
  CHECK(fabs(q1[1] - q0[1]) < 1e-6, "nothing moved (psi %.6f -> %.6f deg)", q0[1] / deg, q1[1] / deg);

  /* out of the band and back beyond where it started: refused */
  double amp[3] = {0, 0.3 * deg, 0}, ph[3] = {0, M_PI, 0}, f[3] = {0, 0.5, 0};
  prs_profile *p = prs_profile_sine(PRS_WORKSPACE, amp, A, ph, f, 2.0, &e);
  CHECK(p != NULL, "sine: %s", e.msg);
  lg = NULL;
  rc = prs_rig_run(r, p, NULL, NULL, &lg, &e);
  CHECK(rc == PRS_EINVAL && strstr(e.msg, "refused, nothing moved"), "back in, then out again: refused: %d %s", rc,
        e.msg);
  prs_log_free(lg);
  prs_profile_free(p);

  /* back home: allowed, and the log says it started outside */
  lg = NULL;
  rc = prs_rig_move_to(r, home, 1.5, NULL, NULL, &lg, &e);
  CHECK(rc == PRS_OK, "the move back home runs: %s", rc ? e.msg : "");
  const char *why = lg ? prs_log_get_meta(lg, "rig.retreat") : NULL;
  CHECK(why && strstr(why, "bending"), "the log says it started outside a limit: %s", why ? why : "(none)");
  prs_log_free(lg);
  stands(r, q1);
  CHECK(fabs(q1[0] - home[0]) < 20e-6 && fabs(q1[1]) < 0.01 * deg, "at home: pz %.4f mm, psi %.4f deg", q1[0] * 1e3,
        q1[1] / deg);

  /* inside the limits, a run is an ordinary one (no retreat noted) */
  r->cfg.limits.beta_bend_max = saved;
  lg = NULL;
  CHECK(prs_rig_move_to(r, A, 1.0, NULL, NULL, &lg, &e) == PRS_OK, "move to A again: %s", e.msg);
  CHECK(lg && !prs_log_get_meta(lg, "rig.retreat"), "an ordinary run notes no retreat");
  prs_log_free(lg);
  prs_rig_close(r);
  return CHECK_DONE();
}
