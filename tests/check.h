/* check.h — the C test harness of prsh: a handful of macros, no framework.
 * A test file defines static void test_x(void) functions and lists them in
 * main() with RUN(test_x); CHECK* report file:line and the values, and the
 * process exits non-zero if any check failed (ctest reads the exit code). */
#ifndef PRS_TEST_CHECK_H
#define PRS_TEST_CHECK_H

#include <math.h>
#include <stdio.h>

static int check_failures = 0, check_count = 0;

#define CHECK(cond, ...)                                              \
  do {                                                                \
    check_count++;                                                    \
    if (!(cond)) {                                                    \
      check_failures++;                                               \
      fprintf(stderr, "%s:%d: CHECK(%s) failed: ", __FILE__, __LINE__, #cond); \
      fprintf(stderr, __VA_ARGS__);                                   \
      fputc('\n', stderr);                                            \
    }                                                                 \
  } while (0)

/* |a - b| <= tol, and both finite */
#define CHECK_NEAR(a, b, tol)                                                              \
  do {                                                                                     \
    double ca_ = (a), cb_ = (b), ct_ = (tol);                                              \
    CHECK(isfinite(ca_) && isfinite(cb_) && fabs(ca_ - cb_) <= ct_, "%s = %.17g, %s = %.17g, |diff| = %.3g > %.3g", \
          #a, ca_, #b, cb_, fabs(ca_ - cb_), ct_);                                         \
  } while (0)

#define RUN(fn)                                  \
  do {                                           \
    int before_ = check_failures;                \
    fn();                                        \
    fprintf(stderr, "%-40s %s\n", #fn, check_failures == before_ ? "ok" : "FAILED"); \
  } while (0)

#define CHECK_DONE()                                                                   \
  (fprintf(stderr, "%d checks, %d failed\n", check_count, check_failures), check_failures ? 1 : 0)

#endif
