/* geometry.c — the as-built geometry of a 3PRS (issue 12): its name
 * table, Table 1's values, validation, and the constants a prs_model
 * derives from it once: unit directions, the in-plane frame of each
 * revolute angle, and the flexures' rest state at the assembly
 * configuration.
 *
 * A model is "symmetric" when its geometry is Table 1's bit for bit (and
 * the general path is not forced): then the kinematics keep the paper's
 * closed forms and the rest state is the analytic one (alpha = alpha0,
 * R = I at home). Otherwise the rest state comes from the general direct
 * kinematics at g.s_rest, so the flexures are undeformed where the real
 * machine was assembled, whatever its errors. See prs_model.h for the
 * parameterisation and its redundancies. */
#include "prs_model.h"
#include "small.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define GV(f, i, k, nm, unit_, doc_) {.name = nm, .offset = offsetof(prs_geometry, f[i][k]), .unit = unit_, .doc = doc_}
#define G3(f, i, nm, c0, c1, c2, unit_, doc_)                                                                         \
  GV(f, i, 0, nm "." c0, unit_, doc_ " (" c0 ")"), GV(f, i, 1, nm "." c1, unit_, doc_ " (" c1 ")"),                    \
      GV(f, i, 2, nm "." c2, unit_, doc_ " (" c2 ")")
#define GS(f, i, nm, unit_, doc_) {.name = nm, .offset = offsetof(prs_geometry, f[i]), .unit = unit_, .doc = doc_}
#define LEG(i, n)                                                                                                  \
  G3(A, i, "A" n, "x", "y", "z", "m", "A_" n ", base frame: where C_" n " is at s_" n " = 0"),                     \
      G3(s0, i, "s0_" n, "x", "y", "z", "-", "slider " n " direction, base frame (normalised)"),                   \
      G3(m0, i, "m0_" n, "x", "y", "z", "-", "revolute axis " n ", base frame (normalised)"),                      \
      GS(L, i, "L" n, "m", "bar " n " length C_" n "B_" n),                                                        \
      G3(PB, i, "PB" n, "u", "v", "w", "m", "spherical joint " n " centre from P, platform frame"),                 \
      GS(s_rest, i, "s_rest" n, "m", "slider " n " at the assembly configuration (flexures at rest)")
const prs_param_info prs_geometry_table[] = {
    LEG(0, "1"),
    LEG(1, "2"),
    LEG(2, "3"),
    {.name = "force_general", .offset = offsetof(prs_geometry, force_general), .unit = "", .type = PRS_PT_BOOL,
     .doc = "take the general path even when the geometry is Table 1's (tests, benchmarks)"},
    {.name = NULL}};
#undef LEG
#undef GS
#undef G3
#undef GV

void prs_geometry_nominal(const prs_params *p, prs_geometry *g) {
  memset(g, 0, sizeof *g);
  for (int i = 0; i < 3; i++) {
    /* exact values at 0 and +-120 deg (A8), so that the symmetry is exact */
    double c = i == 0 ? 1 : -0.5, s = i == 0 ? 0 : (i == 1 ? 1 : -1) * sqrt(3.0) / 2;
    double OA[3] = {p->a * c, p->a * s, 0}, s0[3] = {-c, -s, 0}, ez[3] = {0, 0, 1}, m0[3];
    v3_cross(ez, s0, m0); /* (A19): m_i0 = ez x s_i0 reproduces the printed values */
    v3_copy(OA, g->A[i]);
    v3_copy(s0, g->s0[i]);
    v3_copy(m0, g->m0[i]);
    g->PB[i][0] = p->b * c;
    g->PB[i][1] = p->b * s;
    g->PB[i][2] = 0;
    g->L[i] = p->L;
    g->s_rest[i] = p->a - p->b - p->L * cos(p->alpha0);
  }
}

static int same_geometry(const prs_geometry *a, const prs_geometry *b) {
  return !memcmp(a->A, b->A, sizeof a->A) && !memcmp(a->s0, b->s0, sizeof a->s0) &&
         !memcmp(a->m0, b->m0, sizeof a->m0) && !memcmp(a->L, b->L, sizeof a->L) &&
         !memcmp(a->PB, b->PB, sizeof a->PB) && !memcmp(a->s_rest, b->s_rest, sizeof a->s_rest);
}

static prs_status unit(const double v[3], double o[3], const char *name, int leg, prs_error *err) {
  double n = sqrt(v3_dot(v, v));
  if (!(n >= 0.9 && n <= 1.1))
    return prs_fail(err, PRS_EINVAL,
                    "geometry %s_%d = (%g, %g, %g) has length %g: a direction must be within 10%% of unit length",
                    name, leg + 1, v[0], v[1], v[2], n);
  v3_scale(v, 1.0 / n, o);
  return PRS_OK;
}

static prs_status validate(const prs_geometry *g, prs_error *err) {
  for (const prs_param_info *pi = prs_geometry_table; pi->name; pi++) {
    if (pi->type != PRS_PT_DOUBLE) continue;
    double v = prs_param_get(pi, g);
    if (!isfinite(v)) return prs_fail(err, PRS_EINVAL, "geometry %s = %g is not a finite number", pi->name, v);
  }
  for (int i = 0; i < 3; i++)
    if (!(g->L[i] > 0)) return prs_fail(err, PRS_EINVAL, "geometry L%d = %g m must be positive", i + 1, g->L[i]);
  return PRS_OK;
}

/* The derived constants of the symmetric model, in closed form. */
static void rest_symmetric(prs_model *m) {
  const prs_params *p = &m->p;
  for (int i = 0; i < 3; i++) {
    /* bar frame at home, platform axes (R = I at home): l along C_i -> B_i */
    double l[3] = {cos(p->alpha0) * m->s0[i][0], cos(p->alpha0) * m->s0[i][1], sin(p->alpha0)}, n[3];
    v3_cross(l, m->m0[i], n);
    v3_copy(m->m0[i], m->mm[i]);
    v3_copy(l, m->lm[i]);
    v3_copy(n, m->nm[i]);
    m->alpha_rest[i] = p->alpha0;
  }
  m->pz_home = p->L * sin(p->alpha0);
  prs_pose h = {0, 0, m->pz_home, 0, 0, 0};
  m->home = h;
}

/* The rest state of an as-built geometry: the direct kinematics at s_rest,
 * then the bar frames there expressed in platform axes. */
static prs_status rest_general(prs_model *m, prs_error *err) {
  prs_pose q;
  /* start from Table 1's home: the errors are small against the workspace */
  m->home = (prs_pose){0, 0, m->p.L * sin(m->p.alpha0), 0, 0, 0};
  prs_status rc = prs_fk(m, m->g.s_rest, &m->home, &q, NULL, err);
  if (rc)
    return prs_error_wrap(err, "geometry: the assembly configuration s_rest = (%g, %g, %g) mm cannot be assembled: ",
                          m->g.s_rest[0] * 1e3, m->g.s_rest[1] * 1e3, m->g.s_rest[2] * 1e3);
  double R[3][3];
  prs_rotation(q.psi, q.theta, q.phi, R);
  for (int i = 0; i < 3; i++) {
    double PB[3], CB[3], l[3], n[3];
    m3_mulv((const double(*)[3])R, m->PBm[i], PB);
    for (int k = 0; k < 3; k++)
      CB[k] = (k == 0 ? q.px : k == 1 ? q.py : q.pz) + PB[k] - m->OA[i][k] - m->g.s_rest[i] * m->s0[i][k];
    v3_scale(CB, 1.0 / m->Lb[i], l);
    v3_cross(l, m->m0[i], n);
    m3_tmulv((const double(*)[3])R, m->m0[i], m->mm[i]);
    m3_tmulv((const double(*)[3])R, n, m->nm[i]);
    m3_tmulv((const double(*)[3])R, l, m->lm[i]);
    m->alpha_rest[i] = atan2(v3_dot(l, m->up[i]), v3_dot(l, m->sp[i]));
    if (!(m->alpha_rest[i] > 0 && m->alpha_rest[i] < M_PI / 2))
      return prs_fail(err, PRS_EINVAL, "geometry: bar %d's rest angle is %g deg, outside (0, 90) deg", i + 1,
                      m->alpha_rest[i] * 180 / M_PI);
  }
  m->home = q;
  m->pz_home = q.pz;
  return PRS_OK;
}

prs_status prs_model_init_geometry(prs_model *m, const prs_params *p, const prs_geometry *g, prs_error *err) {
  prs_status st = prs_params_validate(p, err);
  if (st) return st;
  memset(m, 0, sizeof *m);
  m->p = *p;
  prs_geometry nom;
  prs_geometry_nominal(p, &nom);
  m->g = g ? *g : nom;
  if ((st = validate(&m->g, err))) return st;
  m->symmetric = !m->g.force_general && same_geometry(&m->g, &nom);
  m->s_home = p->a - p->b - p->L * cos(p->alpha0);
  m->elastic_factor = p->elastic == PRS_ELASTIC_PAPER ? 2.0 : 1.0;
  for (int i = 0; i < 3; i++) {
    v3_copy(m->g.A[i], m->OA[i]);
    v3_copy(m->g.PB[i], m->PBm[i]);
    m->Lb[i] = m->g.L[i];
    if (m->symmetric) { /* the exact printed values, not renormalised */
      v3_copy(m->g.s0[i], m->s0[i]);
      v3_copy(m->g.m0[i], m->m0[i]);
    } else {
      if ((st = unit(m->g.s0[i], m->s0[i], "s0", i, err)) || (st = unit(m->g.m0[i], m->m0[i], "m0", i, err)))
        return st;
    }
    m->ms[i] = v3_dot(m->m0[i], m->s0[i]);
    if (!(fabs(m->ms[i]) < sin(10 * M_PI / 180)))
      return prs_fail(err, PRS_EINVAL,
                      "geometry: revolute axis m0_%d is %g deg from perpendicular to slider s0_%d (at most 10 deg)",
                      i + 1, asin(fmin(1, fabs(m->ms[i]))) * 180 / M_PI, i + 1);
    double sp[3];
    for (int k = 0; k < 3; k++) sp[k] = m->s0[i][k] - m->ms[i] * m->m0[i][k];
    v3_scale(sp, m->symmetric ? 1.0 : 1.0 / sqrt(v3_dot(sp, sp)), m->sp[i]);
    v3_cross(m->sp[i], m->m0[i], m->up[i]);
  }
  if (m->symmetric) rest_symmetric(m);
  else if ((st = rest_general(m, err))) return st;
  for (int i = 0; i < 3; i++) { /* the state update measures alpha from them */
    m->alpha_rest_cs[i][0] = cos(m->alpha_rest[i]);
    m->alpha_rest_cs[i][1] = sin(m->alpha_rest[i]);
  }
  return PRS_OK;
}

prs_status prs_model_init(prs_model *m, const prs_params *p, prs_error *err) {
  return prs_model_init_geometry(m, p, NULL, err);
}
