/* qrng.c — quasi-random sequences for study designs, from GSL's gsl_qrng
 * (see prs_opt.h). GSL's own limits hold: Sobol up to 40 dimensions,
 * Niederreiter (base 2) up to 12, Halton up to 1229. */
#include <string.h>

#include <gsl/gsl_errno.h>
#include <gsl/gsl_qrng.h>

#include "prs_opt.h"

static const struct {
  const char *name;
  int max_dim;
} kinds[] = {{"sobol", 40}, {"niederreiter", 12}, {"halton", 1229}};

static const gsl_qrng_type *type_of(const char *kind) {
  if (!strcmp(kind, "sobol")) return gsl_qrng_sobol;
  if (!strcmp(kind, "niederreiter")) return gsl_qrng_niederreiter_2;
  if (!strcmp(kind, "halton")) return gsl_qrng_halton;
  return NULL;
}

int prs_qrng_max_dim(const char *kind) {
  for (size_t i = 0; kind && i < sizeof kinds / sizeof kinds[0]; i++)
    if (!strcmp(kinds[i].name, kind)) return kinds[i].max_dim;
  return 0;
}

int prs_qrng_fill(const char *kind, int dim, size_t n, size_t skip, double *out, prs_error *err) {
  int max = prs_qrng_max_dim(kind);
  if (!max)
    return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "unknown sequence '%s' (sobol, niederreiter, halton)",
                         kind ? kind : "(none)"), -1;
  if (dim < 1 || dim > max)
    return prs_error_set(err, PRS_DOM_SIM, PRS_ELIMIT, "%s: %d dimensions (GSL's %s takes 1 to %d)", kind, dim, kind,
                         max), -1;
  /* GSL's default handler abort()s; prsh never aborts (its codes are checked) */
  gsl_set_error_handler_off();
  gsl_qrng *q = gsl_qrng_alloc(type_of(kind), (unsigned)dim);
  if (!q) return prs_error_set(err, PRS_DOM_SIM, PRS_ENOMEM, "out of memory for a %d-dimensional %s", dim, kind), -1;
  double tmp[1229];
  int bad = 0;
  /* GSL's Sobol and Niederreiter generators start after the origin (their
   * first point is 0.5, ...); the nets' balance (one point in each 1/2^m of
   * every coordinate for the first 2^m points) counts it, so it is point 0 here */
  int net = strcmp(kind, "halton") != 0;
  size_t i = 0;
  if (net && skip == 0 && n > 0) memset(out, 0, (size_t)dim * sizeof *out), i = 1;
  for (size_t k = 0; k + (net ? 1 : 0) < skip && !bad; k++) bad = gsl_qrng_get(q, tmp) != GSL_SUCCESS;
  for (; i < n && !bad; i++) bad = gsl_qrng_get(q, out + i * (size_t)dim) != GSL_SUCCESS;
  gsl_qrng_free(q);
  if (bad)
    return prs_error_set(err, PRS_DOM_SIM, PRS_ELIMIT, "%s: %zu points after %zu exceed the sequence's length",
                         kind, n, skip), -1;
  return 0;
}
