/* core_bench.c — ns per call of the model's per-step work in a simulation:
 * what the plant step (src/sim/plant_core.c evaluate) does every 0.5 ms.
 *
 * The inputs are a Fig. 8-like trajectory sampled at h = 0.5 ms (pz sine
 * 2 mm at 0.5 Hz, plus a 0.5 deg tilt at 3 Hz so that psi, theta and phi
 * are not zero), the slider rates from its derivative, and the state's
 * direct kinematics warm-started as the plant does (the previous pose moved
 * along Jplat and Jq by the slider step). prs_bench measures the same
 * functions on random, unrelated configurations; this one measures them as
 * a simulation calls them, in sequence, where the warm start matters.
 *
 * Each figure is the median over 21 passes of the mean per call over the
 * 8000 steps, CPU time of the thread (the machine is shared: read figures
 * taken under load with care; callgrind's instruction counts are stable:
 * `valgrind --tool=callgrind core_bench --once` runs each benchmark once
 * on Table 1's model, --once-general on the as-built one, so that the
 * inclusive Ir of each b_* function / 8000 is the cost per step). Both geometries: Table 1's (symmetric closed forms) and an
 * as-built one (the general path, errors of 0.1-0.5 mm / deg).
 * --fig8: Fig. 8's own trajectory, pz alone (no tilt): the plant's first-
 * order warm start then leaves one Newton step per FK instead of two.
 * Usage: core_bench [--fig8] [--once | --once-general] [filter] */
#include "prs_model.h"
#include "bench_clock.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define NSTEP 8000
#define PASSES 21

static prs_model MODEL[2];
static double SS[2][NSTEP][3], SDS[2][NSTEP][3];
static int CUR;
static volatile double sink;
static long fk_iters; /* Newton steps of the state updates of b_state */

static double now(void) { return bench_clock(CLOCK_THREAD_CPUTIME_ID); }

/* the plant's warm start (plant_core.c evaluate) */
static const prs_pose *predict(const prs_state *st, const double s[3], prs_pose *guess) {
  if (!st->valid) return NULL;
  double ds[3] = {s[0] - st->s[0], s[1] - st->s[1], s[2] - st->s[2]};
  *guess = st->pose;
  prs_state_move(st, ds, guess);
  return guess;
}

static void die(const prs_error *e) {
  fprintf(stderr, "core_bench: %s\n", e->msg);
  exit(1);
}

/* a precomputed sequence of states for the benchmarks of ID and M alone */
static prs_state STATES[2][64];

static void b_fk(void) {
  prs_pose p = MODEL[CUR].home;
  double acc = 0;
  prs_error e;
  for (int k = 0; k < NSTEP; k++) {
    if (prs_fk(&MODEL[CUR], SS[CUR][k], &p, &p, NULL, &e)) die(&e);
    acc += p.pz;
  }
  sink = acc;
}

static void b_state(void) {
  static prs_state st;
  memset(&st, 0, sizeof st);
  prs_pose guess;
  prs_error e;
  double acc = 0;
  for (int k = 0; k < NSTEP; k++) {
    if (prs_state_update(&MODEL[CUR], &st, SS[CUR][k], SDS[CUR][k], predict(&st, SS[CUR][k], &guess), &e)) die(&e);
    acc += st.dJplat[2][1];
    fk_iters += st.fk_iters;
  }
  sink = acc;
}

#ifdef PRS_STATE_DYNAMICS
static void b_state_dyn(void) {
  static prs_state st;
  memset(&st, 0, sizeof st);
  prs_pose guess;
  prs_error e;
  double acc = 0;
  for (int k = 0; k < NSTEP; k++) {
    if (prs_state_update_parts(&MODEL[CUR], &st, SS[CUR][k], SDS[CUR][k], predict(&st, SS[CUR][k], &guess),
                               PRS_STATE_DYNAMICS, &e))
      die(&e);
    acc += st.dJplat[2][1];
  }
  sink = acc;
}
#endif

static void b_id(void) {
  static const double zero[3] = {0, 0, 0};
  double F[3], acc = 0;
  for (int k = 0; k < NSTEP; k++) {
    prs_inverse_dynamics(&MODEL[CUR], &STATES[CUR][k & 63], zero, NULL, F, NULL);
    acc += F[0];
  }
  sink = acc;
}

static void b_mass(void) {
  double M[3][3], acc = 0;
  for (int k = 0; k < NSTEP; k++) {
    prs_mass(&MODEL[CUR], &STATES[CUR][k & 63], M);
    acc += M[0][1];
  }
  sink = acc;
}

/* what the coupled plant step calls: state (warm), h = ID(sdd = 0), M */
static void plant_step(int light) {
  static prs_state st;
  static const double zero[3] = {0, 0, 0};
  memset(&st, 0, sizeof st);
  prs_pose guess;
  prs_error e;
  double acc = 0, h[3], M[3][3];
  for (int k = 0; k < NSTEP; k++) {
    const prs_pose *g = predict(&st, SS[CUR][k], &guess);
    prs_status rc;
#ifdef PRS_STATE_DYNAMICS
    rc = light ? prs_state_update_parts(&MODEL[CUR], &st, SS[CUR][k], SDS[CUR][k], g, PRS_STATE_DYNAMICS, &e)
               : prs_state_update(&MODEL[CUR], &st, SS[CUR][k], SDS[CUR][k], g, &e);
#else
    (void)light;
    rc = prs_state_update(&MODEL[CUR], &st, SS[CUR][k], SDS[CUR][k], g, &e);
#endif
    if (rc) die(&e);
    prs_inverse_dynamics(&MODEL[CUR], &st, zero, NULL, h, NULL);
    prs_mass(&MODEL[CUR], &st, M);
    acc += h[0] + M[0][1];
  }
  sink = acc;
}
static void b_plant(void) { plant_step(0); }
#ifdef PRS_STATE_DYNAMICS
static void b_plant_dyn(void) { plant_step(1); }
#endif

static double median_ns(void (*f)(void)) {
  double t[PASSES];
  f();
  for (int r = 0; r < PASSES; r++) {
    double t0 = now();
    f();
    t[r] = (now() - t0) / NSTEP * 1e9;
  }
  return bench_median(t, PASSES);
}

static void as_built(const prs_params *p, prs_geometry *g) {
  srand(12345);
  prs_geometry_nominal(p, g);
#define ERR(lo, hi) ((rand() & 1 ? 1 : -1) * ((lo) + ((hi) - (lo)) * (rand() / (double)RAND_MAX)))
  for (int i = 0; i < 3; i++) {
    for (int k = 0; k < 3; k++) {
      g->A[i][k] += ERR(0.1e-3, 0.5e-3);
      g->PB[i][k] += ERR(0.1e-3, 0.5e-3);
    }
    g->L[i] += ERR(0.1e-3, 0.5e-3);
    double t1 = ERR(0.1, 0.5) * M_PI / 180, t2 = ERR(0.1, 0.5) * M_PI / 180;
    double *s0 = g->s0[i], *m0 = g->m0[i], u[3] = {s0[1] * m0[2] - s0[2] * m0[1], s0[2] * m0[0] - s0[0] * m0[2],
                                                   s0[0] * m0[1] - s0[1] * m0[0]};
    for (int k = 0; k < 3; k++) {
      s0[k] += t1 * u[k] + t2 * m0[k];
      m0[k] += ERR(0.1, 0.5) * M_PI / 180 * u[k] - t2 * g->s0[i][k];
    }
  }
#undef ERR
}

int main(int argc, char **argv) {
  int pure_pz = argc > 1 && !strcmp(argv[1], "--fig8");
  if (pure_pz) argc--, argv++;
  int once = argc > 1 && !strcmp(argv[1], "--once") ? 1 : argc > 1 && !strcmp(argv[1], "--once-general") ? 2 : 0;
  const char *filter = argc > 1 + !!once ? argv[1 + !!once] : "";
  prs_params p;
  prs_params_default(&p);
  prs_error e;
  prs_geometry g;
  as_built(&p, &g);
  if (prs_model_init(&MODEL[0], &p, &e) || prs_model_init_geometry(&MODEL[1], &p, &g, &e)) die(&e);
  const double h = 0.5e-3;
  for (int c = 0; c < 2; c++) {
    for (int k = 0; k < NSTEP; k++) {
      double t = k * h, w = 2 * M_PI * 0.5, w2 = 2 * M_PI * 3, a = pure_pz ? 0 : 0.5 * M_PI / 180;
      double q[3] = {MODEL[c].pz_home + 2e-3 * sin(w * t), a * sin(w2 * t), 0.5 * a * cos(w2 * t)};
      double qd[3] = {2e-3 * w * cos(w * t), a * w2 * cos(w2 * t), -0.5 * a * w2 * sin(w2 * t)};
      if (prs_ik(&MODEL[c], q[0], q[1], q[2], SS[c][k], &e)) die(&e);
      /* sd = ds/dq qd by a central difference of the IK (1e-7 steps) */
      for (int j = 0; j < 3; j++) SDS[c][k][j] = 0;
      for (int d = 0; d < 3; d++) {
        double qp[3] = {q[0], q[1], q[2]}, qm[3] = {q[0], q[1], q[2]}, sp[3], sm[3];
        qp[d] += 1e-7;
        qm[d] -= 1e-7;
        if (prs_ik(&MODEL[c], qp[0], qp[1], qp[2], sp, &e) || prs_ik(&MODEL[c], qm[0], qm[1], qm[2], sm, &e)) die(&e);
        for (int j = 0; j < 3; j++) SDS[c][k][j] += (sp[j] - sm[j]) / 2e-7 * qd[d];
      }
    }
    for (int k = 0; k < 64; k++)
      if (prs_state_update(&MODEL[c], &STATES[c][k], SS[c][k * 125], SDS[c][k * 125], NULL, &e)) die(&e);
  }
  static const struct {
    const char *name;
    void (*f)(void);
  } B[] = {
      {"fk (warm, previous pose)", b_fk},
      {"state_update (plant's warm start)", b_state},
#ifdef PRS_STATE_DYNAMICS
      {"state_update_parts DYNAMICS (warm)", b_state_dyn},
#endif
      {"inverse_dynamics (sdd = 0)", b_id},
      {"mass", b_mass},
      {"plant step: state + ID + M", b_plant},
#ifdef PRS_STATE_DYNAMICS
      {"plant step, DYNAMICS parts", b_plant_dyn},
#endif
  };
  if (!once) printf("%-40s %10s %10s   (ns per call, median of %d passes of %d steps)\n", "benchmark", "Table 1",
                    "as-built", PASSES, NSTEP);
  for (size_t i = 0; i < sizeof B / sizeof B[0]; i++) {
    if (!strstr(B[i].name, filter)) continue;
    if (once) {
      CUR = once - 1;
      B[i].f();
      continue;
    }
    double ns[2];
    for (CUR = 0; CUR < 2; CUR++) ns[CUR] = median_ns(B[i].f);
    printf("%-40s %10.1f %10.1f\n", B[i].name, ns[0], ns[1]);
    if (B[i].f == b_state) {
      double it[2];
      for (CUR = 0; CUR < 2; CUR++) {
        fk_iters = 0;
        b_state();
        it[CUR] = (double)fk_iters / NSTEP;
      }
      printf("%-40s %10.2f %10.2f\n", "  its FK's Newton steps per call", it[0], it[1]);
    }
  }
  return 0;
}
