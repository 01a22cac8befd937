/* check.c — pre-run checks of poses and profiles against the limits.
 *
 * Default limits (documented in prs_limits_table and help): the paper's
 * design envelope is pz +-2 mm about home with psi, theta +-1 deg; over
 * that envelope (all combinations) the model gives |alpha_i - alpha0| <=
 * 2.38 deg, spherical bending <= 3.74 deg, torsion <= 0.97 deg and s in
 * [-2.69, 3.59] mm. The defaults leave a margin above that envelope and
 * are ASSUMED: the paper gives no fatigue or travel limits, so set them
 * from the machine (FEM fatigue limits of the flexures, the slider's
 * mechanical travel). Messages use mm and deg because people read them. */
#include "prs_check.h"
#include "prs_linalg.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#define DEG (M_PI / 180.0)

#define P(field, u_, d_) {.name = #field, .offset = offsetof(prs_limits, field), .unit = u_, .doc = d_}
const prs_param_info prs_limits_table[] = {
    P(s_min, "m", "actuator stroke, lower end (default -5 mm, assumed)"),
    P(s_max, "m", "actuator stroke, upper end (default +5 mm, assumed)"),
    P(alpha_max, "rad", "revolute flexure deflection |alpha_i - alpha0| (default 3.5 deg, assumed)"),
    P(beta_bend_max, "rad", "spherical flexure bending |beta_m|, |beta_n| (default 5 deg, assumed)"),
    P(beta_tors_max, "rad", "spherical flexure torsion |beta_l| (default 2 deg, assumed)"),
    P(v_max, "m/s", "slider speed (default 0.5 m/s: ~7000 rpm at the motor)"),
    P(a_max, "m/s^2", "slider acceleration (default 20 m/s^2)"),
    P(cond_max, "-", "condition number of J_plat, angular rows scaled by b (default 50; 1.41 at home)"),
    {.name = NULL}};
#undef P

const char *const prs_limit_names[PRS_LIM_NKINDS] = {"reach",    "stroke",   "revolute", "spherical_bending",
                                                     "spherical_torsion", "singularity", "velocity", "acceleration",
                                                     "profile"};

void prs_limits_default(prs_limits *l) {
  l->s_min = -5e-3;
  l->s_max = 5e-3;
  l->alpha_max = 3.5 * DEG;
  l->beta_bend_max = 5 * DEG;
  l->beta_tors_max = 2 * DEG;
  l->v_max = 0.5;
  l->a_max = 20;
  l->cond_max = 50;
}

prs_status prs_limits_validate(const prs_limits *l, prs_error *err) {
  for (const prs_param_info *pi = prs_limits_table; pi->name; pi++) {
    double v = *(const double *)((const char *)l + pi->offset);
    if (!isfinite(v)) return prs_fail(err, PRS_EINVAL, "limit %s = %g is not finite", pi->name, v);
    if (strcmp(pi->name, "s_min") && strcmp(pi->name, "s_max") && !(v > 0))
      return prs_fail(err, PRS_EINVAL, "limit %s = %g must be > 0 (%s)", pi->name, v, pi->unit);
  }
  if (!(l->s_min < l->s_max)) return prs_fail(err, PRS_EINVAL, "s_min = %g m must be below s_max = %g m", l->s_min, l->s_max);
  if (!(l->cond_max >= 1)) return prs_fail(err, PRS_EINVAL, "limit cond_max = %g must be >= 1", l->cond_max);
  return PRS_OK;
}

typedef struct {
  prs_violation *out;
  int max, n;
} sink;

static void add(sink *k, prs_limit_kind kind, int axis, double t, double value, double limit, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 7, 8)))
#endif
    ;

#include <stdarg.h>
static void add(sink *k, prs_limit_kind kind, int axis, double t, double value, double limit, const char *fmt, ...) {
  if (k->n < k->max) {
    prs_violation *v = &k->out[k->n];
    v->kind = kind;
    v->axis = axis;
    v->t = t;
    v->t_worst = t;
    v->value = value;
    v->limit = limit;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(v->msg, sizeof v->msg, fmt, ap);
    va_end(ap);
  }
  k->n++;
}

/* cond(J) for the 6x3 J_plat (angular rows scaled by b) from the
 * eigenvalues of the symmetric 3x3 J^T J (prs_la_symeig3, Eigen's
 * iterative solver: no allocation, accurate to rounding of the largest
 * whatever their spacing; the trigonometric closed form used before lost
 * half the digits where two eigenvalues meet, as they do at home by the
 * symmetry: 1e-8 relative there). */
static double cond_plat(const prs_model *m, const prs_state *st) {
  double A[9] = {0}, lam[3];
  for (int r = 0; r < 6; r++) {
    double sc = r >= 3 ? m->p.b : 1.0;
    for (int i = 0; i < 3; i++)
      for (int j = 0; j < 3; j++) A[3 * i + j] += sc * sc * st->Jplat[r][i] * st->Jplat[r][j];
  }
  if (prs_la_symeig3(A, lam) || !(lam[0] > 0)) return INFINITY;
  return sqrt(lam[2] / lam[0]);
}

/* the pose-level checks of slider positions s; st is a warm workspace */
static void check_joint(const prs_model *m, const prs_limits *l, const double s[3], prs_state *st, sink *k) {
  for (int i = 0; i < 3; i++)
    if (s[i] < l->s_min || s[i] > l->s_max)
      add(k, PRS_LIM_STROKE, i + 1, 0, s[i], s[i] < l->s_min ? l->s_min : l->s_max,
          "actuator %d stroke: s = %.4f mm beyond [%.4f, %.4f] mm", i + 1, s[i] * 1e3, l->s_min * 1e3, l->s_max * 1e3);
  prs_error e;
  if (prs_state_update(m, st, s, NULL, NULL, &e)) {
    st->valid = 0;
    add(k, PRS_LIM_REACH, 0, 0, NAN, NAN, "not reachable: %s", e.msg);
    return;
  }
  for (int i = 0; i < 3; i++) {
    double d = st->alpha[i] - m->alpha_rest[i]; /* from the as-built rest angle (alpha0 for Table 1) */
    if (fabs(d) > l->alpha_max)
      add(k, PRS_LIM_REVOLUTE, i + 1, 0, d, l->alpha_max,
          "revolute flexure %d: alpha - alpha_rest = %.4f deg beyond +-%.4f deg", i + 1, d / DEG, l->alpha_max / DEG);
  }
  for (int i = 0; i < 3; i++) {
    double b = fabs(st->beta[i][0]) > fabs(st->beta[i][1]) ? st->beta[i][0] : st->beta[i][1];
    if (fabs(b) > l->beta_bend_max)
      add(k, PRS_LIM_SPH_BEND, i + 1, 0, b, l->beta_bend_max,
          "spherical flexure %d bending: %.4f deg beyond +-%.4f deg", i + 1, b / DEG, l->beta_bend_max / DEG);
    double tb = st->beta[i][2];
    if (fabs(tb) > l->beta_tors_max)
      add(k, PRS_LIM_SPH_TORSION, i + 1, 0, tb, l->beta_tors_max,
          "spherical flexure %d torsion: %.4f deg beyond +-%.4f deg", i + 1, tb / DEG, l->beta_tors_max / DEG);
  }
  double c = cond_plat(m, st);
  if (!(c <= l->cond_max))
    add(k, PRS_LIM_SINGULAR, 0, 0, c, l->cond_max, "near a singularity: cond(J_plat) = %.4g above %.4g", c, l->cond_max);
}

static int bad_args(const prs_model *m, const prs_limits *l, prs_violation *out, int max) {
  return !m || !l || max < 0 || (max > 0 && !out);
}

int prs_check_joint(const prs_model *m, const prs_limits *l, const double s[3], prs_violation *out, int max) {
  if (bad_args(m, l, out, max) || !s) return -1;
  sink k = {out, max, 0};
  for (int i = 0; i < 3; i++)
    if (!isfinite(s[i])) {
      add(&k, PRS_LIM_REACH, i + 1, 0, s[i], NAN, "actuator %d: s = %g is not finite", i + 1, s[i]);
      return k.n;
    }
  prs_state st;
  memset(&st, 0, sizeof st);
  check_joint(m, l, s, &st, &k);
  return k.n;
}

static int ik_or_report(const prs_model *m, double pz, double psi, double th, double s[3], sink *k) {
  prs_error e;
  if (prs_ik(m, pz, psi, th, s, &e)) {
    add(k, PRS_LIM_REACH, 0, 0, NAN, NAN, "pose (pz = %.4f mm, psi = %.4f deg, theta = %.4f deg) not reachable: %s",
        pz * 1e3, psi / DEG, th / DEG, e.msg);
    return -1;
  }
  return 0;
}

int prs_check_pose(const prs_model *m, const prs_limits *l, double pz, double psi, double theta, prs_violation *out,
                   int max) {
  if (bad_args(m, l, out, max)) return -1;
  sink k = {out, max, 0};
  double s[3];
  if (ik_or_report(m, pz, psi, theta, s, &k)) return k.n;
  prs_state st;
  memset(&st, 0, sizeof st);
  check_joint(m, l, s, &st, &k);
  return k.n;
}

/* ---- profiles: aggregate one entry per (kind, axis) ------------------ */

typedef struct {
  int seen;
  prs_violation v;
} agg_t;

static void merge(agg_t agg[PRS_LIM_NKINDS][4], const prs_violation *v, double t) {
  agg_t *a = &agg[v->kind][v->axis];
  if (!a->seen) {
    a->seen = 1;
    a->v = *v;
    a->v.t = a->v.t_worst = t;
  } else if (isfinite(v->value) && fabs(v->value) > fabs(a->v.value)) {
    a->v.value = v->value;
    a->v.t_worst = t;
  }
}

int prs_check_profile(const prs_model *m, const prs_limits *l, const prs_profile *p, double dt, prs_violation *out,
                      int max) {
  prs_check_opts o = {dt, 0, NULL, NULL};
  return prs_check_profile_opts(m, l, p, &o, out, max, NULL);
}

const prs_param_info prs_check_opts_table[] = {
    PRS_PARAM(prs_check_opts, dt, PRS_PT_DOUBLE, 0, 1e9, "s", "sample period (0 = 1 ms)"),
    PRS_PARAM(prs_check_opts, max_samples, PRS_PT_DOUBLE, 0, 1e15, "", "refuse a profile of more samples (0 = 1e7)"),
    {.name = NULL}};

int prs_check_profile_opts(const prs_model *m, const prs_limits *l, const prs_profile *p, const prs_check_opts *o,
                           prs_violation *out, int max, prs_error *err) {
  static const prs_check_opts defaults = {0, 0, NULL, NULL};
  if (!o) o = &defaults;
  double dt = o->dt;
  if (bad_args(m, l, out, max) || !p) {
    prs_fail(err, PRS_EINVAL, "missing argument");
    return -1;
  }
  if (!(dt >= 0) || !isfinite(dt)) {
    prs_fail(err, PRS_EINVAL, "dt = %g s must be finite and >= 0 (0 = 1 ms)", dt);
    return -1;
  }
  if (dt == 0) dt = 1e-3;
  if (prs_profile_nsamples(p, dt, o->max_samples, NULL, err)) return -1;
  static agg_t zero_agg[PRS_LIM_NKINDS][4];
  agg_t agg[PRS_LIM_NKINDS][4];
  memcpy(agg, zero_agg, sizeof agg);
  double T = prs_profile_duration(p);
  long N = (long)ceil(T / dt - 1e-9);
  if (N < 1) N = 1;
  prs_state st;
  memset(&st, 0, sizeof st);
  double sh[3][3] = {{0}}; /* s at k-1, k, k+1 */
  int have = 0;
  prs_violation tmp[16];
  int ws = prs_profile_space(p) == PRS_WORKSPACE;
  /* samples k = 0..N (the last at T), plus one held sample on each side:
   * the machine is at rest before the profile and holds its end after */
  for (long k = -1; k <= N + 1; k++) {
    if (k > 0 && (k & 4095) == 0 && o->cancel && o->cancel(o->cancel_ud)) {
      prs_fail(err, PRS_EINTR, "interrupted at t = %.6g s of %.6g s", (double)k * dt, T);
      return -1;
    }
    double t = k < 0 ? 0 : (k >= N ? T : (double)k * dt);
    double q[3], s[3];
    prs_error e;
    sink sk = {tmp, 16, 0};
    if (prs_profile_eval(p, t, q, &e)) {
      prs_violation v = {PRS_LIM_PROFILE, 0, t, NAN, t, NAN, ""};
      snprintf(v.msg, sizeof v.msg, "%.*s", (int)sizeof v.msg - 1, e.msg);
      merge(agg, &v, t);
      break;
    }
    if (ws) {
      if (ik_or_report(m, q[0], q[1], q[2], s, &sk)) {
        merge(agg, &tmp[0], t);
        have = 0;
        continue;
      }
    } else {
      memcpy(s, q, sizeof s);
    }
    if (k >= 0 && k <= N) {
      check_joint(m, l, s, &st, &sk);
      for (int j = 0; j < sk.n && j < 16; j++) merge(agg, &tmp[j], t);
    }
    memcpy(sh[0], sh[1], sizeof sh[0]);
    memcpy(sh[1], sh[2], sizeof sh[1]);
    memcpy(sh[2], s, sizeof s);
    have++;
    if (have >= 3) {
      double tc = (double)(k - 1 < 0 ? 0 : (k - 1 > N ? N : k - 1)) * dt;
      if (tc > T) tc = T;
      for (int i = 0; i < 3; i++) {
        double v = (sh[2][i] - sh[0][i]) / (2 * dt), a = (sh[2][i] - 2 * sh[1][i] + sh[0][i]) / (dt * dt);
        if (fabs(v) > l->v_max) {
          prs_violation x = {PRS_LIM_VELOCITY, i + 1, tc, v, tc, l->v_max, ""};
          merge(agg, &x, tc);
        }
        if (fabs(a) > l->a_max) {
          prs_violation x = {PRS_LIM_ACCEL, i + 1, tc, a, tc, l->a_max, ""};
          merge(agg, &x, tc);
        }
      }
    }
  }
  /* write out, with the time in every message */
  sink k = {out, max, 0};
  for (int kind = 0; kind < PRS_LIM_NKINDS; kind++)
    for (int ax = 0; ax < 4; ax++) {
      agg_t *a = &agg[kind][ax];
      if (!a->seen) continue;
      prs_violation v = a->v;
      char buf[160];
      const char *what = buf;
      if (kind == PRS_LIM_VELOCITY)
        snprintf(buf, sizeof buf, "actuator %d speed %.4g mm/s above %.4g mm/s", ax, fabs(v.value) * 1e3, v.limit * 1e3);
      else if (kind == PRS_LIM_ACCEL)
        snprintf(buf, sizeof buf, "actuator %d acceleration %.4g m/s^2 above %.4g m/s^2 (a velocity step shows as v/dt)",
                 ax, fabs(v.value), v.limit);
      else
        what = v.msg;
      add(&k, (prs_limit_kind)kind, ax, v.t, v.value, v.limit, "t = %.4f s: %s%s", v.t, what, "");
      if (k.n <= max && isfinite(v.value) && v.t_worst != v.t) {
        prs_violation *o = &out[k.n - 1];
        size_t len = strlen(o->msg);
        double sc = 1;
        const char *u = "";
        if (kind == PRS_LIM_STROKE) sc = 1e3, u = " mm";
        else if (kind == PRS_LIM_REVOLUTE || kind == PRS_LIM_SPH_BEND || kind == PRS_LIM_SPH_TORSION) sc = 1 / DEG, u = " deg";
        else if (kind == PRS_LIM_VELOCITY) sc = 1e3, u = " mm/s";
        else if (kind == PRS_LIM_ACCEL) u = " m/s^2";
        snprintf(o->msg + len, sizeof o->msg - len, " (worst %.4g%s at t = %.4f s)", fabs(v.value) * sc, u, v.t_worst);
      }
      if (k.n <= max) out[k.n - 1].t_worst = v.t_worst;
    }
  return k.n;
}
