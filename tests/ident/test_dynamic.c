/* test_dynamic.c — identification against truths it is not given.
 *
 * The "measurements" are made by an independent path: the torques are the
 * core's prs_inverse_dynamics of a model built with a PERTURBED parameter
 * vector (not the regressor), plus the rigid actuator written from (60)
 * here, plus Gaussian noise of known sigma, along the optimised excitation;
 * the motor angles are i_R s sampled from the excitation's series. The
 * identification sees only the log's arrays. */
#include "../check.h"
#include "prs_ident.h"

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <stdlib.h>
#include <string.h>

#define PI_ 3.14159265358979323846

static prs_model M0;
static prs_ident_cfg CFG;
static prs_ident_base B;
static double NOM[PRS_IDENT_NP];
static prs_ident_excite_opts EO;
static prs_ident_excite_result ER, ER2;

static double urand(gsl_rng *r, double lo, double hi) { return lo + (hi - lo) * gsl_rng_uniform(r); }

static void random_pi(gsl_rng *r, double pi[PRS_IDENT_NP]) {
  for (int j = 0; j < PRS_IDENT_NP; j++) pi[j] = NOM[j] * urand(r, 0.6, 1.4);
  for (int i = 0; i < 3; i++) {
    pi[PRS_PI_FC + 4 * i] = urand(r, 0.002, 0.02);
    pi[PRS_PI_TAU0 + 4 * i] = urand(r, -0.01, 0.01);
  }
}

typedef struct {
  size_t n;
  double *t, *th[3], *tau[3], *buf;
} series;

/* n samples at dt of the excitation er with the truth pi, noise sigma */
static void make_log(const prs_ident_excite_result *er, const double pi[PRS_IDENT_NP], double sigma, gsl_rng *r,
                     size_t n, double dt, series *S) {
  prs_error e;
  prs_params p = M0.p;
  prs_ident_params_apply(pi, &p);
  prs_model m;
  CHECK(prs_model_init(&m, &p, &e) == PRS_OK, "%s", e.msg);
  S->n = n;
  S->buf = malloc(7 * n * sizeof(double));
  S->t = S->buf;
  for (int i = 0; i < 3; i++) S->th[i] = S->buf + (1 + i) * n, S->tau[i] = S->buf + (4 + i) * n;
  prs_state st;
  memset(&st, 0, sizeof st);
  double w0 = 2 * PI_ * EO.f0;
  for (size_t k = 0; k < n; k++) {
    double t = k * dt, s[3], sd[3], sdd[3];
    for (int i = 0; i < 3; i++) {
      s[i] = M0.g.s_rest[i], sd[i] = sdd[i] = 0;
      for (int h = 1; h <= EO.harmonics; h++) {
        double a = er->a[i][h - 1], b = er->b[i][h - 1], w = h * w0;
        s[i] += a * sin(w * t) + b * cos(w * t);
        sd[i] += w * (a * cos(w * t) - b * sin(w * t));
        sdd[i] -= w * w * (a * sin(w * t) + b * cos(w * t));
      }
    }
    CHECK(prs_state_update(&m, &st, s, sd, NULL, &e) == PRS_OK, "%s", e.msg);
    double F[3];
    prs_inverse_dynamics(&m, &st, sdd, NULL, F, NULL);
    S->t[k] = t;
    for (int i = 0; i < 3; i++) {
      const double *a = pi + PRS_IDENT_NM + 4 * i;
      double iR = CFG.iR[i], w = iR * sd[i];
      S->th[i][k] = iR * s[i];
      S->tau[i][k] = F[i] / iR + a[0] * iR * sdd[i] + a[1] * w + a[2] * tanh(w / CFG.w_coulomb) + a[3] +
                     (sigma > 0 ? gsl_ran_gaussian(r, sigma) : 0);
    }
  }
}

static prs_ident_data data_of(const series *S) {
  prs_ident_data d = {.n = S->n, .t = S->t};
  for (int i = 0; i < 3; i++) d.th[i] = S->th[i], d.tau[i] = S->tau[i];
  return d;
}

static void setup(void) {
  prs_error e;
  prs_params p;
  prs_params_default(&p);
  CHECK(prs_model_init(&M0, &p, &e) == PRS_OK, "%s", e.msg);
  prs_ident_cfg_default(&CFG, NULL);
  prs_ident_params_of(&M0, NULL, NOM);
  CHECK(prs_ident_base_compute(&M0, &CFG, NULL, 200, 1, 0, &B, &e) == PRS_OK, "%s", e.msg);
  prs_ident_excite_opts_default(&EO);
  EO.maxeval = 150;
  prs_profile *prof = prs_ident_excitation(&M0, &CFG, &B, NOM, &EO, &ER, &e);
  CHECK(prof != NULL, "%s", e.msg);
  fprintf(stderr, "  excitation: cond %.4g -> %.4g in %d evaluations, peak torque %.3g N m\n", ER.cond0, ER.cond,
          ER.nevals, ER.tau_peak);
  CHECK(ER.cond < ER.cond0, "the optimiser did not improve the condition number: %g -> %g", ER.cond0, ER.cond);
  CHECK(ER.nviol == 0, "violations %d", ER.nviol);
  prs_profile_free(prof);
  prs_ident_excite_opts o2 = EO;
  o2.seed = 2;
  prof = prs_ident_excitation(&M0, &CFG, &B, NOM, &o2, &ER2, &e);
  CHECK(prof != NULL, "%s", e.msg);
  prs_profile_free(prof);
}

/* >= 20 seeded draws: normalised errors of the base parameters */
static void test_statistics(void) {
  enum { DRAWS = 24 };
  gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(r, 2024);
  double sigma = 2e-3, sum = 0, sum2 = 0;
  int N = 0, within = 0, nphys = 0;
  prs_ident_opts o;
  prs_ident_opts_default(&o);
  o.period = 1 / EO.f0;
  for (int draw = 0; draw < DRAWS; draw++) {
    double pi[PRS_IDENT_NP], pib[PRS_IDENT_NP];
    random_pi(r, pi);
    prs_ident_base_params(&B, pi, pib);
    series S;
    make_log(&ER, pi, sigma, r, 10000, 1e-3, &S);
    prs_ident_data d = data_of(&S);
    prs_ident_result res;
    prs_error e;
    CHECK(prs_ident_dynamic(&M0, &CFG, &B, &d, &o, &res, &e) == PRS_OK, "draw %d: %s", draw, e.msg);
    if (draw == 0)
      fprintf(stderr, "  %d periods, %d harmonics kept, %zu rows, cond %.4g, sigma_raw %.3g %.3g %.3g\n", res.periods,
              res.harmonics, res.rows, res.cond, res.sigma_raw[0], res.sigma_raw[1], res.sigma_raw[2]);
    CHECK(res.harmonics == EO.harmonics, "harmonics found %d, excitation %d", res.harmonics, EO.harmonics);
    for (int i = 0; i < 3; i++) CHECK(fabs(res.sigma_raw[i] / sigma - 1) < 0.1, "axis %d sigma %g vs %g", i + 1, res.sigma_raw[i], sigma);
    for (int j = 0; j < B.nb; j++) {
      double z = (res.pib[j] - pib[j]) / res.sd[j];
      sum += z, sum2 += z * z, N++;
      within += fabs(z) < 3;
      if (res.physical[j]) nphys++;
    }
    free(S.buf);
  }
  double mean = sum / N, rms = sqrt(sum2 / N);
  fprintf(stderr, "  %d draws, %d normalised errors: mean %.4f (bound %.4f), rms %.4f; %d within 3 sigma\n", DRAWS, N,
          mean, 3 / sqrt(N), rms, within);
  CHECK(fabs(mean) < 3 / sqrt((double)N), "mean of the normalised errors %g", mean);
  CHECK(rms > 0.8 && rms < 1.25, "rms of the normalised errors %g", rms);
  CHECK(within > 0.98 * N, "%d of %d within 3 sigma", within, N);
  gsl_rng_free(r);
}

/* validation on a second trajectory: the identified model predicts the
 * torque >= 95 %, the nominal one does not */
static void test_validation_fit(void) {
  gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(r, 5);
  double pi[PRS_IDENT_NP], pib_nom[PRS_IDENT_NP];
  random_pi(r, pi);
  pi[PRS_PI_MPLAT] = NOM[PRS_PI_MPLAT] * 1.4; /* a clearly different machine */
  pi[PRS_PI_KR] = NOM[PRS_PI_KR] * 0.6;
  prs_ident_base_params(&B, NOM, pib_nom);
  series S, V;
  make_log(&ER, pi, 2e-3, r, 10000, 1e-3, &S);
  make_log(&ER2, pi, 2e-3, r, 6000, 1e-3, &V);
  prs_ident_data d = data_of(&S), dv = data_of(&V);
  prs_ident_opts o;
  prs_ident_opts_default(&o);
  o.period = 1 / EO.f0;
  prs_ident_result res;
  prs_error e;
  CHECK(prs_ident_dynamic(&M0, &CFG, &B, &d, &o, &res, &e) == PRS_OK, "%s", e.msg);
  size_t rows;
  double *pred[3], *used[3], *nom[3];
  for (int i = 0; i < 3; i++) pred[i] = malloc(V.n * 8), used[i] = malloc(V.n * 8), nom[i] = malloc(V.n * 8);
  CHECK(prs_ident_predict(&M0, &CFG, &B, res.pib, &dv, &o, pred, used, &rows, &e) == PRS_OK, "%s", e.msg);
  CHECK(prs_ident_predict(&M0, &CFG, &B, pib_nom, &dv, &o, nom, used, &rows, &e) == PRS_OK, "%s", e.msg);
  for (int i = 0; i < 3; i++) {
    prs_fit fi, fn;
    prs_fit_score(used[i], pred[i], rows, &fi);
    prs_fit_score(used[i], nom[i], rows, &fn);
    fprintf(stderr, "  validation axis %d: nominal %.1f %%, identified %.1f %%\n", i + 1, fn.fit, fi.fit);
    CHECK(fi.fit >= 95, "identified fit %g %%", fi.fit);
    CHECK(fn.fit < fi.fit - 5, "nominal fit %g %% not lower than identified %g %%", fn.fit, fi.fit);
    free(pred[i]), free(used[i]), free(nom[i]);
  }
  /* the non-periodic path (Gaussian zero-phase filter) on the same log agrees */
  prs_ident_opts og;
  prs_ident_opts_default(&og);
  og.fcut = 20;
  prs_ident_result rg;
  CHECK(prs_ident_dynamic(&M0, &CFG, &B, &d, &og, &rg, &e) == PRS_OK, "%s", e.msg);
  int agree = 0;
  for (int j = 0; j < B.nb; j++) agree += fabs(rg.pib[j] - res.pib[j]) < 4 * hypot(rg.sd[j], res.sd[j]) + 1e-3 * fabs(res.pib[j]);
  fprintf(stderr, "  gaussian path: %d of %d base parameters agree with the periodic one; fit %.1f %.1f %.1f %%\n", agree,
          B.nb, rg.fit[0], rg.fit[1], rg.fit[2]);
  CHECK(agree >= B.nb - 1, "only %d of %d agree", agree, B.nb);
  free(S.buf), free(V.buf);
  gsl_rng_free(r);
}

static prs_log *small_log(int drop_col, size_t n, int nan_row, int back_row) {
  prs_log *L = prs_log_new();
  const char *names[] = {"t", "motor_1", "motor_2", "motor_3", "torque_1", "torque_2", "torque_3"};
  for (int c = 0; c < 7; c++)
    if (c != drop_col) prs_log_add_column(L, names[c], "");
  for (size_t k = 0; k < n; k++) {
    double row[7], *o = row;
    for (int c = 0; c < 7; c++) {
      if (c == drop_col) continue;
      double v = c == 0 ? k * 1e-3 : sin(k * 0.01 + c);
      if ((int)k == nan_row && c == 5) v = NAN;
      if ((int)k == back_row && c == 0) v = (k - 2) * 1e-3;
      *o++ = v;
    }
    prs_log_append(L, row);
  }
  return L;
}

static void test_input_errors(void) {
  prs_ident_data d;
  prs_error e;
  prs_log *L = small_log(2, 100, -1, -1);
  CHECK(prs_ident_data_from_log(L, 0, &d, &e) == PRS_EINVAL && strstr(e.msg, "motor_2"), "%s", e.msg);
  prs_log_free(L);
  L = small_log(-1, 100, 37, -1);
  CHECK(prs_ident_data_from_log(L, 0, &d, &e) == PRS_EINVAL && strstr(e.msg, "torque_2") && strstr(e.msg, "row 38"), "%s",
        e.msg);
  prs_log_free(L);
  L = small_log(-1, 10, -1, -1);
  CHECK(prs_ident_data_from_log(L, 0, &d, &e) == PRS_EINVAL && strstr(e.msg, "10 rows"), "%s", e.msg);
  prs_log_free(L);
  L = small_log(-1, 100, -1, 50);
  CHECK(prs_ident_data_from_log(L, 0, &d, &e) == PRS_EINVAL && strstr(e.msg, "row 51"), "%s", e.msg);
  prs_log_free(L);
  /* currents without kT: the message says what to give */
  {
    prs_log *C = prs_log_new();
    const char *names[] = {"t", "motor_1", "motor_2", "motor_3", "current_1", "current_2", "current_3"};
    for (int c = 0; c < 7; c++) prs_log_add_column(C, names[c], "");
    for (int k = 0; k < 50; k++) {
      double row[7] = {k * 1e-3, 0, 0, 0, 0.1, 0.1, 0.1};
      prs_log_append(C, row);
    }
    CHECK(prs_ident_data_from_log(C, 0, &d, &e) == PRS_EINVAL && strstr(e.msg, "kT"), "%s", e.msg);
    CHECK(prs_ident_data_from_log(C, 0.03, &d, &e) == PRS_OK && fabs(d.tau[1][3] - 0.003) < 1e-15, "%s", e.msg);
    prs_ident_data_free(&d);
    prs_log_free(C);
  }
  /* a period that is not a whole number of samples; too short for one period */
  L = small_log(-1, 100, -1, -1);
  CHECK(prs_ident_data_from_log(L, 0, &d, &e) == PRS_OK, "%s", e.msg);
  prs_ident_opts o;
  prs_ident_opts_default(&o);
  prs_ident_result res;
  o.period = 0.0305;
  CHECK(prs_ident_dynamic(&M0, &CFG, &B, &d, &o, &res, &e) == PRS_EINVAL && strstr(e.msg, "whole number"), "%s", e.msg);
  o.period = 1;
  CHECK(prs_ident_dynamic(&M0, &CFG, &B, &d, &o, &res, &e) == PRS_EINVAL && strstr(e.msg, "less than one period"), "%s",
        e.msg);
  prs_log_free(L);
}

/* friction from constant-velocity moves: plateaus of +-1..3 mm/s, truth
 * fc sign(w) + c w + tau0 on top of the core's inverse dynamics */
static void test_friction(void) {
  size_t n = 6000;
  double dt = 1e-3, lv[6] = {1e-3, -1e-3, 2e-3, -2e-3, 3e-3, -3e-3}, fc[3] = {0.01, 0.015, 0.008},
         cv[3] = {2e-4, 1e-4, 3e-4}, t0[3] = {0.002, -0.001, 0};
  double *buf = malloc(7 * n * 8), *t = buf, *th[3], *tau[3];
  for (int i = 0; i < 3; i++) th[i] = buf + (1 + i) * n, tau[i] = buf + (4 + i) * n;
  gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(r, 11);
  double s[3], prev = 0;
  for (int i = 0; i < 3; i++) s[i] = M0.g.s_rest[i];
  prs_state st;
  memset(&st, 0, sizeof st);
  prs_error e;
  for (size_t k = 0; k < n; k++) {
    double tk = k * dt;
    int seg = (int)(tk / 1.0);
    double u = tk - seg, v0 = seg ? lv[seg - 1] : 0, v1 = lv[seg];
    double ramp = u < 0.2 ? 0.5 - 0.5 * cos(PI_ * u / 0.2) : 1, v = v0 + (v1 - v0) * ramp;
    double a = u < 0.2 ? (v1 - v0) * 0.5 * PI_ / 0.2 * sin(PI_ * u / 0.2) : 0;
    double sd[3] = {v, -0.5 * v, 0.8 * v}, sdd[3] = {a, -0.5 * a, 0.8 * a};
    if (k) for (int i = 0; i < 3; i++) s[i] += 0.5 * (sd[i] + (i == 0 ? prev : i == 1 ? -0.5 * prev : 0.8 * prev)) * dt;
    prev = v;
    CHECK(prs_state_update(&M0, &st, s, sd, NULL, &e) == PRS_OK, "%s", e.msg);
    double F[3];
    prs_inverse_dynamics(&M0, &st, sdd, NULL, F, NULL);
    t[k] = tk;
    for (int i = 0; i < 3; i++) {
      double iR = CFG.iR[i], w = iR * sd[i];
      th[i][k] = iR * s[i];
      tau[i][k] = F[i] / iR + NOM[PRS_PI_JA + 4 * i] * iR * sdd[i] + cv[i] * w + (w > 0 ? fc[i] : w < 0 ? -fc[i] : 0) +
                  t0[i] + gsl_ran_gaussian(r, 5e-4);
    }
  }
  prs_ident_data d = {.n = n, .t = t};
  for (int i = 0; i < 3; i++) d.th[i] = th[i], d.tau[i] = tau[i];
  prs_ident_friction_result fr;
  CHECK(prs_ident_friction(&M0, &CFG, &d, 0, 0, &fr, &e) == PRS_OK, "%s", e.msg);
  for (int i = 0; i < 3; i++) {
    fprintf(stderr, "  axis %d: fc %.5g +- %.2g (truth %g), c %.4g +- %.2g (truth %g), %d plateaus\n", i + 1, fr.fc[i],
            fr.sd_fc[i], fc[i], fr.c[i], fr.sd_c[i], cv[i], fr.plateaus[i]);
    CHECK(fabs(fr.fc[i] - fc[i]) < 4 * fr.sd_fc[i] + 0.01 * fc[i], "axis %d fc %g vs %g", i + 1, fr.fc[i], fc[i]);
    CHECK(fabs(fr.c[i] - cv[i]) < 4 * fr.sd_c[i] + 0.01 * cv[i], "axis %d c %g vs %g", i + 1, fr.c[i], cv[i]);
  }
  /* one direction only: refused, naming the axis */
  for (size_t k = 0; k < n; k++) th[0][k] = CFG.iR[0] * (M0.g.s_rest[0] + 1e-3 * k * dt / 6);
  CHECK(prs_ident_friction(&M0, &CFG, &d, 0, 0, &fr, &e) == PRS_EINVAL && strstr(e.msg, "axis 1"), "%s", e.msg);
  gsl_rng_free(r);
  free(buf);
}

int main(void) {
  setup();
  RUN(test_statistics);
  RUN(test_validation_fit);
  RUN(test_input_errors);
  RUN(test_friction);
  return CHECK_DONE();
}
