/* test_log_bounds.c — the text readers (prs.log.load's prs_log_load_csv and
 * prs.profile.csv's prs_profile_csv) end in bounded time whatever the file,
 * in time linear in its size, and refuse what is not a text file.
 *
 * Truths used: files whose faulty line and column are known; the kernel's
 * own files (/dev/zero never ends, /proc/self/status is a pseudo-file); a
 * FIFO fed zeros, a line and a file just over a lowered limit; page faults
 * for the reserve (at most the pre-fault cap, where the old one touched all
 * of it); wall-clock
 * bounds that a linear reader meets 20x over and the quadratic one missed by
 * minutes (200k metadata lines: > 120 s; 100k columns: 34 s). A hang fails
 * the test through alarm(), not through ctest's timeout. */
#include "../check.h"
#include "../tmpdir.h"
#include "prs_log.h"
#include "prs_profile.h"
#include "prs_text_lines.h"

#include <errno.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

static char tmpdir[] = "/tmp/prs_test_log_bounds_XXXXXX";

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Both readers refuse path with a message containing want. */
static void refused_by_both(const char *path, const char *want) {
  prs_error e;
  prs_log *L = prs_log_load_csv(path, &e);
  CHECK(!L && strstr(e.msg, want), "log %s: %s (want \"%s\")", path, L ? "accepted" : e.msg, want);
  prs_log_free(L);
  prs_profile *p = prs_profile_csv(path, &e);
  CHECK(!p && strstr(e.msg, want), "profile %s: %s (want \"%s\")", path, p ? "accepted" : e.msg, want);
  prs_profile_free(p);
}

static void test_not_files(void) {
  alarm(20); /* /dev/zero hung both readers */
  refused_by_both("/dev/zero", "/dev/zero: is a character device");
  refused_by_both("/tmp", "/tmp: is a directory");
  refused_by_both("/proc/self/status", "/proc/self/status: is a kernel pseudo-file");
  refused_by_both(tmpdir_path(tmpdir, "absent.csv"), "No such file or directory");
  alarm(0);
}

static void test_nul(void) {
  tmpdir_write(tmpdir_path(tmpdir, "nul.csv"), "t,pz,psi,theta\n0,0.077,0,0\n1,0.0\00077,0,0\n", 40);
  refused_by_both(tmpdir_path(tmpdir, "nul.csv"), "nul.csv:3:6: NUL byte");
  tmpdir_write(tmpdir_path(tmpdir, "nul1.csv"), "\0t,pz,psi,theta\n", 16);
  refused_by_both(tmpdir_path(tmpdir, "nul1.csv"), "nul1.csv:1:1: NUL byte");
}

/* prs.profile.csv skipped these rows while prs.log.load refused them */
static void test_profile_refuses_what_log_refuses(void) {
  static const struct {
    const char *name, *text, *where;
  } bad[] = {
      {"lead.csv", "t,pz,psi,theta\n0,0.077,0,0\n  # a comment after blanks is a row\n1,0.077,0,0\n", "lead.csv:3:"},
      {"ff.csv", "t,pz,psi,theta\n0,0.077,0,0\n\f\n1,0.077,0,0\n", "ff.csv:3:"},
      {"cr.csv", "t,pz,psi,theta\n0,0.077,0,0\n\r\r\n1,0.077,0,0\n", "cr.csv:3:"},
      {"nulrow.csv", "t,pz,psi,theta\n0,0.077,0,0\n\0001,0.077,0,0\n", "nulrow.csv:3:1:"},
      {"empty_name.csv", "t,,pz,psi,theta\n0,0,0.077,0,0\n", "empty_name.csv:1"},
  };
  for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
    const char *p = tmpdir_path(tmpdir, bad[k].name);
    size_t n = strlen(bad[k].text);
    if (strstr(bad[k].name, "nulrow")) n = 41;
    tmpdir_write(p, bad[k].text, n);
    refused_by_both(p, bad[k].where);
  }
  /* and what both accept stays accepted: '#' comments and blank lines */
  const char *ok = "# a profile\nt,pz [m],psi,theta\n\n0,0.077,0,0\n# between rows\n \t\n1,0.0771,0,0\n";
  tmpdir_write(tmpdir_path(tmpdir, "ok.csv"), ok, strlen(ok));
  prs_error e;
  prs_profile *p = prs_profile_csv(tmpdir_path(tmpdir, "ok.csv"), &e);
  CHECK(p != NULL, "%s", e.msg);
  if (p) {
    CHECK_NEAR(prs_profile_duration(p), 1.0, 0);
    prs_profile_free(p);
  }
}

/* A FIFO of zeros and of one endless line: the limits stop both. */
static void fifo_case(const char *byte, const char *want) {
  const char *fifo = tmpdir_path(tmpdir, "fifo");
  unlink(fifo);
  CHECK(mkfifo(fifo, 0600) == 0, "mkfifo: %s", strerror(errno));
  for (int which = 0; which < 2; which++) {
    pid_t pid = fork();
    if (pid == 0) {
      signal(SIGPIPE, SIG_DFL);
      FILE *f = fopen(fifo, "w");
      char buf[4096];
      memset(buf, byte[0], sizeof buf);
      for (int i = 0; i < 1 << 20 && f; i++)
        if (fwrite(buf, 1, sizeof buf, f) != sizeof buf) break;
      _exit(0);
    }
    prs_error e;
    if (which == 0) {
      prs_log *L = prs_log_load_csv(fifo, &e);
      CHECK(!L && strstr(e.msg, want), "log fifo of '%c': %s", byte[0], L ? "accepted" : e.msg);
      prs_log_free(L);
    } else {
      prs_profile *p = prs_profile_csv(fifo, &e);
      CHECK(!p && strstr(e.msg, want), "profile fifo of '%c': %s", byte[0], p ? "accepted" : e.msg);
      prs_profile_free(p);
    }
    kill(pid, SIGKILL);
    waitpid(pid, NULL, 0);
  }
  unlink(fifo);
}

static void test_limits(void) {
  alarm(60);
  prs_text_limits def = prs_text_limits_get();
  CHECK(def.max_line == PRS_TEXT_LINE_MAX && def.max_size == PRS_TEXT_SIZE_MAX, "defaults %zu %llu", def.max_line,
        (unsigned long long)def.max_size);
  fifo_case("\0", ":1:1: NUL byte");
  fifo_case("x", ":1: line longer than 16777216 bytes, the limit (raise it: prs.log.read_limits{max_line = n})");
  /* lowered limits: a line of 11 bytes over max_line 10, a file over max_size 40 */
  CHECK(prs_text_limits_set((prs_text_limits){10, 40}) == 0, "set");
  tmpdir_write(tmpdir_path(tmpdir, "long.csv"), "t,pz,psi,theta\n", 15);
  refused_by_both(tmpdir_path(tmpdir, "long.csv"), "long.csv:1: line longer than 10 bytes");
  CHECK(prs_text_limits_set((prs_text_limits){100, 40}) == 0, "set");
  const char *big = "t,pz,psi,theta\n0,0.077,0,0\n1,0.077,0,0\n2,0.077,0,0\n";
  tmpdir_write(tmpdir_path(tmpdir, "big.csv"), big, strlen(big));
  refused_by_both(tmpdir_path(tmpdir, "big.csv"), "big.csv:4: the file is larger than 40 bytes, the limit");
  CHECK(prs_text_limits_set((prs_text_limits){0, 40}) == -1, "a zero limit is refused");
  CHECK(prs_text_limits_set(def) == 0, "restore");
  prs_error e;
  prs_log *L = prs_log_load_csv(tmpdir_path(tmpdir, "big.csv"), &e);
  CHECK(L && prs_log_rows(L) == 3, "%s", L ? "rows" : e.msg);
  prs_log_free(L);
  alarm(0);
}

static void test_linear(void) {
  alarm(120);
  /* 200,000 metadata lines */
  FILE *f = fopen(tmpdir_path(tmpdir, "meta.csv"), "w");
  for (int i = 0; i < 200000; i++) fprintf(f, "# meta k%d = v%d\n", i, i);
  fputs("t,x\n0,1\n", f);
  fclose(f);
  double t0 = now();
  prs_error e;
  prs_log *L = prs_log_load_csv(tmpdir_path(tmpdir, "meta.csv"), &e);
  double dt = now() - t0;
  CHECK(L && prs_log_meta_count(L) >= 200000, "%s", L ? "count" : e.msg); /* + the schema stamp */
  CHECK(L && !strcmp(prs_log_get_meta(L, "k123456"), "v123456"), "lookup");
  CHECK(dt < 6, "200k metadata lines took %.2f s (linear: ~0.3 s)", dt);
  prs_log_free(L);
  /* 100,000 columns, three rows */
  f = fopen(tmpdir_path(tmpdir, "cols.csv"), "w");
  fputs("t", f);
  for (int c = 1; c < 100000; c++) fprintf(f, ",c%d", c);
  for (int r = 0; r < 3; r++) {
    fprintf(f, "\n%d", r);
    for (int c = 1; c < 100000; c++) fputs(",1.5", f);
  }
  fputc('\n', f);
  fclose(f);
  t0 = now();
  L = prs_log_load_csv(tmpdir_path(tmpdir, "cols.csv"), &e);
  dt = now() - t0;
  CHECK(L && prs_log_cols(L) == 100000 && prs_log_rows(L) == 3, "%s", L ? "shape" : e.msg);
  CHECK(L && prs_log_find(L, "c99999") == 99999 && prs_log_col(L, 99999)[2] == 1.5, "last column");
  CHECK(dt < 6, "100k columns took %.2f s (linear: ~0.1 s)", dt);
  /* a rename keeps the name table right (hash removal) */
  CHECK(L && prs_log_rename_column(L, 5, "renamed") == 0 && prs_log_find(L, "c5") < 0 && prs_log_find(L, "renamed") == 5,
        "rename");
  for (int c = 1; L && c < 100000; c += 997) CHECK(prs_log_find(L, prs_log_name(L, c)) == c, "find %d", c);
  prs_log_free(L);
  /* the profile reader takes a wide log too (it stopped at 64 columns) */
  t0 = now();
  f = fopen(tmpdir_path(tmpdir, "wide_profile.csv"), "w");
  fputs("t,pz,psi,theta", f);
  for (int c = 0; c < 100000; c++) fprintf(f, ",c%d", c);
  for (int r = 0; r < 3; r++) {
    fprintf(f, "\n%d,0.077,0,0", r);
    for (int c = 0; c < 100000; c++) fputs(",0", f);
  }
  fputc('\n', f);
  fclose(f);
  prs_profile *p = prs_profile_csv(tmpdir_path(tmpdir, "wide_profile.csv"), &e);
  CHECK(p && prs_profile_duration(p) == 2, "%s", p ? "duration" : e.msg);
  prs_profile_free(p);
  CHECK(now() - t0 < 6, "wide profile took %.2f s", now() - t0);
  alarm(0);
}

/* reserve is a hint: 2^28 rows is address space, not 2 GB written now */
static void test_reserve(void) {
  alarm(30);
  prs_log *L = prs_log_new();
  prs_log_add_column(L, "t", "s");
  /* counted in page faults, not seconds (a loaded machine makes any wall
   * bound flaky): the reserve may touch PRS_LOG_PREFAULT_MAX, the old one
   * touched all 2 GiB (16 s) */
  struct rusage r0, r1;
  getrusage(RUSAGE_SELF, &r0);
  CHECK(prs_log_reserve(L, (size_t)1 << 28) == 0, "reserve 2^28");
  getrusage(RUSAGE_SELF, &r1);
  long faults = r1.ru_minflt - r0.ru_minflt, page = sysconf(_SC_PAGESIZE);
  /* the cap, twice over for a sanitizer's shadow memory and allocator,
   * and still far below the 2 GiB (524288 pages of 4 KiB) the old reserve
   * touched */
  long most = 2 * (long)(PRS_LOG_PREFAULT_MAX / (size_t)page) + 16384;
  CHECK(faults <= most, "reserve 2^28 rows took %ld page faults (%.0f MiB), at most %ld expected", faults,
        (double)faults * (double)page / (1 << 20), most);
  double row[1] = {0};
  CHECK(prs_log_append(L, row) == 0 && prs_log_rows(L) == 1, "append after reserve");
  CHECK(prs_log_reserve(L, PRS_LOG_ROWS_MAX + 1) == -1, "over PRS_LOG_ROWS_MAX");
  prs_log_free(L);
  alarm(0);
}

/* A Fig. 8 log (46 columns of 8001 rows, 2.9 MB) is one block advised as
 * huge pages (log.c): its reserve takes a few page faults, where one
 * allocation per column took 720 of 4 KiB (8 ms of a 20 ms run). Where
 * the kernel has no transparent huge pages, or under AddressSanitizer, the
 * count is only printed. */
static void test_reserve_huge(void) {
  char mode[128] = "";
  FILE *f = fopen("/sys/kernel/mm/transparent_hugepage/enabled", "r");
  if (f) {
    if (!fgets(mode, sizeof mode, f)) mode[0] = 0;
    fclose(f);
  }
  int thp = strstr(mode, "[always]") || strstr(mode, "[madvise]");
  prs_log *L = prs_log_new();
  for (int c = 0; c < 46; c++) {
    char name[8];
    snprintf(name, sizeof name, "c%d", c);
    prs_log_add_column(L, name, "");
  }
  struct rusage r0, r1;
  getrusage(RUSAGE_SELF, &r0);
  CHECK(prs_log_reserve(L, 8001) == 0, "reserve");
  getrusage(RUSAGE_SELF, &r1);
  long faults = r1.ru_minflt - r0.ru_minflt;
  printf("  reserve of 46 x 8001: %ld page faults (transparent huge pages: %s)\n", faults, thp ? "yes" : "no");
  /* 720 and more with 4 KiB pages. AddressSanitizer's allocator maps its
   * own memory (no huge pages there): counted, not bounded */
#if defined(__SANITIZE_ADDRESS__)
  thp = 0;
#endif
  if (thp) CHECK(faults < 300, "a 2.9 MB reserve took %ld page faults", faults);
  prs_log_free(L);
}

int main(void) {
  if (tmpdir_make(tmpdir)) return 1;
  signal(SIGPIPE, SIG_IGN);
  RUN(test_reserve_huge); /* first: a fresh process, no freed memory to reuse */
  RUN(test_not_files);
  RUN(test_nul);
  RUN(test_profile_refuses_what_log_refuses);
  RUN(test_limits);
  RUN(test_linear);
  RUN(test_reserve);
  tmpdir_remove(tmpdir);
  return CHECK_DONE();
}
