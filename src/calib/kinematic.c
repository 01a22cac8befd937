/* kinematic.c — the kinematic error model and its identification
 * (prs_kcal.h): parameters by name, the measurement model, the residuals
 * and the identification Jacobian, cross-validation.
 *
 * The predicted measurement at a row is the direct kinematics of the
 * candidate geometry (the core's prs_fk, started from the starting
 * geometry's pose at that row: see pose_at) mapped through the instrument
 * and target frames. The
 * Jacobian is not differenced through the Newton solver: the pose p solves
 * the six constraints g(p, theta, s) = 0 (prs_model.h: bar lengths and bar
 * planes), so by the implicit function theorem dp/dtheta = -(dg/dp)^-1
 * dg/dtheta, where both partials are of the closed-form constraints,
 * analytic (block6): one 6x6 factorisation per row, no Newton solve per
 * parameter. The test compares it with central differences of the whole
 * prediction. */
#include "prs_kcal.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DEG (M_PI / 180)

const char *const prs_kcal_cols[PRS_KC_NCOL] = {"px", "py", "pz", "psi", "theta", "phi"};

#define LEGN(n)                                                                                             \
  "A" n ".x", "A" n ".y", "A" n ".z", "s0_" n ".t1", "s0_" n ".t2", "m0_" n ".t1", "m0_" n ".t2", "L" n, "PB" n ".u", \
      "PB" n ".v", "PB" n ".w"
static const char *const names[PRS_KC_NPAR] = {
    LEGN("1"), LEGN("2"), LEGN("3"), "offset1", "offset2", "offset3", "scale1", "scale2", "scale3",
    "world.x", "world.y", "world.z", "world.rx", "world.ry", "world.rz",
    "tool.x", "tool.y", "tool.z", "tool.rx", "tool.ry", "tool.rz"};
#undef LEGN

/* kind of parameter k: 0 length, 1 angle, 2 scale */
static int kind(int k) {
  if (k < PRS_KC_NGEOM) {
    int j = k % 11;
    return j >= 3 && j <= 6 ? 1 : 0;
  }
  if (k < PRS_KC_SCALE) return 0;
  if (k < PRS_KC_WORLD) return 2;
  return (k - PRS_KC_WORLD) % 6 >= 3 ? 1 : 0;
}

const char *prs_kcal_name(int k) { return k >= 0 && k < PRS_KC_NPAR ? names[k] : NULL; }
const char *prs_kcal_unit(int k) {
  static const char *const u[3] = {"m", "rad", "-"};
  return k >= 0 && k < PRS_KC_NPAR ? u[kind(k)] : NULL;
}
double prs_kcal_typical(int k) {
  static const double t[3] = {0.5e-3, 0.5 * DEG, 1e-3};
  return t[kind(k)];
}
int prs_kcal_find(const char *name) {
  for (int k = 0; k < PRS_KC_NPAR; k++)
    if (!strcmp(names[k], name)) return k;
  return -1;
}

/* group membership: prefix of the name before the leg number or the dot */
static int in_group(int k, const char *g) {
  if (!strcmp(g, "geometry")) return k < PRS_KC_NGEOM;
  if (!strcmp(g, "frames")) return k >= PRS_KC_WORLD;
  if (!strcmp(g, "world")) return k >= PRS_KC_WORLD && k < PRS_KC_TOOL;
  if (!strcmp(g, "tool")) return k >= PRS_KC_TOOL;
  if (!strcmp(g, "offset")) return k >= PRS_KC_OFFSET && k < PRS_KC_SCALE;
  if (!strcmp(g, "scale")) return k >= PRS_KC_SCALE && k < PRS_KC_WORLD;
  if (k >= PRS_KC_NGEOM) return 0;
  int j = k % 11;
  if (!strcmp(g, "A")) return j < 3;
  if (!strcmp(g, "s0")) return j == 3 || j == 4;
  if (!strcmp(g, "m0")) return j == 5 || j == 6;
  if (!strcmp(g, "L")) return j == 7;
  if (!strcmp(g, "PB")) return j >= 8;
  return -1;
}

prs_status prs_kcal_select(const char *spec, unsigned char free[PRS_KC_NPAR], prs_error *err) {
  memset(free, 0, PRS_KC_NPAR);
  if (!spec || !*spec) spec = "geometry";
  const char *p = spec;
  while (*p) {
    while (*p == ',' || *p == ' ' || *p == '\t') p++;
    if (!*p) break;
    char w[32];
    size_t n = 0;
    while (p[n] && p[n] != ',' && p[n] != ' ' && p[n] != '\t') n++;
    if (n >= sizeof w)
      return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "parameter name '%.*s...' is too long", 20, p);
    memcpy(w, p, n);
    w[n] = 0;
    p += n;
    int k = prs_kcal_find(w), any = 0;
    if (k >= 0) {
      free[k] = 1;
      continue;
    }
    for (int j = 0; j < PRS_KC_NPAR; j++) {
      int g = in_group(j, w);
      if (g < 0) break;
      if (g) free[j] = 1, any = 1;
    }
    if (!any)
      return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL,
                           "unknown parameter or group '%s' (groups: geometry A s0 m0 L PB offset scale frames world "
                           "tool; names like L1 A2.x s0_3.t1 PB1.u offset1 scale1 world.rz tool.x)",
                           w);
  }
  return PRS_OK;
}

/* ---- the parameterisation ------------------------------------------------ */

static void cross(const double a[3], const double b[3], double o[3]) {
  double x = a[1] * b[2] - a[2] * b[1], y = a[2] * b[0] - a[0] * b[2], z = a[0] * b[1] - a[1] * b[0];
  o[0] = x, o[1] = y, o[2] = z;
}
static double dot(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/* the tangent basis of a nominal (horizontal) direction n: e1 = ez x n, e2 = ez */
static void basis(const double n[3], double e1[3], double e2[3]) {
  static const double ez[3] = {0, 0, 1};
  cross(ez, n, e1);
  double l = sqrt(dot(e1, e1));
  for (int k = 0; k < 3; k++) e1[k] /= l, e2[k] = ez[k];
}

static void dir_of(const double n[3], double t1, double t2, double o[3]) {
  double e1[3], e2[3];
  basis(n, e1, e2);
  for (int k = 0; k < 3; k++) o[k] = n[k] + t1 * e1[k] + t2 * e2[k];
  double l = sqrt(dot(o, o));
  for (int k = 0; k < 3; k++) o[k] /= l;
}

static void angles_of(const double n[3], const double v[3], double *t1, double *t2) {
  double e1[3], e2[3], c = dot(v, n);
  basis(n, e1, e2);
  *t1 = dot(v, e1) / c;
  *t2 = dot(v, e2) / c;
}

/* R = Rx(a) Ry(b) Rz(c): the frames' small rotations */
static void rot_xyz(double a, double b, double c, double R[3][3]) {
  double ca = cos(a), sa = sin(a), cb = cos(b), sb = sin(b), cc = cos(c), sc = sin(c);
  R[0][0] = cb * cc, R[0][1] = -cb * sc, R[0][2] = sb;
  R[1][0] = sa * sb * cc + ca * sc, R[1][1] = -sa * sb * sc + ca * cc, R[1][2] = -sa * cb;
  R[2][0] = -ca * sb * cc + sa * sc, R[2][1] = ca * sb * sc + sa * cc, R[2][2] = ca * cb;
}

void prs_kcal_from_geometry(const prs_params *p, const prs_geometry *g, double th[PRS_KC_NPAR]) {
  prs_geometry nom;
  prs_geometry_nominal(p, &nom);
  memset(th, 0, sizeof(double) * PRS_KC_NPAR);
  for (int i = 0; i < 3; i++) {
    double *t = th + 11 * i;
    for (int k = 0; k < 3; k++) t[k] = g->A[i][k], t[8 + k] = g->PB[i][k];
    angles_of(nom.s0[i], g->s0[i], &t[3], &t[4]);
    angles_of(nom.m0[i], g->m0[i], &t[5], &t[6]);
    t[7] = g->L[i];
    th[PRS_KC_SCALE + i] = 1;
  }
}

void prs_kcal_to_geometry(const prs_params *p, const double th[PRS_KC_NPAR], const prs_geometry *base, int fold,
                          prs_geometry *g) {
  prs_geometry nom;
  prs_geometry_nominal(p, &nom);
  *g = base ? *base : nom;
  for (int i = 0; i < 3; i++) {
    const double *t = th + 11 * i;
    dir_of(nom.s0[i], t[3], t[4], g->s0[i]);
    dir_of(nom.m0[i], t[5], t[6], g->m0[i]);
    for (int k = 0; k < 3; k++) {
      g->A[i][k] = t[k] + (fold ? th[PRS_KC_OFFSET + i] * g->s0[i][k] : 0);
      g->PB[i][k] = t[8 + k];
    }
    g->L[i] = t[7];
  }
}

/* Everything the constraints and the measurement map need, from a vector,
 * with the tangent bases of the directions (for their derivatives). */
typedef struct {
  double A[3][3], s0[3][3], m0[3][3], L[3], PB[3][3], off[3], scl[3];
  double se[3][2][3], su[3]; /* s0_i's basis e1, e2 and |n + t1 e1 + t2 e2| */
  double me[3][2][3], mu[3]; /* m0_i's likewise */
  int frames;                /* any frame parameter non-zero: the measurement map is not the identity */
  double pw[3], Rw[3][3];    /* instrument frame in the base */
  double pt[3], Rt[3][3];    /* target in the platform */
} kgeom;

static void dir_basis(const double n[3], double t1, double t2, double o[3], double e[2][3], double *len) {
  basis(n, e[0], e[1]);
  for (int c = 0; c < 3; c++) o[c] = n[c] + t1 * e[0][c] + t2 * e[1][c];
  *len = sqrt(dot(o, o));
  for (int c = 0; c < 3; c++) o[c] /= *len;
}

static void kgeom_of(const prs_params *p, const double th[PRS_KC_NPAR], kgeom *k) {
  prs_geometry nom;
  prs_geometry_nominal(p, &nom);
  for (int i = 0; i < 3; i++) {
    const double *t = th + 11 * i;
    dir_basis(nom.s0[i], t[3], t[4], k->s0[i], k->se[i], &k->su[i]);
    dir_basis(nom.m0[i], t[5], t[6], k->m0[i], k->me[i], &k->mu[i]);
    for (int c = 0; c < 3; c++) k->A[i][c] = t[c], k->PB[i][c] = t[8 + c];
    k->L[i] = t[7];
    k->off[i] = th[PRS_KC_OFFSET + i], k->scl[i] = th[PRS_KC_SCALE + i];
  }
  const double *w = th + PRS_KC_WORLD, *t = th + PRS_KC_TOOL;
  k->frames = 0;
  for (int j = 0; j < 12; j++) k->frames |= w[j] != 0;
  for (int j = 0; j < 3; j++) k->pw[j] = w[j], k->pt[j] = t[j];
  rot_xyz(w[3], w[4], w[5], k->Rw);
  rot_xyz(t[3], t[4], t[5], k->Rt);
}

static void slider_of(const kgeom *k, const double enc[3], double s[3]) {
  for (int i = 0; i < 3; i++) s[i] = k->off[i] + k->scl[i] * enc[i];
}

/* angles of R = Ry(theta) Rx(psi) Rz(phi) */
static void angles_of_R(const double R[3][3], double *psi, double *theta, double *phi) {
  *psi = asin(fmax(-1, fmin(1, -R[1][2])));
  *theta = atan2(R[0][2], R[2][2]);
  *phi = atan2(R[1][0], R[1][1]);
}

/* the measurement: the target's pose in the instrument frame */
static void measure(const kgeom *k, const double x[6], double y[6]) {
  if (!k->frames) {
    memcpy(y, x, sizeof(double) * 6);
    return;
  }
  double R[3][3], Rm[3][3], RRt[3][3], q[3];
  prs_rotation(x[3], x[4], x[5], R);
  for (int a = 0; a < 3; a++) {
    q[a] = x[a] - k->pw[a];
    for (int b = 0; b < 3; b++) q[a] += R[a][b] * k->pt[b];
  }
  for (int a = 0; a < 3; a++) {
    y[a] = k->Rw[0][a] * q[0] + k->Rw[1][a] * q[1] + k->Rw[2][a] * q[2];
    for (int b = 0; b < 3; b++) RRt[a][b] = R[a][0] * k->Rt[0][b] + R[a][1] * k->Rt[1][b] + R[a][2] * k->Rt[2][b];
  }
  for (int a = 0; a < 3; a++)
    for (int b = 0; b < 3; b++) Rm[a][b] = k->Rw[0][a] * RRt[0][b] + k->Rw[1][a] * RRt[1][b] + k->Rw[2][a] * RRt[2][b];
  angles_of_R((const double(*)[3])Rm, &y[3], &y[4], &y[5]);
}

static double col_diff(int c, double pred, double meas) {
  double d = pred - meas;
  return c >= 3 ? remainder(d, 2 * M_PI) : d;
}

/* ---- the problem over a subset of rows ------------------------------------ */

typedef struct {
  const prs_model *m;
  const prs_kcal_data *d;
  const int *rows; /* data rows used, nrows */
  int nrows, nres;
  int nf;
  const int *idx;           /* free parameter k -> full index */
  double full[PRS_KC_NPAR]; /* the fixed values; free ones overwritten per call */
  const double *sigma;
  const prs_pose *guess;    /* per data row: the Newton start, fixed (see pose_at) */
  prs_model model;          /* workspace */
  int calls;                /* residual evaluations so far */
} kctx;

static void full_of(kctx *c, const double *th) {
  for (int j = 0; j < c->nf; j++) c->full[c->idx[j]] = th[j];
}

static prs_status model_of(const prs_model *m, const double full[PRS_KC_NPAR], prs_model *out, prs_error *err) {
  prs_geometry g;
  prs_kcal_to_geometry(&m->p, full, &m->g, 0, &g);
  g.force_general = 0;
  prs_status rc = prs_model_init_geometry(out, &m->p, &g, err);
  if (rc) prs_error_wrap(err, "candidate geometry: ");
  return rc;
}

/* the pose at data row r: FK of the current model from the row's fixed
 * start (the starting geometry's pose there). Not from the last solution:
 * rejected trial steps and difference quotients would then steer later
 * solves, and a solve that lands on another root of the constraints makes
 * the residual depend on the history instead of on theta (seen: a fit that
 * restarted at a point it had accepted found its cost 10^4 times higher). */
static prs_status pose_at(kctx *c, const kgeom *k, int r, double x[6], prs_error *err) {
  double s[3];
  slider_of(k, c->d->s[r], s);
  prs_pose q;
  prs_status rc = prs_fk(&c->model, s, &c->guess[r], &q, NULL, err);
  if (rc) return prs_error_wrap(err, "row %d: ", r + 1);
  x[0] = q.px, x[1] = q.py, x[2] = q.pz, x[3] = q.psi, x[4] = q.theta, x[5] = q.phi;
  return PRS_OK;
}

/* A trial step of the fit may leave the machines that can be assembled (a
 * bar axis 10 deg off, a row the candidate cannot reach): then every
 * residual is a large penalty, so that the trust region rejects the step
 * and shrinks. Only the starting point's failure is an error. */
#define PENALTY 1e8

static prs_status resid(void *ud, const double *th, double *res, prs_error *err) {
  kctx *c = ud;
  full_of(c, th);
  prs_error e1;
  prs_status rc = model_of(c->m, c->full, &c->model, &e1);
  int first = c->calls++ == 0;
  kgeom k;
  kgeom_of(&c->m->p, c->full, &k);
  int n = 0;
  for (int q = 0; q < c->nrows && !rc; q++) {
    int r = c->rows[q];
    double x[6], y[6];
    if ((rc = pose_at(c, &k, r, x, &e1))) break;
    measure(&k, x, y);
    for (int col = 0; col < PRS_KC_NCOL; col++)
      if (isfinite(c->d->y[r][col])) res[n++] = col_diff(col, y[col], c->d->y[r][col]) / c->sigma[col];
  }
  if (rc && first) {
    if (err) *err = e1;
    return rc;
  }
  if (rc)
    for (int j = 0; j < c->nres; j++) res[j] = PENALTY;
  return PRS_OK;
}

/* d(measurement)/d(free parameters) at one configuration (6 x nf, unscaled),
 * the pose x solving the constraints of k at encoders enc. The partials
 * of the constraints are analytic: with d_i = P + R PB_i - A_i - s_i s_i0,
 * g_i = |d_i| - L_i and g_3+i = d_i . m_i0; a rotation coordinate q moves
 * R PB_i by w_q x (R PB_i) (w_theta = ey, w_psi = Ry ex, w_phi = Ry Rx ez,
 * the axes of R = Ry Rx Rz). The measurement map (the frames) is closed
 * form and cheap: its partials are central differences. */
static prs_status block6(const prs_params *p, const double full_in[PRS_KC_NPAR], const int *idx, int nf,
                         const kgeom *k, const double enc[3], const double x[6], double *D, prs_error *err) {
  double Gp[36], Gt[6 * PRS_KC_NPAR] = {0}, Hp[36] = {0}, Ht[6 * PRS_KC_NPAR] = {0};
  double R[3][3], s[3], d[3][3], nd[3], rpb[3][3];
  prs_rotation(x[3], x[4], x[5], R);
  slider_of(k, enc, s);
  double cps = cos(x[3]), sps = sin(x[3]), cth = cos(x[4]), sth = sin(x[4]);
  const double w[3][3] = {{cth, 0, -sth}, {0, 1, 0}, {sth * cps, -sps, cth * cps}}; /* psi, theta, phi */
  for (int i = 0; i < 3; i++) {
    for (int c = 0; c < 3; c++) rpb[i][c] = R[c][0] * k->PB[i][0] + R[c][1] * k->PB[i][1] + R[c][2] * k->PB[i][2];
    for (int c = 0; c < 3; c++) d[i][c] = x[c] + rpb[i][c] - k->A[i][c] - s[i] * k->s0[i][c];
    nd[i] = sqrt(dot(d[i], d[i]));
    for (int c = 0; c < 3; c++) Gp[i * 6 + c] = d[i][c] / nd[i], Gp[(3 + i) * 6 + c] = k->m0[i][c];
    for (int q = 0; q < 3; q++) {
      double v[3];
      cross(w[q], rpb[i], v);
      Gp[i * 6 + 3 + q] = dot(v, d[i]) / nd[i];
      Gp[(3 + i) * 6 + 3 + q] = dot(v, k->m0[i]);
    }
  }
  int frames = k->frames;
  for (int j = 0; j < nf; j++) frames |= idx[j] >= PRS_KC_WORLD;
  for (int j = 0; j < nf; j++) {
    int f = idx[j], i, kind;
    double dd[3] = {0, 0, 0}, dm[3] = {0, 0, 0}, dl = 0;
    if (f < PRS_KC_NGEOM) i = f / 11, kind = f % 11;
    else if (f < PRS_KC_WORLD) i = (f - PRS_KC_OFFSET) % 3, kind = f < PRS_KC_SCALE ? 11 : 12;
    else continue; /* a frame moves no constraint */
    if (kind < 3) dd[kind] = -1;
    else if (kind < 5) { /* slider direction */
      const double *e = k->se[i][kind - 3];
      double se = dot(k->s0[i], e);
      for (int c = 0; c < 3; c++) dd[c] = -s[i] * (e[c] - k->s0[i][c] * se) / k->su[i];
    } else if (kind < 7) { /* hinge axis */
      const double *e = k->me[i][kind - 5];
      double me = dot(k->m0[i], e);
      for (int c = 0; c < 3; c++) dm[c] = (e[c] - k->m0[i][c] * me) / k->mu[i];
    } else if (kind == 7) dl = -1;
    else if (kind < 11)
      for (int c = 0; c < 3; c++) dd[c] = R[c][kind - 8];
    else
      for (int c = 0; c < 3; c++) dd[c] = -(kind == 11 ? 1 : enc[i]) * k->s0[i][c];
    Gt[i * nf + j] = dot(d[i], dd) / nd[i] + dl;
    Gt[(3 + i) * nf + j] = dot(dd, k->m0[i]) + dot(d[i], dm);
  }
  if (!frames)
    for (int a = 0; a < 6; a++) Hp[a * 6 + a] = 1;
  else {
    double xp[6], yp[6], ym[6], full[PRS_KC_NPAR];
    for (int q = 0; q < 6; q++) {
      double h = q < 3 ? 1e-7 : 1e-6;
      memcpy(xp, x, sizeof xp);
      xp[q] = x[q] + h;
      measure(k, xp, yp);
      xp[q] = x[q] - h;
      measure(k, xp, ym);
      for (int a = 0; a < 6; a++) Hp[a * 6 + q] = col_diff(a, yp[a], ym[a]) / (2 * h);
    }
    memcpy(full, full_in, sizeof full);
    for (int j = 0; j < nf; j++) {
      int f = idx[j];
      if (f < PRS_KC_WORLD) continue; /* the measurement map holds only the frames */
      double h = 1e-4 * prs_kcal_typical(f), v = full[f];
      kgeom kp = *k, km = *k;
      const double *wt = full + (f < PRS_KC_TOOL ? PRS_KC_WORLD : PRS_KC_TOOL);
      double tp[6], tm[6];
      memcpy(tp, wt, sizeof tp), memcpy(tm, wt, sizeof tm);
      tp[(f - PRS_KC_WORLD) % 6] = v + h, tm[(f - PRS_KC_WORLD) % 6] = v - h;
      double *pp = f < PRS_KC_TOOL ? kp.pw : kp.pt, *pm = f < PRS_KC_TOOL ? km.pw : km.pt;
      memcpy(pp, tp, sizeof(double) * 3), memcpy(pm, tm, sizeof(double) * 3);
      rot_xyz(tp[3], tp[4], tp[5], f < PRS_KC_TOOL ? kp.Rw : kp.Rt);
      rot_xyz(tm[3], tm[4], tm[5], f < PRS_KC_TOOL ? km.Rw : km.Rt);
      kp.frames = km.frames = 1;
      measure(&kp, x, yp);
      measure(&km, x, ym);
      for (int a = 0; a < 6; a++) Ht[a * nf + j] = col_diff(a, yp[a], ym[a]) / (2 * h);
    }
  }
  (void)p;
  /* dx/dtheta = -Gp^-1 Gt */
  gsl_matrix_view G = gsl_matrix_view_array(Gp, 6, 6);
  size_t pd[6];
  gsl_permutation perm = {6, pd};
  int sg;
  if (gsl_linalg_LU_decomp(&G.matrix, &perm, &sg) || fabs(gsl_linalg_LU_det(&G.matrix, sg)) < 1e-300)
    return prs_error_set(err, PRS_DOM_SIM, PRS_ESINGULAR,
                         "the constraint Jacobian is singular at pz = %g mm (a singular configuration)", x[2] * 1e3);
  for (int j = 0; j < nf; j++) {
    double b[6];
    for (int a = 0; a < 6; a++) b[a] = -Gt[a * nf + j];
    gsl_vector_view bv = gsl_vector_view_array(b, 6);
    gsl_linalg_LU_svx(&G.matrix, &perm, &bv.vector);
    for (int a = 0; a < 6; a++) {
      double sum = Ht[a * nf + j];
      for (int q = 0; q < 6; q++) sum += Hp[a * 6 + q] * b[q];
      D[a * nf + j] = sum;
    }
  }
  return PRS_OK;
}

static prs_status jac(void *ud, const double *th, double *J, prs_error *err) {
  kctx *c = ud;
  full_of(c, th);
  prs_status rc = model_of(c->m, c->full, &c->model, err);
  if (rc) return rc;
  kgeom k;
  kgeom_of(&c->m->p, c->full, &k);
  gsl_set_error_handler_off();
  double D[6 * PRS_KC_NPAR];
  int n = 0;
  for (int q = 0; q < c->nrows; q++) {
    int r = c->rows[q];
    double x[6];
    if ((rc = pose_at(c, &k, r, x, err))) return rc;
    if ((rc = block6(&c->m->p, c->full, c->idx, c->nf, &k, c->d->s[r], x, D, err))) return prs_error_wrap(err, "row %d: ", r + 1);
    for (int col = 0; col < PRS_KC_NCOL; col++)
      if (isfinite(c->d->y[r][col])) {
        for (int j = 0; j < c->nf; j++) J[(size_t)n * c->nf + j] = D[col * c->nf + j] / c->sigma[col];
        n++;
      }
  }
  return PRS_OK;
}

prs_status prs_kcal_block(const prs_model *m, const double theta[PRS_KC_NPAR], const unsigned char free[PRS_KC_NPAR],
                          const double enc[3], const unsigned char mask[PRS_KC_NCOL], const double sigma[PRS_KC_NCOL],
                          double *J, int *rows, prs_error *err) {
  int idx[PRS_KC_NPAR], nf = 0;
  for (int k = 0; k < PRS_KC_NPAR; k++)
    if (free[k]) idx[nf++] = k;
  prs_model mm;
  prs_status rc = model_of(m, theta, &mm, err);
  if (rc) return rc;
  kgeom k;
  kgeom_of(&m->p, theta, &k);
  double s[3], x[6], D[6 * PRS_KC_NPAR];
  slider_of(&k, enc, s);
  prs_pose q;
  if ((rc = prs_fk(&mm, s, &mm.home, &q, NULL, err))) return rc;
  x[0] = q.px, x[1] = q.py, x[2] = q.pz, x[3] = q.psi, x[4] = q.theta, x[5] = q.phi;
  gsl_set_error_handler_off();
  if ((rc = block6(&m->p, theta, idx, nf, &k, enc, x, D, err))) return rc;
  int n = 0;
  for (int col = 0; col < PRS_KC_NCOL; col++)
    if (!mask || mask[col]) {
      for (int j = 0; j < nf; j++) J[n * nf + j] = D[col * nf + j] * prs_kcal_typical(idx[j]) / sigma[col];
      n++;
    }
  *rows = n;
  return PRS_OK;
}

prs_status prs_kcal_predict(const prs_model *m, const double theta[PRS_KC_NPAR], int n, const double (*enc)[3],
                            double (*y)[PRS_KC_NCOL], prs_error *err) {
  prs_model mm;
  prs_status rc = model_of(m, theta, &mm, err), first = PRS_OK;
  if (rc) return rc;
  kgeom k;
  kgeom_of(&m->p, theta, &k);
  for (int r = 0; r < n; r++) { /* each from home: a function of theta and s alone */
    double s[3], x[6];
    prs_pose q;
    slider_of(&k, enc[r], s);
    prs_error e1;
    rc = prs_fk(&mm, s, &mm.home, &q, NULL, &e1);
    if (rc) {
      for (int c = 0; c < PRS_KC_NCOL; c++) y[r][c] = NAN;
      if (!first) {
        first = rc;
        if (err) *err = e1;
        prs_error_wrap(err, "row %d: ", r + 1);
      }
      continue;
    }
    x[0] = q.px, x[1] = q.py, x[2] = q.pz, x[3] = q.psi, x[4] = q.theta, x[5] = q.phi;
    measure(&k, x, y[r]);
  }
  return first;
}

/* ---- identification -------------------------------------------------------- */

void prs_kcal_opts_default(prs_kcal_opts *o) {
  memset(o, 0, sizeof *o);
  prs_kcal_select(NULL, o->free, NULL);
  for (int c = 0; c < PRS_KC_NCOL; c++) o->sigma[c] = c < 3 ? 1e-6 : 5e-6;
  o->folds = -1;
  prs_lsq_opts_default(&o->lsq);
}

const prs_param_info prs_kcal_settings_table[] = {
    {.name = "folds", .offset = offsetof(prs_kcal_settings, folds), .type = PRS_PT_INT, .lo = -1, .hi = 1000, .doc = "cross-validation folds (-1 auto)"},
    {.name = "max_iter", .offset = offsetof(prs_kcal_settings, max_iter), .type = PRS_PT_INT, .lo = 1, .hi = 100000, .doc = "LM iterations"},
    {.name = "fd_jacobian", .offset = offsetof(prs_kcal_settings, fd_jacobian), .type = PRS_PT_BOOL, .doc = "central differences"},
    {.name = "rank_tol", .offset = offsetof(prs_kcal_settings, rank_tol), .lo = 1e-16, .hi = 0.1, .doc = "relative singular-value threshold"},
    {0}};

void prs_kcal_settings_default(prs_kcal_settings *s) { *s = (prs_kcal_settings){.folds = -1, .max_iter = 200, .fd_jacobian = 0, .rank_tol = 1e-7}; }

void prs_kcal_settings_apply(const prs_kcal_settings *s, prs_kcal_opts *o) {
  o->folds = s->folds, o->lsq.max_iter = s->max_iter, o->lsq.rank_tol = s->rank_tol, o->fd_jacobian = s->fd_jacobian;
}

void prs_kcal_result_free(prs_kcal_result *res) {
  if (res) prs_lsq_result_free(&res->lsq);
}

/* RMS per column of prediction errors (SI) of a full vector over rows */
static prs_status rms_of(const prs_model *m, const double th[PRS_KC_NPAR], const prs_kcal_data *d, const int *rows,
                         int nrows, double sum2[PRS_KC_NCOL], int cnt[PRS_KC_NCOL], prs_error *err) {
  double(*s)[3] = malloc(sizeof(double[3]) * (size_t)nrows), (*y)[PRS_KC_NCOL] = malloc(sizeof(double[6]) * (size_t)nrows);
  if (!s || !y) {
    free(s), free(y);
    return prs_error_set(err, PRS_DOM_SIM, PRS_ENOMEM, "out of memory for %d rows", nrows);
  }
  for (int q = 0; q < nrows; q++) memcpy(s[q], d->s[rows[q]], sizeof s[q]);
  prs_status rc = prs_kcal_predict(m, th, nrows, (const double(*)[3])s, y, err);
  for (int q = 0; q < nrows && !rc; q++)
    for (int c = 0; c < PRS_KC_NCOL; c++)
      if (isfinite(d->y[rows[q]][c])) {
        double e = col_diff(c, y[q][c], d->y[rows[q]][c]);
        sum2[c] += e * e, cnt[c]++;
      }
  free(s), free(y);
  return rc;
}

static prs_status fit(const prs_model *m, const prs_kcal_data *d, const prs_kcal_opts *o, const double th0[PRS_KC_NPAR],
                      const int *idx, int nf, const double *scale, const char *const *nm, const int *rows, int nrows,
                      prs_pose *guess, prs_lsq_result *lr, double out[PRS_KC_NPAR], prs_error *err) {
  kctx *c = malloc(sizeof *c);
  double t0[PRS_KC_NPAR];
  if (!c) return prs_error_set(err, PRS_DOM_SIM, PRS_ENOMEM, "out of memory");
  memset(c, 0, sizeof *c);
  c->m = m, c->d = d, c->rows = rows, c->nrows = nrows, c->nf = nf, c->idx = idx, c->sigma = o->sigma, c->guess = guess;
  memcpy(c->full, th0, sizeof c->full);
  for (int q = 0; q < nrows; q++)
    for (int col = 0; col < PRS_KC_NCOL; col++) c->nres += isfinite(d->y[rows[q]][col]);
  for (int j = 0; j < nf; j++) t0[j] = th0[idx[j]];
  prs_lsq_problem p = {nf, c->nres, resid, o->fd_jacobian ? NULL : jac, c, scale, nm};
  prs_status rc = c->nres ? prs_lsq_solve(&p, t0, &o->lsq, lr, err)
                          : prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "no measured value in %d rows", nrows);
  memcpy(out, th0, sizeof(double) * PRS_KC_NPAR);
  if (!rc)
    for (int j = 0; j < nf; j++) out[idx[j]] = lr->theta[j];
  free(c);
  return rc;
}

prs_status prs_kcal_identify(const prs_model *m, const prs_kcal_data *d, const prs_kcal_opts *o_in, prs_kcal_result *res,
                             prs_error *err) {
  memset(res, 0, sizeof *res);
  prs_kcal_opts od;
  if (!o_in) prs_kcal_opts_default(&od);
  const prs_kcal_opts *o = o_in ? o_in : &od;
  if (d->n < 1) return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "the data set has no rows");
  for (int c = 0; c < PRS_KC_NCOL; c++)
    if (!(o->sigma[c] > 0) || !isfinite(o->sigma[c]))
      return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "sigma of %s = %g must be > 0", prs_kcal_cols[c], o->sigma[c]);
  for (int r = 0; r < d->n; r++)
    for (int i = 0; i < 3; i++)
      if (!isfinite(d->s[r][i]))
        return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "row %d: s_%d = %g is not a finite number", r + 1, i + 1,
                             d->s[r][i]);
  if (o->theta0) memcpy(res->theta0, o->theta0, sizeof res->theta0);
  else prs_kcal_from_geometry(&m->p, &m->g, res->theta0);
  for (int k = 0; k < PRS_KC_NPAR; k++)
    if (o->free[k]) {
      res->idx[res->n_free] = k;
      res->names[res->n_free] = names[k];
      res->scale[res->n_free] = prs_kcal_typical(k);
      res->n_free++;
    }
  if (!res->n_free) return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "no parameter is free");
  int folds = o->folds < 0 ? (d->n >= 10 ? 5 : 0) : o->folds;
  if (folds == 1 || folds > d->n)
    return prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "%d folds for %d rows (0 or 2..rows)", folds, d->n);
  int *rows = malloc(sizeof(int) * (size_t)d->n), *train = malloc(sizeof(int) * (size_t)d->n);
  prs_pose *guess = malloc(sizeof(prs_pose) * (size_t)d->n);
  if (!rows || !train || !guess) {
    free(rows), free(train), free(guess);
    return prs_error_set(err, PRS_DOM_SIM, PRS_ENOMEM, "out of memory for %d rows", d->n);
  }
  res->rows = d->n;
  /* the Newton starts: the starting geometry's pose at each row (from
   * home; its own start is the measured pose where that fails) */
  prs_model m0;
  prs_status rc = model_of(m, res->theta0, &m0, err);
  kgeom k0;
  kgeom_of(&m->p, res->theta0, &k0);
  for (int r = 0; r < d->n && !rc; r++) {
    rows[r] = r;
    double s[3];
    slider_of(&k0, d->s[r], s);
    if (prs_fk(&m0, s, &m0.home, &guess[r], NULL, NULL)) {
      const double *y = d->y[r];
      prs_pose q = m0.home;
      double *f[6] = {&q.px, &q.py, &q.pz, &q.psi, &q.theta, &q.phi};
      for (int c = 0; c < 6; c++)
        if (isfinite(y[c])) *f[c] = y[c];
      guess[r] = q;
    }
  }
  double s2[PRS_KC_NCOL] = {0};
  if (!rc) rc = rms_of(m, res->theta0, d, rows, d->n, s2, res->count, err);
  for (int c = 0; c < PRS_KC_NCOL; c++) res->rms0[c] = res->count[c] ? sqrt(s2[c] / res->count[c]) : NAN;
  if (!rc)
    rc = fit(m, d, o, res->theta0, res->idx, res->n_free, res->scale, res->names, rows, d->n, guess, &res->lsq,
             res->theta, err);
  if (rc) goto out;
  {
    int cnt[PRS_KC_NCOL] = {0};
    memset(s2, 0, sizeof s2);
    if ((rc = rms_of(m, res->theta, d, rows, d->n, s2, cnt, err))) goto out;
    for (int c = 0; c < PRS_KC_NCOL; c++) res->rms[c] = cnt[c] ? sqrt(s2[c] / cnt[c]) : NAN;
  }
  for (int j = 0; j < res->n_free; j++) res->stdv[res->idx[j]] = res->lsq.std[j];
  /* the strongest correlations */
  int nf = res->n_free;
  for (int a = 0; a < nf; a++)
    for (int b = a + 1; b < nf; b++) {
      double sa = res->lsq.std[a], sb = res->lsq.std[b];
      if (!(sa > 0 && sb > 0)) continue;
      double rho = res->lsq.cov[(size_t)a * nf + b] / (sa * sb);
      int pos = res->ncorr;
      while (pos > 0 && fabs(res->corr[pos - 1]) < fabs(rho)) pos--;
      if (pos >= PRS_KC_MAXCORR) continue;
      int last = res->ncorr < PRS_KC_MAXCORR ? res->ncorr : PRS_KC_MAXCORR - 1;
      for (int q = last; q > pos; q--)
        res->corr[q] = res->corr[q - 1], res->corr_a[q] = res->corr_a[q - 1], res->corr_b[q] = res->corr_b[q - 1];
      res->corr[pos] = rho, res->corr_a[pos] = res->idx[a], res->corr_b[pos] = res->idx[b];
      if (res->ncorr < PRS_KC_MAXCORR) res->ncorr++;
    }
  {
    prs_lsq_problem p = {nf, 1, resid, NULL, NULL, res->scale, res->names};
    res->nnull = prs_lsq_describe_null(&p, &res->lsq, res->null_text, sizeof res->null_text);
  }
  prs_kcal_to_geometry(&m->p, res->theta, &m->g, 1, &res->geometry);
  /* cross-validation: fold f holds out rows r with r % folds == f */
  res->folds = folds;
  for (int c = 0; c < PRS_KC_NCOL; c++) res->cv_rms[c] = NAN;
  if (folds) {
    double cs2[PRS_KC_NCOL] = {0};
    int ccnt[PRS_KC_NCOL] = {0};
    for (int f = 0; f < folds && !rc; f++) {
      int nt = 0, nh = 0;
      for (int r = 0; r < d->n; r++)
        if (r % folds != f) train[nt++] = r;
        else rows[nh++] = r;
      prs_lsq_result lr;
      double th[PRS_KC_NPAR];
      rc = fit(m, d, o, res->theta0, res->idx, nf, res->scale, res->names, train, nt, guess, &lr, th, err);
      prs_lsq_result_free(&lr);
      if (!rc) rc = rms_of(m, th, d, rows, nh, cs2, ccnt, err);
      if (rc) prs_error_wrap(err, "cross-validation fold %d of %d: ", f + 1, folds);
    }
    for (int c = 0; c < PRS_KC_NCOL && !rc; c++) res->cv_rms[c] = ccnt[c] ? sqrt(cs2[c] / ccnt[c]) : NAN;
  }
out:
  free(rows), free(train), free(guess);
  return rc;
}
