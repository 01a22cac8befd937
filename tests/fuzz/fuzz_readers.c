/* fuzz_readers.c — libFuzzer target over prsh's text readers: the log CSV
 * (prs_log_load_csv, prs.log.load) and the profile CSV (prs_profile_csv,
 * prs.profile.csv). Run by tests/fuzz/run_fuzz_readers.sh, bounded in time.
 *
 * The input's first byte picks the reader (even: log, odd: profile); the
 * rest is the file, written to a temporary file because the readers take
 * paths (and the path checks are part of what is fuzzed). Invariants beyond
 * "no crash, no sanitizer report": a refusal has a message; a log that
 * loads saves and loads back with the same shape, names and metadata. Small
 * read limits are set so that the limit paths are reached by small inputs. */
#include "prs_log.h"
#include "prs_profile.h"
#include "prs_text_lines.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static char in_path[64], out_path[80];

static void setup(void) {
  if (in_path[0]) return;
  snprintf(in_path, sizeof in_path, "/tmp/prs_fuzz_readers_%d.csv", (int)getpid());
  snprintf(out_path, sizeof out_path, "%s.out.csv", in_path);
  prs_text_limits lim = {4096, 1 << 16}; /* the fuzzer's inputs reach them */
  prs_text_limits_set(lim);
}

static void roundtrip(const prs_log *a) {
  prs_error e;
  if (prs_log_save_csv(a, out_path, &e)) {
    if (prs_log_cols(a) == 0) return; /* a log with no column cannot be saved: stated */
    fprintf(stderr, "a loaded log does not save: %s\n", e.msg);
    abort();
  }
  prs_text_limits lim = prs_text_limits_get(), big = {1 << 24, 1ull << 32};
  prs_text_limits_set(big); /* the saved file may be longer than the input (%.17g) */
  prs_log *b = prs_log_load_csv(out_path, &e);
  prs_text_limits_set(lim);
  if (!b) {
    fprintf(stderr, "a saved log does not load back: %s\n", e.msg);
    abort();
  }
  if (prs_log_cols(a) != prs_log_cols(b) || prs_log_rows(a) != prs_log_rows(b)) abort();
  for (int c = 0; c < prs_log_cols(a); c++) {
    if (strcmp(prs_log_name(a, c), prs_log_name(b, c)) || strcmp(prs_log_unit(a, c), prs_log_unit(b, c))) abort();
    if (prs_log_rows(a) && memcmp(prs_log_col(a, c), prs_log_col(b, c), sizeof(double) * prs_log_rows(a))) abort();
  }
  for (size_t k = 0; k < prs_log_meta_count(a); k++) {
    const char *key = prs_log_meta_key(a, k), *v = prs_log_get_meta(b, key);
    if (!v || strcmp(v, prs_log_get_meta(a, key))) abort();
  }
  prs_log_free(b);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  setup();
  if (size < 1) return 0;
  FILE *f = fopen(in_path, "wb");
  if (!f) abort();
  if (size > 1 && fwrite(data + 1, 1, size - 1, f) != size - 1) abort();
  fclose(f);
  prs_error e;
  e.msg[0] = 0;
  if (data[0] & 1) {
    prs_profile *p = prs_profile_csv(in_path, &e);
    if (!p && !e.msg[0]) abort();
    if (p) {
      double q[3];
      double T = prs_profile_duration(p);
      if (!(T >= 0)) abort();
      prs_profile_eval(p, T / 2, q, &e);
    }
    prs_profile_free(p);
  } else {
    prs_log *L = prs_log_load_csv(in_path, &e);
    if (!L && !e.msg[0]) abort();
    if (L) roundtrip(L);
    prs_log_free(L);
  }
  return 0;
}
