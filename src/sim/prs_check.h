/* prs_check.h — the pre-run checks ("virtual move" of a hexapod controller).
 *
 * Before anything moves — a simulation, or the rig (issue 6) — every pose
 * of the profile is checked against the machine's limits and the run is
 * refused with the list of reasons, each naming the time, the axis, the
 * value and the limit. A pose is checked for: reachability (IK), actuator
 * stroke, revolute flexure deflection |alpha_i - alpha0|, spherical flexure
 * bending (|beta_m|, |beta_n|) and torsion (|beta_l|), and closeness to a
 * singularity (condition number of J_plat with its angular rows scaled by
 * the platform radius b, so that the number does not depend on units). A
 * profile is also checked for slider velocity and acceleration (central
 * differences of the IK of samples every dt, so every kind of profile is
 * checked the same way).
 */
#ifndef PRS_CHECK_H
#define PRS_CHECK_H

#include "prs_model.h"
#include "prs_profile.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
  double s_min, s_max;     /* m: actuator stroke */
  double alpha_max;        /* rad: |alpha_i - alpha0| */
  double beta_bend_max;    /* rad: |beta_m|, |beta_n| of the spherical flexures */
  double beta_tors_max;    /* rad: |beta_l| */
  double v_max;            /* m/s: slider speed */
  double a_max;            /* m/s^2: slider acceleration */
  double cond_max;         /* condition number of the scaled J_plat */
} prs_limits;

extern const prs_param_info prs_limits_table[]; /* NULL-terminated */
void prs_limits_default(prs_limits *l);
prs_status prs_limits_validate(const prs_limits *l, prs_error *err);

typedef enum {
  PRS_LIM_REACH = 0, /* IK has no solution */
  PRS_LIM_STROKE,
  PRS_LIM_REVOLUTE,
  PRS_LIM_SPH_BEND,
  PRS_LIM_SPH_TORSION,
  PRS_LIM_SINGULAR,
  PRS_LIM_VELOCITY,
  PRS_LIM_ACCEL,
  PRS_LIM_PROFILE, /* the profile itself failed (function error, NaN) */
  PRS_LIM_NKINDS
} prs_limit_kind;
extern const char *const prs_limit_names[PRS_LIM_NKINDS]; /* "reach", "stroke", ... */

typedef struct {
  prs_limit_kind kind;
  int axis;          /* 1..3 (actuator or joint), 0 when not per axis */
  double t;          /* s: first time the limit is exceeded (0 for a pose) */
  double value;      /* the worst value found (SI) */
  double t_worst;    /* s: when the worst value occurs */
  double limit;      /* the limit it exceeds (SI) */
  char msg[320];
} prs_violation;

/* Checks the workspace pose (pz, psi, theta). Writes at most max
 * violations, returns how many there are (0 = ok), -1 on bad arguments. */
int prs_check_pose(const prs_model *m, const prs_limits *lim, double pz, double psi, double theta,
                   prs_violation *out, int max);
/* The same for slider positions s (joint space). */
int prs_check_joint(const prs_model *m, const prs_limits *lim, const double s[3], prs_violation *out, int max);

/* Checks a profile sampled every dt (0 = 1 ms) over [0, duration]: one
 * violation per (kind, axis), with the first time and the worst value.
 * At most PRS_PROFILE_MAX_SAMPLES samples; -1 for bad arguments or a
 * profile over that limit (prs_check_profile_opts says which). */
int prs_check_profile(const prs_model *m, const prs_limits *lim, const prs_profile *p, double dt,
                      prs_violation *out, int max);

typedef struct {
  double dt;          /* s: sample period (0 = 1 ms) */
  double max_samples; /* refuse a profile of more samples (0 = PRS_PROFILE_MAX_SAMPLES) */
  /* polled every 4096 samples; nonzero stops the check with PRS_EINTR
   * (Ctrl-C at the prompt). NULL = never. */
  int (*cancel)(void *ud);
  void *cancel_ud;
} prs_check_opts;
/* dt, max_samples (prs_names.h), for p:check's options. */
extern const prs_param_info prs_check_opts_table[];
/* prs_check_profile with options (o may be NULL: the defaults). Returns
 * the number of violations, or -1 with err set: PRS_EINVAL (arguments),
 * PRS_ELIMIT (more than max_samples samples), PRS_EINTR (cancelled). */
int prs_check_profile_opts(const prs_model *m, const prs_limits *lim, const prs_profile *p, const prs_check_opts *o,
                           prs_violation *out, int max, prs_error *err);

#ifdef __cplusplus
}
#endif
#endif
