/* prs_ident.h — dynamic identification of the 3PRS machine (issue 13,
 * items 3-5): the regressor, the base parameters, the excitation, the
 * estimation from logs, the friction curve and the belt stiffness.
 *
 * The parameter vector pi (PRS_IDENT_NP = 22 entries, names in
 * prs_ident_param_names) is
 *   pi_m = (Mplat, Iu, Iv, Iw, Mb, IbG, Mi, kr, ksf, kst)      10, Table 1
 *   per axis i = 1..3: (Ja_i, c_i, fc_i, tau0_i)                  12
 * and the motor torque of axis i with a RIGID transmission is
 *   tau_i = Y_m[i] pi_m / iR_i                                      (59)/iR
 *         + Ja_i iR_i sdd_i + c_i iR_i sd_i                         (60) rigid
 *         + fc_i tanh(iR_i sd_i / w_c) + tau0_i                     friction, offset
 * = Y[i] pi. Where each column of Y_m (3 x 10, slider forces in N) comes
 * from, with the terms of prs_inverse_dynamics (dynamics.c):
 *   Mplat  platform translation (39): J_T^T (J_T sdd + dJ_T sd) + g J_T[z]
 *          (the gravity of the platform, J_plat row z, is in this column)
 *   Iu, Iv, Iw  platform rotation (47) in Euler form: J_R^T R (e_k dw_k +
 *          w x e_k w_k), one principal inertia each
 *   Mb     bars' translation (58), rows x, y, z of J_bar, + g J_bar[z]
 *          (the bars' gravity)
 *   IbG    bars' rotation (58), row alpha of J_bar
 *   Mi     sliders (52): sdd
 *   kr     revolute flexures: ef J_alpha^T (alpha - alpha_rest)
 *   ksf    spherical bending: ef J_beta,m^T beta_m + J_beta,n^T beta_n
 *   kst    spherical torsion: ef J_beta,l^T beta_l
 * (ef = the model's elastic_factor, 1 "energy", 2 "paper"; g, alpha0 and
 * the geometry are fixed: they are not identified here). Rigid transmission:
 * th1 = th2 = iR s, so (60) summed over its two inertias is
 * tau_m = (J1 + J2) iR sdd + c1 iR sd + F/iR: Ja = J1 + J2, c = c1 (the belt
 * damper c_t does no work without a deflection). With a compliant belt the
 * motor torque is not a function of (s, sd, sdd): k_t is identified apart
 * (prs_ident_kt).
 *
 * Model/Data split: prs_ident_base is computed once per model (constants);
 * prs_ident_regressor allocates nothing. Functions that can fail return a
 * prs_status with a prs_error whose message names the input and the value.
 */
#ifndef PRS_IDENT_H
#define PRS_IDENT_H

#include <stddef.h>

#include "prs_actuator.h"
#include "prs_check.h"
#include "prs_log.h"
#include "prs_model.h"
#include "prs_profile.h"

#ifdef __cplusplus
extern "C" {
#endif

enum { PRS_IDENT_NM = 10, PRS_IDENT_NA = 4, PRS_IDENT_NP = 22 };
/* indices into pi */
enum {
  PRS_PI_MPLAT = 0, PRS_PI_IU, PRS_PI_IV, PRS_PI_IW, PRS_PI_MB, PRS_PI_IBG, PRS_PI_MI, PRS_PI_KR, PRS_PI_KSF, PRS_PI_KST,
  PRS_PI_JA = 10, PRS_PI_C = 11, PRS_PI_FC = 12, PRS_PI_TAU0 = 13 /* + 4 (axis - 1) */
};
extern const char *const prs_ident_param_names[PRS_IDENT_NP]; /* "Mplat", ..., "Ja_1", "c_1", "fc_1", "tau0_1", ... */
extern const char *const prs_ident_param_units[PRS_IDENT_NP];
/* 1: must be > 0 (masses, inertias, stiffnesses, Ja); 2: >= 0 (c, fc); 0: any sign (tau0) */
extern const int prs_ident_param_sign[PRS_IDENT_NP];

/* What the regressor needs beyond the model: the transmission ratios and
 * the width of the Coulomb sign (tanh(w / w_c), rad/s at the motor). */
typedef struct {
  double iR[3];      /* rad/m */
  double w_coulomb;  /* rad/s, > 0 */
} prs_ident_cfg;

/* iR from act (NULL: the defaults), w_c = 0.5 rad/s */
void prs_ident_cfg_default(prs_ident_cfg *c, const prs_actuator_params act[3]);
/* The option names of the structs below (prs_names.h), read by the Lua
 * binding: w_coulomb; the excitation's; the identification's (sigma, per
 * axis, is read by the caller); the belt-stiffness excitation's and fit's. */
extern const prs_param_info prs_ident_cfg_table[];
extern const prs_param_info prs_ident_excite_table[];
extern const prs_param_info prs_ident_opts_table[];
extern const prs_param_info prs_ident_kt_excite_table[];
extern const prs_param_info prs_ident_kt_opts_table[];

/* The parameters of a model and its actuators as pi (Ja = J1 + J2, c = c1,
 * fc = tau0 = 0). act may be NULL (defaults). */
void prs_ident_params_of(const prs_model *m, const prs_actuator_params act[3], double pi[PRS_IDENT_NP]);
/* The reverse for the manipulator's 10 (pi_m -> m->p); the rest is ignored. */
void prs_ident_params_apply(const double pi[PRS_IDENT_NP], prs_params *p);

/* Y_m (3 x 10, N per unit of each parameter) at the state's (s, sd) for sdd:
 * F = Y_m pi_m is prs_inverse_dynamics without external wrench. The state
 * must have rates (prs_state_update with sd). */
void prs_ident_regressor_m(const prs_model *m, const prs_state *st, const double sdd[3], double Y[3][PRS_IDENT_NM]);
/* Y (3 x 22, N m per unit): the motor torques tau = Y pi (see the top). */
void prs_ident_regressor(const prs_model *m, const prs_ident_cfg *c, const prs_state *st, const double sdd[3],
                         double Y[3][PRS_IDENT_NP]);

/* ---- base parameters (base.c) ---------------------------------------- */
typedef struct {
  int nb;                       /* numerical rank = number of base parameters */
  int ind[PRS_IDENT_NP];        /* the nb parameters kept (the base's leading terms) */
  int nd, dep[PRS_IDENT_NP];    /* the others, expressed in the kept ones */
  /* base parameter j = pi[ind[j]] + sum_k beta[j][k] pi[dep[k]] */
  double beta[PRS_IDENT_NP][PRS_IDENT_NP];
  double rdiag[PRS_IDENT_NP];   /* |R_kk| of the pivoted QR of the column-scaled Y, descending */
  double tol;                   /* rank tolerance on rdiag / rdiag[0] */
  int nstates;                  /* random states stacked */
} prs_ident_base;

/* The base parameters from Y stacked on nstates random states (seeded: the
 * same seed gives the same base) inside the checked workspace lim (NULL:
 * defaults): column-scaled QR with column pivoting (GSL) for the rank, then
 * the kept columns chosen greedily (actuators' per-axis parameters first,
 * the bars' and sliders' masses last: see base.c), listed in the order of
 * pi, and the others solved for by least squares. tol 0 = 1e-8. */
prs_status prs_ident_base_compute(const prs_model *m, const prs_ident_cfg *c, const prs_limits *lim, int nstates,
                                  unsigned seed, double tol, prs_ident_base *b, prs_error *err);
/* pi (22) -> the nb base parameters */
void prs_ident_base_params(const prs_ident_base *b, const double pi[PRS_IDENT_NP], double *pib);
/* Y (3 x 22) -> Yb (3 x nb, row-major) */
void prs_ident_base_regressor(const prs_ident_base *b, const double Y[3][PRS_IDENT_NP], double *Yb);
/* "Ja_1 + 6.333e-07 Mi" for base parameter j: coefficients within 1e-6 of
 * a fraction p/q (q <= 12) print as the fraction. Returns buf. */
const char *prs_ident_base_describe(const prs_ident_base *b, int j, char *buf, size_t n);
/* The unit of base parameter j (its leading parameter's). */
const char *prs_ident_base_unit(const prs_ident_base *b, int j);

/* A random state in the workspace lim (rejection sampling of s about the
 * assembly configuration, sd and sdd uniform within v_max/2, a_max/2).
 * rng: a gsl_rng*. */
prs_status prs_ident_random_state(const prs_model *m, const prs_limits *lim, void *rng, prs_state *st, double sdd[3],
                                  prs_error *err);

/* ---- excitation (excitation.c) ---------------------------------------
 * s_i(t) = s_rest_i + sum_k a_ik sin(2 pi k f0 t) + b_ik cos(2 pi k f0 t), a
 * finite Fourier series in slider coordinates (so the motion is
 * band-limited to harmonics * f0 and periodic), returned as a joint-space
 * multisine profile. */
enum { PRS_IDENT_HMAX = 10 };
typedef struct {
  int harmonics;     /* per axis, 1..PRS_IDENT_HMAX (5) */
  double f0;         /* Hz: base frequency (0.5) */
  int periods;       /* duration = periods / f0 (5) */
  int nstates;       /* samples per period in the condition number (60) */
  int maxeval;       /* NLopt evaluations (400) */
  unsigned seed;     /* start point (1) */
  double tau_max;    /* N m: |motor torque| of the nominal model (current limit * k_T) */
  double margin;     /* fraction of every limit used (0.9) */
  prs_limits lim;    /* the checks */
  const char *algorithm; /* NLopt (LN_SBPLX) */
} prs_ident_excite_opts;
void prs_ident_excite_opts_default(prs_ident_excite_opts *o);
typedef struct {
  double a[3][PRS_IDENT_HMAX], b[3][PRS_IDENT_HMAX]; /* m */
  double cond0, cond;  /* condition number (columns scaled to unit norm) at the start and the end */
  double tau_peak;     /* N m: largest nominal motor torque */
  int nevals;
  int nviol;           /* violations of the final profile's full check (0) */
  char reason[48];
} prs_ident_excite_result;
/* pi_nom: the model's parameters (for tau_max). The profile is checked at
 * the end with prs_check_profile at 1 ms; a violation is an error
 * (PRS_ELIMIT) listing it. */
prs_profile *prs_ident_excitation(const prs_model *m, const prs_ident_cfg *c, const prs_ident_base *b,
                                  const double pi_nom[PRS_IDENT_NP], const prs_ident_excite_opts *o,
                                  prs_ident_excite_result *r, prs_error *err);

/* ---- identification (dynamic.c) ------------------------------------- */
typedef struct {
  double period;      /* s: > 0 = periodic excitation (averaging over whole periods + spectral
                       * differentiation); 0 = zero-phase Gaussian filtering */
  int harmonics;      /* periodic: harmonics of 1/period kept (0 = from the spectrum) */
  double fcut;        /* Hz: non-periodic: the filter's -3 dB frequency (20) */
  double skip;        /* s: dropped at the start (a start transient; 0) */
  double sigma[3];    /* N m: torque noise per axis per sample (0 = from the residuals) */
  int decimate;       /* non-periodic: every k-th sample is a row (0 = 1) */
} prs_ident_opts;
void prs_ident_opts_default(prs_ident_opts *o);

/* Motion and torque as arrays (the log reader fills them): n samples at
 * t (strictly increasing, uniform within 1 %), motor angles th[i] (rad),
 * motor torques tau[i] (N m). */
typedef struct {
  size_t n;
  const double *t;
  const double *th[3];
  const double *tau[3];
  double *own;      /* torques made from currents (prs_ident_data_free) */
} prs_ident_data;
void prs_ident_data_free(prs_ident_data *d);

typedef struct {
  int nb;
  double pib[PRS_IDENT_NP], sd[PRS_IDENT_NP]; /* base parameters, their standard deviations */
  double cov[PRS_IDENT_NP * PRS_IDENT_NP];    /* nb x nb */
  double sigma[3];    /* N m: residual std per axis, per averaged/filtered row */
  double sigma_raw[3];/* N m: the same per raw sample (x sqrt(periods) when averaged) */
  double fit[3];      /* %: prs_fit_score of the predicted against the used torque */
  double cond;        /* condition number of the weighted base regressor, columns scaled */
  size_t rows;        /* regressor rows per axis */
  int periods, harmonics; /* periodic: whole periods averaged, harmonics kept */
  int periodic;
  /* the physical parameters a base parameter is alone (beta row zero) */
  int physical[PRS_IDENT_NP]; /* 1 when pib[j] is pi[b.ind[j]] itself */
} prs_ident_result;

prs_status prs_ident_dynamic(const prs_model *m, const prs_ident_cfg *c, const prs_ident_base *b,
                             const prs_ident_data *d, const prs_ident_opts *o, prs_ident_result *r, prs_error *err);

/* The motion of d differentiated as prs_ident_dynamic does, and the
 * torques the base parameters pib predict on it: *rows per axis into
 * tau_pred[i] and tau_used[i] (the measured torque on the same rows,
 * averaged or filtered), each of d->n doubles. */
prs_status prs_ident_predict(const prs_model *m, const prs_ident_cfg *c, const prs_ident_base *b, const double *pib,
                             const prs_ident_data *d, const prs_ident_opts *o, double *tau_pred[3],
                             double *tau_used[3], size_t *rows, prs_error *err);

/* The columns of a log: t, motor_i and torque_i (or current_i times kT when
 * kT > 0 and there is no torque_i). Errors name the missing column, a
 * non-finite value (column and row), a non-increasing t (row), too few
 * rows. The arrays point into the log (currents are scaled into d->own:
 * free with prs_ident_data_free). */
prs_status prs_ident_data_from_log(const prs_log *log, double kT, prs_ident_data *d, prs_error *err);

/* ---- friction and belt (friction.c) -------------------------------- */
typedef struct {
  double fc[3], c[3], fs[3], vs[3]; /* N m, N m s/rad, N m (Stribeck excess), rad/s */
  double sd_fc[3], sd_c[3];
  int plateaus[3];   /* constant-velocity segments used per axis */
  int stribeck;
} prs_ident_friction_result;
/* tau - F(s, sd, 0)/iR - tau0 against the motor velocity on the
 * constant-velocity segments of d (|acceleration| below accel_tol, rad/s^2,
 * 0 = 2 % of the largest, within +-20 ms; velocities and accelerations as
 * differences over +-10 ms; velocities below 5 % of the fastest are left
 * out): tau_f = fc sign(w) + c w [+ fs exp(-(w/vs)^2) sign(w) when
 * stribeck]. c is the whole viscous term at the motor (the actuator's c1
 * included). */
prs_status prs_ident_friction(const prs_model *m, const prs_ident_cfg *c, const prs_ident_data *d, double accel_tol,
                              int stribeck, prs_ident_friction_result *r, prs_error *err);

/* ---- belt stiffness from a swept sine (kt.c) ------------------------
 * Per axis the two-inertia system of (60) with the manipulator's load:
 *   J1 th1'' = tau_m - c1 th1' - k_t (th1 - th2) - c_t (th1' - th2')
 *   J_L th2'' = k_t (th1 - th2) + c_t (th1' - th2') - k_L th2
 * J_L = J2 + M/iR^2, k_L = K/iR^2 (row sums of the manipulator's M and K at
 * the mean position when all three axes are driven together, the diagonal
 * when one is). Torque -> motor angle has an anti-resonance at
 * w_a^2 = (k_t + k_L)/J_L and a resonance w_r, with, undamped,
 * k_t = J1 (w_r^2 + w_0^2 - w_a^2) (w_0 the low mode on k_L), i.e.
 * k_t = J1 (w_r^2 - w_a^2) when k_L = 0. The estimate is a fit of the exact
 * zero-order-hold discretisation of that model to the Welch-averaged H1
 * frequency response (torque -> motor angle) over the coherent bins. */
typedef struct {
  int axis;        /* 0: all three driven together (pz), 1..3: only that axis */
  double f0, f1;   /* Hz: the set-point's lines (1 and 95: below the 5 ms position loop's Nyquist) */
  double period;   /* s: one period of the multisine (1: lines every 1 Hz) */
  int periods;     /* periods (4; the first is dropped by the estimate's skip) */
  double amp;      /* m: rms of the set-point at the slider (20e-6) */
} prs_ident_kt_excite_opts;
void prs_ident_kt_excite_opts_default(prs_ident_kt_excite_opts *o);
/* A joint-space multisine (Schroeder phases, flat amplitude) on the axis or
 * all three about s_home. */
prs_profile *prs_ident_kt_excitation(const prs_model *m, const prs_ident_kt_excite_opts *o, prs_error *err);

typedef struct {
  int axis;          /* 0: all three were driven together; 1..3: only that axis (the only one fitted) */
  double period;     /* s: > 0 = periodic excitation: segments are whole periods, no window; 0 = Welch, Hann, 50 % */
  double resolution; /* Hz: Welch segment length 1/resolution (1) when period = 0 */
  double skip;       /* s: dropped at the start (0) */
  double f_lo, f_hi; /* Hz: band fitted (5; 0 = 0.9 x Nyquist) */
  double coherence_min; /* bins below are not fitted (0.9) */
  double kt0;        /* N m/rad: start of the fit (0 = scan) */
} prs_ident_kt_opts;
void prs_ident_kt_opts_default(prs_ident_kt_opts *o);

typedef struct {
  int fitted[3];
  double kt[3], sd_kt[3];       /* N m/rad */
  double JL[3], sd_JL[3];       /* kg m^2 at the motor */
  double J1[3], c1[3], ct[3];   /* fitted too */
  double kL[3];                 /* N m/rad: the manipulator's stiffness at the motor (model, fixed) */
  double f_anti[3], f_res[3];   /* Hz: of the fitted model, undamped */
  double coherence[3];          /* mean coherence over the fitted bins */
  double coh_res[3];            /* coherence at the bin nearest f_res */
  double rms[3];                /* rms of the complex log residual over the fitted bins */
  int bins[3];                  /* bins fitted */
  int segments;
  double df, f_nyq;             /* Hz */
} prs_ident_kt_result;

/* act: the nominal actuators (NULL: defaults): J1, J2, c1, ct start the fit
 * and kt predicts where the resonance lies; errors are PRS_EINVAL (too
 * short, no excitation in the band, the pair above the band: PRS_ELIMIT)
 * naming the value. */
prs_status prs_ident_kt(const prs_model *m, const prs_actuator_params act[3], const prs_ident_data *d,
                        const prs_ident_kt_opts *o, prs_ident_kt_result *r, prs_error *err);

#ifdef __cplusplus
}
#endif
#endif
