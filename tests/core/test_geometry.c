/* test_geometry.c — the as-built geometry (issue 12) against independent
 * truths:
 *  - with zero errors the general path (forced) equals the symmetric
 *    closed forms for every kinematic and dynamic result, to 1e-12 of each
 *    quantity's norm, on random states;
 *  - with random errors of realistic size (0.1-0.5 mm, 0.1-0.5 deg) the six
 *    constraints, evaluated here from the geometry alone, hold to 1e-12 at
 *    the IK's and the FK's solutions, and FK(IK(pose)) = pose;
 *  - the flexures are at rest at the assembly configuration, not at the
 *    nominal angles;
 *  - the mirror assembly below the base is refused; an unstable
 *    configuration has no modes; a huge velocity is an error, never inf;
 *  - the name table maps every name to its own field, and bad geometries
 *    are refused naming the entry.
 * Finite differences and the energy checks with errors live in
 * test_jacobians.c and test_dynamics.c (they run on a perturbed model). */
#include "../check.h"
#include "fixtures.h"
#include "prs_linalg.h"

#include <string.h>

/* max |a - b| / max |b| over n entries */
static double rel(const double *a, const double *b, int n) {
  double num = 0, den = 0;
  for (int i = 0; i < n; i++) {
    num = fmax(num, fabs(a[i] - b[i]));
    den = fmax(den, fabs(b[i]));
  }
  return den > 0 ? num / den : num;
}

static double worst_rel;
#define SAME(a, b, n, what)                                                              \
  do {                                                                                   \
    double r_ = rel((const double *)(a), (const double *)(b), n);                        \
    CHECK(r_ <= 1e-12, "%s: general vs symmetric relative difference %.3g", what, r_);   \
    worst_rel = fmax(worst_rel, r_);                                                     \
  } while (0)

static void compare_models(const prs_model *ms, const prs_model *mg) {
  for (int n = 0; n < 50; n++) {
    double pz = ms->pz_home + urand(-3, 3) * MM, psi = urand(-2, 2) * DEG, th = urand(-2, 2) * DEG;
    double s1[3], s2[3];
    prs_pose q1 = {0, 0, pz, psi, th, 0}, q2 = q1;
    CHECK(prs_ik_pose(ms, &q1, s1, NULL) == PRS_OK && prs_ik_pose(mg, &q2, s2, NULL) == PRS_OK, "ik");
    SAME(s2, s1, 3, "ik s");
    double P1[3] = {q1.px, q1.py, q1.pz}, P2[3] = {q2.px, q2.py, q2.pz};
    double A1[3] = {q1.psi, q1.theta, q1.phi}, A2[3] = {q2.psi, q2.theta, q2.phi};
    SAME(P2, P1, 3, "ik pose position");
    SAME(A2, A1, 3, "ik pose angles");
    prs_pose f1, f2;
    CHECK(prs_fk(ms, s1, NULL, &f1, NULL, NULL) == PRS_OK && prs_fk(mg, s1, NULL, &f2, NULL, NULL) == PRS_OK, "fk");
    double F1[3] = {f1.px, f1.py, f1.pz}, F2[3] = {f2.px, f2.py, f2.pz};
    double G1[3] = {f1.psi, f1.theta, f1.phi}, G2[3] = {f2.psi, f2.theta, f2.phi};
    SAME(F2, F1, 3, "fk position");
    SAME(G2, G1, 3, "fk angles");

    double sd[3] = {urand(-0.05, 0.05), urand(-0.05, 0.05), urand(-0.05, 0.05)};
    double sdd[3] = {urand(-5, 5), urand(-5, 5), urand(-5, 5)};
    prs_state a = state_at(ms, s1, sd), b = state_at(mg, s1, sd);
#define FIELD(f) SAME(&b.f, &a.f, (int)(sizeof a.f / sizeof(double)), #f)
    FIELD(R); FIELD(PB); FIELD(B); FIELD(l); FIELD(n0); FIELD(alpha); FIELD(beta); FIELD(zG);
    FIELD(Jplat); FIELD(dJplat); FIELD(Jalpha); FIELD(dJalpha); FIELD(Jbar); FIELD(dJbar);
    FIELD(Jbeta); FIELD(dJbeta); FIELD(Jq); FIELD(dJq); FIELD(vp); FIELD(wp); FIELD(wb);
    FIELD(alphad); FIELD(betad);
#undef FIELD
    prs_wrench w = {{urand(-10, 10), urand(-10, 10), urand(-10, 10)}, {urand(-0.05, 0.05), 0.01, urand(-0.02, 0.02)}};
    double Fa[3], Fb[3];
    prs_id_terms ta, tb;
    prs_inverse_dynamics(ms, &a, sdd, &w, Fa, &ta);
    prs_inverse_dynamics(mg, &b, sdd, &w, Fb, &tb);
    SAME(Fb, Fa, 3, "F");
    const double *pa[PRS_ID_NTERMS] = {ta.sliders, ta.bars, ta.plat_trans, ta.plat_rot,
                                       ta.revolute, ta.spherical, ta.gravity, ta.external};
    const double *pb[PRS_ID_NTERMS] = {tb.sliders, tb.bars, tb.plat_trans, tb.plat_rot,
                                       tb.revolute, tb.spherical, tb.gravity, tb.external};
    for (int k = 0; k < PRS_ID_NTERMS; k++) SAME(pb[k], pa[k], 3, prs_id_term_names[k]);
    double Ma[3][3], Mb[3][3], Ta, Va, Tb, Vb, xa[3], xb[3];
    prs_mass(ms, &a, Ma);
    prs_mass(mg, &b, Mb);
    SAME(Mb, Ma, 9, "M");
    prs_energy(ms, &a, &Ta, &Va);
    prs_energy(mg, &b, &Tb, &Vb);
    SAME(&Tb, &Ta, 1, "T");
    SAME(&Vb, &Va, 1, "V");
    CHECK(prs_forward_dynamics(ms, &a, Fa, &w, xa, NULL) == PRS_OK, "fd");
    CHECK(prs_forward_dynamics(mg, &b, Fa, &w, xb, NULL) == PRS_OK, "fd");
    /* sdd = M^-1 (F - h) cancels F against h: its scale is M^-1 F */
    double MF[3];
    CHECK(prs_la_solve(3, 1, &Ma[0][0], Fa, MF, NULL, 0) == 0, "solve");
    double sc = fmax(fmax(fabs(MF[0]), fabs(MF[1])), fabs(MF[2])), dx = 0;
    for (int j = 0; j < 3; j++) dx = fmax(dx, fabs(xb[j] - xa[j]));
    CHECK(dx <= 1e-12 * sc, "forward dynamics: general vs symmetric %.3g of the scale M^-1 F = %.3g", dx, sc);
    worst_rel = fmax(worst_rel, dx / sc);
    if (n % 10 == 0) {
      double Ka[3][3], Kb[3][3], fa[3], fb[3], Va_[3][3], Vb_[3][3];
      CHECK(prs_stiffness(ms, s1, Ka, NULL) == PRS_OK && prs_stiffness(mg, s1, Kb, NULL) == PRS_OK, "K");
      SAME(Kb, Ka, 9, "K");
      CHECK(prs_modes(ms, s1, fa, Va_, NULL) == PRS_OK && prs_modes(mg, s1, fb, Vb_, NULL) == PRS_OK, "modes");
      SAME(fb, fa, 3, "modes");
      SAME(Vb_, Va_, 9, "mode shapes");
    }
  }
}

static void test_zero_errors(void) {
  worst_rel = 0;
  for (int el = 0; el < 2; el++) {
    prs_params p;
    prs_params_default(&p);
    p.elastic = el ? PRS_ELASTIC_PAPER : PRS_ELASTIC_ENERGY;
    prs_model ms;
    prs_model_init(&ms, &p, NULL);
    prs_model mg = general_model(p.elastic);
    CHECK(ms.symmetric && !mg.symmetric, "flags: %d %d", ms.symmetric, mg.symmetric);
    /* a geometry given equal to Table 1's is detected as symmetric */
    prs_geometry g;
    prs_geometry_nominal(&p, &g);
    prs_model mn = model_geometry(&p, &g);
    CHECK(mn.symmetric, "the nominal geometry takes the fast path");
    g.L[1] += 1e-9;
    prs_model mp = model_geometry(&p, &g);
    CHECK(!mp.symmetric, "any error takes the general path");
    compare_models(&ms, &mg);
  }
  fprintf(stderr, "  zero errors: general vs symmetric, worst relative difference %.2g\n", worst_rel);
}

/* The six constraints from the geometry alone (directions normalised
 * here): worst |C_iB_i| - L_i and (B_i - C_i) . m_i0, metres. */
static double constraint_error(const prs_geometry *g, const prs_pose *q, const double s[3]) {
  double R[3][3], worst = 0;
  prs_rotation(q->psi, q->theta, q->phi, R);
  for (int i = 0; i < 3; i++) {
    double ns = sqrt(g->s0[i][0] * g->s0[i][0] + g->s0[i][1] * g->s0[i][1] + g->s0[i][2] * g->s0[i][2]);
    double nm = sqrt(g->m0[i][0] * g->m0[i][0] + g->m0[i][1] * g->m0[i][1] + g->m0[i][2] * g->m0[i][2]);
    double d[3], d2 = 0, pl = 0;
    for (int k = 0; k < 3; k++) {
      double B = (k == 0 ? q->px : k == 1 ? q->py : q->pz) + R[k][0] * g->PB[i][0] + R[k][1] * g->PB[i][1] +
                 R[k][2] * g->PB[i][2];
      double C = g->A[i][k] + s[i] * g->s0[i][k] / ns;
      d[k] = B - C;
      d2 += d[k] * d[k];
      pl += d[k] * g->m0[i][k] / nm;
    }
    worst = fmax(worst, fmax(fabs(sqrt(d2) - g->L[i]), fabs(pl)));
  }
  return worst;
}

static void test_errors_roundtrip(void) {
  prs_params p;
  prs_params_default(&p);
  double worst_c = 0, worst_q = 0, worst_s = 0;
  int maxit = 0, fails = 0;
  for (int k = 0; k < 10; k++) {
    prs_geometry g = random_geometry(&p);
    prs_model m = model_geometry(&p, &g);
    CHECK(!m.symmetric, "perturbed model is general");
    for (int n = 0; n < 300; n++) {
      prs_pose q = {0, 0, m.pz_home + urand(-3, 3) * MM, urand(-2, 2) * DEG, urand(-2, 2) * DEG, 0}, f;
      double s[3], s2[3];
      int it;
      if (prs_ik_pose(&m, &q, s, NULL) || prs_fk(&m, s, NULL, &f, &it, NULL)) {
        fails++;
        continue;
      }
      worst_c = fmax(worst_c, fmax(constraint_error(&g, &q, s), constraint_error(&g, &f, s)));
      double d[6] = {f.px - q.px, f.py - q.py, f.pz - q.pz, f.psi - q.psi, f.theta - q.theta, f.phi - q.phi};
      for (int j = 0; j < 6; j++) worst_q = fmax(worst_q, fabs(d[j]));
      if (it > maxit) maxit = it;
      CHECK(prs_ik(&m, f.pz, f.psi, f.theta, s2, NULL) == PRS_OK, "ik of fk");
      for (int i = 0; i < 3; i++) worst_s = fmax(worst_s, fabs(s2[i] - s[i]));
    }
  }
  CHECK(fails == 0, "%d of 3000 round trips failed", fails);
  CHECK(worst_c <= 1e-12, "constraints hold to %.3g m", worst_c);
  CHECK(worst_q <= 1e-12, "FK(IK(pose)) - pose up to %.3g", worst_q);
  CHECK(worst_s <= 1e-12, "IK(FK(s)) - s up to %.3g m", worst_s);
  CHECK(maxit <= 8, "FK from home needed %d Newton steps", maxit);
  fprintf(stderr, "  with errors: constraints <= %.2g m, |FK(IK(q)) - q| <= %.2g, |ds| <= %.2g m, <= %d steps\n",
          worst_c, worst_q, worst_s, maxit);
  /* the errors matter: the nominal IK of the same pose is off by > 10 um */
  prs_geometry g = random_geometry(&p);
  prs_model m = model_geometry(&p, &g), m0 = default_model();
  double s[3], s0[3];
  prs_ik(&m, m.pz_home, 0.5 * DEG, 0, s, NULL);
  prs_ik(&m0, m.pz_home, 0.5 * DEG, 0, s0, NULL);
  CHECK(fabs(s[0] - s0[0]) + fabs(s[1] - s0[1]) + fabs(s[2] - s0[2]) > 10e-6, "errors change the IK");
}

static void test_rest_state(void) {
  prs_params p;
  prs_params_default(&p);
  for (int k = 0; k < 5; k++) {
    prs_geometry g = random_geometry(&p);
    if (k == 4) { /* an assembly configuration away from home */
      g.s_rest[0] += 1 * MM;
      g.s_rest[1] -= 0.5 * MM;
    }
    prs_model m = model_geometry(&p, &g);
    double z[3] = {0, 0, 0}, F[3];
    prs_id_terms t;
    prs_state st = state_at(&m, g.s_rest, z);
    prs_inverse_dynamics(&m, &st, z, NULL, F, &t);
    double off = 0;
    for (int i = 0; i < 3; i++) {
      CHECK_NEAR(st.alpha[i], m.alpha_rest[i], 1e-13);
      for (int j = 0; j < 3; j++) CHECK_NEAR(st.beta[i][j], 0, 1e-13);
      CHECK_NEAR(t.revolute[i], 0, 1e-10);
      CHECK_NEAR(t.spherical[i], 0, 1e-10);
      off = fmax(off, fabs(m.alpha_rest[i] - p.alpha0));
    }
    /* not the nominal angles: errors of 0.1-0.5 mm move them by ~1e-3 rad */
    CHECK(off > 1e-4, "rest angles differ from alpha0 by only %.3g rad", off);
    CHECK_NEAR(st.pose.pz, m.pz_home, 1e-15);
    /* elsewhere the flexures are loaded (the check above can fail) */
    double s2[3] = {g.s_rest[0] + 1 * MM, g.s_rest[1], g.s_rest[2]};
    prs_state s2t = state_at(&m, s2, z);
    prs_inverse_dynamics(&m, &s2t, z, NULL, F, &t);
    CHECK(fabs(t.revolute[0]) > 1, "revolute force away from rest %.3g N", t.revolute[0]);
  }
}

static void test_mirror(void) {
  prs_params p;
  prs_params_default(&p);
  prs_geometry g = random_geometry(&p);
  prs_model models[2] = {default_model(), model_geometry(&p, &g)};
  for (int k = 0; k < 2; k++) {
    prs_model *m = &models[k];
    double s[3], s2[3];
    prs_error e;
    CHECK(prs_ik(m, 78 * MM, 0, 0, s, NULL) == PRS_OK, "upper mode");
    CHECK(prs_ik(m, -78 * MM, 0, 0, s2, &e) == PRS_EUNREACHABLE, "mirror below the base refused (%s)",
          m->symmetric ? "symmetric" : "general");
    CHECK(strstr(e.msg, "assembly mode") && strstr(e.msg, "below"), "message: %s", e.msg);
    prs_pose q = {0, 0, -78 * MM, 1 * DEG, 0, 0};
    CHECK(prs_ik_pose(m, &q, s2, &e) == PRS_EUNREACHABLE, "ik_pose mirror");
    /* a tilt that drops one spherical joint below its slider */
    CHECK(prs_ik(m, 5 * MM, 0, 10 * DEG, s2, &e) == PRS_EUNREACHABLE && strstr(e.msg, "bar 1"), "one bar: %s",
          e.msg);
  }
}

static void test_unstable_modes(void) {
  prs_params p;
  prs_params_default(&p);
  p.kr = p.ksf = p.kst = 0;
  prs_model m;
  prs_model_init(&m, &p, NULL);
  double s[3] = {m.s_home, m.s_home, m.s_home}, f[3] = {1, 2, 3}, V[3][3];
  prs_error e;
  CHECK(prs_modes(&m, s, f, V, &e) == PRS_EUNSTABLE, "gravity alone is unstable");
  CHECK(strstr(e.msg, "unstable") && strstr(e.msg, "negative eigenvalue"), "message: %s", e.msg);
  CHECK(!strcmp(prs_status_name(PRS_EUNSTABLE), "unstable"), "status name");
  /* stable again with the flexures: frequencies positive */
  prs_model d = default_model();
  CHECK(prs_modes(&d, s, f, V, NULL) == PRS_OK && f[0] > 0, "default stable");
}

static void test_huge_inputs(void) {
  prs_model models[2] = {default_model(), perturbed_model()};
  for (int k = 0; k < 2; k++) {
    prs_model *m = &models[k];
    double s[3], big[3] = {1e308, 0, 0}, mid[3] = {1e200, 0, 0}, z[3] = {0, 0, 0}, F[3], sdd[3];
    random_s(m, s);
    prs_state st = {0};
    prs_error e;
    CHECK(prs_state_update(m, &st, s, big, NULL, &e) == PRS_EINVAL && strstr(e.msg, "sd = (1e+308"), "sd 1e308: %s",
          e.msg);
    CHECK(prs_state_update(m, &st, s, mid, NULL, &e) == PRS_OK, "sd 1e200 has finite Jacobian derivatives");
    prs_inverse_dynamics(m, &st, z, NULL, F, NULL);
    CHECK(prs_id_check(&st, z, NULL, F, &e) == PRS_EINVAL && strstr(e.msg, "sd = (1e+200"), "F overflow: %s", e.msg);
    CHECK(prs_forward_dynamics(m, &st, z, NULL, sdd, &e) == PRS_EINVAL, "forward dynamics overflow: %s", e.msg);
    prs_state_update(m, &st, s, z, NULL, NULL);
    double hs[3] = {1e308, 1e308, 0};
    prs_inverse_dynamics(m, &st, hs, NULL, F, NULL);
    CHECK(prs_id_check(&st, hs, NULL, F, &e) == PRS_EINVAL && strstr(e.msg, "sdd = (1e+308"), "sdd: %s", e.msg);
    prs_inverse_dynamics(m, &st, z, NULL, F, NULL);
    CHECK(prs_id_check(&st, z, NULL, F, NULL) == PRS_OK, "finite F passes");
  }
}

static void test_names_and_validation(void) {
  prs_params p;
  prs_params_default(&p);
  prs_geometry g;
  memset(&g, 0, sizeof g);
  int n = 0;
  for (const prs_param_info *pi = prs_geometry_table; pi->name; pi++, n++) {
    for (const prs_param_info *q = pi + 1; q->name; q++) {
      CHECK(strcmp(pi->name, q->name), "duplicate name %s", pi->name);
      CHECK(pi->offset != q->offset, "%s and %s share a field", pi->name, q->name);
    }
    CHECK(pi->doc && *pi->doc, "%s documented", pi->name);
  }
  CHECK(n == 3 * 14 + 1, "%d names", n);
  const prs_param_info *pi = prs_param_find(prs_geometry_table, "L2");
  CHECK(pi && prs_param_set(pi, &g, 0.11, "geometry", NULL) == PRS_OK && g.L[1] == 0.11, "L2");
  pi = prs_param_find(prs_geometry_table, "PB3.w");
  CHECK(pi && prs_param_set(pi, &g, 0.002, "geometry", NULL) == PRS_OK && g.PB[2][2] == 0.002, "PB3.w");
  pi = prs_param_find(prs_geometry_table, "m0_2.y");
  CHECK(pi && prs_param_set(pi, &g, 0.5, "geometry", NULL) == PRS_OK && g.m0[1][1] == 0.5, "m0_2.y");
  pi = prs_param_find(prs_geometry_table, "A1.z");
  CHECK(pi && prs_param_set(pi, &g, -1e-4, "geometry", NULL) == PRS_OK && g.A[0][2] == -1e-4, "A1.z");
  pi = prs_param_find(prs_geometry_table, "s_rest3");
  CHECK(pi && prs_param_set(pi, &g, 1e-3, "geometry", NULL) == PRS_OK && g.s_rest[2] == 1e-3, "s_rest3");

  prs_model m;
  prs_error e;
  prs_geometry_nominal(&p, &g);
  g.A[1][2] = NAN;
  CHECK(prs_model_init_geometry(&m, &p, &g, &e) == PRS_EINVAL && strstr(e.msg, "A2.z"), "NaN: %s", e.msg);
  prs_geometry_nominal(&p, &g);
  g.L[2] = 0;
  CHECK(prs_model_init_geometry(&m, &p, &g, &e) == PRS_EINVAL && strstr(e.msg, "L3"), "L3: %s", e.msg);
  prs_geometry_nominal(&p, &g);
  g.s0[0][0] = g.s0[0][1] = g.s0[0][2] = 0;
  CHECK(prs_model_init_geometry(&m, &p, &g, &e) == PRS_EINVAL && strstr(e.msg, "s0_1"), "zero s0: %s", e.msg);
  prs_geometry_nominal(&p, &g);
  g.m0[1][0] += 0.3 * g.s0[1][0];
  g.m0[1][1] += 0.3 * g.s0[1][1];
  CHECK(prs_model_init_geometry(&m, &p, &g, &e) == PRS_EINVAL && strstr(e.msg, "m0_2") && strstr(e.msg, "perpendicular"),
        "tilted axis: %s", e.msg);
  prs_geometry_nominal(&p, &g);
  g.s_rest[0] = 0.2; /* no assembly: C_1 far beyond the centre */
  CHECK(prs_model_init_geometry(&m, &p, &g, &e) != PRS_OK && strstr(e.msg, "assembly configuration"), "s_rest: %s",
        e.msg);
  /* a direction of length 1.05 is normalised */
  prs_geometry_nominal(&p, &g);
  for (int k = 0; k < 3; k++) g.s0[2][k] *= 1.05;
  CHECK(prs_model_init_geometry(&m, &p, &g, &e) == PRS_OK, "scaled direction: %s", e.msg);
  CHECK_NEAR(m.s0[2][0] * m.s0[2][0] + m.s0[2][1] * m.s0[2][1] + m.s0[2][2] * m.s0[2][2], 1, 1e-15);
  CHECK(!m.symmetric, "a scaled direction is another number: general path");
  CHECK_NEAR(m.pz_home, default_model().pz_home, 1e-15);
}

int main(void) {
  RUN(test_zero_errors);
  RUN(test_errors_roundtrip);
  RUN(test_rest_state);
  RUN(test_mirror);
  RUN(test_unstable_modes);
  RUN(test_huge_inputs);
  RUN(test_names_and_validation);
  return CHECK_DONE();
}
