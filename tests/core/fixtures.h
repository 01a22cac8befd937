/* fixtures.h — shared helpers of the core tests: the default model, a
 * deterministic random generator and poses around home. */
#ifndef PRS_TEST_FIXTURES_H
#define PRS_TEST_FIXTURES_H

#include "prs_model.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static inline double urand(double lo, double hi) { /* xorshift64*, deterministic */
  rng_state ^= rng_state >> 12;
  rng_state ^= rng_state << 25;
  rng_state ^= rng_state >> 27;
  uint64_t r = rng_state * 2685821657736338717ull;
  return lo + (hi - lo) * (double)(r >> 11) / 9007199254740992.0;
}

static inline prs_model default_model(void) {
  prs_params p;
  prs_params_default(&p);
  prs_model m;
  prs_error e;
  if (prs_model_init(&m, &p, &e)) {
    fprintf(stderr, "model: %s\n", e.msg);
    exit(2);
  }
  return m;
}

#define DEG (3.14159265358979323846 / 180.0)
#define MM 1e-3

/* a random reachable configuration: pz +-3 mm, psi/theta +-2 deg about home */
static inline void random_s(const prs_model *m, double s[3]) {
  prs_error e;
  if (prs_ik(m, m->pz_home + urand(-3, 3) * MM, urand(-2, 2) * DEG, urand(-2, 2) * DEG, s, &e)) {
    fprintf(stderr, "random_s: %s\n", e.msg);
    exit(2);
  }
}

static inline prs_state state_at(const prs_model *m, const double s[3], const double *sd) {
  prs_state st = {0};
  prs_error e;
  if (prs_state_update(m, &st, s, sd, NULL, &e)) {
    fprintf(stderr, "state: %s\n", e.msg);
    exit(2);
  }
  return st;
}

/* uniform in +-(lo..hi): a random sign times a magnitude in [lo, hi] */
static inline double urand_pm(double lo, double hi) {
  double v = urand(lo, hi);
  return urand(0, 1) < 0.5 ? -v : v;
}

/* v += a random rotation of it by lo..hi rad about each axis perpendicular
 * to it (first order: the components are added, prs_model normalises) */
static inline void tilt(double v[3], double lo, double hi) {
  double a[3] = {v[1] * 0.3 - v[2], v[2] - v[0] * 0.7, v[0] - v[1]}, b[3], na, nb;
  /* two unit vectors perpendicular to v */
  double d = a[0] * v[0] + a[1] * v[1] + a[2] * v[2];
  for (int k = 0; k < 3; k++) a[k] -= d * v[k];
  na = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
  for (int k = 0; k < 3; k++) a[k] /= na;
  b[0] = v[1] * a[2] - v[2] * a[1];
  b[1] = v[2] * a[0] - v[0] * a[2];
  b[2] = v[0] * a[1] - v[1] * a[0];
  nb = sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
  double ta = urand_pm(lo, hi), tb = urand_pm(lo, hi);
  for (int k = 0; k < 3; k++) v[k] += ta * a[k] + tb * b[k] / nb;
}

/* An as-built geometry with errors of realistic size: every coordinate of
 * A_i and PB_i and every L_i off by 0.1..0.5 mm, every direction tilted by
 * 0.1..0.5 deg about both perpendicular axes (so m_i0 . s_i0 != 0 too). */
static inline prs_geometry random_geometry(const prs_params *p) {
  prs_geometry g;
  prs_geometry_nominal(p, &g);
  for (int i = 0; i < 3; i++) {
    for (int k = 0; k < 3; k++) {
      g.A[i][k] += urand_pm(0.1, 0.5) * 1e-3;
      g.PB[i][k] += urand_pm(0.1, 0.5) * 1e-3;
    }
    g.L[i] += urand_pm(0.1, 0.5) * 1e-3;
    tilt(g.s0[i], 0.1 * DEG, 0.5 * DEG);
    tilt(g.m0[i], 0.1 * DEG, 0.5 * DEG);
  }
  return g;
}

static inline prs_model model_geometry(const prs_params *p, const prs_geometry *g) {
  prs_model m;
  prs_error e;
  if (prs_model_init_geometry(&m, p, g, &e)) {
    fprintf(stderr, "model: %s\n", e.msg);
    exit(2);
  }
  return m;
}

/* Table 1's parameters with a random as-built geometry */
static inline prs_model perturbed_model(void) {
  prs_params p;
  prs_params_default(&p);
  prs_geometry g = random_geometry(&p);
  return model_geometry(&p, &g);
}

/* Table 1's geometry on the general path (forced) */
static inline prs_model general_model(prs_elastic el) {
  prs_params p;
  prs_params_default(&p);
  p.elastic = el;
  prs_geometry g;
  prs_geometry_nominal(&p, &g);
  g.force_general = 1;
  return model_geometry(&p, &g);
}

#endif
