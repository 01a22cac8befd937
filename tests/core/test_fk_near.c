/* test_fk_near.c — prs_fk_near, the direct kinematics near a computed
 * state (issue 14 item 4), against prs_fk: the same pose to 1e-13 m / rad
 * for sliders a belt's stretch (up to 0.2 mm) from a state, with and
 * without a guess, on Table 1's geometry (the chord iteration) and an
 * as-built one (prs_fk from the first-order guess); prs_fk's answers
 * without a valid state, for a slider that is not finite, and 2 mm away
 * (where the chord stops contracting and prs_fk finishes). */
#include "../check.h"
#include "fixtures.h"

#include <string.h>

static void fk_near_on(const prs_model *m, const char *what) {
  double worst = 0;
  int fails = 0;
  for (int k = 0; k < 2000; k++) {
    double s[3], sd[3] = {urand(-0.05, 0.05), urand(-0.05, 0.05), urand(-0.05, 0.05)}, se[3];
    random_s(m, s);
    prs_state st = {0};
    prs_error e;
    if (prs_state_update_parts(m, &st, s, sd, NULL, PRS_STATE_DYNAMICS, &e)) {
      fails++;
      continue;
    }
    double far = k % 4 ? 2e-5 : 2e-4; /* a belt's stretch; a tenth of it mostly */
    for (int i = 0; i < 3; i++) se[i] = s[i] + urand(-far, far);
    prs_pose a, b, g = st.pose;
    g.pz += urand(-1e-6, 1e-6);
    if (prs_fk(m, se, &st.pose, &b, NULL, &e) || prs_fk_near(m, &st, se, NULL, &a, NULL, &e) ||
        prs_fk_near(m, &st, se, &g, &g, NULL, &e)) {
      fails++;
      continue;
    }
    double d[6] = {a.pz - b.pz, a.psi - b.psi, a.theta - b.theta, a.px - b.px, a.py - b.py, a.phi - b.phi};
    double dg[3] = {g.pz - b.pz, g.psi - b.psi, g.theta - b.theta};
    for (int j = 0; j < 6; j++) worst = fmax(worst, fabs(d[j]));
    for (int j = 0; j < 3; j++) worst = fmax(worst, fabs(dg[j]));
  }
  CHECK(fails == 0 && worst <= 1e-13, "%s: %d failures, prs_fk_near is %.3g from prs_fk", what, fails, worst);
  printf("  prs_fk_near vs prs_fk (%s): %.2g at worst\n", what, worst);
}

static void test_fk_near(void) {
  prs_model m = default_model(), g = perturbed_model();
  fk_near_on(&m, "Table 1");
  fk_near_on(&g, "as built");
  /* not finite, not valid: prs_fk's answers */
  prs_state st = {0};
  double s[3], bad[3];
  random_s(&m, s);
  memcpy(bad, s, sizeof bad);
  bad[1] = NAN;
  prs_pose q;
  prs_error e;
  CHECK(prs_fk_near(&m, &st, s, NULL, &q, NULL, &e) == PRS_OK, "no state: prs_fk from home: %s", e.msg);
  CHECK(!prs_state_update(&m, &st, s, NULL, NULL, &e), "%s", e.msg);
  CHECK(prs_fk_near(&m, &st, bad, NULL, &q, NULL, &e) == PRS_EINVAL && strstr(e.msg, "s[2]"), "NaN slider: %s", e.msg);
  /* far away, from a poor start: the chord stops contracting, prs_fk finishes */
  double far[3] = {s[0] + 2e-3, s[1] - 1e-3, s[2]};
  prs_pose b;
  int it = 0;
  CHECK(prs_fk(&m, far, NULL, &b, NULL, &e) == PRS_OK && prs_fk_near(&m, &st, far, NULL, &q, &it, &e) == PRS_OK &&
            fabs(q.pz - b.pz) < 1e-13 && fabs(q.psi - b.psi) < 1e-13 && fabs(q.theta - b.theta) < 1e-13,
        "2 mm away: %s", e.msg);
}

int main(void) {
  RUN(test_fk_near);
  return CHECK_DONE();
}
