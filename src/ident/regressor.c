/* regressor.c — the inverse dynamics (59) and the rigid actuator (60) as a
 * linear function of the dynamic parameters: tau = Y(s, sd, sdd) pi.
 *
 * Why analytic: each term of prs_inverse_dynamics (dynamics.c) is one
 * parameter times a function of the kinematic state, which does not depend
 * on pi. So Y is the same sums as the inverse dynamics with each parameter
 * set to one, read off ONE prs_state_update; 10 calls of the full inverse
 * dynamics would give the same numbers at several times the cost (the
 * test checks Y pi against prs_inverse_dynamics; bench/ident_bench.c times
 * this file). The columns and their equations are listed in prs_ident.h. */
#include "prs_ident.h"

#include <math.h>
#include <string.h>

const char *const prs_ident_param_names[PRS_IDENT_NP] = {
    "Mplat", "Iu",  "Iv",   "Iw",     "Mb",   "IbG", "Mi",   "kr",     "ksf",  "kst", "Ja_1",
    "c_1",   "fc_1", "tau0_1", "Ja_2", "c_2", "fc_2", "tau0_2", "Ja_3", "c_3", "fc_3", "tau0_3"};
const char *const prs_ident_param_units[PRS_IDENT_NP] = {
    "kg",     "kg m^2",    "kg m^2", "kg m^2", "kg",     "kg m^2",    "kg",  "N m/rad", "N m/rad", "N m/rad", "kg m^2",
    "N m s/rad", "N m",    "N m",    "kg m^2", "N m s/rad", "N m", "N m",     "kg m^2",  "N m s/rad", "N m", "N m"};
const int prs_ident_param_sign[PRS_IDENT_NP] = {1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 2, 2, 0, 1, 2, 2, 0, 1, 2, 2, 0};

const prs_param_info prs_ident_cfg_table[] = {
    PRS_PARAM(prs_ident_cfg, w_coulomb, PRS_PT_DOUBLE, 0, 0, "rad/s", "width of the Coulomb law's tanh (> 0)"),
    {.name = NULL}};

void prs_ident_cfg_default(prs_ident_cfg *c, const prs_actuator_params act[3]) {
  prs_actuator_params d;
  prs_actuator_params_default(&d);
  for (int i = 0; i < 3; i++) c->iR[i] = act ? act[i].iR : d.iR;
  c->w_coulomb = 0.5;
}

void prs_ident_params_of(const prs_model *m, const prs_actuator_params act[3], double pi[PRS_IDENT_NP]) {
  const prs_params *p = &m->p;
  const double v[PRS_IDENT_NM] = {p->Mplat, p->Iu, p->Iv, p->Iw, p->Mb, p->IbG, p->Mi, p->kr, p->ksf, p->kst};
  memcpy(pi, v, sizeof v);
  prs_actuator_params d;
  prs_actuator_params_default(&d);
  for (int i = 0; i < 3; i++) {
    const prs_actuator_params *a = act ? &act[i] : &d;
    double *q = pi + PRS_IDENT_NM + PRS_IDENT_NA * i;
    q[0] = a->J1 + a->J2;
    q[1] = a->c1;
    q[2] = 0;
    q[3] = 0;
  }
}

void prs_ident_params_apply(const double pi[PRS_IDENT_NP], prs_params *p) {
  p->Mplat = pi[0], p->Iu = pi[1], p->Iv = pi[2], p->Iw = pi[3], p->Mb = pi[4];
  p->IbG = pi[5], p->Mi = pi[6], p->kr = pi[7], p->ksf = pi[8], p->kst = pi[9];
}

void prs_ident_regressor_m(const prs_model *m, const prs_state *st, const double sdd[3], double Y[3][PRS_IDENT_NM]) {
  const double *sd = st->sd, g = m->p.g, ef = m->elastic_factor;
  memset(Y, 0, 3 * PRS_IDENT_NM * sizeof(double));
  /* accelerations of the platform (linear a_p, angular a_w world) */
  double ap[3], aw[3];
  for (int k = 0; k < 3; k++) {
    ap[k] = aw[k] = 0;
    for (int j = 0; j < 3; j++) {
      ap[k] += st->Jplat[k][j] * sdd[j] + st->dJplat[k][j] * sd[j];
      aw[k] += st->Jplat[3 + k][j] * sdd[j] + st->dJplat[3 + k][j] * sd[j];
    }
  }
  ap[2] += g; /* the platform's gravity rides with Mplat */
  for (int j = 0; j < 3; j++)
    Y[j][PRS_PI_MPLAT] = st->Jplat[0][j] * ap[0] + st->Jplat[1][j] * ap[1] + st->Jplat[2][j] * ap[2];

  /* Euler in UVW: for I = e_k, tb = e_k dwb_k + wb x e_k wb_k; then R tb
   * through J_plat,R^T. The body rows J_R,b = R^T J_R make that a dot. */
  const double(*R)[3] = (const double(*)[3])st->R;
  double dwb[3];
  for (int k = 0; k < 3; k++) dwb[k] = R[0][k] * aw[0] + R[1][k] * aw[1] + R[2][k] * aw[2];
  const double *w = st->wb;
  double JRb[3][3]; /* row k: body axis k of J_plat,R */
  for (int k = 0; k < 3; k++)
    for (int j = 0; j < 3; j++) JRb[k][j] = R[0][k] * st->Jplat[3][j] + R[1][k] * st->Jplat[4][j] + R[2][k] * st->Jplat[5][j];
  /* tb for I = e_0: (dwb0, w2 w0, -w1 w0); e_1: (-w2 w1, dwb1, w0 w1); e_2: (w1 w2, -w0 w2, dwb2) */
  const double tb[3][3] = {{dwb[0], w[2] * w[0], -w[1] * w[0]},
                           {-w[2] * w[1], dwb[1], w[0] * w[1]},
                           {w[1] * w[2], -w[0] * w[2], dwb[2]}};
  for (int k = 0; k < 3; k++)
    for (int j = 0; j < 3; j++) Y[j][PRS_PI_IU + k] = JRb[0][j] * tb[k][0] + JRb[1][j] * tb[k][1] + JRb[2][j] * tb[k][2];

  for (int i = 0; i < 3; i++) {
    double a[4];
    for (int r = 0; r < 4; r++) {
      a[r] = 0;
      for (int j = 0; j < 3; j++) a[r] += st->Jbar[i][r][j] * sdd[j] + st->dJbar[i][r][j] * sd[j];
    }
    a[2] += g; /* the bar's gravity rides with Mb */
    double da = ef * (st->alpha[i] - m->alpha_rest[i]);
    for (int j = 0; j < 3; j++) {
      Y[j][PRS_PI_MB] += st->Jbar[i][0][j] * a[0] + st->Jbar[i][1][j] * a[1] + st->Jbar[i][2][j] * a[2];
      Y[j][PRS_PI_IBG] += st->Jbar[i][3][j] * a[3];
      Y[j][PRS_PI_KR] += st->Jalpha[i][j] * da;
      Y[j][PRS_PI_KSF] += ef * (st->Jbeta[i][0][j] * st->beta[i][0] + st->Jbeta[i][1][j] * st->beta[i][1]);
      Y[j][PRS_PI_KST] += ef * st->Jbeta[i][2][j] * st->beta[i][2];
    }
  }
  for (int j = 0; j < 3; j++) Y[j][PRS_PI_MI] = sdd[j];
}

void prs_ident_regressor(const prs_model *m, const prs_ident_cfg *c, const prs_state *st, const double sdd[3],
                         double Y[3][PRS_IDENT_NP]) {
  double Ym[3][PRS_IDENT_NM];
  prs_ident_regressor_m(m, st, sdd, Ym);
  memset(Y, 0, 3 * PRS_IDENT_NP * sizeof(double));
  for (int i = 0; i < 3; i++) {
    double k = 1.0 / c->iR[i];
    for (int p = 0; p < PRS_IDENT_NM; p++) Y[i][p] = Ym[i][p] * k;
    double w = c->iR[i] * st->sd[i];
    double *a = &Y[i][PRS_IDENT_NM + PRS_IDENT_NA * i];
    a[0] = c->iR[i] * sdd[i];
    a[1] = w;
    a[2] = tanh(w / c->w_coulomb);
    a[3] = 1;
  }
}
