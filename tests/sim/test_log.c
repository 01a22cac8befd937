/* test_log.c — the shared log type and its CSV file.
 *
 * Truths used: the bits of awkward doubles (they must come back identical,
 * compared with memcmp, not ==, so -0 and 0 differ); hand-written malformed
 * files whose faulty line and column are known; linear functions, which
 * linear interpolation must reproduce to rounding; pointer stability as the
 * witness that appending within the reserve does not reallocate. */
#include "../check.h"
#include "../tmpdir.h"
#include "prs_log.h"
#include "prs_log_schema.h"

#include <float.h>
#include <locale.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static char tmpdir[] = "/tmp/prs_test_log_XXXXXX";

static int same_bits(double a, double b) { return memcmp(&a, &b, sizeof a) == 0; }

static const double awkward[] = {
    0.0, -0.0, 1.0 / 3.0, -2.0 / 3.0, 0.1, 1e-300, 4.9406564584124654e-324 /* smallest subnormal */,
    2.2250738585072009e-308 /* largest subnormal */, DBL_MIN, DBL_MAX, -DBL_MAX, 1e308, 123456789012345678.0,
    9007199254740993.0 /* 2^53 + 1 rounds to 2^53 */, 3.141592653589793, 0.30000000000000004, 1.0 + DBL_EPSILON,
    -1e-320, 5e-324 * 3, 1e22, 1e23 /* not exact in binary: shortest and 17-digit forms differ */};
#define NAW (sizeof awkward / sizeof awkward[0])

static prs_log *awkward_log(void) {
  prs_log *log = prs_log_new();
  CHECK(prs_log_add_column(log, "t", "s") == 0, "add t");
  CHECK(prs_log_add_column(log, "x", "m") == 1, "add x");
  CHECK(prs_log_add_column(log, "motor_1", "rad/s") == 2, "add motor_1");
  CHECK(prs_log_add_column(log, "torque_1", "N m") == 3, "add torque_1");
  for (size_t i = 0; i < NAW; i++) {
    double row[4] = {(double)i * 0.001, awkward[i], -awkward[i], awkward[NAW - 1 - i]};
    CHECK(prs_log_append(log, row) == 0, "append");
  }
  double specials[4] = {NAN, INFINITY, -INFINITY, -NAN};
  CHECK(prs_log_append(log, specials) == 0, "append specials");
  CHECK(prs_log_set_meta(log, "date", "2026-12-13T07:50:00Z") == 0, "meta");
  CHECK(prs_log_set_meta(log, "controller", "k_V = 40 1/s, k_P = 0.1\nsecond line\\ with backslash") == 0, "meta");
  CHECK(prs_log_set_meta(log, "note", "  blanks at both ends  ") == 0, "meta");
  CHECK(prs_log_set_meta(log, "empty", "") == 0, "meta");
  CHECK(prs_log_set_meta(log, "utf8", "\xce\xb8\xe2\x82\x81 = 2.5 rad, tab\there, cr\r, bell\a") == 0, "meta");
  return log;
}

static void test_roundtrip_bits(void) {
  prs_log *a = awkward_log();
  prs_error pe = {0};
  const char *err = pe.msg;
  const char *path = tmpdir_path(tmpdir, "rt.csv");
  CHECK(prs_log_save_csv(a, path, &pe) == 0, "save: %s", err);
  prs_log *b = prs_log_load_csv(path, &pe);
  CHECK(b != NULL, "load: %s", err);
  if (!b) {
    prs_log_free(a);
    return;
  }
  CHECK(prs_log_cols(b) == prs_log_cols(a) && prs_log_rows(b) == prs_log_rows(a), "shape %d x %zu", prs_log_cols(b),
        prs_log_rows(b));
  for (int c = 0; c < prs_log_cols(a); c++) {
    CHECK(!strcmp(prs_log_name(a, c), prs_log_name(b, c)), "name %d: %s", c, prs_log_name(b, c));
    CHECK(!strcmp(prs_log_unit(a, c), prs_log_unit(b, c)), "unit %d: '%s'", c, prs_log_unit(b, c));
    const double *x = prs_log_col(a, c), *y = prs_log_col(b, c);
    for (size_t r = 0; r < prs_log_rows(a); r++) {
      if (isnan(x[r]))
        CHECK(isnan(y[r]), "row %zu col %d: NaN came back as %.17g", r, c, y[r]);
      else
        CHECK(same_bits(x[r], y[r]), "row %zu col %d: %.17g came back as %.17g", r, c, x[r], y[r]);
    }
  }
  CHECK(prs_log_meta_count(b) == prs_log_meta_count(a), "meta count %zu", prs_log_meta_count(b));
  for (size_t k = 0; k < prs_log_meta_count(a); k++) {
    const char *key = prs_log_meta_key(a, k);
    const char *v = prs_log_get_meta(b, key);
    CHECK(v && !strcmp(v, prs_log_get_meta(a, key)), "meta %s: '%s'", key, v ? v : "(missing)");
  }
  /* saving the loaded log gives the same file, byte for byte */
  const char *path2 = tmpdir_path(tmpdir, "rt2.csv");
  CHECK(prs_log_save_csv(b, path2, &pe) == 0, "save 2: %s", err);
  FILE *f1 = fopen(path, "rb"), *f2 = fopen(path2, "rb");
  int same = f1 && f2;
  while (same) {
    int c1 = fgetc(f1), c2 = fgetc(f2);
    if (c1 != c2) same = 0;
    if (c1 == EOF || c2 == EOF) break;
  }
  CHECK(same, "second save differs from the first");
  if (f1) fclose(f1);
  if (f2) fclose(f2);
  prs_log_free(a);
  prs_log_free(b);
}

/* Every double of a pseudo-random bit pattern (all exponents) round-trips. */
static void test_roundtrip_random_bits(void) {
  prs_log *a = prs_log_new();
  prs_log_add_column(a, "x", "");
  uint64_t s = 0x9e3779b97f4a7c15u;
  for (int i = 0; i < 5000; i++) {
    s ^= s << 13, s ^= s >> 7, s ^= s << 17;
    double v;
    memcpy(&v, &s, sizeof v);
    if (isnan(v)) v = (double)i;
    prs_log_append(a, &v);
  }
  prs_error pe = {0};
  const char *err = pe.msg;
  const char *path = tmpdir_path(tmpdir, "bits.csv");
  CHECK(prs_log_save_csv(a, path, &pe) == 0, "save: %s", err);
  prs_log *b = prs_log_load_csv(path, &pe);
  CHECK(b && prs_log_rows(b) == 5000, "load: %s", err);
  int bad = 0;
  for (size_t r = 0; b && r < 5000; r++)
    if (!same_bits(prs_log_col(a, 0)[r], prs_log_col(b, 0)[r])) bad++;
  CHECK(bad == 0, "%d of 5000 random doubles changed", bad);
  prs_log_free(a);
  prs_log_free(b);
}

/* Numbers are written in the C locale even when the process uses one with a
 * decimal comma. */
static void test_locale(void) {
  const char *loc = setlocale(LC_NUMERIC, "de_DE.UTF-8");
  if (!loc) loc = setlocale(LC_NUMERIC, "fr_FR.UTF-8");
  prs_log *a = prs_log_new();
  prs_log_add_column(a, "t", "s");
  prs_log_add_column(a, "x", "m");
  double row[2] = {0.5, 1.25};
  prs_log_append(a, row);
  prs_error pe = {0};
  const char *err = pe.msg;
  const char *path = tmpdir_path(tmpdir, "loc.csv");
  CHECK(prs_log_save_csv(a, path, &pe) == 0, "save: %s", err);
  prs_log *b = prs_log_load_csv(path, &pe);
  CHECK(b && prs_log_col(b, 1)[0] == 1.25, "locale %s: %s", loc ? loc : "(none available)", b ? "value changed" : err);
  setlocale(LC_NUMERIC, "C");
  prs_log_free(a);
  prs_log_free(b);
}

static void expect_error(const char *name, const char *text, size_t n, const char *want) {
  const char *path = tmpdir_path(tmpdir, name);
  tmpdir_write(path, text, n);
  prs_error pe = {0};
  const char *err = pe.msg;
  prs_log *log = prs_log_load_csv(path, &pe);
  CHECK(log == NULL, "%s: loaded a malformed file", name);
  char full[600];
  snprintf(full, sizeof full, "%s%s", tmpdir, want); /* want starts with "/name:line:col" */
  CHECK(strstr(err, full) != NULL, "%s: error \"%s\" does not contain \"%s\"", name, err, full);
  prs_log_free(log);
}
#define EXPECT_ERROR(name, text, want) expect_error(name, text, sizeof(text) - 1, want)

static void test_malformed(void) {
  EXPECT_ERROR("empty.csv", "", "/empty.csv:1: empty file");
  EXPECT_ERROR("comments.csv", "# only a comment\n\n", "/comments.csv:2: no header row");
  EXPECT_ERROR("noheader.csv", "0,1,2\n1,2,3\n", "/noheader.csv:1:1: missing header");
  EXPECT_ERROR("short.csv", "t,x,y\n0,1,2\n1,2\n", "/short.csv:3:4: 2 cells, but the header has 3 columns");
  EXPECT_ERROR("long.csv", "t,x\n0,1\n1,2,3\n", "/long.csv:3:5: more cells than the 2 columns");
  EXPECT_ERROR("text.csv", "# c\nt,x\n0,1\n1,abc\n", "/text.csv:4:3: column 2 (x): \"abc\" is not a number");
  EXPECT_ERROR("text2.csv", "t,x\n0, 1.5e\n", "/text2.csv:2:4: column 2 (x): \"1.5e\" is not a number");
  EXPECT_ERROR("emptycell.csv", "t,x\n0,\n", "/emptycell.csv:2:3: column 2 (x): empty cell");
  EXPECT_ERROR("range.csv", "t,x\n0,1e999\n", "/range.csv:2:3: column 2 (x): \"1e999\" is out of the range");
  EXPECT_ERROR("badname.csv", "t,x [m]\n0,1\n", "/badname.csv:1:3: column 2: \"x [m]\" is not a valid column name");
  EXPECT_ERROR("dup.csv", "t,x,x\n0,1,2\n", "/dup.csv:1:5: column 3: \"x\" appears twice");
  EXPECT_ERROR("emptyname.csv", "t,,x\n0,1,2\n", "/emptyname.csv:1:3: column 2 has an empty name");
  EXPECT_ERROR("units.csv", "# units: s,m\nt,x,y\n0,1,2\n", "/units.csv:1:9: 2 units for 3 columns");
  EXPECT_ERROR("units2.csv", "# units: s,m,rad\nt,x\n0,1\n", "/units2.csv:1:9: more units than the 2 columns");
  EXPECT_ERROR("nul.csv", "t,x\n0,1\x00\n", "/nul.csv:2:4: NUL byte");
  EXPECT_ERROR("meta.csv", "# meta key without value\nt\n0\n", "/meta.csv:1:8: metadata line without");
  EXPECT_ERROR("esc.csv", "# meta k = bad \\q escape\nt\n0\n", "/esc.csv:1:12: bad backslash escape");
  EXPECT_ERROR("semicolon.csv", "t;x\n0;1\n", "/semicolon.csv:1:1: column 1: \"t;x\" is not a valid column name");
  EXPECT_ERROR("version.csv", "# prsh-log 99, 2 header lines\nt\n0\n", "/version.csv:1:12: prsh-log format 99");
  prs_error pe = {0};
  const char *err = pe.msg;
  CHECK(prs_log_load_csv(tmpdir_path(tmpdir, "missing.csv"), &pe) == NULL && strstr(err, "cannot open"), "%s", err);
  CHECK(prs_log_load_csv(tmpdir, &pe) == NULL && strstr(err, "is a directory"), "%s", err);
}

/* What other tools write loads too: CRLF, quoted names, blank lines, no
 * prsh comments, hex floats, comments among the data. */
static void test_foreign(void) {
  const char text[] = "\xef\xbb\xbf\"t\",\"x\"\r\n0,1.5\r\n\r\n# a comment among the data\r\n0.001, -2 \r\n0x1p-3,nan\r\n";
  const char *path = tmpdir_path(tmpdir, "foreign.csv");
  tmpdir_write(path, text, sizeof text - 1);
  prs_error pe = {0};
  const char *err = pe.msg;
  prs_log *log = prs_log_load_csv(path, &pe);
  CHECK(log != NULL, "%s", err);
  if (!log) return;
  CHECK(prs_log_rows(log) == 3 && prs_log_cols(log) == 2, "%zu rows", prs_log_rows(log));
  CHECK(!strcmp(prs_log_name(log, 1), "x") && !strcmp(prs_log_unit(log, 1), ""), "name %s", prs_log_name(log, 1));
  const double *x = prs_log_col(log, 1), *t = prs_log_col(log, 0);
  CHECK(x[0] == 1.5 && x[1] == -2 && isnan(x[2]) && t[2] == 0.125, "values %g %g %g %g", x[0], x[1], x[2], t[2]);
  prs_log_free(log);
  /* a header and no rows is a valid, empty log */
  const char hdr[] = "# units: s\nt\n";
  tmpdir_write(path, hdr, sizeof hdr - 1);
  log = prs_log_load_csv(path, &pe);
  CHECK(log && prs_log_rows(log) == 0 && !strcmp(prs_log_unit(log, 0), "s"), "%s", err);
  prs_log_free(log);
}

static void test_rules(void) {
  prs_log *log = prs_log_new();
  CHECK(prs_log_add_column(log, "t", "s") == 0, "t");
  CHECK(prs_log_add_column(log, "t", "s") == -1, "duplicate accepted");
  CHECK(prs_log_add_column(log, "1x", "") == -1, "name starting with a digit accepted");
  CHECK(prs_log_add_column(log, "a b", "") == -1, "name with a blank accepted");
  CHECK(prs_log_add_column(log, "", "") == -1, "empty name accepted");
  CHECK(prs_log_add_column(log, "x", "m,s") == -1, "unit with a comma accepted");
  CHECK(prs_log_add_column(log, "x", "m\n") == -1, "unit with a newline accepted");
  CHECK(prs_log_set_meta(log, "a key", "v") == -1, "meta key with a blank accepted");
  CHECK(prs_log_set_meta(log, "k=v", "v") == -1, "meta key with = accepted");
  CHECK(prs_log_set_meta(log, "k", "v1") == 0 && prs_log_set_meta(log, "k", "v2") == 0, "set");
  CHECK(prs_log_meta_count(log) == 1 && !strcmp(prs_log_get_meta(log, "k"), "v2"), "set did not replace");
  double r = 1;
  CHECK(prs_log_append(log, &r) == 0, "append");
  CHECK(prs_log_add_column(log, "late", "") == -1, "column added after rows");
  prs_error pe = {0};
  const char *err = pe.msg;
  prs_log *empty = prs_log_new();
  CHECK(prs_log_save_csv(empty, tmpdir_path(tmpdir, "none.csv"), &pe) == -1, "saved a log without columns");
  CHECK(prs_log_save_csv(log, "/nonexistent-dir/x.csv", &pe) == -1 && strstr(err, "/nonexistent-dir/x.csv"),
        "%s", err);
  prs_log_free(empty);
  prs_log_free(log);
}

static void test_reserve_no_realloc(void) {
  prs_log *log = prs_log_new();
  prs_log_add_column(log, "t", "s");
  prs_log_add_column(log, "x", "m");
  CHECK(prs_log_reserve(log, 10000) == 0, "reserve");
  const double *t0 = prs_log_col(log, 0), *x0 = prs_log_col(log, 1);
  for (int i = 0; i < 10000; i++) {
    double row[2] = {i * 1e-3, i};
    prs_log_append(log, row);
  }
  CHECK(prs_log_col(log, 0) == t0 && prs_log_col(log, 1) == x0, "columns moved: appending within the reserve reallocated");
  CHECK(prs_log_rows(log) == 10000 && prs_log_col(log, 1)[9999] == 9999, "rows %zu", prs_log_rows(log));
  prs_log_free(log);
}

/* The storage's three forms keep every value: one allocation per column
 * (small logs), one slab for all columns (2 MiB up to the pre-faulted
 * size, log.c), and per column again for a reserve beyond that; appends
 * cross from the first to the second, a reserve from the second to the
 * third. The values are a known function of (row, column). */
static double cell(size_t r, int c) { return (double)r * 4 + c + 0.25; }
static int cells_ok(const prs_log *log, int nc) {
  for (int c = 0; c < nc; c++) {
    const double *d = prs_log_col(log, c);
    for (size_t r = 0; r < prs_log_rows(log); r++)
      if (d[r] != cell(r, c)) return 0;
  }
  return 1;
}
static void test_storage_forms(void) {
  prs_log *log = prs_log_new();
  const int nc = 3;
  for (int c = 0; c < nc; c++) {
    char name[8];
    snprintf(name, sizeof name, "c%d", c);
    CHECK(prs_log_add_column(log, name, "") == c, "add %s", name);
  }
  size_t n = 0;
  for (; n < 300000; n++) { /* 3 columns x 300000 rows: 7 MB, a slab from 2 MiB on */
    double row[3] = {cell(n, 0), cell(n, 1), cell(n, 2)};
    if (prs_log_append(log, row)) break;
  }
  CHECK(n == 300000 && cells_ok(log, nc), "appends through the slab lost a value (%zu rows)", n);
  /* past the pre-faulted size: per column again, the slab's rows copied */
  size_t big = PRS_LOG_PREFAULT_MAX / sizeof(double) / (size_t)nc + 1000;
  CHECK(prs_log_reserve(log, big) == 0, "reserve %zu rows", big);
  CHECK(prs_log_rows(log) == n && cells_ok(log, nc), "the reserve beyond the slab lost a value");
  for (int k = 0; k < 1000; k++, n++) {
    double row[3] = {cell(n, 0), cell(n, 1), cell(n, 2)};
    CHECK(prs_log_append(log, row) == 0, "append after the reserve");
  }
  CHECK(cells_ok(log, nc), "appends after the reserve lost a value");
  /* a column added after a reserve on an empty log, then a slab */
  prs_log *w = prs_log_new();
  prs_log_add_column(w, "a", "");
  CHECK(prs_log_reserve(w, 1000) == 0, "reserve");
  prs_log_add_column(w, "b", "");
  prs_log_add_column(w, "c", "");
  for (size_t r = 0; r < 200000; r++) {
    double row[3] = {cell(r, 0), cell(r, 1), cell(r, 2)};
    prs_log_append(w, row);
  }
  CHECK(prs_log_rows(w) == 200000 && cells_ok(w, nc), "columns added after a reserve, then a slab");
  prs_log_free(w);
  prs_log_free(log);
}

static prs_log *linear_log(size_t n, double dt) {
  prs_log *log = prs_log_new();
  prs_log_add_column(log, "t", "s");
  prs_log_add_column(log, "y", "m");
  prs_log_set_meta(log, "profile", "ramp");
  for (size_t i = 0; i < n; i++) {
    double t = (double)i * dt, row[2] = {t, 3 * t + 1};
    prs_log_append(log, row);
  }
  return log;
}

static void test_slice(void) {
  prs_log *log = linear_log(101, 0.01);
  prs_error pe = {0};
  const char *err = pe.msg;
  /* bounds between samples: rows 20..30 of t = k*0.01 */
  prs_log *s = prs_log_slice(log, 0.195, 0.305, &pe);
  CHECK(s != NULL, "%s", err);
  CHECK(s && prs_log_rows(s) == 11 && prs_log_col(s, 0)[0] == 20 * 0.01 && prs_log_col(s, 0)[10] == 30 * 0.01,
        "rows %zu", s ? prs_log_rows(s) : 0);
  CHECK(s && prs_log_get_meta(s, "profile") && !strcmp(prs_log_get_meta(s, "profile"), "ramp"), "meta not copied");
  /* bounds on samples are inclusive */
  prs_log_free(s);
  s = prs_log_slice(log, 20 * 0.01, 30 * 0.01, &pe);
  CHECK(s && prs_log_rows(s) == 11, "inclusive bounds: %zu rows", s ? prs_log_rows(s) : 0);
  prs_log_free(s);
  s = prs_log_slice(log, 5, 6, &pe);
  CHECK(s && prs_log_rows(s) == 0, "slice beyond the end is empty");
  prs_log_free(s);
  CHECK(prs_log_slice(log, 0.3, 0.2, &pe) == NULL && strstr(err, "t0 <= t1"), "%s", err);
  prs_log_free(log);
}

static void test_resample(void) {
  prs_log *log = linear_log(11, 0.1);
  prs_error pe = {0};
  const char *err = pe.msg;
  prs_log *r = prs_log_resample(log, 0.025, &pe);
  CHECK(r != NULL, "%s", err);
  if (r) {
    CHECK(prs_log_rows(r) == 41, "rows %zu, expected 41", prs_log_rows(r));
    for (size_t k = 0; k < prs_log_rows(r); k++) {
      double t = prs_log_col(r, 0)[k];
      CHECK_NEAR(t, (double)k * 0.025, 1e-15);
      CHECK_NEAR(prs_log_col(r, 1)[k], 3 * t + 1, 1e-14); /* linear interpolation of a line is the line */
    }
  }
  prs_log_free(r);
  /* outside the span: NaN, not extrapolation */
  double times[3] = {-0.1, 0.55, 1.5};
  r = prs_log_resample_at(log, times, 3, &pe);
  CHECK(r && isnan(prs_log_col(r, 1)[0]) && isnan(prs_log_col(r, 1)[2]), "extrapolated");
  if (r) CHECK_NEAR(prs_log_col(r, 1)[1], 3 * 0.55 + 1, 1e-14);
  prs_log_free(r);
  CHECK(prs_log_resample(log, 0, &pe) == NULL && strstr(err, "dt must be"), "%s", err);
  CHECK(prs_log_resample(log, NAN, &pe) == NULL, "NaN dt accepted");
  prs_log_free(log);
  /* a non-monotonic time column is refused with the row */
  prs_log *bad = prs_log_new();
  prs_log_add_column(bad, "t", "s");
  double t[3] = {0, 1, 0.5};
  for (int i = 0; i < 3; i++) prs_log_append(bad, &t[i]);
  CHECK(prs_log_resample(bad, 0.1, &pe) == NULL && strstr(err, "row 3"), "%s", err);
  prs_log_free(bad);
  prs_log *not = prs_log_new();
  prs_log_add_column(not, "x", "");
  CHECK(prs_log_resample(not, 0.1, &pe) == NULL && strstr(err, "no time column"), "%s", err);
  prs_log_free(not);
}

static void test_select_copy(void) {
  prs_log *log = awkward_log();
  int cols[2] = {2, 0};
  prs_log *s = prs_log_select(log, cols, 2);
  CHECK(s && prs_log_cols(s) == 2 && !strcmp(prs_log_name(s, 0), "motor_1") && !strcmp(prs_log_unit(s, 0), "rad/s"),
        "select");
  CHECK(s && same_bits(prs_log_col(s, 0)[0], -0.0) && same_bits(prs_log_col(s, 0)[1], 0.0), "select changed data");
  int dup[2] = {1, 1};
  CHECK(prs_log_select(log, dup, 2) == NULL, "duplicate selection accepted");
  prs_log *c = prs_log_copy(log);
  CHECK(c && prs_log_rows(c) == prs_log_rows(log) && prs_log_meta_count(c) == prs_log_meta_count(log), "copy");
  prs_log_free(s);
  prs_log_free(c);
  prs_log_free(log);
}

/* 200 random corruptions of a valid file (bytes flipped, inserted, lines cut)
 * never crash or hang the loader (ASan watches), and every refusal names
 * the file and a line. */
static void test_mutations(void) {
  prs_log *a = awkward_log();
  prs_error pe = {0};
  const char *err = pe.msg;
  const char *path = tmpdir_path(tmpdir, "mut.csv");
  CHECK(prs_log_save_csv(a, path, &pe) == 0, "save: %s", err);
  prs_log_free(a);
  FILE *f = fopen(path, "rb");
  char orig[8192];
  size_t n = f ? fread(orig, 1, sizeof orig, f) : 0;
  if (f) fclose(f);
  CHECK(n > 100 && n < sizeof orig, "file of %zu bytes", n);
  static const char junk[] = ",\n\r#\\x0-e.NaN \"\t;9";
  uint64_t s = 12345;
  int refused = 0, bad_msg = 0;
  char buf[8200], prefix[300];
  snprintf(prefix, sizeof prefix, "%s:", path);
  for (int trial = 0; trial < 200; trial++) {
    memcpy(buf, orig, n);
    size_t m = n;
    for (int k = 0; k < 1 + trial % 4; k++) {
      s ^= s << 13, s ^= s >> 7, s ^= s << 17;
      size_t at = (size_t)(s % m);
      switch ((s >> 32) % 3) {
        case 0: buf[at] = junk[(s >> 40) % (sizeof junk - 1)]; break;             /* replace */
        case 1: memmove(buf + at + 1, buf + at, m - at), buf[at] = junk[(s >> 40) % (sizeof junk - 1)], m++; break;
        case 2: m = at; break;                                                     /* truncate */
      }
      if (m == 0) break;
    }
    tmpdir_write(path, buf, m);
    prs_log *log = prs_log_load_csv(path, &pe);
    if (!log) {
      refused++;
      if (strncmp(err, prefix, strlen(prefix)) || !strchr(err + strlen(prefix), ':')) bad_msg++;
    }
    prs_log_free(log);
  }
  CHECK(refused > 40, "only %d of 200 corrupted files refused", refused);
  CHECK(bad_msg == 0, "%d refusals without file:line (last: %s)", bad_msg, err);
}

/* the schema's C API as the rig will use it: columns by group and writer,
 * the stamp, the version read back through a file, and the schema-1 map */
static void test_schema(void) {
  prs_log *lg = prs_log_new();
  int n = 0;
  for (int g = 0; g < PRS_LOG_NGROUPS; g++) {
    int k = prs_log_schema_add(lg, (prs_log_group)g, PRS_LOG_W_RIG);
    CHECK(k >= 0, "group %d", g);
    n += k;
  }
  CHECK(n == prs_log_cols(lg) && n == 2 + 6 * 3 + 3 + 3 + 6 + 3 + 3, "rig columns: %d", n);
  CHECK(prs_log_find(lg, "pz_enc") >= 0 && prs_log_find(lg, "s_enc_3") >= 0 && prs_log_find(lg, "t_rx") == 1,
        "rig has the encoder quantities");
  CHECK(prs_log_find(lg, "pz") < 0 && prs_log_find(lg, "s_1") < 0 && prs_log_find(lg, "force_1") < 0,
        "rig has no true quantities");
  CHECK(prs_log_schema_add(lg, PRS_LOG_GROUP_TIME, PRS_LOG_W_RIG) == -1, "a column twice is refused");
  CHECK(prs_log_schema_version(lg) == 1, "no stamp: schema 1");
  CHECK(prs_log_schema_stamp(lg, "rig") == 0 && prs_log_schema_version(lg) == PRS_LOG_SCHEMA_VERSION, "stamped");
  const prs_log_column_info *ci = prs_log_schema_find("motor_vel_2");
  CHECK(ci && !strcmp(ci->unit, "rad/s") && (ci->writers & PRS_LOG_W_SIM), "find by pattern");
  CHECK(!prs_log_schema_find("motor_vel_4") && !prs_log_schema_find("my_signal"), "not schema columns");
  prs_error e = {0};
  CHECK(prs_log_schema_upgrade(lg, &e) == PRS_OK && prs_log_find(lg, "pz_enc") >= 0 && !prs_log_get_meta(lg, "schema_from"),
        "a current log is left alone: %s", e.msg);
  prs_log_free(lg);

  /* a schema-1 rig log, as rig.c wrote it */
  lg = prs_log_new();
  const char *old[] = {"t", "s_1", "s_2", "s_3", "motor_1", "pz", "psi", "theta", "px", "py", "phi", "pz_cmd"};
  for (size_t k = 0; k < sizeof old / sizeof old[0]; k++) prs_log_add_column(lg, old[k], "");
  prs_log_set_meta(lg, "source", "rig (virtual bus, simulated drives)");
  prs_log_set_meta(lg, "config", "kV=65 kff=1 counts_per_rev=4096 iR=1256.6370614359173 rated_torque=0.5");
  CHECK(prs_log_schema_upgrade(lg, &e) == PRS_OK, "%s", e.msg);
  CHECK(prs_log_find(lg, "s_enc_2") == 2 && prs_log_find(lg, "pz_enc") == 5 && prs_log_find(lg, "phi_enc") == 10 &&
            prs_log_find(lg, "pz_cmd") == 11 && prs_log_find(lg, "motor_1") == 4,
        "renamed in place");
  CHECK(!strcmp(prs_log_get_meta(lg, "controller.kV"), "65") && !strcmp(prs_log_get_meta(lg, "actuator3.iR"), "1256.6370614359173") &&
            !strcmp(prs_log_get_meta(lg, "drive.counts_per_rev"), "4096") && !strcmp(prs_log_get_meta(lg, "schema_from"), "1"),
        "config split into the schema's keys");
  prs_log_set_meta(lg, "schema", "7");
  CHECK(prs_log_schema_upgrade(lg, &e) == PRS_EINVAL && strstr(e.msg, "schema 7 is newer"), "%s", e.msg);
  prs_log_free(lg);
}

int main(void) {
  if (tmpdir_make(tmpdir)) return 1;
  RUN(test_roundtrip_bits);
  RUN(test_roundtrip_random_bits);
  RUN(test_locale);
  RUN(test_malformed);
  RUN(test_foreign);
  RUN(test_rules);
  RUN(test_reserve_no_realloc);
  RUN(test_storage_forms);
  RUN(test_slice);
  RUN(test_resample);
  RUN(test_select_copy);
  RUN(test_mutations);
  RUN(test_schema);
  tmpdir_remove(tmpdir);
  return CHECK_DONE();
}
