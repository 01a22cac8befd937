/* fixtures.h — shared helpers of the core tests: the default model, a
 * deterministic random generator and poses around home. */
#ifndef PRS_TEST_FIXTURES_H
#define PRS_TEST_FIXTURES_H

#include "prs_model.h"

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

#endif
