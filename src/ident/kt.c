/* kt.c — the belt stiffness k_t from a swept sine: the two-inertia
 * resonance of each axis seen from its motor (issue 13 item 5).
 *
 * Why this way. The rig measures only motor torque (or current) and motor
 * angle. Between them sits (60) with the manipulator as the load: the motor
 * inertia J1, the belt k_t (c_t), the transmission and the reflected
 * mechanism J_L = J2 + M/iR^2 held by the flexures k_L = K/iR^2. Its
 * response torque -> motor angle is 1/(J1 s^2) at low frequency (with J1 +
 * J_L), has an anti-resonance at w_a^2 = (k_t + k_L)/J_L followed by a
 * resonance, and above them is 1/(J1 s^2) again. With this machine J_L is a
 * six-hundredth of J1 (Table 1), so the pair is very close together and the
 * dip is shallow (a few tenths of a percent at Table 1's assumed k_t): the
 * closed form k_t = J1 (w_r^2 - w_a^2) from two picked peak frequencies
 * does not work (the damping blurs them into one wiggle). Instead the
 * parameters (J1, J_L, c1, c_t, k_t) are fitted by least squares
 * (prs_lsq: GSL's Levenberg-Marquardt, standard deviations from the
 * covariance scaled by the residual scatter) to the measured frequency
 * response, whose wiggle's position gives (k_t + k_L)/J_L and whose step
 * in apparent inertia across it gives J_L. The model is the exact
 * zero-order-hold discretisation at the log's period (the torque of a
 * simulation step, or of a drive's current-loop cycle, is held), so no
 * aliasing or ZOH correction is approximated; k_L is the model's and
 * fixed.
 *
 * The measured response per axis (GSL's mixed-radix real FFT) is, for a
 * periodic excitation, Y/U of the spectra averaged over whole periods
 * without a window (exact lines, no leakage; noise on the measured torque
 * or current averages out, where it would bias H1 low), otherwise
 * H1 = S_yu / S_uu by Welch (Hann, 50 % overlap). The coherence |S_yu|^2 / (S_uu S_yy) selects the bins and is
 * reported; in closed loop on a coupled machine what spoils the coherence
 * is the other axes and the nonlinearity, not noise, so the bins are
 * weighted equally in relative terms (the residual is log H_model/H), not
 * by a noise model the data do not follow. */
#include "prs_ident.h"
#include "prs_linalg.h"
#include "prs_lsq.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_fft_halfcomplex.h>
#include <gsl/gsl_fft_real.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>


#define X(field, ty, lo, hi, u, d) PRS_PARAM(prs_ident_kt_excite_opts, field, ty, lo, hi, u, d)
const prs_param_info prs_ident_kt_excite_table[] = {
    X(axis, PRS_PT_INT, 0, 3, "", "0: all sliders in phase (pz), 1..3: that slider only"),
    X(f0, PRS_PT_DOUBLE, 0, 0, "Hz", "lowest line"),
    X(f1, PRS_PT_DOUBLE, 0, 0, "Hz", "highest line"),
    X(period, PRS_PT_DOUBLE, 0, 0, "s", "one period of the multisine (lines every 1/period Hz)"),
    X(periods, PRS_PT_INT, -2147483647.0, 2147483647.0, "", "periods"),
    X(amp, PRS_PT_DOUBLE, 0, 0, "m", "rms of the set-point at the slider"),
    {.name = NULL}};
#undef X
#define X(field, ty, lo, hi, u, d) PRS_PARAM(prs_ident_kt_opts, field, ty, lo, hi, u, d)
const prs_param_info prs_ident_kt_opts_table[] = {
    X(axis, PRS_PT_INT, 0, 3, "", "0: all three axes were driven together, 1..3: only that one"),
    X(period, PRS_PT_DOUBLE, 0, 0, "s", "> 0: periodic excitation, segments of whole periods; 0: Welch"),
    X(resolution, PRS_PT_DOUBLE, 0, 0, "Hz", "Welch segment length 1/resolution"),
    X(skip, PRS_PT_DOUBLE, 0, 0, "s", "dropped at the start"),
    X(f_lo, PRS_PT_DOUBLE, 0, 0, "Hz", "lowest frequency fitted"),
    X(f_hi, PRS_PT_DOUBLE, 0, 0, "Hz", "highest frequency fitted (0 = 0.9 x Nyquist)"),
    X(coherence_min, PRS_PT_DOUBLE, 0, 0, "", "bins below are not fitted, in [0, 1)"),
    X(kt0, PRS_PT_DOUBLE, 0, 0, "N m/rad", "start of the fit (0 = scan)"),
    {.name = NULL}};
#undef X

void prs_ident_kt_excite_opts_default(prs_ident_kt_excite_opts *o) {
  o->axis = 0;
  o->f0 = 1;
  o->f1 = 95;
  o->period = 1;
  o->periods = 4;
  o->amp = 20e-6;
}

prs_profile *prs_ident_kt_excitation(const prs_model *m, const prs_ident_kt_excite_opts *o, prs_error *err) {
  if (o->axis < 0 || o->axis > 3) return prs_fail(err, PRS_EINVAL, "axis = %d: 0 (all) or 1..3", o->axis), NULL;
  if (!(o->period > 0) || o->periods < 1 || !(o->amp > 0) || !(o->f0 > 0) || !(o->f1 > o->f0))
    return prs_fail(err, PRS_EINVAL, "period = %g s, periods = %d, amp = %g m, f0 = %g, f1 = %g Hz: need period > 0, "
                    "periods >= 1, amp > 0, 0 < f0 < f1", o->period, o->periods, o->amp, o->f0, o->f1), NULL;
  int k0 = (int)ceil(o->f0 * o->period - 1e-9), k1 = (int)floor(o->f1 * o->period + 1e-9);
  if (k0 < 1) k0 = 1;
  int K = k1 - k0 + 1;
  if (K < 1 || K > 20000)
    return prs_fail(err, PRS_EINVAL, "%d lines between f0 = %g and f1 = %g Hz at 1/period = %g Hz: 1..20000", K, o->f0,
                    o->f1, 1 / o->period), NULL;
  int na = o->axis ? 1 : 3;
  prs_sine_comp *c = malloc((size_t)K * na * sizeof *c);
  if (!c) return prs_fail(err, PRS_ENOMEM, "out of memory for %d lines", K), NULL;
  double a = o->amp * sqrt(2.0 / K);
  for (int k = 0; k < K; k++)
    for (int j = 0; j < na; j++) {
      prs_sine_comp *q = &c[k * na + j];
      q->axis = o->axis ? o->axis - 1 : j;
      q->amp = a;
      q->freq = (k0 + k) / o->period;
      /* Schroeder: a flat spectrum with a low crest factor */
      q->phase = fmod(-M_PI * (double)k * (k + 1) / K, (2 * M_PI));
    }
  prs_profile *p = prs_profile_multisine(PRS_JOINT, m->g.s_rest, K * na, c, o->periods * o->period, err);
  free(c);
  return p;
}

void prs_ident_kt_opts_default(prs_ident_kt_opts *o) {
  memset(o, 0, sizeof *o);
  o->resolution = 1;
  o->f_lo = 5;
  o->coherence_min = 0.9;
}

/* ---- the model: exact ZOH discretisation of the axis at dt ------------ */
enum { NP = 5, P_J1 = 0, P_JL, P_KT, P_CT, P_C1 };
static const char *const pnames[NP] = {"log J1", "log J_L", "log k_t", "log c_t", "log c1"};

typedef struct {
  double dt, iR, kL;
  double wr;                   /* residual weight: 1 / their rms at the start, so the fit runs in ~sigmas */
  int nb;
  const double *w;             /* rad/s per bin */
  const double *hre, *him;     /* measured H */
} fitctx;

static prs_status model_frf(const fitctx *c, const double *th, double *gre, double *gim, prs_error *err) {
  prs_actuator_params p = {.J1 = exp(th[P_J1]), .J2 = exp(th[P_JL]), .c1 = exp(th[P_C1]), .ct = exp(th[P_CT]),
                           .kt = exp(th[P_KT]), .iR = c->iR};
  double A[4][4], B[4][2];
  prs_actuator_ss(&p, 0, A, B);
  A[3][2] -= c->kL / p.J2;
  double Z[25] = {0}, E[25];
  for (int i = 0; i < 4; i++) {
    for (int j = 0; j < 4; j++) Z[i * 5 + j] = A[i][j] * c->dt;
    Z[i * 5 + 4] = B[i][0] * c->dt;
  }
  char msg[128];
  if (prs_la_expm(5, Z, E, msg, sizeof msg)) return prs_fail(err, PRS_ESINGULAR, "the model's discretisation: %s", msg);
  double Mr[16], Mi[16], br[4], bi[4] = {0}, xr[4], xi[4];
  for (int k = 0; k < c->nb; k++) {
    double zr = cos(c->w[k] * c->dt), zi = sin(c->w[k] * c->dt);
    for (int i = 0; i < 4; i++) {
      for (int j = 0; j < 4; j++) Mr[i * 4 + j] = -E[i * 5 + j], Mi[i * 4 + j] = 0;
      Mr[i * 4 + i] += zr;
      Mi[i * 4 + i] = zi;
      br[i] = E[i * 5 + 4];
    }
    if (prs_la_csolve(4, 1, Mr, Mi, br, bi, xr, xi, msg, sizeof msg))
      return prs_fail(err, PRS_ESINGULAR, "the model's response at %g Hz: %s", c->w[k] / (2 * M_PI), msg);
    gre[k] = xr[0], gim[k] = xi[0];
  }
  return PRS_OK;
}

static prs_status residual(void *ctx, const double *th, double *r, prs_error *err) {
  const fitctx *c = ctx;
  double *g = malloc(2 * (size_t)c->nb * sizeof(double));
  if (!g) return prs_fail(err, PRS_ENOMEM, "out of memory for %d bins", c->nb);
  prs_error e2;
  if (model_frf(c, th, g, g + c->nb, &e2)) {
    /* a trial far from the data (a pole on the unit circle): steer away */
    for (int k = 0; k < 2 * c->nb; k++) r[k] = 1e3;
    free(g);
    return PRS_OK;
  }
  (void)err;
  for (int k = 0; k < c->nb; k++) {
    /* log(G / H) */
    double hr = c->hre[k], hi = c->him[k], d = hr * hr + hi * hi;
    double qr = (g[k] * hr + g[c->nb + k] * hi) / d, qi = (g[c->nb + k] * hr - g[k] * hi) / d;
    r[2 * k] = c->wr * 0.5 * log(qr * qr + qi * qi);
    r[2 * k + 1] = c->wr * atan2(qi, qr);
  }
  free(g);
  return PRS_OK;
}

static double cost_of(fitctx *c, const double *th, double *r) {
  prs_error e;
  if (residual(c, th, r, &e)) return INFINITY;
  double s = 0;
  for (int k = 0; k < 2 * c->nb; k++) s += r[k] * r[k];
  return s;
}

/* the undamped frequencies of the fitted axis: anti-resonance and the
 * higher root of J1 J_L l^2 - (J1 (kt + kL) + J_L kt) l + kt kL = 0 */
static void pair(double J1, double JL, double kt, double kL, double *fa, double *fr) {
  *fa = sqrt((kt + kL) / JL) / (2 * M_PI);
  double b = J1 * (kt + kL) + JL * kt, disc = b * b - 4 * J1 * JL * kt * kL;
  *fr = sqrt((b + sqrt(fmax(disc, 0))) / (2 * J1 * JL)) / (2 * M_PI);
}

/* ---- the spectra ----------------------------------------------------- */
typedef struct {
  size_t N;       /* segment length */
  int segs;
  double *suu, *syy, *syr, *syi; /* N/2 + 1 each */
  double *usr, *usi, *ysr, *ysi; /* periodic: the sums of the spectra themselves */
} spectra;

static prs_status welch(const double *u, const double *y, size_t n, size_t N, int periodic, spectra *S,
                        gsl_fft_real_wavetable *wt, gsl_fft_real_workspace *ws, double *buf, prs_error *err) {
  size_t nh = N / 2 + 1, step = periodic ? N : N / 2;
  double *U = buf, *Y = buf + N, *cu = buf + 2 * N, *cy = buf + 4 * N, *win = buf + 6 * N;
  for (size_t j = 0; j < N; j++) win[j] = periodic ? 1 : 0.5 - 0.5 * cos((2 * M_PI) * (double)j / (double)N);
  memset(S->suu, 0, 8 * nh * sizeof(double));
  S->segs = 0;
  /* periodic: the last whole periods (the start holds the transient) */
  size_t start = periodic ? n % N : 0;
  for (size_t s0 = start; s0 + N <= n; s0 += step) {
    double mu = 0, my = 0;
    for (size_t j = 0; j < N; j++) mu += u[s0 + j], my += y[s0 + j];
    mu /= (double)N, my /= (double)N;
    for (size_t j = 0; j < N; j++) U[j] = (u[s0 + j] - mu) * win[j], Y[j] = (y[s0 + j] - my) * win[j];
    if (gsl_fft_real_transform(U, 1, N, wt, ws) || gsl_fft_real_transform(Y, 1, N, wt, ws))
      return prs_fail(err, PRS_ESINGULAR, "the FFT of %zu samples failed", N);
    gsl_fft_halfcomplex_unpack(U, cu, 1, N);
    gsl_fft_halfcomplex_unpack(Y, cy, 1, N);
    for (size_t k = 0; k < nh; k++) {
      double ur = cu[2 * k], ui = cu[2 * k + 1], yr = cy[2 * k], yi = cy[2 * k + 1];
      S->suu[k] += ur * ur + ui * ui;
      S->syy[k] += yr * yr + yi * yi;
      S->syr[k] += yr * ur + yi * ui; /* Y conj(U) */
      S->syi[k] += yi * ur - yr * ui;
      S->usr[k] += ur, S->usi[k] += ui, S->ysr[k] += yr, S->ysi[k] += yi;
    }
    S->segs++;
  }
  return PRS_OK;
}

prs_status prs_ident_kt(const prs_model *m, const prs_actuator_params act_in[3], const prs_ident_data *d,
                        const prs_ident_kt_opts *o, prs_ident_kt_result *r, prs_error *err) {
  memset(r, 0, sizeof *r);
  prs_actuator_params act[3];
  for (int i = 0; i < 3; i++)
    if (act_in) act[i] = act_in[i];
    else prs_actuator_params_default(&act[i]);
  if (o->axis < 0 || o->axis > 3) return prs_fail(err, PRS_EINVAL, "axis = %d: 0 (all driven together) or 1..3", o->axis);
  if (!(o->coherence_min >= 0 && o->coherence_min < 1))
    return prs_fail(err, PRS_EINVAL, "coherence_min = %g must be in [0, 1)", o->coherence_min);
  size_t n0 = d->n;
  if (n0 < 16) return prs_fail(err, PRS_EINVAL, "%zu samples: far too short for a frequency response", n0);
  double dt = (d->t[n0 - 1] - d->t[0]) / (double)(n0 - 1);
  for (size_t k = 1; k < n0; k++)
    if (fabs(d->t[k] - d->t[k - 1] - dt) > 0.01 * dt)
      return prs_fail(err, PRS_EINVAL, "the sampling is not uniform at row %zu (%g s after %g s; mean period %g s)",
                      k + 1, d->t[k] - d->t[k - 1], d->t[k - 1], dt);
  size_t k0 = (size_t)ceil(o->skip / dt - 1e-9);
  if (o->skip < 0 || k0 >= n0) return prs_fail(err, PRS_EINVAL, "skip = %g s is not inside the log's %g s", o->skip, dt * (double)n0);
  size_t n = n0 - k0;
  int periodic = o->period > 0;
  double seglen = periodic ? o->period : 1 / o->resolution;
  if (!(seglen > 0) || !isfinite(seglen))
    return prs_fail(err, PRS_EINVAL, "resolution = %g Hz must be > 0", o->resolution);
  size_t N = (size_t)floor(seglen / dt + 0.5);
  if (periodic && fabs((double)N * dt - o->period) > 0.01 * dt)
    return prs_fail(err, PRS_EINVAL, "period = %g s is not a whole number of samples (%g s)", o->period, dt);
  size_t need = periodic ? 2 * N : 3 * N / 2;
  if (N < 16 || n < need)
    return prs_fail(err, PRS_EINVAL,
                    "%zu samples (%.3g s after skip) for segments of %zu samples (%.3g s): at least %zu (two %s) are "
                    "needed",
                    n, (double)n * dt, N, (double)N * dt, need, periodic ? "whole periods" : "overlapping segments");
  r->df = 1 / ((double)N * dt);
  r->f_nyq = 0.5 / dt;
  double f_hi = o->f_hi > 0 ? fmin(o->f_hi, r->f_nyq) : 0.9 * r->f_nyq;
  double f_lo = fmax(o->f_lo, r->df);
  if (!(f_hi > f_lo)) return prs_fail(err, PRS_EINVAL, "the band %g..%g Hz is empty", f_lo, f_hi);

  size_t nh = N / 2 + 1;
  spectra S = {.N = N};
  double *mem = malloc((8 * nh + 7 * N + 4 * nh) * sizeof(double));
  gsl_fft_real_wavetable *wt = gsl_fft_real_wavetable_alloc(N);
  gsl_fft_real_workspace *ws = gsl_fft_real_workspace_alloc(N);
  if (!mem || !wt || !ws) {
    free(mem), gsl_fft_real_wavetable_free(wt), gsl_fft_real_workspace_free(ws);
    return prs_fail(err, PRS_ENOMEM, "out of memory for segments of %zu samples", N);
  }
  S.suu = mem, S.syy = mem + nh, S.syr = mem + 2 * nh, S.syi = mem + 3 * nh;
  S.usr = mem + 4 * nh, S.usi = mem + 5 * nh, S.ysr = mem + 6 * nh, S.ysi = mem + 7 * nh;
  double *buf = mem + 8 * nh, *bw = buf + 7 * N, *bhr = bw + nh, *bhi = bhr + nh, *bc = bhi + nh;
  /* the manipulator's load at the mean position */
  double smean[3];
  for (int i = 0; i < 3; i++) {
    double s = 0;
    for (size_t k = k0; k < n0; k++) s += d->th[i][k];
    smean[i] = s / (double)n / act[i].iR;
  }
  prs_status rc = PRS_OK;
  double K[3][3], M[3][3];
  prs_state st;
  memset(&st, 0, sizeof st);
  if ((rc = prs_stiffness(m, smean, K, err)) || (rc = prs_state_update(m, &st, smean, NULL, NULL, err))) {
    prs_error_wrap(err, "the mean position (%.4g, %.4g, %.4g) mm: ", 1e3 * smean[0], 1e3 * smean[1], 1e3 * smean[2]);
    goto out;
  }
  prs_mass(m, &st, M);
  for (int i = 0; i < 3 && !rc; i++) {
    if (o->axis && o->axis != i + 1) continue;
    double iR2 = act[i].iR * act[i].iR, Ksum = 0, Msum = 0;
    for (int j = 0; j < 3; j++)
      if (!o->axis || j == i) Ksum += K[i][j], Msum += M[i][j];
    r->kL[i] = Ksum / iR2;
    double JL0 = act[i].J2 + Msum / iR2;
    { /* an absolute floor: 1e-6 N m rms is 33 uA at Table 1's k_T, below any drive's resolution */
      double mu = 0, v = 0;
      for (size_t k = k0; k < n0; k++) mu += d->tau[i][k];
      mu /= (double)n;
      for (size_t k = k0; k < n0; k++) v += (d->tau[i][k] - mu) * (d->tau[i][k] - mu);
      if (!(sqrt(v / (double)n) > 1e-6)) {
        rc = prs_fail(err, PRS_EINVAL,
                      "axis %d: no excitation: the torque varies by %.3g N m rms (at least 1e-6 is needed; run a swept "
                      "sine, prs.ident.kt_excitation)",
                      i + 1, sqrt(v / (double)n));
        break;
      }
    }
    if ((rc = welch(d->tau[i] + k0, d->th[i] + k0, n, N, periodic, &S, wt, ws, buf, err))) break;
    r->segments = S.segs;
    double smax = 0;
    for (size_t k = 1; k < nh; k++) {
      double f = (double)k * r->df;
      if (f >= f_lo && f <= f_hi) smax = fmax(smax, S.suu[k]);
    }
    int nb = 0, nexc = 0;
    double csum = 0;
    for (size_t k = 1; k < nh; k++) {
      double f = (double)k * r->df;
      if (f < f_lo || f > f_hi || !(S.suu[k] > 1e-8 * smax) || !(S.syy[k] > 0)) continue;
      nexc++;
      double coh = (S.syr[k] * S.syr[k] + S.syi[k] * S.syi[k]) / (S.suu[k] * S.syy[k]);
      if (coh < o->coherence_min) continue;
      bw[nb] = (2 * M_PI) * f;
      if (periodic) { /* the averaged period's Y / U: noise on the torque averages out instead of biasing H1 */
        double ur = S.usr[k], ui = S.usi[k], yr = S.ysr[k], yi = S.ysi[k], uu = ur * ur + ui * ui;
        bhr[nb] = (yr * ur + yi * ui) / uu, bhi[nb] = (yi * ur - yr * ui) / uu;
      } else {
        bhr[nb] = S.syr[k] / S.suu[k], bhi[nb] = S.syi[k] / S.suu[k];
      }
      bc[nb] = coh;
      csum += coh;
      nb++;
    }
    if (!(smax > 0) || nexc < 8) {
      rc = prs_fail(err, PRS_EINVAL,
                    "axis %d: no excitation: %d bins of torque between %g and %g Hz carry power (at least 8 are "
                    "needed; run a swept sine, prs.ident.kt_excitation)",
                    i + 1, nexc, f_lo, f_hi);
      break;
    }
    if (nb < 8) {
      rc = prs_fail(err, PRS_EINVAL,
                    "axis %d: %d of %d excited bins between %g and %g Hz have a coherence >= %g (at least 8 are "
                    "needed): the motor angle does not follow the torque linearly there",
                    i + 1, nb, nexc, f_lo, f_hi, o->coherence_min);
      break;
    }
    fitctx c = {.dt = dt, .iR = act[i].iR, .kL = r->kL[i], .wr = 1, .nb = nb, .w = bw, .hre = bhr, .him = bhi};
    double th[NP] = {log(act[i].J1), log(JL0), log(o->kt0 > 0 ? o->kt0 : act[i].kt), log(fmax(act[i].ct, 1e-12)),
                     log(fmax(act[i].c1, 1e-12))};
    double *rr = malloc(2 * (size_t)nb * sizeof(double));
    if (!rr) {
      rc = prs_fail(err, PRS_ENOMEM, "out of memory for %d bins", nb);
      break;
    }
    if (!(o->kt0 > 0)) { /* scan log k_t: the wiggle can be anywhere in the band */
      double best = INFINITY, bk = th[P_KT];
      for (int q = 0; q <= 60; q++) {
        double t2[NP];
        memcpy(t2, th, sizeof t2);
        t2[P_KT] = log(1e-3) + q * (log(1e3) - log(1e-3)) / 60;
        double cst = cost_of(&c, t2, rr);
        if (cst < best) best = cst, bk = t2[P_KT];
      }
      th[P_KT] = bk;
    }
    c.wr = 1 / sqrt(fmax(cost_of(&c, th, rr), 1e-300) / (2.0 * nb));
    free(rr);
    static const double scale[NP] = {0.1, 0.3, 0.3, 1, 1};
    prs_lsq_problem pb = {.n_par = NP, .n_res = 2 * nb, .residual = residual, .ctx = &c, .scale = scale,
                          .names = pnames};
    prs_lsq_opts lo;
    prs_lsq_opts_default(&lo);
    lo.max_iter = 200;
    /* the residuals are in units of their rms at the start, not of a known
     * noise: stop when a step gains less than 1e-8 of that */
    lo.dec_tol = 1e-8;
    prs_lsq_result lr;
    rc = prs_lsq_solve(&pb, th, &lo, &lr, err);
    if (rc) {
      prs_lsq_result_free(&lr);
      double fa0, fr0, fmin_b = bw[0] / (2 * M_PI), fmax_b = bw[nb - 1] / (2 * M_PI);
      pair(act[i].J1, JL0, act[i].kt, r->kL[i], &fa0, &fr0);
      if (!(fa0 > fmin_b && fr0 < fmax_b) && rc != PRS_ENOMEM && rc != PRS_EINTR) {
        /* a fit that leaves the model's domain on a band without the
         * resonance is the unresolved belt, whichever way it failed */
        char why[sizeof err->msg];
        snprintf(why, sizeof why, "%.200s", err->msg);
        rc = prs_fail(err, PRS_ELIMIT,
                      "axis %d: the two-mass fit found no resonance pair inside the coherent band %.4g..%.4g Hz "
                      "(Nyquist %g Hz at one row per %g ms; the fit stopped: %s): the log does not resolve the belt "
                      "(the nominal k_t = %.4g N m/rad puts it at %.4g Hz); log faster, e.g. with the drives' recorder",
                      i + 1, fmin_b, fmax_b, r->f_nyq, 1e3 * dt, why, act[i].kt, fa0);
      } else {
        prs_error_wrap(err, "axis %d: the fit: ", i + 1);
      }
      break;
    }
    double s2 = 2 * lr.cost / (double)(2 * nb - NP) / (c.wr * c.wr);
    r->J1[i] = exp(lr.theta[P_J1]), r->JL[i] = exp(lr.theta[P_JL]), r->kt[i] = exp(lr.theta[P_KT]);
    r->ct[i] = exp(lr.theta[P_CT]), r->c1[i] = exp(lr.theta[P_C1]);
    r->sd_kt[i] = r->kt[i] * lr.std[P_KT] * sqrt(s2) * c.wr;
    r->sd_JL[i] = r->JL[i] * lr.std[P_JL] * sqrt(s2) * c.wr;
    r->rms[i] = sqrt(s2 * (double)(2 * nb - NP) / (double)nb);
    prs_lsq_result_free(&lr);
    r->bins[i] = nb;
    r->coherence[i] = csum / nb;
    pair(r->J1[i], r->JL[i], r->kt[i], r->kL[i], &r->f_anti[i], &r->f_res[i]);
    double bd = INFINITY;
    for (int k = 0; k < nb; k++)
      if (fabs(bw[k] / (2 * M_PI) - r->f_res[i]) < bd) bd = fabs(bw[k] / (2 * M_PI) - r->f_res[i]), r->coh_res[i] = bc[k];
    double fmin_b = bw[0] / (2 * M_PI), fmax_b = bw[nb - 1] / (2 * M_PI);
    if (!(r->f_anti[i] > fmin_b && r->f_res[i] < fmax_b)) {
      double fa0, fr0;
      pair(act[i].J1, JL0, act[i].kt, r->kL[i], &fa0, &fr0);
      rc = prs_fail(err, PRS_ELIMIT,
                    "axis %d: the fitted resonance pair (%.4g and %.4g Hz, k_t = %.4g N m/rad) is not inside the "
                    "coherent band %.4g..%.4g Hz (Nyquist %g Hz at one row per %g ms): the log does not resolve the "
                    "belt (the nominal k_t = %.4g N m/rad puts it at %.4g Hz); log faster, e.g. with the drives' "
                    "recorder",
                    i + 1, r->f_anti[i], r->f_res[i], r->kt[i], fmin_b, fmax_b, r->f_nyq, 1e3 * dt, act[i].kt, fa0);
      break;
    }
    if (!isfinite(r->sd_kt[i])) {
      rc = prs_fail(err, PRS_ESINGULAR, "axis %d: k_t = %.4g N m/rad is not determined by the data", i + 1, r->kt[i]);
      break;
    }
    r->fitted[i] = 1;
  }
out:
  free(mem), gsl_fft_real_wavetable_free(wt), gsl_fft_real_workspace_free(ws);
  return rc;
}
