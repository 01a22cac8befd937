/* test_calfile.c — the calibration file: what is written is read back bit
 * for bit where it matters (a geometry through save and apply predicts the
 * same poses), the reserved sections survive a round trip, and the strict
 * parser refuses what it must, naming the line. */
#include "../check.h"
#include "../core/fixtures.h"
#include "prs_calfile.h"

#include <string.h>
#include <unistd.h>

static char path[256];

static prs_status parse(const char *text, prs_error *e) {
  prs_calfile *cf = prs_calfile_new();
  prs_status rc = prs_calfile_parse(cf, text, strlen(text), "t.cal", e);
  double th[PRS_KC_NPAR] = {0};
  if (!rc) rc = prs_calfile_kinematic(cf, th, NULL, NULL, e);
  prs_calfile_free(cf);
  return rc;
}

static void test_roundtrip_apply(void) {
  prs_model t = perturbed_model();
  double th[PRS_KC_NPAR], sd[PRS_KC_NPAR];
  prs_kcal_from_geometry(&t.p, &t.g, th);
  for (int k = 0; k < PRS_KC_NPAR; k++) sd[k] = 1e-6 * (k + 1);
  th[PRS_KC_OFFSET + 1] = 0.2e-3; /* folded into A2 by apply */
  prs_calfile *cf = prs_calfile_new();
  prs_error e;
  CHECK(prs_calfile_set_kinematic(cf, th, sd, NULL, &e) == PRS_OK, "%s", e.msg);
  CHECK(prs_calfile_set(cf, PRS_CAL_KINEMATIC, "data", "cmm 2026-12-15.csv", &e) == PRS_OK, "%s", e.msg);
  CHECK(prs_calfile_set(cf, PRS_CAL_DRIVE, "node1.counts_per_turn", "4096", &e) == PRS_OK, "%s", e.msg);
  CHECK(prs_calfile_set(cf, PRS_CAL_DYNAMIC, "kt", "1.5e3 +- 20", &e) == PRS_OK, "%s", e.msg);
  CHECK(prs_calfile_write(cf, path, &e) == PRS_OK, "%s", e.msg);
  prs_calfile_free(cf);
  CHECK(prs_calfile_read(path, &cf, &e) == PRS_OK, "%s", e.msg);
  CHECK(cf && !strcmp(prs_calfile_get(cf, PRS_CAL_DRIVE, "node1.counts_per_turn"), "4096"), "[drive] kept");
  CHECK(cf && !strcmp(prs_calfile_get(cf, PRS_CAL_DYNAMIC, "kt"), "1.5e3 +- 20"), "[dynamic] kept verbatim");
  CHECK(cf && !strcmp(prs_calfile_get(cf, PRS_CAL_KINEMATIC, "data"), "cmm 2026-12-15.csv"), "data set name");
  double back[PRS_KC_NPAR] = {0}, bsd[PRS_KC_NPAR] = {0};
  unsigned char given[PRS_KC_NPAR];
  CHECK(cf && prs_calfile_kinematic(cf, back, bsd, given, &e) == PRS_OK, "%s", e.msg);
  double worst = 0;
  for (int k = 0; k < PRS_KC_WORLD; k++) worst = fmax(worst, fabs(back[k] - th[k]));
  CHECK(worst < 1e-9, "values to the 9 decimals written: %.3g", worst);
  CHECK(given[7] && !given[PRS_KC_WORLD] && fabs(bsd[7] - 8e-6) < 1e-8, "L1 given with its std %.3g", bsd[7]);
  prs_calfile_free(cf);
  /* apply: the same machine (offset folded) predicts the same poses */
  prs_geometry g;
  CHECK(prs_calfile_apply(path, &t.p, &g, &e) == PRS_OK, "%s", e.msg);
  prs_model a;
  CHECK(prs_model_init_geometry(&a, &t.p, &g, &e) == PRS_OK, "%s", e.msg);
  prs_model m = default_model();
  double s[3], y[1][6];
  random_s(&t, s);
  CHECK(prs_kcal_predict(&m, th, 1, (const double(*)[3])&s, y, &e) == PRS_OK, "%s", e.msg);
  prs_pose q;
  CHECK(prs_fk(&a, s, NULL, &q, NULL, &e) == PRS_OK, "%s", e.msg);
  CHECK(fabs(q.pz - y[0][2]) < 1e-8 && fabs(q.psi - y[0][3]) < 1e-7, "applied file: pz %.3g um off", (q.pz - y[0][2]) * 1e6);
}

static void test_strict(void) {
  prs_error e;
  CHECK(parse("# c\n[kinematic]\nL1 = 0.1093 +- 1e-6  # ok\n\n[drive]\nanything.goes = x y z\n", &e) == PRS_OK, "%s", e.msg);
  CHECK(parse("[kinematic]\nL4 = 0.1\n", &e) == PRS_EINVAL && strstr(e.msg, "line 2") && strstr(e.msg, "'L4'"), "%s", e.msg);
  CHECK(parse("[kinematic]\nL1 = 0.1\nL1 = 0.2\n", &e) == PRS_EINVAL && strstr(e.msg, "t.cal:3") && strstr(e.msg, "line 2"),
        "%s", e.msg);
  CHECK(parse("L1 = 0.1\n", &e) == PRS_EINVAL && strstr(e.msg, "t.cal:1: a key before"), "%s", e.msg);
  CHECK(parse("[kinemaitc]\n", &e) == PRS_EINVAL && strstr(e.msg, "unknown section"), "%s", e.msg);
  CHECK(parse("[kinematic]\nL1 = os.execute('rm -rf /')\n", &e) == PRS_EINVAL && strstr(e.msg, "not a finite number"),
        "%s", e.msg);
  CHECK(parse("[kinematic]\nL1 = 0.1 mm\n", &e) == PRS_EINVAL && strstr(e.msg, "unexpected 'mm'"), "%s", e.msg);
  CHECK(parse("[kinematic]\nL1 = nan\n", &e) == PRS_EINVAL, "NaN refused");
  CHECK(parse("[kinematic]\nscale1 = 0\n", &e) == PRS_EINVAL, "scale 0 refused");
  CHECK(parse("[kinematic]\njunk\n", &e) == PRS_EINVAL && strstr(e.msg, "t.cal:2: expected"), "%s", e.msg);
  CHECK(parse("[kinematic]\nnull.x = a\n", &e) == PRS_EINVAL, "null.<n> needs a number");
  char big[2000];
  memset(big, 'a', sizeof big);
  memcpy(big, "[drive]\nk = ", 12);
  big[sizeof big - 1] = 0;
  CHECK(parse(big, &e) == PRS_ELIMIT && strstr(e.msg, "t.cal:2: line longer"), "%s", e.msg);
  CHECK(parse("[drive]\nk = a\001b\n", &e) == PRS_EINVAL && strstr(e.msg, "control byte"), "%s", e.msg);
  /* a NUL and an oversized file, from disk */
  FILE *f = fopen(path, "wb");
  fwrite("[drive]\nk = a\0b\n", 1, 16, f);
  fclose(f);
  prs_calfile *cf;
  CHECK(prs_calfile_read(path, &cf, &e) == PRS_EINVAL && strstr(e.msg, "NUL"), "%s", e.msg);
  f = fopen(path, "wb");
  for (int i = 0; i < PRS_CALFILE_SIZE / 10 + 10; i++) fputs("# padding\n", f);
  fclose(f);
  CHECK(prs_calfile_read(path, &cf, &e) == PRS_ELIMIT, "oversized refused: %s", e.msg);
  CHECK(prs_calfile_read("/nonexistent/x.cal", &cf, &e) == PRS_EIO && strstr(e.msg, "/nonexistent/x.cal"), "%s", e.msg);
}

int main(void) {
  snprintf(path, sizeof path, "/tmp/test_calfile_%d.cal", (int)getpid());
  RUN(test_roundtrip_apply);
  RUN(test_strict);
  remove(path);
  return CHECK_DONE();
}
