/* test_sim_exact.c — the exact mode's results do not move when the code
 * gets faster (issue 14 item 4: "identical to rounding").
 *
 *  - the logged encoder pose (pz_enc ... phi_enc) of a Fig. 8 run is the
 *    direct kinematics of the logged encoder sliders s_enc at every row, to
 *    1e-13 m / rad: the log's shortcut for it (prs_fk_near, a chord
 *    iteration on the true state's Jacobians) may not drift from prs_fk;
 *  - every column of Fig. 8's exact log agrees with the log of commit
 *    6ff2805 (before the speed work of issue 14 item 4's second pass),
 *    every 40th row of it kept in fixtures/fig8_exact_6ff2805.csv, to
 *    1e-12 of the column's largest magnitude, or 1e-14 of its unit for a
 *    column that is zero up to rounding (psi, theta, px, py, phi of Fig. 8's
 *    pure pz motion are ~5e-16 of noise, different for each solver path).
 * The reference is the physics of today: a change that moves the model on
 * purpose (a bug fixed in the plant) writes a new one with
 *   test_sim_exact --write tests/sim/fixtures/fig8_exact_<commit>.csv
 * and says so in its commit. */
#include "check.h"
#include "prs_sim.h"
#include "sim_fixture.h"

#include <stdlib.h>
#include <string.h>

#ifndef FIXTURE_DIR
#define FIXTURE_DIR "."
#endif
#define EVERY 40 /* rows of the reference: t = 0, 20 ms, ..., 4 s */

static prs_controller_params C;

static prs_log *fig8_exact(void) {
  prs_error e;
  prs_profile *p = sim_pz_sine(2e-3, 0.5, 4, &e);
  CHECK(p, "profile: %s", e.msg);
  prs_sim_opts o;
  prs_sim_opts_default(&o);
  prs_log *lg = NULL;
  CHECK(p && prs_sim_run(&M, A, &C, p, &o, &lg, NULL, 0, NULL, &e) == PRS_OK, "%s", e.msg);
  prs_profile_free(p);
  return lg;
}

static const double *col(const prs_log *l, const char *n) {
  int c = prs_log_find(l, n);
  CHECK(c >= 0, "column %s", n);
  return c >= 0 ? prs_log_col(l, c) : NULL;
}

static void test_encoder_pose(void) {
  prs_log *lg = fig8_exact();
  if (!lg) return;
  static const char *const se[3] = {"s_enc_1", "s_enc_2", "s_enc_3"};
  static const char *const pe[6] = {"pz_enc", "psi_enc", "theta_enc", "px_enc", "py_enc", "phi_enc"};
  static const char *const pt[6] = {"pz", "psi", "theta", "px", "py", "phi"};
  const double *s[3], *q[6], *qt[6];
  for (int i = 0; i < 3; i++) s[i] = col(lg, se[i]);
  for (int j = 0; j < 6; j++) q[j] = col(lg, pe[j]), qt[j] = col(lg, pt[j]);
  size_t n = prs_log_rows(lg), bad = 0;
  double worst[6] = {0};
  for (size_t k = 0; k < n; k++) {
    double sk[3] = {s[0][k], s[1][k], s[2][k]};
    prs_pose g = {qt[3][k], qt[4][k], qt[0][k], qt[1][k], qt[2][k], qt[5][k]}, r;
    prs_error e;
    if (prs_fk(&M, sk, &g, &r, NULL, &e)) {
      bad++;
      continue;
    }
    double v[6] = {r.pz, r.psi, r.theta, r.px, r.py, r.phi};
    for (int j = 0; j < 6; j++) worst[j] = fmax(worst[j], fabs(v[j] - q[j][k]));
  }
  CHECK(n == 8001 && bad == 0, "%zu rows, %zu without a direct kinematics", n, bad);
  for (int j = 0; j < 6; j++)
    CHECK(worst[j] <= 1e-13, "%s: the logged encoder pose is %.3g from prs_fk of s_enc", pe[j], worst[j]);
  printf("encoder pose vs prs_fk(s_enc), max over %zu rows: pz %.2g m, psi %.2g, theta %.2g, px %.2g, py %.2g, "
         "phi %.2g\n", n, worst[0], worst[1], worst[2], worst[3], worst[4], worst[5]);
  prs_log_free(lg);
}

static void test_reference(void) {
  prs_error e;
  prs_log *ref = prs_log_load_csv(FIXTURE_DIR "/fig8_exact_6ff2805.csv", &e);
  CHECK(ref, "reference: %s", ref ? "" : e.msg);
  prs_log *lg = fig8_exact();
  if (!ref || !lg) return;
  size_t nr = prs_log_rows(ref);
  CHECK(prs_log_cols(ref) == prs_log_cols(lg) && nr == (prs_log_rows(lg) - 1) / EVERY + 1,
        "reference %d x %zu, log %d x %zu", prs_log_cols(ref), nr, prs_log_cols(lg), prs_log_rows(lg));
  double worst_rel = 0;
  const char *worst_col = "";
  int same = 0;
  for (int c = 0; c < prs_log_cols(ref); c++) {
    const char *name = prs_log_name(ref, c);
    int cl = prs_log_find(lg, name);
    CHECK(cl >= 0, "column %s", name);
    if (cl < 0) continue;
    const double *a = prs_log_col(ref, c), *b = prs_log_col(lg, cl);
    double scale = 0, d = 0;
    for (size_t k = 0; k < nr; k++) scale = fmax(scale, fabs(a[k]));
    for (size_t k = 0; k < nr && k * EVERY < prs_log_rows(lg); k++) d = fmax(d, fabs(a[k] - b[k * EVERY]));
    double tol = fmax(1e-12 * scale, 1e-14);
    CHECK(d <= tol, "%s differs from the reference by %.3g (largest magnitude %.3g, tolerance %.3g)", name, d, scale,
          tol);
    if (d / tol > worst_rel) worst_rel = d / tol, worst_col = name;
    same += d == 0;
  }
  printf("exact log vs 6ff2805: %d of %d columns the same to the bit; worst %s at %.2g of its tolerance\n", same,
         prs_log_cols(ref), worst_col, worst_rel);
  prs_log_free(lg);
  prs_log_free(ref);
}

/* --write path: the reference from this build (every EVERY-th row) */
static int write_reference(const char *path) {
  prs_log *lg = fig8_exact(), *out = prs_log_new();
  if (!lg || !out) return 1;
  int nc = prs_log_cols(lg);
  for (int c = 0; c < nc; c++) prs_log_add_column(out, prs_log_name(lg, c), prs_log_unit(lg, c));
  double *row = malloc(sizeof(double) * (size_t)nc);
  for (size_t k = 0; k < prs_log_rows(lg); k += EVERY) {
    for (int c = 0; c < nc; c++) row[c] = prs_log_col(lg, c)[k];
    prs_log_append(out, row);
  }
  free(row);
  prs_error e;
  int rc = prs_log_save_csv(out, path, &e);
  if (rc) fprintf(stderr, "%s\n", e.msg);
  prs_log_free(out);
  prs_log_free(lg);
  return rc != 0;
}

int main(int argc, char **argv) {
  sim_fixture_init();
  prs_controller_params_default(&C);
  if (argc == 3 && !strcmp(argv[1], "--write")) return write_reference(argv[2]);
  RUN(test_encoder_pose);
  RUN(test_reference);
  return CHECK_DONE();
}
