/* prs_kcal.h — kinematic calibration of a 3PRS: the error model's
 * parameters, the identification from measured poses, the choice of the
 * poses to measure (the calibration file: prs_calfile.h).
 *
 * Parameters (the full vector, PRS_KC_NPAR = 51, by name):
 *   per leg i (11 each, 33 in all; the "geometry"):
 *     Ai.x Ai.y Ai.z         m    A_i, base frame (where C_i is at s_i = 0)
 *     s0_i.t1 s0_i.t2        rad  slider direction: s_i0 is proportional to
 *                                 n + t1 e1 + t2 e2, n Table 1's direction,
 *                                 e1 = ez x n (horizontal), e2 = ez: two
 *                                 small angles (gnomonic: exact, invertible,
 *                                 ~ rad for small errors), not 3 components
 *     m0_i.t1 m0_i.t2        rad  revolute axis, the same way from its
 *                                 Table 1 direction n (e1 = ez x n, e2 = ez)
 *     Li                     m    bar length
 *     PBi.u PBi.v PBi.w      m    spherical-joint centre, platform frame
 *   per axis (only when asked, groups "offset", "scale"):
 *     offseti                m    slider = offset_i + scale_i * encoder_i
 *     scalei                 -    (redundant: offset_i with A_i along s_i0;
 *                                 scale_i with i_R, whose error it absorbs)
 *   frames (only when asked, group "frames"; small rotations XYZ, R =
 *   Rx(rx) Ry(ry) Rz(rz)):
 *     world.x .y .z .rx .ry .rz  the instrument's frame in the base frame
 *     tool.x  .y .z .rx .ry .rz  the measured target in the platform frame
 * The measured pose is that of the target frame in the instrument frame:
 * T_meas = T_world^-1 T_platform T_tool, as (px, py, pz, psi, theta, phi)
 * with the model's R = Ry(theta) Rx(psi) Rz(phi).
 *
 * The redundancies (see prs_model.h, "Parameterisation"): with both frames
 * free, 12 combinations (a rigid motion of the base, one of the platform)
 * are unidentifiable by construction; with offsets and A, 3 more. The
 * identification finds them by the SVD of the scaled Jacobian, reports
 * them in words and holds them at their initial values (prs_lsq.h). */
#ifndef PRS_KCAL_H
#define PRS_KCAL_H

#include "prs_lsq.h"
#include "prs_model.h"

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

enum {
  PRS_KC_NGEOM = 33,
  PRS_KC_OFFSET = 33, /* offset1..3 */
  PRS_KC_SCALE = 36,  /* scale1..3 */
  PRS_KC_WORLD = 39,  /* world.x .. world.rz */
  PRS_KC_TOOL = 45,   /* tool.x .. tool.rz */
  PRS_KC_NPAR = 51
};

/* Name, unit ("m", "rad", "-") and typical error (the parameter scaling:
 * 0.5 mm, 0.5 deg, 1e-3 for a scale) of parameter k of the full vector. */
const char *prs_kcal_name(int k);
const char *prs_kcal_unit(int k);
double prs_kcal_typical(int k);
int prs_kcal_find(const char *name); /* -1 if unknown */

/* Parameters chosen by a list of names and groups separated by commas or
 * blanks: "A", "s0", "m0", "L", "PB", "offset", "scale", "frames",
 * "world", "tool", "geometry" (the 33), or single names ("L1", "A2.x").
 * NULL or "" is "geometry". free[k] = 1 when chosen. */
prs_status prs_kcal_select(const char *spec, unsigned char free[PRS_KC_NPAR], prs_error *err);

/* The full vector of a geometry (offsets 0, scales 1, frames 0), relative
 * to Table 1's directions for p. */
void prs_kcal_from_geometry(const prs_params *p, const prs_geometry *g, double theta[PRS_KC_NPAR]);
/* The geometry of a full vector; s_rest and force_general from base (NULL:
 * Table 1's). fold: the offsets are moved into A_i (A_i + offset_i s_i0,
 * the same machine with zero offsets), so that a model needs no encoder
 * correction but the scales. */
void prs_kcal_to_geometry(const prs_params *p, const double theta[PRS_KC_NPAR], const prs_geometry *base, int fold,
                          prs_geometry *g);

/* ---- data ---------------------------------------------------------------
 * One row per configuration: the encoders s (m) and the measured pose y =
 * px, py, pz (m), psi, theta, phi (rad); NaN = not measured. */
enum { PRS_KC_NCOL = 6 };
extern const char *const prs_kcal_cols[PRS_KC_NCOL]; /* "px" .. "phi" */
typedef struct {
  int n;
  const double (*s)[3];
  const double (*y)[PRS_KC_NCOL];
} prs_kcal_data;

typedef struct {
  unsigned char free[PRS_KC_NPAR]; /* chosen parameters (prs_kcal_select) */
  double sigma[PRS_KC_NCOL];       /* per column (defaults 1 um, 5 urad) */
  int folds;                       /* cross-validation: -1 auto (5 when >= 10 rows, else 0), 0 none, 2.. */
  prs_lsq_opts lsq;
  int fd_jacobian;                 /* 1: central differences of the residuals (tests, checks) */
  const double *theta0;            /* NULL: the model's geometry (offsets 0, scales 1, frames 0) */
} prs_kcal_opts;
void prs_kcal_opts_default(prs_kcal_opts *o);

/* What a user sets of an identification by name (prs.calib.kinematic's
 * options: prs_kcal_settings_table), applied onto a prs_kcal_opts. Its own
 * struct because its defaults are the shell's, not the engine's: 200
 * Levenberg-Marquardt iterations where prs_lsq_opts_default gives 100 (the
 * engine's default is what the C tests fit with; the shell's has always
 * been 200, and a calibration's result must not change with the layer it
 * is run from). */
typedef struct {
  int folds;       /* as prs_kcal_opts.folds (default -1, auto) */
  int max_iter;    /* prs_lsq_opts.max_iter (default 200) */
  int fd_jacobian; /* as prs_kcal_opts.fd_jacobian (default 0) */
  double rank_tol; /* prs_lsq_opts.rank_tol (default 1e-7) */
} prs_kcal_settings;
extern const prs_param_info prs_kcal_settings_table[];
void prs_kcal_settings_default(prs_kcal_settings *s);
void prs_kcal_settings_apply(const prs_kcal_settings *s, prs_kcal_opts *o);

#define PRS_KC_MAXCORR 8
typedef struct {
  int n_free, idx[PRS_KC_NPAR]; /* the free parameters: their indices in the full vector */
  const char *names[PRS_KC_NPAR];
  double scale[PRS_KC_NPAR];
  prs_lsq_result lsq;           /* over the free parameters */
  double theta0[PRS_KC_NPAR], theta[PRS_KC_NPAR]; /* full vectors, before and after */
  double stdv[PRS_KC_NPAR];     /* full vector; 0 when fixed or only in the null space */
  int rows, count[PRS_KC_NCOL];  /* measurements per column */
  double rms0[PRS_KC_NCOL], rms[PRS_KC_NCOL]; /* residual RMS before / after (SI) */
  int folds;
  double cv_rms[PRS_KC_NCOL];   /* held-out prediction RMS over the folds (NaN when folds = 0) */
  int ncorr;                    /* the strongest correlations, |rho| descending */
  int corr_a[PRS_KC_MAXCORR], corr_b[PRS_KC_MAXCORR]; /* full-vector indices */
  double corr[PRS_KC_MAXCORR];
  int nnull;
  char null_text[4096];         /* prs_lsq_describe_null: one line per combination */
  prs_geometry geometry;        /* the calibrated geometry, offsets folded into A */
} prs_kcal_result;

/* Identifies the chosen parameters from data, starting from m's geometry
 * (or o->theta0). res is filled (free with prs_kcal_result_free, also on
 * failure). Errors: PRS_EINVAL (data, options), the lsq engine's, or the
 * direct kinematics' at a row (wrapped: "row 7: ..."). */
prs_status prs_kcal_identify(const prs_model *m, const prs_kcal_data *d, const prs_kcal_opts *o, prs_kcal_result *res,
                             prs_error *err);
void prs_kcal_result_free(prs_kcal_result *res);

/* Predicted measurements of a full vector at encoders s (n rows) into y;
 * NaN rows where the direct kinematics fails (its error in err, the first). */
prs_status prs_kcal_predict(const prs_model *m, const double theta[PRS_KC_NPAR], int n, const double (*s)[3],
                            double (*y)[PRS_KC_NCOL], prs_error *err);

/* The scaled identification Jacobian at one configuration: rows = measured
 * columns (mask), n_free columns (d y / d theta_j * typical_j / sigma_c).
 * By the implicit function theorem on the six constraints. */
prs_status prs_kcal_block(const prs_model *m, const double theta[PRS_KC_NPAR], const unsigned char free[PRS_KC_NPAR],
                          const double s[3], const unsigned char mask[PRS_KC_NCOL], const double sigma[PRS_KC_NCOL],
                          double *J, int *rows, prs_error *err);

/* ---- design --------------------------------------------------------------
 * n configurations among ncand candidates sampled uniformly in pz_home +-
 * dz, psi, theta +- tilt, kept when they pass prs_check_pose (stroke,
 * flexures, singularity: m:check's default limits), chosen D-optimally
 * (prs_design_select) for the chosen parameters and measured columns. */
typedef struct {
  unsigned char free[PRS_KC_NPAR];
  unsigned char mask[PRS_KC_NCOL]; /* measured columns (default all) */
  double sigma[PRS_KC_NCOL];
  int ncand;          /* candidates (default 400) */
  double dz, tilt;    /* sampling box (default 3 mm, 2.5 deg) */
  int nrandom;        /* random selections for the comparison (default 51) */
  unsigned long long seed;
  prs_design_opts design;
} prs_kcal_design_opts;
void prs_kcal_design_opts_default(prs_kcal_design_opts *o);

/* What a user sets of a design by name (prs.calib.design's options:
 * prs_kcal_design_settings_table), applied onto a prs_kcal_design_opts.
 * The seed is a 32-bit number a user can type (default 12345), not the
 * design's 64-bit state: the state is seed + 1, so that seed 0 does not
 * give the xorshift its one forbidden state. The other defaults are
 * prs_kcal_design_opts_default's. */
typedef struct {
  int ncand, nrandom; /* "candidates", "random" */
  double dz, tilt;
  uint32_t seed;
} prs_kcal_design_settings;
extern const prs_param_info prs_kcal_design_settings_table[];
void prs_kcal_design_settings_default(prs_kcal_design_settings *s);
void prs_kcal_design_settings_apply(const prs_kcal_design_settings *s, prs_kcal_design_opts *o);

typedef struct {
  int n;
  double (*s)[3];     /* n configurations (malloc'd) */
  prs_pose *pose;     /* their poses */
  int ncand, rank;
  double index, smin; /* reached: geometric mean and smallest singular value */
  double random_index, random_smin; /* medians over nrandom random selections of n candidates */
} prs_kcal_design;
prs_status prs_kcal_design_run(const prs_model *m, int n, const prs_kcal_design_opts *o, prs_kcal_design *out,
                               prs_error *err);
void prs_kcal_design_free(prs_kcal_design *d);

#ifdef __cplusplus
}
#endif
#endif
