/* prs_opt.h — optimisation (NLopt) and quasi-random sequences (GSL) for
 * studies, behind one small C API so that nothing else includes nlopt.h or
 * gsl_qrng.h (DESIGN.md: maintained libraries enter behind a C API).
 *
 * prs_minimize runs one NLopt algorithm, always bounded: a zero maxeval and
 * maxtime are refused, because an optimiser left to its own stopping rules
 * on a noisy simulation can run for hours. The objective and the
 * constraints are C callbacks; a callback that cannot go on (a Lua error,
 * Ctrl-C) sets *stop and the run ends with PRS_OPT_STOPPED via
 * nlopt_force_stop. Constraints are inequalities c(x) <= 0. */
#ifndef PRS_OPT_H
#define PRS_OPT_H

#include <stddef.h>

#include "prs_error.h"
#include "prs_names.h"

/* f(x) -> value; set *stop = 1 to end the run (the value is ignored then). */
typedef double (*prs_opt_fn)(const double *x, int n, void *ud, int *stop);

typedef struct {
  int n;                 /* variables, 1..PRS_OPT_NMAX */
  const char *algorithm; /* NLopt's name without NLOPT_: "LN_BOBYQA", "GN_DIRECT_L", ... */
  prs_opt_fn f;          /* minimised */
  void *f_ud;
  int ncons;             /* inequality constraints c_k(x) <= 0 */
  prs_opt_fn *cons;
  void **cons_ud;
  double cons_tol;       /* tolerance of each constraint (0 = 1e-8) */
  const double *lower, *upper; /* n each; NULL = unbounded (globals need both) */
  int maxeval;           /* > 0, or maxtime > 0 */
  double maxtime;        /* seconds, 0 = none */
  double xtol_rel, ftol_rel, ftol_abs, stopval; /* 0 = unused (stopval: -HUGE_VAL) */
  const double *step;    /* initial step per variable, NULL = NLopt's */
  unsigned population;   /* 0 = NLopt's default */
  unsigned seed;         /* for the stochastic globals (CRS, ISRES, MLSL) */
  const char *local_algorithm; /* for MLSL/AUGLAG: the local one; NULL = LN_BOBYQA */
} prs_opt_problem;

#define PRS_OPT_NMAX 64

/* The defaults of the scalars (what prs.opt.minimize documents): algorithm
 * LN_BOBYQA, xtol_rel 1e-8, cons_tol 1e-8, seed 1, the rest 0 / NULL.
 * The table names the scalars for the Lua binding: maxeval, maxtime,
 * xtol_rel, ftol_rel, ftol_abs, stopval, population, seed, constraint_tol. */
void prs_opt_problem_default(prs_opt_problem *p);
extern const prs_param_info prs_opt_problem_table[];

typedef enum { PRS_OPT_CONVERGED = 0, PRS_OPT_MAXEVAL, PRS_OPT_MAXTIME, PRS_OPT_STOPVAL, PRS_OPT_STOPPED } prs_opt_stop;

typedef struct {
  double f;         /* best value found */
  int nevals;       /* objective evaluations */
  prs_opt_stop why; /* why it ended */
  const char *reason; /* NLopt's result as text ("XTOL_REACHED", "MAXEVAL_REACHED", ...) */
} prs_opt_result;

/* x: n values in (x0) and out (the best point). Returns 0, or -1 with err
 * (PRS_EINVAL: unknown algorithm, bad bounds, no bound on the run; PRS_ENOMEM;
 * PRS_ENOCONV: NLopt's failure, e.g. a roundoff-limited run, with its text). A
 * forced stop is not an error here: res->why says so and x is the best point
 * seen. */
int prs_minimize(const prs_opt_problem *p, double *x, prs_opt_result *res, prs_error *err);

/* Whether name is an NLopt algorithm; *global, *constrained (may be NULL)
 * say whether it needs finite bounds and whether it takes inequality
 * constraints. */
int prs_opt_algorithm_info(const char *name, int *global, int *constrained);
/* The NLopt version as "2.7.1" (static storage). */
const char *prs_opt_nlopt_version(void);

/* ---- quasi-random sequences (GSL gsl_qrng) ---------------------------
 * kind: "sobol" (dim 1..40), "niederreiter" (1..12), "halton" (1..1229).
 * Fills out[i*dim + j] (row i, coordinate j) with points skip .. skip+n-1 of
 * the sequence in [0,1)^dim. Sobol's first point is the origin; its first
 * n = 2^m points (skip = 0) have exactly one point in each of the 2^m
 * intervals [k/2^m, (k+1)/2^m) of every coordinate. */
int prs_qrng_fill(const char *kind, int dim, size_t n, size_t skip, double *out, prs_error *err);
int prs_qrng_max_dim(const char *kind); /* 0 for an unknown kind */

#endif
