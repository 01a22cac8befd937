/* tmpdir.h — a C test's private temporary directory: made at the start of
 * main by tmpdir_make (mkdtemp: new, private, never shared with a parallel
 * run), its files named by tmpdir_path and written whole by tmpdir_write,
 * removed with everything in it by tmpdir_remove at the end, whatever the
 * test left there. One copy for the tests that write files (tests/sim's
 * log readers, tests/shell's private HOME). */
#ifndef PRS_TEST_TMPDIR_H
#define PRS_TEST_TMPDIR_H

#include "check.h"

#include <stdio.h>
#include <stdlib.h>

/* tmpl ends in XXXXXX and becomes the directory's name; 0, or -1 said */
static inline int tmpdir_make(char *tmpl) {
  if (mkdtemp(tmpl)) return 0;
  perror("mkdtemp");
  return -1;
}

/* dir/name, in two buffers taken in turn: two paths may be held at once */
static inline const char *tmpdir_path(const char *dir, const char *name) {
  static char buf[2][512];
  static int k;
  k ^= 1;
  snprintf(buf[k], sizeof buf[k], "%s/%s", dir, name);
  return buf[k];
}

/* n bytes of text as the whole file (NUL bytes included) */
static inline void tmpdir_write(const char *path, const char *text, size_t n) {
  FILE *f = fopen(path, "wb");
  CHECK(f != NULL, "cannot write %s", path);
  if (!f) return;
  fwrite(text, 1, n, f);
  fclose(f);
}

static inline void tmpdir_remove(const char *dir) {
  char cmd[600];
  snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
  if (system(cmd)) fprintf(stderr, "could not remove %s\n", dir);
}

#endif
