/* minimize.c — prs_minimize over NLopt (see prs_opt.h).
 *
 * NLopt's objective signature carries no way to stop but
 * nlopt_force_stop(opt), so the adapters below keep the nlopt_opt in their
 * context and call it when the prsh callback sets *stop. The best point is
 * tracked here as well as by NLopt: after a forced stop NLopt returns
 * NLOPT_FORCED_STOP and, for some algorithms, leaves x at the last point
 * tried rather than the best. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <stdio.h>
#include <string.h>

#include <nlopt.h>

#include "prs_opt.h"

typedef struct {
  nlopt_opt opt;
  prs_opt_fn fn;
  void *ud;
  int *stopped;
  /* objective only: the best feasible-or-not value seen, for forced stops */
  double *best_x, best_f;
  int n, nevals, is_objective;
} adapter;

static double call(unsigned n, const double *x, double *grad, void *data) {
  adapter *a = data;
  (void)grad; /* derivative-free algorithms only: prs_minimize refuses the others */
  if (*a->stopped) return HUGE_VAL;
  int stop = 0;
  double v = a->fn(x, (int)n, a->ud, &stop);
  if (stop) {
    *a->stopped = 1;
    nlopt_force_stop(a->opt);
    return HUGE_VAL;
  }
  if (a->is_objective) {
    a->nevals++;
    if (!(v >= a->best_f) && v == v) {
      a->best_f = v;
      memcpy(a->best_x, x, n * sizeof *x);
    }
  }
  return v;
}

int prs_opt_algorithm_info(const char *name, int *global, int *constrained) {
  if (!name) return 0;
  nlopt_algorithm alg = nlopt_algorithm_from_string(name);
  if ((int)alg < 0 || strcmp(nlopt_algorithm_to_string(alg), name)) return 0;
  if (name[1] == 'D') return 0; /* LD_, GD_: need gradients prsh does not provide */
  if (global) *global = name[0] == 'G';
  if (constrained)
    *constrained = alg == NLOPT_LN_COBYLA || alg == NLOPT_GN_ISRES || alg == NLOPT_AUGLAG ||
                   alg == NLOPT_AUGLAG_EQ || alg == NLOPT_GN_AGS;
  return 1;
}

const char *prs_opt_nlopt_version(void) {
  static char v[32];
  int a, b, c;
  nlopt_version(&a, &b, &c);
  snprintf(v, sizeof v, "%d.%d.%d", a, b, c);
  return v;
}

static prs_opt_stop why_of(nlopt_result r) {
  switch (r) {
  case NLOPT_MAXEVAL_REACHED: return PRS_OPT_MAXEVAL;
  case NLOPT_MAXTIME_REACHED: return PRS_OPT_MAXTIME;
  case NLOPT_STOPVAL_REACHED: return PRS_OPT_STOPVAL;
  case NLOPT_FORCED_STOP: return PRS_OPT_STOPPED;
  default: return PRS_OPT_CONVERGED;
  }
}

#define X(field, ty, lo, hi, u, d) PRS_PARAM(prs_opt_problem, field, ty, lo, hi, u, d)
_Static_assert(sizeof(unsigned) == sizeof(uint32_t), "population and seed are read as uint32_t");
const prs_param_info prs_opt_problem_table[] = {
    X(maxeval, PRS_PT_INT, -2147483647.0, 2147483647.0, "", "objective evaluations at most (<= 0 with maxtime = 0: 1000 n)"),
    X(maxtime, PRS_PT_DOUBLE, 0, 0, "s", "wall time at most (0 = none)"),
    X(xtol_rel, PRS_PT_DOUBLE, 0, 0, "", "relative tolerance on x (0 = unused)"),
    X(ftol_rel, PRS_PT_DOUBLE, 0, 0, "", "relative tolerance on f (0 = unused)"),
    X(ftol_abs, PRS_PT_DOUBLE, 0, 0, "", "absolute tolerance on f (0 = unused)"),
    X(stopval, PRS_PT_DOUBLE, 0, 0, "", "stop when f <= stopval (0 = unused)"),
    X(population, PRS_PT_U32, 0, 2147483647.0, "", "stochastic globals' population (0 = NLopt's)"),
    X(seed, PRS_PT_U32, 0, 2147483647.0, "", "stochastic globals' seed"),
    {.name = "constraint_tol", .offset = offsetof(prs_opt_problem, cons_tol), .unit = "", .type = PRS_PT_DOUBLE,
     .doc = "tolerance of each constraint"},
    {.name = NULL}};
#undef X

void prs_opt_problem_default(prs_opt_problem *p) {
  memset(p, 0, sizeof *p);
  p->algorithm = "LN_BOBYQA";
  p->xtol_rel = 1e-8;
  p->cons_tol = 1e-8;
  p->seed = 1;
}

int prs_minimize(const prs_opt_problem *p, double *x, prs_opt_result *res, prs_error *err) {
  int global = 0, constrained = 0;
  if (!prs_opt_algorithm_info(p->algorithm, &global, &constrained))
    return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL,
                         "unknown or gradient-based algorithm '%s' (derivative-free NLopt names: LN_BOBYQA, "
                         "LN_COBYLA, LN_NELDERMEAD, LN_SBPLX, GN_DIRECT_L, GN_CRS2_LM, GN_ISRES, GN_ESCH, ...)",
                         p->algorithm ? p->algorithm : "(none)"), -1;
  if (p->n < 1 || p->n > PRS_OPT_NMAX)
    return prs_error_set(err, PRS_DOM_SIM, PRS_ELIMIT, "%d variables (1 to %d)", p->n, PRS_OPT_NMAX), -1;
  if (p->maxeval <= 0 && !(p->maxtime > 0))
    return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "unbounded run: give maxeval > 0 or maxtime > 0"), -1;
  if (p->ncons > 0 && !constrained)
    return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL,
                         "%s takes no inequality constraints (use LN_COBYLA, GN_ISRES or AUGLAG)", p->algorithm), -1;
  for (int i = 0; i < p->n; i++) {
    int finite = p->lower && p->upper && isfinite(p->lower[i]) && isfinite(p->upper[i]);
    if (global && !finite)
      return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "%s is global: it needs finite lower and upper bounds "
                           "(variable %d has none)", p->algorithm, i + 1), -1;
    if (p->lower && p->upper && !(p->lower[i] < p->upper[i]))
      return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "variable %d: lower %g not below upper %g", i + 1,
                           p->lower[i], p->upper[i]), -1;
    if (!isfinite(x[i]) || (p->lower && x[i] < p->lower[i]) || (p->upper && x[i] > p->upper[i]))
      return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "x0[%d] = %g is outside its bounds [%g, %g]", i + 1, x[i],
                           p->lower ? p->lower[i] : -HUGE_VAL, p->upper ? p->upper[i] : HUGE_VAL), -1;
  }
  nlopt_opt opt = nlopt_create(nlopt_algorithm_from_string(p->algorithm), (unsigned)p->n);
  nlopt_opt local = NULL;
  adapter *ca = NULL;
  double best_x[PRS_OPT_NMAX];
  int stopped = 0, rc = -1;
  if (!opt) return prs_error_set(err, PRS_DOM_SIM, PRS_ENOMEM, "out of memory creating the optimiser"), -1;
  nlopt_srand(p->seed ? p->seed : 1);
  adapter fa = {opt, p->f, p->f_ud, &stopped, best_x, HUGE_VAL, p->n, 0, 1};
  memcpy(best_x, x, (size_t)p->n * sizeof *x);
  nlopt_set_min_objective(opt, call, &fa);
  if (p->lower) nlopt_set_lower_bounds(opt, p->lower);
  if (p->upper) nlopt_set_upper_bounds(opt, p->upper);
  if (p->maxeval > 0) nlopt_set_maxeval(opt, p->maxeval);
  if (p->maxtime > 0) nlopt_set_maxtime(opt, p->maxtime);
  if (p->xtol_rel > 0) nlopt_set_xtol_rel(opt, p->xtol_rel);
  if (p->ftol_rel > 0) nlopt_set_ftol_rel(opt, p->ftol_rel);
  if (p->ftol_abs > 0) nlopt_set_ftol_abs(opt, p->ftol_abs);
  if (p->stopval != 0) nlopt_set_stopval(opt, p->stopval);
  if (p->step) nlopt_set_initial_step(opt, p->step);
  if (p->population) nlopt_set_population(opt, p->population);
  const char *lname = p->local_algorithm ? p->local_algorithm : "LN_BOBYQA";
  if (!strncmp(p->algorithm, "AUGLAG", 6) || strstr(p->algorithm, "MLSL")) {
    if (!prs_opt_algorithm_info(lname, NULL, NULL)) {
      prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "unknown local algorithm '%s'", lname);
      goto out;
    }
    local = nlopt_create(nlopt_algorithm_from_string(lname), (unsigned)p->n);
    if (!local) goto oom;
    nlopt_set_xtol_rel(local, p->xtol_rel > 0 ? p->xtol_rel : 1e-6);
    nlopt_set_local_optimizer(opt, local);
  }
  if (p->ncons > 0) {
    ca = calloc((size_t)p->ncons, sizeof *ca);
    if (!ca) goto oom;
    for (int k = 0; k < p->ncons; k++) {
      ca[k] = (adapter){opt, p->cons[k], p->cons_ud ? p->cons_ud[k] : NULL, &stopped, NULL, 0, p->n, 0, 0};
      if (nlopt_add_inequality_constraint(opt, call, &ca[k], p->cons_tol > 0 ? p->cons_tol : 1e-8) < 0) goto oom;
    }
  }
  double f = HUGE_VAL;
  nlopt_result r = nlopt_optimize(opt, x, &f);
  res->nevals = fa.nevals;
  res->reason = nlopt_result_to_string(r);
  res->why = why_of(r);
  if (stopped || r == NLOPT_FORCED_STOP) {
    res->why = PRS_OPT_STOPPED;
    /* with constraints the best objective seen may be infeasible: keep NLopt's x then */
    if (p->ncons == 0 && fa.best_f < HUGE_VAL) memcpy(x, best_x, (size_t)p->n * sizeof *x), f = fa.best_f;
  } else if (r < 0) {
    prs_error_set(err, PRS_DOM_SIM, r == NLOPT_OUT_OF_MEMORY ? PRS_ENOMEM : PRS_ENOCONV,
                  "NLopt %s failed: %s%s%s after %d evaluations", p->algorithm, nlopt_result_to_string(r),
                  nlopt_get_errmsg(opt) ? ": " : "", nlopt_get_errmsg(opt) ? nlopt_get_errmsg(opt) : "", fa.nevals);
    goto out;
  }
  res->f = f;
  rc = 0;
  goto out;
oom:
  prs_error_set(err, PRS_DOM_SIM, PRS_ENOMEM, "out of memory setting up the optimiser");
out:
  free(ca);
  if (local) nlopt_destroy(local);
  nlopt_destroy(opt);
  return rc;
}
