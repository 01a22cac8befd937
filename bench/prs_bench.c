/* prs_bench.c — ns per call of the model's hot paths, in C and through Lua.
 *
 * Each figure is the median over 31 batches of the mean time per call in a
 * batch, after a warm-up batch. Time is the thread's CPU time
 * (CLOCK_THREAD_CPUTIME_ID): on an idle machine it equals the wall time, and
 * on a machine shared with builds it does not count other processes' time
 * slices (caches are still shared, so read loaded figures with care). Inputs cycle through 64
 * precomputed random configurations within +-3 mm / +-2 deg of home, so
 * that no result is computed on constant data the compiler could hoist.
 * The model paths run twice, side by side: on Table 1's symmetric model
 * (the closed forms) and on an as-built model with errors of realistic size
 * (0.1-0.5 mm, 0.1-0.5 deg, fixed seed: the general path, issue 12).
 * Usage: prs_bench [filter]   (runs the benchmarks whose name contains it) */
#include "bench_clock.h"
#include "prs_lua.h"
#include "prs_model.h"

#include <lualib.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define NCFG 64
#define BATCHES 31

/* the model under test and its inputs: index 0 Table 1, 1 as-built */
static prs_model MODEL[2];
static double SS[2][NCFG][3], QQ[2][NCFG][3], TT[2][1024][3];
static double SD[NCFG][3], SDD[NCFG][3];
#define M (MODEL[CUR])
#define S (SS[CUR])
#define Q (QQ[CUR])
#define TRAJ (TT[CUR])
static int CUR;
static volatile double sink;

static double now(void) { return bench_clock(CLOCK_THREAD_CPUTIME_ID); }

typedef void (*bench_fn)(long n);

static double median_ns(bench_fn f, long n) {
  double t[BATCHES];
  f(n / 4);
  for (int b = 0; b < BATCHES; b++) {
    double t0 = now();
    f(n);
    t[b] = (now() - t0) / n * 1e9;
  }
  return bench_median(t, BATCHES);
}

static void b_ik(long n) {
  double s[3], acc = 0;
  for (long i = 0; i < n; i++) {
    const double *q = Q[i & (NCFG - 1)];
    prs_ik(&M, q[0], q[1], q[2], s, NULL);
    acc += s[0];
  }
  sink = acc;
}

static void b_fk_home(long n) {
  prs_pose p;
  double acc = 0;
  for (long i = 0; i < n; i++) {
    prs_fk(&M, S[i & (NCFG - 1)], NULL, &p, NULL, NULL);
    acc += p.pz;
  }
  sink = acc;
}

/* FK warm-started from the previous sample of a smooth trajectory (what a
 * simulation or the rig does every step): 1 ms apart on a 2 mm, 5 Hz sine */
static void b_fk_warm(long n) {
  prs_pose p = M.home;
  double acc = 0;
  for (long i = 0; i < n; i++) {
    prs_fk(&M, TRAJ[i & 1023], &p, &p, NULL, NULL);
    acc += p.pz;
  }
  sink = acc;
}

static void b_state(long n) {
  static prs_state st;
  double acc = 0;
  for (long i = 0; i < n; i++) {
    int k = i & (NCFG - 1);
    prs_state_update(&M, &st, S[k], SD[k], NULL, NULL);
    acc += st.dJbeta[2][1][1];
  }
  sink = acc;
}

static void b_id(long n) {
  static prs_state st;
  double F[3], acc = 0;
  for (long i = 0; i < n; i++) {
    int k = i & (NCFG - 1);
    prs_state_update(&M, &st, S[k], SD[k], NULL, NULL);
    prs_inverse_dynamics(&M, &st, SDD[k], NULL, F, NULL);
    acc += F[0];
  }
  sink = acc;
}

static void b_id_warm(long n) {
  static prs_state st;
  double F[3], acc = 0;
  for (long i = 0; i < n; i++) {
    const double *s = TRAJ[i & 1023];
    prs_state_update(&M, &st, s, SD[0], NULL, NULL);
    prs_inverse_dynamics(&M, &st, SDD[0], NULL, F, NULL);
    acc += F[0];
  }
  sink = acc;
}

static void b_id_only(long n) {
  static prs_state st;
  prs_state_update(&M, &st, S[0], SD[0], NULL, NULL);
  double F[3], acc = 0;
  for (long i = 0; i < n; i++) {
    prs_inverse_dynamics(&M, &st, SDD[i & (NCFG - 1)], NULL, F, NULL);
    acc += F[0];
  }
  sink = acc;
}

/* DESIGN.md: fixed-size algebra in hot paths may stay in plain C if that is
 * faster. The one 6x6 system of the hot path (J_P Jplat = J_S, 3 right-hand
 * sides), solved by the plain-C LU of small.h inside prs_state_update, and
 * the same system through the Eigen unit's extern "C" API. */
#include "prs_linalg.h"
static double JP6[6][6], JS6[6][3];
static void b_solve_eigen(long n) {
  double x[18], acc = 0;
  for (long i = 0; i < n; i++) {
    prs_la_solve(6, 3, &JP6[0][0], &JS6[0][0], x, NULL, 0);
    acc += x[0];
  }
  sink = acc;
}
#include "small.h"
static void b_solve_plain(long n) {
  double acc = 0;
  for (long i = 0; i < n; i++) {
    double A[6][6], B[6][3];
    int piv[6];
    memcpy(A, JP6, sizeof A);
    memcpy(B, JS6, sizeof B);
    B[i % 3][i % 3] += 1e-12;
    m6_lu(A, piv);
    m6_lu_solve3((const double(*)[6])A, piv, B);
    acc += B[0][0];
  }
  sink = acc;
}

static lua_State *L;
static void lua_run(const char *chunk, long n) {
  lua_getglobal(L, chunk);
  lua_pushinteger(L, n);
  if (lua_pcall(L, 1, 0, 0)) {
    fprintf(stderr, "lua: %s\n", lua_tostring(L, -1));
    exit(1);
  }
}
static void b_lua_ik(long n) { lua_run("bench_ik", n); }
static void b_lua_ik_ctor(long n) { lua_run("bench_ik_ctor", n); }
static void b_lua_empty(long n) { lua_run("bench_empty", n); }

int main(int argc, char **argv) {
  const char *filter = argc > 1 ? argv[1] : "";
  prs_params p;
  prs_params_default(&p);
  prs_model_init(&MODEL[0], &p, NULL);
  srand(12345);
  {
    /* errors of 0.1-0.5 mm on every coordinate of A_i, PB_i and on L_i,
     * directions tilted by 0.1-0.5 deg about both perpendicular axes */
    prs_geometry g;
    prs_geometry_nominal(&p, &g);
#define ERR(lo, hi) ((rand() & 1 ? 1 : -1) * ((lo) + ((hi) - (lo)) * (rand() / (double)RAND_MAX)))
    for (int i = 0; i < 3; i++) {
      for (int k = 0; k < 3; k++) {
        g.A[i][k] += ERR(0.1e-3, 0.5e-3);
        g.PB[i][k] += ERR(0.1e-3, 0.5e-3);
      }
      g.L[i] += ERR(0.1e-3, 0.5e-3);
      double t1 = ERR(0.1, 0.5) * M_PI / 180, t2 = ERR(0.1, 0.5) * M_PI / 180;
      double *s0 = g.s0[i], *m0 = g.m0[i], u[3] = {s0[1] * m0[2] - s0[2] * m0[1], s0[2] * m0[0] - s0[0] * m0[2],
                                                     s0[0] * m0[1] - s0[1] * m0[0]};
      for (int k = 0; k < 3; k++) {
        s0[k] += t1 * u[k] + t2 * m0[k];
        m0[k] += ERR(0.1, 0.5) * M_PI / 180 * u[k] - t2 * g.s0[i][k];
      }
    }
#undef ERR
    prs_error e;
    if (prs_model_init_geometry(&MODEL[1], &p, &g, &e)) {
      fprintf(stderr, "as-built model: %s\n", e.msg);
      return 1;
    }
  }
  for (int k = 0; k < NCFG; k++) {
    double r[3];
    for (int j = 0; j < 3; j++) r[j] = rand() / (double)RAND_MAX * 2 - 1;
    for (int c = 0; c < 2; c++) {
      QQ[c][k][0] = MODEL[c].pz_home + 3e-3 * r[0];
      QQ[c][k][1] = 2 * M_PI / 180 * r[1];
      QQ[c][k][2] = 2 * M_PI / 180 * r[2];
      if (prs_ik(&MODEL[c], QQ[c][k][0], QQ[c][k][1], QQ[c][k][2], SS[c][k], NULL)) return 1;
    }
    for (int j = 0; j < 3; j++) {
      SD[k][j] = 0.02 * (rand() / (double)RAND_MAX * 2 - 1);
      SDD[k][j] = 2 * (rand() / (double)RAND_MAX * 2 - 1);
    }
  }
  for (int k = 0; k < 1024; k++) {
    double t = k * 1e-3;
    for (int c = 0; c < 2; c++)
      prs_ik(&MODEL[c], MODEL[c].pz_home + 2e-3 * sin(2 * M_PI * 5 * t), 0.5 * M_PI / 180 * sin(2 * M_PI * 3 * t), 0,
             TT[c][k], NULL);
  }
  CUR = 0;

  {
    prs_state st = {0};
    prs_state_update(&M, &st, S[0], NULL, NULL, NULL);
    for (int i = 0; i < 3; i++)
      for (int k = 0; k < 3; k++) {
        JP6[i][k] = st.l[i][k];
        JP6[3 + i][k] = M.m0[i][k];
      }
    for (int i = 0; i < 3; i++) {
      double *PB = st.PB[i], *l = st.l[i];
      const double *m0 = M.m0[i];
      JP6[i][3] = PB[1] * l[2] - PB[2] * l[1];
      JP6[i][4] = PB[2] * l[0] - PB[0] * l[2];
      JP6[i][5] = PB[0] * l[1] - PB[1] * l[0];
      JP6[3 + i][3] = PB[1] * m0[2] - PB[2] * m0[1];
      JP6[3 + i][4] = PB[2] * m0[0] - PB[0] * m0[2];
      JP6[3 + i][5] = PB[0] * m0[1] - PB[1] * m0[0];
      JS6[i][i] = st.l[i][0] * M.s0[i][0] + st.l[i][1] * M.s0[i][1];
    }
  }
  L = luaL_newstate();
  luaL_openlibs(L);
  luaopen_prs(L);
  lua_pop(L, 1);
  if (luaL_dostring(L,
                    "local m = prs.model()\n"
                    "local t = {pz = 78*mm, psi = 0.1*deg, theta = 0}\n"
                    "function bench_ik(n) local ik = m.ik; for i = 1, n do local s = ik(m, t) end end\n"
                    "function bench_ik_ctor(n) for i = 1, n do local s = m:ik{pz = 78*mm, psi = 0.1*deg} end end\n"
                    "function bench_empty(n) local f = function() end; for i = 1, n do f() end end\n")) {
    fprintf(stderr, "lua: %s\n", lua_tostring(L, -1));
    return 1;
  }

  static const struct {
    const char *name;
    bench_fn f;
    long n;
    double target;
    int both; /* also on the as-built model */
  } B[] = {
      {"ik", b_ik, 200000, 100, 1}, /* the target is the symmetric path's (issue 2) */
      {"fk (from home)", b_fk_home, 20000, 1000, 1},
      {"fk (warm start, 1 ms steps)", b_fk_warm, 50000, 1000, 1},
      {"state: fk + all Jacobians + derivatives", b_state, 20000, 0, 1},
      {"inverse dynamics incl. state (from home)", b_id, 20000, 3000, 1},
      {"inverse dynamics incl. state (warm)", b_id_warm, 20000, 3000, 1},
      {"inverse dynamics alone (state given)", b_id_only, 200000, 0, 1},
      {"6x6 solve, 3 rhs, plain-C LU (small.h, used)", b_solve_plain, 200000, 0, 0},
      {"6x6 solve, 3 rhs, via the Eigen unit (prs_la_solve)", b_solve_eigen, 100000, 0, 0},
      {"lua: m:ik(t)", b_lua_ik, 100000, 1000, 0},
      {"lua: m:ik{pz=, psi=} (table built per call)", b_lua_ik_ctor, 100000, 1000, 0},
      {"lua: empty function call (reference)", b_lua_empty, 1000000, 0, 0},
  };
  printf("%-46s %10s %10s %12s\n", "benchmark (median of 31 batches), ns/call", "Table 1", "as-built", "target");
  for (size_t i = 0; i < sizeof B / sizeof B[0]; i++) {
    if (!strstr(B[i].name, filter)) continue;
    double ns[2] = {0, 0};
    for (CUR = 0; CUR < (B[i].both ? 2 : 1); CUR++) ns[CUR] = median_ns(B[i].f, B[i].n);
    CUR = 0;
    char tgt[48] = "", gen[16] = "-";
    if (B[i].both) snprintf(gen, sizeof gen, "%.1f", ns[1]);
    double worst = B[i].both && B[i].f != b_ik ? fmax(ns[0], ns[1]) : ns[0];
    if (B[i].target > 0)
      snprintf(tgt, sizeof tgt, "<= %.0f %s", B[i].target,
               worst <= B[i].target ? "ok" : (ns[0] <= B[i].target ? "MISSED (as-built)" : "MISSED"));
    printf("%-46s %10.1f %10s %12s\n", B[i].name, ns[0], gen, tgt);
  }
  lua_close(L);
  return 0;
}
