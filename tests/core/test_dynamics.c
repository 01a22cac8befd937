/* test_dynamics.c — inverse dynamics (59) and what is derived from it,
 * against truths that do not use the Jacobian formulation:
 *  - power balance: F . sd = d(T + V)/dt along a trajectory (energy
 *    convention), d/dt by a 5-point stencil in time;
 *  - the Euler-Lagrange equations built from T(s, sd) and V(s) alone by
 *    finite differences (catches gyroscopic and Coriolis errors, which do
 *    no work and so escape the power balance);
 *  - elastic = "paper" minus "energy" equals exactly the repeated elastic
 *    terms, and equals the gradient of the elastic energy;
 *  - the external wrench equals minus the virtual work of the force at D;
 *  - M from the linearity of F in sdd; forward dynamics inverts F;
 *  - the stiffness against finite differences of the static forces, and
 *    the modes against the generalised eigen-equation and DESIGN.md's
 *    45 Hz / 84 Hz at home.
 * Each runs on Table 1's model and on as-built models with random errors
 * of realistic size (issue 12), whose flexures rest at the assembly
 * configuration. */
#include "../check.h"
#include "fixtures.h"

#include <string.h>

typedef struct {
  double s0[3], A[3], w[3], ph[3];
} traj;

static void traj_eval(const traj *tr, double t, double s[3], double sd[3], double sdd[3]) {
  for (int i = 0; i < 3; i++) {
    double a = tr->w[i] * t + tr->ph[i];
    s[i] = tr->s0[i] + tr->A[i] * sin(a);
    sd[i] = tr->A[i] * tr->w[i] * cos(a);
    sdd[i] = -tr->A[i] * tr->w[i] * tr->w[i] * sin(a);
  }
}

static double total_energy(const prs_model *m, prs_state *st, const traj *tr, double t) {
  double s[3], sd[3], sdd[3], T, V;
  traj_eval(tr, t, s, sd, sdd);
  prs_error e;
  if (prs_state_update(m, st, s, sd, NULL, &e)) fprintf(stderr, "%s\n", e.msg);
  prs_energy(m, st, &T, &V);
  return T + V;
}

static traj random_traj(const prs_model *m) {
  traj tr;
  for (int i = 0; i < 3; i++) {
    tr.s0[i] = m->s_home;
    tr.A[i] = urand(0.5, 2) * MM;
    tr.w[i] = 2 * 3.14159265358979 * urand(1, 20);
    tr.ph[i] = urand(0, 6.28);
  }
  return tr;
}

static void power_balance(prs_elastic el, const prs_geometry *g) {
  prs_params p;
  prs_params_default(&p);
  p.elastic = el;
  prs_model m = model_geometry(&p, g);
  double worst = 0, pmax = 0;
  prs_state st = {0}, sw = {0};
  for (int n = 0; n < 5; n++) {
    traj tr = random_traj(&m);
    for (int k = 0; k < 40; k++) {
      double t = k * 0.0123;
      double s[3], sd[3], sdd[3], F[3];
      traj_eval(&tr, t, s, sd, sdd);
      prs_state_update(&m, &st, s, sd, NULL, NULL);
      prs_inverse_dynamics(&m, &st, sdd, NULL, F, NULL);
      double P = F[0] * sd[0] + F[1] * sd[1] + F[2] * sd[2];
      const double dt = 2e-5;
      double E2 = total_energy(&m, &sw, &tr, t + 2 * dt), E1 = total_energy(&m, &sw, &tr, t + dt);
      double Em1 = total_energy(&m, &sw, &tr, t - dt), Em2 = total_energy(&m, &sw, &tr, t - 2 * dt);
      double dE = (-E2 + 8 * E1 - 8 * Em1 + Em2) / (12 * dt);
      worst = fmax(worst, fabs(P - dE));
      pmax = fmax(pmax, fabs(P));
    }
  }
  CHECK(worst <= 1e-8 * pmax, "power balance (%s): |F.sd - dE/dt| = %.3g W vs max power %.3g W (rel %.3g)",
        prs_elastic_name(el), worst, pmax, worst / pmax);
  fprintf(stderr, "  power balance, elastic=%s (%s): max |F.sd - d(T+V)/dt| / max|F.sd| = %.2g\n",
          prs_elastic_name(el), m.symmetric ? "Table 1" : "with errors", worst / pmax);
}

static void test_power_balance(void) {
  power_balance(PRS_ELASTIC_ENERGY, NULL);
  power_balance(PRS_ELASTIC_PAPER, NULL); /* V counts flexures twice there: balances against its own V */
  prs_params p;
  prs_params_default(&p);
  for (int k = 0; k < 2; k++) {
    prs_geometry g = random_geometry(&p);
    power_balance(PRS_ELASTIC_ENERGY, &g);
    power_balance(PRS_ELASTIC_PAPER, &g);
  }
}

/* Euler-Lagrange from T and V by finite differences */
static double T_at(const prs_model *m, const double s[3], const double sd[3]) {
  prs_state st = state_at(m, s, sd);
  double T, V;
  prs_energy(m, &st, &T, &V);
  return T;
}
static double V_at(const prs_model *m, const double s[3]) {
  prs_state st = state_at(m, s, NULL);
  double T, V;
  prs_energy(m, &st, &T, &V);
  return V;
}

static void lagrange(prs_model m) {
  double worst = 0, fmax_ = 0;
  for (int n = 0; n < 10; n++) {
    traj tr = random_traj(&m);
    for (int i = 0; i < 3; i++) tr.A[i] *= 1.5, tr.w[i] *= 4; /* fast, so inertia dominates */
    double t = urand(0, 1), s[3], sd[3], sdd[3], F[3];
    traj_eval(&tr, t, s, sd, sdd);
    prs_state st = state_at(&m, s, sd);
    prs_inverse_dynamics(&m, &st, sdd, NULL, F, NULL);
    /* d/dt (M(s) sd) by central differences in time */
    const double dt = 1e-6, h = 1e-8;
    double pa[3], pb[3];
    for (int sgn = -1; sgn <= 1; sgn += 2) {
      double s2[3], sd2[3], sdd2[3], M[3][3];
      traj_eval(&tr, t + sgn * dt, s2, sd2, sdd2);
      prs_state s_ = state_at(&m, s2, NULL);
      prs_mass(&m, &s_, M);
      double *pp = sgn < 0 ? pb : pa;
      for (int r = 0; r < 3; r++) pp[r] = M[r][0] * sd2[0] + M[r][1] * sd2[1] + M[r][2] * sd2[2];
    }
    for (int k = 0; k < 3; k++) {
      double sp[3] = {s[0], s[1], s[2]}, sm[3] = {s[0], s[1], s[2]};
      sp[k] += h;
      sm[k] -= h;
      double dTds = (T_at(&m, sp, sd) - T_at(&m, sm, sd)) / (2 * h);
      double dVds = (V_at(&m, sp) - V_at(&m, sm)) / (2 * h);
      double EL = (pa[k] - pb[k]) / (2 * dt) - dTds + dVds;
      worst = fmax(worst, fabs(EL - F[k]));
      fmax_ = fmax(fmax_, fabs(F[k]));
    }
  }
  CHECK(worst <= 2e-7 * fmax_, "Euler-Lagrange vs inverse dynamics: %.3g N (max |F| %.3g N)", worst, fmax_);
  fprintf(stderr, "  Euler-Lagrange from T, V (%s): max deviation %.2g N of max |F| %.2g N\n",
          m.symmetric ? "Table 1" : "with errors", worst, fmax_);
}

static void test_lagrange(void) {
  lagrange(default_model());
  for (int k = 0; k < 3; k++) lagrange(perturbed_model());
}

static void paper_vs_energy(const prs_geometry *g) {
  prs_params p;
  prs_params_default(&p);
  prs_model me = model_geometry(&p, g);
  p.elastic = PRS_ELASTIC_PAPER;
  prs_model mp = model_geometry(&p, g);
  const double h = 1e-8;
  for (int n = 0; n < 20; n++) {
    double s[3], sd[3] = {urand(-0.05, 0.05), urand(-0.05, 0.05), urand(-0.05, 0.05)},
                 sdd[3] = {urand(-5, 5), urand(-5, 5), urand(-5, 5)};
    random_s(&me, s);
    prs_state st = state_at(&me, s, sd);
    double Fe[3], Fp[3];
    prs_id_terms te, tp;
    prs_inverse_dynamics(&me, &st, sdd, NULL, Fe, &te);
    prs_inverse_dynamics(&mp, &st, sdd, NULL, Fp, &tp);
    for (int j = 0; j < 3; j++) {
      /* exactly the repeated elastic terms, nothing else */
      CHECK_NEAR(Fp[j] - Fe[j], te.revolute[j] + te.spherical[j], 1e-12);
      CHECK(tp.revolute[j] == 2 * te.revolute[j] && tp.spherical[j] == 2 * te.spherical[j], "doubling");
      CHECK(tp.bars[j] == te.bars[j] && tp.gravity[j] == te.gravity[j], "inertia and gravity identical");
      /* and the elastic term is the gradient of the flexure energy */
      double sp[3] = {s[0], s[1], s[2]}, sm[3] = {s[0], s[1], s[2]};
      sp[j] += h;
      sm[j] -= h;
      prs_state a = state_at(&me, sp, NULL), b = state_at(&me, sm, NULL);
      double Va, Vb, T;
      prs_energy(&me, &a, &T, &Va);
      prs_energy(&me, &b, &T, &Vb);
      double grav_a = p.Mplat * p.g * a.pose.pz + p.Mb * p.g * (a.zG[0] + a.zG[1] + a.zG[2]);
      double grav_b = p.Mplat * p.g * b.pose.pz + p.Mb * p.g * (b.zG[0] + b.zG[1] + b.zG[2]);
      double dVel = ((Va - grav_a) - (Vb - grav_b)) / (2 * h);
      CHECK_NEAR(te.revolute[j] + te.spherical[j], dVel, 1e-6 * (1 + fabs(dVel)));
      double dVg = (grav_a - grav_b) / (2 * h);
      CHECK_NEAR(te.gravity[j], dVg, 1e-6 * fabs(dVg));
    }
  }
}

static void test_paper_vs_energy(void) {
  paper_vs_energy(NULL);
  prs_params p;
  prs_params_default(&p);
  prs_geometry g = random_geometry(&p);
  paper_vs_energy(&g);
}

static void external_wrench(prs_model m) {
  const double h = 1e-8;
  for (int n = 0; n < 20; n++) {
    double s[3], z[3] = {0, 0, 0};
    random_s(&m, s);
    prs_wrench w = {{urand(-10, 10), urand(-10, 10), urand(-10, 10)}, {urand(-0.05, 0.05), urand(-0.05, 0.05), urand(-0.02, 0.02)}};
    prs_state st = state_at(&m, s, z);
    double F[3];
    prs_id_terms t;
    prs_inverse_dynamics(&m, &st, z, &w, F, &t);
    double fw[3];
    for (int k = 0; k < 3; k++) fw[k] = st.R[k][0] * w.f[0] + st.R[k][1] * w.f[1] + st.R[k][2] * w.f[2];
    for (int j = 0; j < 3; j++) {
      double D[2][3];
      for (int sg = 0; sg < 2; sg++) {
        double s2[3] = {s[0], s[1], s[2]};
        s2[j] += sg ? -h : h;
        prs_state a = state_at(&m, s2, NULL);
        const double OP[3] = {a.pose.px, a.pose.py, a.pose.pz};
        for (int k = 0; k < 3; k++) D[sg][k] = OP[k] + a.R[k][0] * w.at[0] + a.R[k][1] * w.at[1] + a.R[k][2] * w.at[2];
      }
      double vw = 0; /* virtual work of the force on D per unit ds_j */
      for (int k = 0; k < 3; k++) vw += fw[k] * (D[0][k] - D[1][k]) / (2 * h);
      CHECK_NEAR(t.external[j], -vw, 1e-6 * (1 + fabs(vw)));
    }
  }
}

static void test_external_wrench(void) {
  external_wrench(default_model());
  external_wrench(perturbed_model());
}

static void mass_and_forward(prs_model m) {
  for (int n = 0; n < 20; n++) {
    double s[3], sd[3] = {urand(-0.05, 0.05), urand(-0.05, 0.05), urand(-0.05, 0.05)}, z[3] = {0, 0, 0};
    random_s(&m, s);
    prs_state st = state_at(&m, s, sd);
    double M[3][3], h0[3];
    prs_mass(&m, &st, M);
    prs_inverse_dynamics(&m, &st, z, NULL, h0, NULL);
    for (int k = 0; k < 3; k++) {
      double e[3] = {0, 0, 0}, Fk[3];
      e[k] = 1;
      prs_inverse_dynamics(&m, &st, e, NULL, Fk, NULL);
      for (int r = 0; r < 3; r++) CHECK_NEAR(Fk[r] - h0[r], M[r][k], 1e-12);
    }
    CHECK(M[0][0] > 0 && fabs(M[0][1] - M[1][0]) < 1e-15, "M symmetric positive");
    double F[3] = {urand(-50, 50), urand(-50, 50), urand(-50, 50)}, sdd[3], F2[3];
    CHECK(prs_forward_dynamics(&m, &st, F, NULL, sdd, NULL) == PRS_OK, "forward dynamics");
    prs_inverse_dynamics(&m, &st, sdd, NULL, F2, NULL);
    for (int r = 0; r < 3; r++) CHECK_NEAR(F2[r], F[r], 1e-10);
  }
  double s[3] = {m.s_home, m.s_home, m.s_home}, bad[3] = {NAN, 0, 0}, sdd[3];
  prs_state st = state_at(&m, s, s);
  prs_error e;
  CHECK(prs_forward_dynamics(&m, &st, bad, NULL, sdd, &e) == PRS_EINVAL && strstr(e.msg, "F[1]"), "NaN F: %s", e.msg);
}

static void test_mass_and_forward(void) {
  mass_and_forward(default_model());
  mass_and_forward(perturbed_model());
}

static void stiffness_modes(prs_model m) {
  const double h = 1e-7;
  for (int n = 0; n < 5; n++) {
    double s[3], K[3][3], z[3] = {0, 0, 0};
    if (n == 0) s[0] = s[1] = s[2] = m.s_home;
    else random_s(&m, s);
    CHECK(prs_stiffness(&m, s, K, NULL) == PRS_OK, "stiffness");
    double kmax = 0;
    for (int k = 0; k < 3; k++) {
      double sp[3] = {s[0], s[1], s[2]}, sm[3] = {s[0], s[1], s[2]}, Fa[3], Fb[3];
      sp[k] += h;
      sm[k] -= h;
      prs_state a = state_at(&m, sp, z), b = state_at(&m, sm, z);
      prs_inverse_dynamics(&m, &a, z, NULL, Fa, NULL);
      prs_inverse_dynamics(&m, &b, z, NULL, Fb, NULL);
      for (int r = 0; r < 3; r++) {
        double fd = (Fa[r] - Fb[r]) / (2 * h);
        CHECK_NEAR(K[r][k], fd, 1e-5 * fabs(fd) + 1e-3);
        kmax = fmax(kmax, fabs(fd));
      }
    }
    double f[3], V[3][3], M[3][3];
    CHECK(prs_modes(&m, s, f, V, NULL) == PRS_OK, "modes");
    prs_state st = state_at(&m, s, NULL);
    prs_mass(&m, &st, M);
    for (int c = 0; c < 3; c++) {
      double lam = pow(2 * 3.14159265358979323846 * f[c], 2);
      for (int r = 0; r < 3; r++) {
        double Kv = 0, Mv = 0;
        for (int j = 0; j < 3; j++) {
          Kv += K[r][j] * V[j][c];
          Mv += M[r][j] * V[j][c];
        }
        CHECK_NEAR(Kv, lam * Mv, 1e-8 * kmax);
      }
    }
    if (n == 0 && m.symmetric) {
      fprintf(stderr, "  modes at home: %.2f %.2f %.2f Hz\n", f[0], f[1], f[2]);
      CHECK(fabs(f[0] - 45) < 1.5 && fabs(f[1] - 84) < 1.5 && fabs(f[2] - 84) < 1.5, "DESIGN.md: ~45 Hz Z, ~84 Hz tilts");
      /* the first mode moves the three sliders together (pure Z) */
      CHECK(fabs(V[0][0] - V[1][0]) < 1e-9 && fabs(V[1][0] - V[2][0]) < 1e-9, "Z mode shape");
    }
  }
}

static void test_stiffness_modes(void) {
  stiffness_modes(default_model());
  for (int k = 0; k < 2; k++) stiffness_modes(perturbed_model());
}

int main(void) {
  RUN(test_power_balance);
  RUN(test_lagrange);
  RUN(test_paper_vs_energy);
  RUN(test_external_wrench);
  RUN(test_mass_and_forward);
  RUN(test_stiffness_modes);
  return CHECK_DONE();
}
