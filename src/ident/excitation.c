/* excitation.c — an optimal periodic excitation for the dynamic
 * identification: a finite Fourier series per slider, its coefficients
 * chosen by NLopt (prs_minimize) for the condition number of the stacked
 * base regressor, inside the machine's checks.
 *
 * Why slider coordinates: the series is then the motion itself, band-limited
 * to its last harmonic and exactly periodic, which is what makes dynamic.c's
 * spectral differentiation exact; a series in pose coordinates would reach
 * the sliders through the IK with every harmonic. Why the condition number
 * with unit-norm columns: it bounds the relative error amplification of the
 * least squares whatever the parameters' units (Gautier & Khalil's
 * criterion with column scaling).
 *
 * The checks during the search are those of prs_check_joint (reach, stroke,
 * flexures, singularity) on nstates samples of one period, with the analytic
 * velocity and acceleration against v_max and a_max, and the nominal
 * model's motor torque against tau_max (the current limit), each limit used
 * at `margin`; a violation is a penalty proportional to its relative excess,
 * so the search can leave an infeasible region. The result is then checked
 * like any profile (prs_check_profile at 1 ms, full limits) and refused if
 * anything fails. */
#include "prs_ident.h"
#include "prs_linalg.h"
#include "prs_opt.h"

#include <gsl/gsl_rng.h>
#include <stdint.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>


#define X(field, ty, lo, hi, u, d) PRS_PARAM(prs_ident_excite_opts, field, ty, lo, hi, u, d)
_Static_assert(sizeof(unsigned) == sizeof(uint32_t), "seed is read as a uint32_t");
const prs_param_info prs_ident_excite_table[] = {
    X(harmonics, PRS_PT_INT, 1, PRS_IDENT_HMAX, "", "harmonics of f0 per axis"),
    X(f0, PRS_PT_DOUBLE, 0, 0, "Hz", "base frequency (> 0)"),
    X(periods, PRS_PT_INT, 1, 2147483647.0, "", "duration = periods / f0"),
    X(nstates, PRS_PT_INT, -2147483647.0, 2147483647.0, "", "samples per period in the condition number"),
    X(maxeval, PRS_PT_INT, -2147483647.0, 2147483647.0, "", "NLopt evaluations"),
    X(tau_max, PRS_PT_DOUBLE, 0, 0, "N m", "largest nominal motor torque (> 0)"),
    X(margin, PRS_PT_DOUBLE, 0, 0, "", "fraction of every limit used, in (0, 1]"),
    X(seed, PRS_PT_U32, 0, 2147483647.0, "", "start point"),
    {.name = NULL}};
#undef X

void prs_ident_excite_opts_default(prs_ident_excite_opts *o) {
  memset(o, 0, sizeof *o);
  o->harmonics = 5;
  o->f0 = 0.5;
  o->periods = 5;
  o->nstates = 60;
  o->maxeval = 400;
  o->seed = 1;
  o->tau_max = 0.3;
  o->margin = 0.9;
  prs_limits_default(&o->lim);
  o->algorithm = "LN_SBPLX";
}

typedef struct {
  const prs_model *m;
  const prs_ident_cfg *c;
  const prs_ident_base *b;
  const double *pi;
  const prs_ident_excite_opts *o;
  prs_limits lim; /* at margin */
  double *W;      /* 3 ns x nb */
  double tau_peak;
  prs_state st;
} ectx;

static void motion(const ectx *e, const double *x, double t, double s[3], double sd[3], double sdd[3]) {
  int H = e->o->harmonics;
  double w0 = 2 * M_PI * e->o->f0;
  for (int i = 0; i < 3; i++) {
    s[i] = e->m->g.s_rest[i], sd[i] = sdd[i] = 0;
    for (int k = 1; k <= H; k++) {
      double a = x[(i * H + k - 1) * 2], b = x[(i * H + k - 1) * 2 + 1], w = k * w0, sn = sin(w * t), cs = cos(w * t);
      s[i] += a * sn + b * cs;
      sd[i] += w * (a * cs - b * sn);
      sdd[i] -= w * w * (a * sn + b * cs);
    }
  }
}

/* penalty (0 = inside every limit) and the condition number */
static double evaluate(ectx *e, const double *x, double *cond) {
  const prs_ident_excite_opts *o = e->o;
  int ns = o->nstates, nb = e->b->nb;
  double pen = 0, T = 1 / o->f0;
  e->tau_peak = 0;
  const prs_pose *guess = &e->m->home;
  for (int k = 0; k < ns; k++) {
    double s[3], sd[3], sdd[3];
    motion(e, x, k * T / ns, s, sd, sdd);
    for (int i = 0; i < 3; i++) {
      pen += fmax(0, fabs(sd[i]) / e->lim.v_max - 1) + fmax(0, fabs(sdd[i]) / e->lim.a_max - 1);
    }
    prs_violation v[8];
    int nv = prs_check_joint(e->m, &e->lim, s, v, 8);
    for (int q = 0; q < nv && q < 8; q++) {
      if (v[q].kind == PRS_LIM_REACH || !isfinite(v[q].value)) {
        pen += 10;
        continue;
      }
      double scale = v[q].kind == PRS_LIM_STROKE ? e->lim.s_max - e->lim.s_min : fabs(v[q].limit);
      pen += fabs(fabs(v[q].value) - fabs(v[q].limit)) / (scale > 0 ? scale : 1);
    }
    prs_error err;
    if (nv < 0 || prs_state_update(e->m, &e->st, s, sd, guess, &err)) {
      *cond = 1e12;
      return pen + 10;
    }
    guess = NULL;
    double Y[3][PRS_IDENT_NP];
    prs_ident_regressor(e->m, e->c, &e->st, sdd, Y);
    for (int i = 0; i < 3; i++) {
      double tau = 0;
      for (int j = 0; j < PRS_IDENT_NP; j++) tau += Y[i][j] * e->pi[j];
      e->tau_peak = fmax(e->tau_peak, fabs(tau));
      for (int j = 0; j < nb; j++) e->W[(3 * k + i) * nb + j] = Y[i][e->b->ind[j]];
    }
  }
  pen += fmax(0, e->tau_peak / (o->tau_max * o->margin) - 1);
  for (int j = 0; j < nb; j++) {
    double n = 0;
    for (int r = 0; r < 3 * ns; r++) n += e->W[r * nb + j] * e->W[r * nb + j];
    n = sqrt(n);
    for (int r = 0; r < 3 * ns; r++) e->W[r * nb + j] = n > 0 ? e->W[r * nb + j] / n : 0;
  }
  double sv[PRS_IDENT_NP];
  char msg[96];
  if (prs_la_svd(3 * ns, nb, e->W, sv, msg, sizeof msg) || !(sv[nb - 1] > 0)) *cond = 1e12;
  else *cond = fmin(sv[0] / sv[nb - 1], 1e12);
  return pen;
}

static double objective(const double *x, int n, void *ud, int *stop) {
  (void)n, (void)stop;
  double cond;
  double pen = evaluate(ud, x, &cond);
  return log10(cond) + 10 * pen;
}

prs_profile *prs_ident_excitation(const prs_model *m, const prs_ident_cfg *c, const prs_ident_base *b,
                                  const double pi_nom[PRS_IDENT_NP], const prs_ident_excite_opts *o,
                                  prs_ident_excite_result *r, prs_error *err) {
  memset(r, 0, sizeof *r);
  int H = o->harmonics;
  if (H < 1 || H > PRS_IDENT_HMAX) return prs_fail(err, PRS_EINVAL, "harmonics = %d must be 1..%d", H, PRS_IDENT_HMAX), NULL;
  if (!(o->f0 > 0 && isfinite(o->f0))) return prs_fail(err, PRS_EINVAL, "f0 = %g Hz must be > 0", o->f0), NULL;
  if (o->periods < 1) return prs_fail(err, PRS_EINVAL, "periods = %d must be >= 1", o->periods), NULL;
  if (o->nstates * 3 < 2 * b->nb)
    return prs_fail(err, PRS_EINVAL, "nstates = %d: at least %d samples per period for %d base parameters", o->nstates,
                    (2 * b->nb + 2) / 3, b->nb), NULL;
  if (!(o->margin > 0 && o->margin <= 1)) return prs_fail(err, PRS_EINVAL, "margin = %g must be in (0, 1]", o->margin), NULL;
  if (!(o->tau_max > 0)) return prs_fail(err, PRS_EINVAL, "tau_max = %g N m must be > 0", o->tau_max), NULL;
  if (prs_limits_validate(&o->lim, err)) return NULL;
  ectx e = {.m = m, .c = c, .b = b, .pi = pi_nom, .o = o, .lim = o->lim};
  memset(&e.st, 0, sizeof e.st);
  /* the limits at margin: the stroke shrunk about its centre */
  double mid = 0.5 * (o->lim.s_min + o->lim.s_max), hw = 0.5 * (o->lim.s_max - o->lim.s_min) * o->margin;
  e.lim.s_min = mid - hw, e.lim.s_max = mid + hw;
  e.lim.alpha_max *= o->margin, e.lim.beta_bend_max *= o->margin, e.lim.beta_tors_max *= o->margin;
  e.lim.v_max *= o->margin, e.lim.a_max *= o->margin, e.lim.cond_max /= o->margin;
  e.W = malloc(3 * (size_t)o->nstates * b->nb * sizeof(double));
  if (!e.W) return prs_fail(err, PRS_ENOMEM, "out of memory"), NULL;
  int n = 6 * H;
  double x[PRS_OPT_NMAX], lo[PRS_OPT_NMAX], hi[PRS_OPT_NMAX], step[PRS_OPT_NMAX];
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(rng, o->seed);
  /* the start: random coefficients falling as 1/k^2 (bounded acceleration), scaled
   * down until the sampled motion passes the checks */
  double A0 = 0.25 * hw;
  for (int i = 0; i < 3; i++)
    for (int k = 1; k <= H; k++)
      for (int q = 0; q < 2; q++) {
        int j = (i * H + k - 1) * 2 + q;
        x[j] = A0 * (2 * gsl_rng_uniform(rng) - 1) / (k * k);
        lo[j] = -hw / k, hi[j] = hw / k;
        step[j] = 0.2 * hw / k;
      }
  gsl_rng_free(rng);
  double cond;
  for (int tries = 0; tries < 30 && evaluate(&e, x, &cond) > 0; tries++)
    for (int j = 0; j < n; j++) x[j] *= 0.7;
  evaluate(&e, x, &r->cond0);
  prs_opt_problem pb = {.n = n, .algorithm = o->algorithm ? o->algorithm : "LN_SBPLX", .f = objective, .f_ud = &e,
                        .lower = lo, .upper = hi, .maxeval = o->maxeval, .step = step, .xtol_rel = 1e-4};
  prs_opt_result res;
  if (prs_minimize(&pb, x, &res, err)) {
    free(e.W);
    return NULL;
  }
  double pen = evaluate(&e, x, &r->cond);
  r->tau_peak = e.tau_peak;
  r->nevals = res.nevals;
  snprintf(r->reason, sizeof r->reason, "%s", res.reason ? res.reason : "");
  free(e.W);
  if (pen > 0)
    return prs_fail(err, PRS_ELIMIT,
                    "no excitation inside the limits found in %d evaluations (penalty %.3g): lower the harmonics or "
                    "f0, or raise maxeval",
                    res.nevals, pen), NULL;
  prs_sine_comp comp[3 * PRS_IDENT_HMAX];
  for (int i = 0; i < 3; i++)
    for (int k = 1; k <= H; k++) {
      double a = x[(i * H + k - 1) * 2], bb = x[(i * H + k - 1) * 2 + 1];
      r->a[i][k - 1] = a, r->b[i][k - 1] = bb;
      comp[i * H + k - 1] = (prs_sine_comp){.axis = i, .amp = hypot(a, bb), .freq = k * o->f0, .phase = atan2(bb, a)};
    }
  prs_profile *p = prs_profile_multisine(PRS_JOINT, m->g.s_rest, 3 * H, comp, o->periods / o->f0, err);
  if (!p) return NULL;
  prs_violation v[4];
  int nv = prs_check_profile_opts(m, &o->lim, p, NULL, v, 4, err);
  if (nv < 0) {
    prs_profile_free(p);
    return NULL;
  }
  r->nviol = nv;
  if (nv > 0) {
    prs_fail(err, PRS_ELIMIT, "the optimised excitation fails its check (%d violations; first: %s)", nv,
                  v[0].msg);
    prs_profile_free(p);
    return NULL;
  }
  return p;
}
