/* profile.c — motion profiles (see prs_profile.h).
 *
 * One node struct for every kind, because profiles nest (concatenation) and
 * are shared between Lua values and running simulations: reference counts
 * instead of copies, immutability instead of locks. Point-to-point moves
 * share one representation: a scalar path u(t) in [0, 1] made of segments
 * of constant jerk whose start states are integrated exactly when the move
 * is built, so that evaluation is a segment lookup and a cubic.
 *
 * (Over 800 lines only until the CSV reader moves to profile_csv.c.) */
#include "prs_profile.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAXSEG 7

typedef struct {
  double t0, T, j, u0, v0, a0; /* segment start time, length, jerk, start state */
} seg;

struct prs_profile {
  int refs;
  prs_profile_kind kind;
  prs_space space;
  double duration;
  double amp[3], offset[3], phase[3], freq[3];
  /* chirp */
  double f0, f1;
  int logarithmic;
  /* multisine */
  int ncomp;
  prs_sine_comp *comp;
  /* move */
  prs_move_shape shape;
  double q0[3], dq[3];
  int nseg;
  seg segs[MAXSEG];
  /* dwell */
  int hold_prev;
  /* table */
  int n;
  double *tt, *tq;
  /* concat */
  prs_profile **parts;
  double *starts;
  /* func */
  prs_profile_fn fn;
  void *ud;
  void (*free_ud)(void *);
};

static const char *space_name(prs_space s) { return s == PRS_JOINT ? "joint" : "workspace"; }

static prs_profile *node(prs_profile_kind k, prs_space sp, double duration, prs_error *err) {
  if (sp != PRS_WORKSPACE && sp != PRS_JOINT) {
    prs_fail(err, PRS_EINVAL, "unknown space %d", (int)sp);
    return NULL;
  }
  if (!isfinite(duration) || duration < 0) {
    prs_fail(err, PRS_EINVAL, "duration = %g s must be finite and >= 0", duration);
    return NULL;
  }
  prs_profile *p = calloc(1, sizeof *p);
  if (!p) {
    prs_fail(err, PRS_ENOMEM, "out of memory");
    return NULL;
  }
  p->refs = 1;
  p->kind = k;
  p->space = sp;
  p->duration = duration;
  return p;
}

static int finite3(const double *v, const char *what, prs_error *err) {
  for (int i = 0; i < 3; i++)
    if (!isfinite(v[i])) {
      prs_fail(err, PRS_EINVAL, "%s[%d] = %g is not finite", what, i + 1, v[i]);
      return 0;
    }
  return 1;
}

prs_profile *prs_profile_sine(prs_space sp, const double amp[3], const double offset[3], const double phase[3],
                              const double freq[3], double duration, prs_error *err) {
  if (!finite3(amp, "amp", err) || !finite3(offset, "offset", err) || !finite3(phase, "phase", err) ||
      !finite3(freq, "freq", err))
    return NULL;
  for (int i = 0; i < 3; i++)
    if (freq[i] < 0) {
      prs_fail(err, PRS_EINVAL, "freq[%d] = %g Hz must be >= 0", i + 1, freq[i]);
      return NULL;
    }
  prs_profile *p = node(PRS_PROF_SINE, sp, duration, err);
  if (!p) return NULL;
  memcpy(p->amp, amp, sizeof p->amp);
  memcpy(p->offset, offset, sizeof p->offset);
  memcpy(p->phase, phase, sizeof p->phase);
  memcpy(p->freq, freq, sizeof p->freq);
  return p;
}

const prs_param_info prs_sine_comp_table[] = {
    PRS_PARAM(prs_sine_comp, amp, PRS_PT_DOUBLE, 0, 0, "profile units", "amplitude"),
    PRS_PARAM(prs_sine_comp, freq, PRS_PT_DOUBLE, 0, 0, "Hz", "frequency"),
    PRS_PARAM(prs_sine_comp, phase, PRS_PT_DOUBLE, 0, 0, "rad", "phase"),
    {.name = NULL}};

prs_profile *prs_profile_multisine(prs_space sp, const double offset[3], int n, const prs_sine_comp *c,
                                   double duration, prs_error *err) {
  if (!finite3(offset, "offset", err)) return NULL;
  if (n < 1 || !c) {
    prs_fail(err, PRS_EINVAL, "needs at least one component");
    return NULL;
  }
  for (int k = 0; k < n; k++) {
    if (c[k].axis < 0 || c[k].axis > 2) {
      prs_fail(err, PRS_EINVAL, "component %d has axis %d, expected 1..3", k + 1, c[k].axis + 1);
      return NULL;
    }
    if (!isfinite(c[k].amp) || !isfinite(c[k].freq) || !isfinite(c[k].phase) || c[k].freq < 0) {
      prs_fail(err, PRS_EINVAL, "component %d (amp %g, freq %g Hz, phase %g) must be finite, freq >= 0",
               k + 1, c[k].amp, c[k].freq, c[k].phase);
      return NULL;
    }
  }
  prs_profile *p = node(PRS_PROF_MULTISINE, sp, duration, err);
  if (!p) return NULL;
  p->comp = malloc((size_t)n * sizeof *c);
  if (!p->comp) {
    free(p);
    prs_fail(err, PRS_ENOMEM, "out of memory");
    return NULL;
  }
  memcpy(p->comp, c, (size_t)n * sizeof *c);
  p->ncomp = n;
  memcpy(p->offset, offset, sizeof p->offset);
  return p;
}

prs_profile *prs_profile_chirp(prs_space sp, const double amp[3], const double offset[3], double f0, double f1,
                               double duration, int logarithmic, prs_error *err) {
  if (!finite3(amp, "amp", err) || !finite3(offset, "offset", err)) return NULL;
  if (!isfinite(f0) || !isfinite(f1) || f0 < 0 || f1 < 0 || (logarithmic && (f0 <= 0 || f1 <= 0))) {
    prs_fail(err, PRS_EINVAL, "f0 = %g Hz, f1 = %g Hz must be finite and %s", f0, f1,
             logarithmic ? "> 0 (logarithmic)" : ">= 0");
    return NULL;
  }
  if (!(duration > 0)) {
    prs_fail(err, PRS_EINVAL, "duration = %g s must be > 0", duration);
    return NULL;
  }
  prs_profile *p = node(PRS_PROF_CHIRP, sp, duration, err);
  if (!p) return NULL;
  memcpy(p->amp, amp, sizeof p->amp);
  memcpy(p->offset, offset, sizeof p->offset);
  p->f0 = f0;
  p->f1 = f1;
  p->logarithmic = logarithmic && f0 != f1;
  return p;
}

/* Append a constant-jerk segment, integrating the path state exactly. */
static void add_seg(prs_profile *p, double T, double j, double a_override, int set_a) {
  double u = 0, v = 0, a = 0, t0 = 0;
  if (p->nseg) {
    seg *s = &p->segs[p->nseg - 1];
    double t = s->T;
    u = s->u0 + s->v0 * t + s->a0 * t * t / 2 + s->j * t * t * t / 6;
    v = s->v0 + s->a0 * t + s->j * t * t / 2;
    a = s->a0 + s->j * t;
    t0 = s->t0 + s->T;
  }
  if (set_a) a = a_override;
  p->segs[p->nseg++] = (seg){t0, T, j, u, v, a};
}

static double lim_ratio(const double lim[3], const double dq[3]) {
  /* the path-parameter limit: the tightest axis */
  double r = INFINITY;
  if (!lim) return r;
  for (int i = 0; i < 3; i++)
    if (lim[i] > 0 && dq[i] != 0) r = fmin(r, lim[i] / fabs(dq[i]));
  return r;
}

/* Why a shape cannot use limit k (0 vmax, 1 amax, 2 jmax): none given on a
 * moving axis, or one so large against the distance that the ratio
 * overflows. NULL when usable. */
static const char *lim_problem(const double lim[3], const double dq[3], double ratio, char *buf, size_t n) {
  if (isfinite(ratio) && ratio > 0) return NULL;
  for (int i = 0; i < 3; i++)
    if (lim && lim[i] > 0 && dq[i] != 0) {
      snprintf(buf, n, "= %g on axis %d, too large for a distance of %g (the ratio overflows)", lim[i], i + 1,
               fabs(dq[i]));
      return buf;
    }
  return "is not given (0 = no limit) on any moving axis";
}

static prs_profile *move_needs(prs_profile *p, const char *shape, const double *const lims[3], const double ratio[3],
                               int nneed, const double dq[3], double duration, prs_error *err) {
  static const char *const ln[3] = {"vmax", "amax", "jmax"};
  char buf[160];
  for (int k = 0; k < nneed; k++) {
    const char *why = lim_problem(lims[k], dq, ratio[k], buf, sizeof buf);
    if (why) {
      free(p);
      prs_fail(err, PRS_EINVAL, "move (%s) needs %s > 0 on the moving axes: %s %s%s", shape,
               nneed == 2 ? "vmax and amax" : "vmax, amax and jmax", ln[k], why,
               duration > 0 ? " (a duration is used by shape = 'quintic' only)" : "");
      return NULL;
    }
  }
  return p;
}

prs_profile *prs_profile_move(prs_space sp, const double q0[3], const double q1[3], prs_move_shape shape,
                              const double vmax[3], const double amax[3], const double jmax[3], double duration,
                              prs_error *err) {
  if (!finite3(q0, "from", err) || !finite3(q1, "to", err)) return NULL;
  const double *lims[3] = {vmax, amax, jmax};
  static const char *const ln[3] = {"vmax", "amax", "jmax"};
  for (int k = 0; k < 3; k++)
    if (lims[k])
      for (int i = 0; i < 3; i++)
        if (!isfinite(lims[k][i]) || lims[k][i] < 0) {
          prs_fail(err, PRS_EINVAL, "%s[%d] = %g must be finite and >= 0 (0 = no limit)", ln[k], i + 1, lims[k][i]);
          return NULL;
        }
  if (!isfinite(duration) || duration < 0) {
    prs_fail(err, PRS_EINVAL, "duration = %g s must be >= 0", duration);
    return NULL;
  }
  double dq[3] = {q1[0] - q0[0], q1[1] - q0[1], q1[2] - q0[2]};
  double V = lim_ratio(vmax, dq), A = lim_ratio(amax, dq), J = lim_ratio(jmax, dq);
  int still = dq[0] == 0 && dq[1] == 0 && dq[2] == 0;
  prs_profile *p = node(PRS_PROF_MOVE, sp, 0, err);
  if (!p) return NULL;
  p->shape = shape;
  memcpy(p->q0, q0, sizeof p->q0);
  memcpy(p->dq, dq, sizeof p->dq);
  if (still) {
    p->duration = duration;
    add_seg(p, duration, 0, 0, 1);
    return p;
  }
  switch (shape) {
  case PRS_MOVE_TRAPEZOID: {
    const double r[3] = {V, A, J};
    if (!move_needs(p, "trapezoid", lims, r, 2, dq, duration, err)) return NULL;
    double Ta = V / A, Tv;
    if (V * V / A <= 1) Tv = 1 / V - V / A;
    else {
      Ta = sqrt(1 / A);
      Tv = 0;
    }
    add_seg(p, Ta, 0, A, 1);
    add_seg(p, Tv, 0, 0, 1);
    add_seg(p, Ta, 0, -A, 1);
    break;
  }
  case PRS_MOVE_SCURVE: {
    const double r[3] = {V, A, J};
    if (!move_needs(p, "scurve", lims, r, 3, dq, duration, err)) return NULL;
    /* double-S, rest to rest, unit distance (Biagiotti & Melchiorri 3.4) */
    double Tj, Ta, Tv;
    if (V * J >= A * A) {
      Tj = A / J;
      Ta = Tj + V / A;
    } else {
      Tj = sqrt(V / J);
      Ta = 2 * Tj;
    }
    Tv = 1 / V - Ta;
    if (Tv < 0) {
      Tv = 0;
      Tj = A / J;
      double D = A * A * A * A / (J * J) + 4 * A;
      Ta = (A * A / J + sqrt(D)) / (2 * A);
      if (Ta < 2 * Tj) {
        Tj = cbrt(1 / (2 * J));
        Ta = 2 * Tj;
      }
    }
    add_seg(p, Tj, J, 0, 1);
    add_seg(p, Ta - 2 * Tj, 0, 0, 0);
    add_seg(p, Tj, -J, 0, 0);
    add_seg(p, Tv, 0, 0, 1);
    add_seg(p, Tj, -J, 0, 1);
    add_seg(p, Ta - 2 * Tj, 0, 0, 0);
    add_seg(p, Tj, J, 0, 0);
    break;
  }
  case PRS_MOVE_QUINTIC: {
    double T = duration;
    if (!(T > 0)) {
      T = 0;
      if (isfinite(V)) T = fmax(T, 15.0 / (8 * V));
      if (isfinite(A)) T = fmax(T, sqrt(10 / (sqrt(3.0) * A)));
      if (isfinite(J)) T = fmax(T, cbrt(60 / J));
      if (!(T > 0)) {
        free(p);
        prs_fail(err, PRS_EINVAL, "move (quintic): duration = %g s and no vmax, amax or jmax on the moving axes: give "
                 "a duration > 0 or limits", duration);
        return NULL;
      }
    }
    if (!(T <= PRS_PROFILE_MAX_DURATION)) {
      free(p);
      prs_fail(err, PRS_EINVAL, "move (quintic): the limits give a duration of %g s (at most %g s): a limit is too "
               "small", T, PRS_PROFILE_MAX_DURATION);
      return NULL;
    }
    p->duration = T;
    return p;
  }
  default:
    free(p);
    prs_fail(err, PRS_EINVAL, "unknown shape %d", (int)shape);
    return NULL;
  }
  seg *s = &p->segs[p->nseg - 1];
  p->duration = s->t0 + s->T;
  /* tiny limits (jmax = 1e-300) overflow the segment times: refuse, never
   * return a profile that evaluates to NaN */
  int ok = p->duration <= PRS_PROFILE_MAX_DURATION;
  for (int k = 0; k < p->nseg && ok; k++) {
    const seg *g = &p->segs[k];
    ok = isfinite(g->T) && g->T >= 0 && isfinite(g->u0) && isfinite(g->v0) && isfinite(g->a0) && isfinite(g->j);
  }
  if (!ok) {
    double d = p->duration;
    free(p);
    prs_fail(err, PRS_EINVAL, "move (%s): vmax = %g, amax = %g, jmax = %g (per unit of distance) give a duration of "
             "%g s (at most %g s): a limit is too small", shape == PRS_MOVE_SCURVE ? "scurve" : "trapezoid", V, A,
             J, d, PRS_PROFILE_MAX_DURATION);
    return NULL;
  }
  return p;
}

prs_profile *prs_profile_dwell(prs_space sp, const double q[3], double duration, prs_error *err) {
  if (q && !finite3(q, "at", err)) return NULL;
  prs_profile *p = node(PRS_PROF_DWELL, sp, duration, err);
  if (!p) return NULL;
  if (q) memcpy(p->offset, q, sizeof p->offset);
  else p->hold_prev = 1;
  return p;
}

prs_profile *prs_profile_table(prs_space sp, int n, const double *t, const double *q, prs_error *err) {
  if (n < 1) {
    prs_fail(err, PRS_EINVAL, "needs at least one row");
    return NULL;
  }
  for (int k = 0; k < n; k++) {
    if (!isfinite(t[k])) {
      prs_fail(err, PRS_EINVAL, "row %d: t = %g is not finite", k + 1, t[k]);
      return NULL;
    }
    if (k && !(t[k] > t[k - 1])) {
      prs_fail(err, PRS_EINVAL, "row %d: t = %g s does not increase (previous %g s)", k + 1, t[k], t[k - 1]);
      return NULL;
    }
    for (int i = 0; i < 3; i++)
      if (!isfinite(q[3 * k + i])) {
        prs_fail(err, PRS_EINVAL, "row %d, axis %d: %g is not finite", k + 1, i + 1, q[3 * k + i]);
        return NULL;
      }
  }
  if (t[0] != 0) {
    prs_fail(err, PRS_EINVAL, "the first time must be 0, got %g s", t[0]);
    return NULL;
  }
  prs_profile *p = node(PRS_PROF_TABLE, sp, t[n - 1], err);
  if (!p) return NULL;
  p->tt = malloc((size_t)n * sizeof(double));
  p->tq = malloc((size_t)n * 3 * sizeof(double));
  if (!p->tt || !p->tq) {
    free(p->tt);
    free(p->tq);
    free(p);
    prs_fail(err, PRS_ENOMEM, "out of memory");
    return NULL;
  }
  memcpy(p->tt, t, (size_t)n * sizeof(double));
  memcpy(p->tq, q, (size_t)n * 3 * sizeof(double));
  p->n = n;
  return p;
}

/* ---- concat, func ---------------------------------------------------- */

static prs_status eval(const prs_profile *p, double t, double q[3], prs_error *err);

/* open = 1 (prs_profile_join): leading dwells without a position stay
 * unresolved, waiting for a part before them; the joins after them are
 * checked once that part comes. */
static prs_profile *concat(int n, prs_profile *const *parts, int open, prs_error *err) {
  if (n < 1) {
    prs_fail(err, PRS_EINVAL, "needs at least one part");
    return NULL;
  }
  for (int k = 0; k < n; k++)
    if (!parts[k] || parts[k]->space != parts[0]->space) {
      prs_fail(err, PRS_EINVAL, "part %d is %s but part 1 is %s", k + 1,
               parts[k] ? space_name(parts[k]->space) : "missing", space_name(parts[0]->space));
      return NULL;
    }
  if (!open && parts[0]->kind == PRS_PROF_DWELL && parts[0]->hold_prev) {
    prs_fail(err, PRS_EINVAL, "part 1 is a dwell without a position (nothing before it to hold)");
    return NULL;
  }
  prs_profile *p = node(PRS_PROF_CONCAT, parts[0]->space, 0, err);
  if (!p) return NULL;
  p->parts = calloc((size_t)n, sizeof *p->parts);
  p->starts = calloc((size_t)n, sizeof *p->starts);
  if (!p->parts || !p->starts) {
    free(p->parts);
    free(p->starts);
    free(p);
    prs_fail(err, PRS_ENOMEM, "out of memory");
    return NULL;
  }
  p->n = n;
  double t = 0, prev_end[3];
  int known = 0; /* prev_end holds the end of the previous part */
  for (int k = 0; k < n; k++) {
    prs_profile *c = parts[k];
    int hold = c->kind == PRS_PROF_DWELL && c->hold_prev;
    if (hold && known) {
      c = prs_profile_dwell(p->space, prev_end, c->duration, err);
      if (!c) goto fail;
    } else {
      prs_profile_ref(c);
    }
    p->parts[k] = c;
    p->starts[k] = t;
    t += c->duration;
    if (hold && !known) continue; /* open: resolved when joined after a part */
    double q0[3];
    if (eval(c, 0, q0, err)) {
      prs_error_wrap(err, "part %d: ", k + 1);
      goto fail;
    }
    if (known)
      for (int i = 0; i < 3; i++)
        if (fabs(q0[i] - prev_end[i]) > 1e-9 * fmax(1, fabs(prev_end[i]))) {
          if (open) { /* a .. b: Lua groups from the right, so name the parts, not their numbers */
            char da[200], db[200];
            prs_profile_describe(p->parts[k - 1], da, sizeof da);
            prs_profile_describe(c, db, sizeof db);
            prs_fail(err, PRS_EINVAL,
                     "the part ending at axis %d = %.9g (%s) is followed by one starting at %.9g (%s): a jump is an "
                     "infinite velocity (insert a move)",
                     i + 1, prev_end[i], da, q0[i], db);
            goto fail;
          }
          prs_fail(err, PRS_EINVAL,
                   "part %d starts at axis %d = %.9g but part %d ends at %.9g: a jump is an infinite velocity "
                   "(insert a move)",
                   k + 1, i + 1, q0[i], k, prev_end[i]);
          goto fail;
        }
    if (eval(c, c->duration, prev_end, err)) {
      prs_error_wrap(err, "part %d: ", k + 1);
      goto fail;
    }
    known = 1;
  }
  p->duration = t;
  return p;
fail:
  prs_profile_free(p);
  return NULL;
}

prs_profile *prs_profile_concat(int n, prs_profile *const *parts, prs_error *err) { return concat(n, parts, 0, err); }

/* the leaves of a concatenation, in order */
static int count_leaves(const prs_profile *p) {
  if (p->kind != PRS_PROF_CONCAT) return 1;
  int n = 0;
  for (int k = 0; k < p->n; k++) n += count_leaves(p->parts[k]);
  return n;
}
static void leaves(prs_profile *p, prs_profile **out, int *n) {
  if (p->kind != PRS_PROF_CONCAT) {
    out[(*n)++] = p;
    return;
  }
  for (int k = 0; k < p->n; k++) leaves(p->parts[k], out, n);
}

prs_profile *prs_profile_join(prs_profile *a, prs_profile *b, prs_error *err) {
  if (!a || !b) {
    prs_fail(err, PRS_EINVAL, "missing part");
    return NULL;
  }
  int na = count_leaves(a), nb = count_leaves(b), n = 0;
  prs_profile **parts = malloc((size_t)(na + nb) * sizeof *parts);
  if (!parts) {
    prs_fail(err, PRS_ENOMEM, "out of memory");
    return NULL;
  }
  leaves(a, parts, &n);
  leaves(b, parts, &n);
  prs_profile *p = concat(n, parts, 1, err);
  free(parts);
  return p;
}

prs_profile *prs_profile_func(prs_space sp, double duration, prs_profile_fn fn, void *ud, void (*free_ud)(void *),
                              prs_error *err) {
  if (!fn) {
    prs_fail(err, PRS_EINVAL, "function profile: no function");
    return NULL;
  }
  prs_profile *p = node(PRS_PROF_FUNC, sp, duration, err);
  if (!p) {
    if (free_ud) free_ud(ud);
    return NULL;
  }
  p->fn = fn;
  p->ud = ud;
  p->free_ud = free_ud;
  return p;
}

prs_profile *prs_profile_ref(prs_profile *p) {
  if (p) p->refs++;
  return p;
}

void prs_profile_free(prs_profile *p) {
  if (!p || --p->refs > 0) return;
  free(p->comp);
  free(p->tt);
  free(p->tq);
  if (p->parts)
    for (int k = 0; k < p->n; k++) prs_profile_free(p->parts[k]);
  free(p->parts);
  free(p->starts);
  if (p->free_ud) p->free_ud(p->ud);
  free(p);
}

prs_status prs_profile_nsamples(const prs_profile *p, double dt, double max_samples, long *n, prs_error *err) {
  if (!p) return prs_fail(err, PRS_EINVAL, "no profile");
  if (!(dt > 0) || !isfinite(dt)) return prs_fail(err, PRS_EINVAL, "dt (s) must be > 0 and finite, got %g", dt);
  if (max_samples == 0) max_samples = PRS_PROFILE_MAX_SAMPLES;
  if (!(max_samples >= 1) || !(max_samples <= 9e15))
    return prs_fail(err, PRS_EINVAL, "max_samples = %g must be in [1, 9e15]", max_samples);
  double k = floor(p->duration / dt + 1e-9) + 1;
  if (!(k <= max_samples))
    return prs_fail(err, PRS_ELIMIT, "%.6g s at dt = %.6g s is %.4g samples, more than max_samples = %.4g (raise it "
                    "with the option max_samples, or sample less often)", p->duration, dt, k, max_samples);
  if (n) *n = (long)k;
  return PRS_OK;
}

prs_space prs_profile_space(const prs_profile *p) { return p->space; }
prs_profile_kind prs_profile_kind_of(const prs_profile *p) { return p->kind; }
double prs_profile_duration(const prs_profile *p) { return p->duration; }

const char *prs_profile_describe(const prs_profile *p, char *buf, size_t n) {
  static const char *const kinds[] = {"sine", "multisine", "chirp", "move", "dwell", "table", "concat", "function"};
  static const char *const shapes[] = {"trapezoid", "scurve", "quintic"};
  const char *ax[3] = {"pz", "psi", "theta"};
  if (p->space == PRS_JOINT) ax[0] = "s1", ax[1] = "s2", ax[2] = "s3";
  int k = snprintf(buf, n, "%s %s %.6g s", kinds[p->kind], space_name(p->space), p->duration);
  size_t u = k > 0 ? (size_t)k : 0;
  switch (p->kind) {
  case PRS_PROF_SINE:
    for (int i = 0; i < 3 && u < n; i++)
      u += (size_t)snprintf(buf + u, n - u, "; %s = %.6g + %.6g sin(2 pi %.6g t + %.6g)", ax[i], p->offset[i], p->amp[i],
                            p->freq[i], p->phase[i]);
    break;
  case PRS_PROF_CHIRP:
    if (u < n) u += (size_t)snprintf(buf + u, n - u, ", %s %.6g -> %.6g Hz", p->logarithmic ? "log" : "linear", p->f0, p->f1);
    for (int i = 0; i < 3 && u < n; i++)
      u += (size_t)snprintf(buf + u, n - u, "; %s = %.6g + %.6g sin", ax[i], p->offset[i], p->amp[i]);
    break;
  case PRS_PROF_MULTISINE:
    if (u < n) u += (size_t)snprintf(buf + u, n - u, ", %d components", p->ncomp);
    break;
  case PRS_PROF_MOVE:
    if (u < n)
      u += (size_t)snprintf(buf + u, n - u, ", %s from (%.6g, %.6g, %.6g) by (%.6g, %.6g, %.6g)", shapes[p->shape],
                            p->q0[0], p->q0[1], p->q0[2], p->dq[0], p->dq[1], p->dq[2]);
    break;
  case PRS_PROF_DWELL:
    if (u < n) u += (size_t)snprintf(buf + u, n - u, " at (%.6g, %.6g, %.6g)", p->offset[0], p->offset[1], p->offset[2]);
    break;
  case PRS_PROF_TABLE:
    if (u < n) u += (size_t)snprintf(buf + u, n - u, ", %d rows", p->n);
    break;
  case PRS_PROF_CONCAT:
    if (u < n) u += (size_t)snprintf(buf + u, n - u, ", %d parts", p->n);
    break;
  default:
    break;
  }
  (void)u;
  return buf;
}

static double path_u(const prs_profile *p, double t) {
  if (p->shape == PRS_MOVE_QUINTIC) {
    if (!(p->duration > 0)) return 1;
    double x = t / p->duration;
    return x * x * x * (10 - 15 * x + 6 * x * x);
  }
  int lo = 0;
  while (lo + 1 < p->nseg && t >= p->segs[lo + 1].t0) lo++;
  const seg *s = &p->segs[lo];
  double x = fmin(fmax(t - s->t0, 0), s->T);
  double u = s->u0 + s->v0 * x + s->a0 * x * x / 2 + s->j * x * x * x / 6;
  /* the final state is exactly 1 by construction up to rounding */
  return fmin(u, 1.0);
}

static prs_status eval(const prs_profile *p, double t, double q[3], prs_error *err) {
  if (!isfinite(t)) return prs_fail(err, PRS_EINVAL, "t = %g is not finite", t);
  if (t < 0) t = 0;
  if (t > p->duration) t = p->duration;
  switch (p->kind) {
  case PRS_PROF_SINE:
    for (int i = 0; i < 3; i++) q[i] = p->offset[i] + p->amp[i] * sin((2 * M_PI) * p->freq[i] * t + p->phase[i]);
    break;
  case PRS_PROF_MULTISINE:
    memcpy(q, p->offset, 3 * sizeof(double));
    for (int k = 0; k < p->ncomp; k++)
      q[p->comp[k].axis] += p->comp[k].amp * sin((2 * M_PI) * p->comp[k].freq * t + p->comp[k].phase);
    break;
  case PRS_PROF_CHIRP: {
    double T = p->duration, ph;
    if (p->logarithmic) {
      double k = p->f1 / p->f0, lk = log(k);
      ph = (2 * M_PI) * p->f0 * T / lk * (exp(lk * t / T) - 1);
    } else {
      ph = (2 * M_PI) * (p->f0 * t + (p->f1 - p->f0) * t * t / (2 * T));
    }
    double sn = sin(ph);
    for (int i = 0; i < 3; i++) q[i] = p->offset[i] + p->amp[i] * sn;
    break;
  }
  case PRS_PROF_MOVE: {
    double u = path_u(p, t);
    for (int i = 0; i < 3; i++) q[i] = p->q0[i] + u * p->dq[i];
    break;
  }
  case PRS_PROF_DWELL:
    if (p->hold_prev)
      return prs_fail(err, PRS_EINVAL, "a dwell without a position holds the end of the part before it: use it "
                      "inside a concatenation (a .. prs.profile.dwell(T) .. b) or give it 'at'");
    memcpy(q, p->offset, 3 * sizeof(double));
    break;
  case PRS_PROF_TABLE: {
    int lo = 0, hi = p->n - 1;
    if (p->n == 1 || t <= p->tt[0]) {
      memcpy(q, p->tq, 3 * sizeof(double));
      break;
    }
    while (hi - lo > 1) {
      int mid = (lo + hi) / 2;
      if (p->tt[mid] <= t) lo = mid;
      else hi = mid;
    }
    double w = (t - p->tt[lo]) / (p->tt[hi] - p->tt[lo]);
    for (int i = 0; i < 3; i++) q[i] = (1 - w) * p->tq[3 * lo + i] + w * p->tq[3 * hi + i];
    break;
  }
  case PRS_PROF_CONCAT: {
    int lo = 0, hi = p->n - 1;
    while (lo < hi) {
      int mid = (lo + hi + 1) / 2;
      if (p->starts[mid] <= t) lo = mid;
      else hi = mid - 1;
    }
    return eval(p->parts[lo], t - p->starts[lo], q, err);
  }
  case PRS_PROF_FUNC: {
    prs_error fe;
    prs_error_clear(&fe);
    prs_status rc = p->fn(p->ud, t, q, &fe);
    if (rc) {
      if (err) *err = fe;
      if (!fe.msg[0]) prs_fail(err, rc, "failed");
      return prs_error_wrap(err, "profile function at t = %.6g s: ", t);
    }
    break;
  }
  }
  for (int i = 0; i < 3; i++)
    if (!isfinite(q[i]))
      return prs_fail(err, PRS_EINVAL, "profile at t = %.6g s: axis %d = %g is not finite", t, i + 1, q[i]);
  return PRS_OK;
}

prs_status prs_profile_eval(const prs_profile *p, double t, double q[3], prs_error *err) {
  if (!p) return prs_fail(err, PRS_EINVAL, "no profile");
  return eval(p, t, q, err);
}
