/* kdesign.c — the poses to measure for a kinematic calibration
 * (prs_kcal_design_run in prs_kcal.h).
 *
 * Candidates are drawn uniformly in a box around home (pz, psi, theta) and
 * kept only when m:check's pose checks pass with the default limits
 * (reachability, stroke, flexures, singularity: prs_check_pose, the same
 * code m:check runs), so a designed pose is one the machine may be sent to.
 * Each candidate contributes its block of the scaled identification
 * Jacobian (prs_kcal_block, at the model's own geometry: the design is for
 * the machine we believe in, the errors being small), and prs_design_select
 * picks n of them D-optimally. The comparison is honest: the median index
 * of random selections of n of the SAME candidates. */
#include "prs_check.h"
#include "prs_kcal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void prs_kcal_design_opts_default(prs_kcal_design_opts *o) {
  memset(o, 0, sizeof *o);
  prs_kcal_select(NULL, o->free, NULL);
  memset(o->mask, 1, sizeof o->mask);
  for (int c = 0; c < PRS_KC_NCOL; c++) o->sigma[c] = c < 3 ? 1e-6 : 5e-6;
  o->ncand = 400;
  o->dz = 3e-3;
  o->tilt = 2.5 * M_PI / 180;
  o->nrandom = 51;
  o->seed = 0x9E3779B97F4A7C15ull;
  prs_design_opts_default(&o->design);
}

const prs_param_info prs_kcal_design_settings_table[] = {
    {.name = "candidates", .offset = offsetof(prs_kcal_design_settings, ncand), .type = PRS_PT_INT, .lo = 1, .hi = 100000, .doc = "candidate poses"},
    {.name = "random", .offset = offsetof(prs_kcal_design_settings, nrandom), .type = PRS_PT_INT, .lo = 0, .hi = 10000, .doc = "random selections compared"},
    {.name = "dz", .offset = offsetof(prs_kcal_design_settings, dz), .unit = "m", .lo = 0, .hi = 0.05, .doc = "pz range about home"},
    {.name = "tilt", .offset = offsetof(prs_kcal_design_settings, tilt), .unit = "rad", .lo = 0, .hi = 0.5, .doc = "psi, theta range"},
    {.name = "seed", .offset = offsetof(prs_kcal_design_settings, seed), .type = PRS_PT_U32, .doc = "random seed"},
    {0}};

void prs_kcal_design_settings_default(prs_kcal_design_settings *s) {
  prs_kcal_design_opts o;
  prs_kcal_design_opts_default(&o);
  *s = (prs_kcal_design_settings){.ncand = o.ncand, .nrandom = o.nrandom, .dz = o.dz, .tilt = o.tilt, .seed = 12345};
}

void prs_kcal_design_settings_apply(const prs_kcal_design_settings *s, prs_kcal_design_opts *o) {
  o->ncand = s->ncand, o->nrandom = s->nrandom, o->dz = s->dz, o->tilt = s->tilt;
  o->seed = (unsigned long long)s->seed + 1;
}

void prs_kcal_design_free(prs_kcal_design *d) {
  if (!d) return;
  free(d->s), free(d->pose);
  d->s = NULL, d->pose = NULL;
}

static double urand(unsigned long long *st) { /* xorshift64*: deterministic for a seed */
  *st ^= *st >> 12, *st ^= *st << 25, *st ^= *st >> 27;
  return (double)((*st * 2685821657736338717ull) >> 11) / 9007199254740992.0;
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

prs_status prs_kcal_design_run(const prs_model *m, int n, const prs_kcal_design_opts *o_in, prs_kcal_design *out,
                               prs_error *err) {
  memset(out, 0, sizeof *out);
  prs_kcal_design_opts od;
  if (!o_in) prs_kcal_design_opts_default(&od);
  const prs_kcal_design_opts *o = o_in ? o_in : &od;
  int nf = 0, rows = 0;
  for (int k = 0; k < PRS_KC_NPAR; k++) nf += o->free[k] != 0;
  for (int c = 0; c < PRS_KC_NCOL; c++) rows += o->mask[c] != 0;
  if (!nf || !rows) return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "no free parameter or no measured column");
  if (o->ncand < 1 || o->ncand > 100000)
    return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "%d candidates (1..100000)", o->ncand);
  if (n < 1 || n > o->ncand)
    return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "cannot choose %d of %d candidates", n, o->ncand);
  if (!(o->dz >= 0 && o->tilt >= 0 && isfinite(o->dz) && isfinite(o->tilt)))
    return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "sampling box dz = %g m, tilt = %g rad", o->dz, o->tilt);
  double th[PRS_KC_NPAR];
  prs_kcal_from_geometry(&m->p, &m->g, th);
  prs_limits lim;
  prs_limits_default(&lim);
  double *B = malloc(sizeof(double) * (size_t)o->ncand * rows * nf), *S = malloc(sizeof(double[3]) * (size_t)o->ncand);
  prs_pose *Q = malloc(sizeof(prs_pose) * (size_t)o->ncand);
  int *sel = malloc(sizeof(int) * (size_t)n), *rs = malloc(sizeof(int) * (size_t)o->ncand);
  double *ri = malloc(sizeof(double) * (size_t)(o->nrandom > 0 ? o->nrandom : 1) * 2);
  prs_status rc = PRS_OK;
  if (!B || !S || !Q || !sel || !rs || !ri) {
    rc = prs_error_set(err, PRS_DOM_SIM, PRS_ENOMEM, "out of memory for %d candidates", o->ncand);
    goto done;
  }
  unsigned long long st = o->seed ? o->seed : 1;
  int nc = 0, tries = 0;
  while (nc < o->ncand && tries < 100 * o->ncand) {
    tries++;
    double pz = m->pz_home + o->dz * (2 * urand(&st) - 1), psi = o->tilt * (2 * urand(&st) - 1),
           theta = o->tilt * (2 * urand(&st) - 1);
    prs_violation v[1];
    if (prs_check_pose(m, &lim, pz, psi, theta, v, 1) != 0) continue;
    prs_pose q = {0, 0, pz, psi, theta, 0};
    double s[3];
    prs_error e1;
    if (prs_ik_pose(m, &q, s, &e1)) continue;
    int r = 0;
    if (prs_kcal_block(m, th, o->free, s, o->mask, o->sigma, B + (size_t)nc * rows * nf, &r, &e1)) continue;
    memcpy(S + 3 * (size_t)nc, s, sizeof s);
    Q[nc++] = q;
  }
  if (nc < n) {
    rc = prs_error_set(err, PRS_DOM_SIM, PRS_ELIMIT,
                       "only %d of %d sampled poses pass the checks (pz +- %g mm, tilt +- %g deg): fewer than the %d "
                       "asked for",
                       nc, tries, o->dz * 1e3, o->tilt * 180 / M_PI, n);
    goto done;
  }
  out->ncand = nc;
  if ((rc = prs_design_select(B, nc, rows, nf, n, &o->design, sel, &out->index, &out->smin, &out->rank, err))) goto done;
  /* random selections of the same candidates: partial Fisher-Yates */
  for (int k = 0; k < o->nrandom; k++) {
    for (int c = 0; c < nc; c++) rs[c] = c;
    for (int q = 0; q < n; q++) {
      int j = q + (int)(urand(&st) * (nc - q));
      int t = rs[q];
      rs[q] = rs[j], rs[j] = t;
    }
    if ((rc = prs_design_index(B, nc, rows, nf, rs, n, o->design.rank_tol, &ri[k], &ri[o->nrandom + k], NULL, err)))
      goto done;
  }
  if (o->nrandom > 0) {
    qsort(ri, (size_t)o->nrandom, sizeof *ri, cmp_double);
    qsort(ri + o->nrandom, (size_t)o->nrandom, sizeof *ri, cmp_double);
    out->random_index = ri[o->nrandom / 2];
    out->random_smin = ri[o->nrandom + o->nrandom / 2];
  }
  out->s = malloc(sizeof(double[3]) * (size_t)n);
  out->pose = malloc(sizeof(prs_pose) * (size_t)n);
  if (!out->s || !out->pose) {
    prs_kcal_design_free(out);
    rc = prs_error_set(err, PRS_DOM_SIM, PRS_ENOMEM, "out of memory");
    goto done;
  }
  out->n = n;
  for (int q = 0; q < n; q++) {
    memcpy(out->s[q], S + 3 * (size_t)sel[q], sizeof out->s[q]);
    out->pose[q] = Q[sel[q]];
  }
done:
  free(B), free(S), free(Q), free(sel), free(rs), free(ri);
  return rc;
}
