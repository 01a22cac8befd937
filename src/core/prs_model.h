/* prs_model.h — the model of the compliant 3PRS manipulator.
 *
 * Two structs, as Pinocchio splits Model and Data:
 *   prs_model  constants: parameters (Table 1) and everything derived from
 *              them once (OA_i, s_i0, m_i0, PB_im, the spherical-joint rest
 *              frames, the home pose).
 *   prs_state  a workspace for one configuration (s, sd): the pose from the
 *              direct kinematics, the passive coordinates, every Jacobian and
 *              its time derivative along sd. Filled by prs_state_update();
 *              read by the dynamics functions. No allocation anywhere.
 *
 * Conventions (see README "Conventions"): SI units; fixed frame XYZ at the
 * centre of the revolute-joint plane, X along OA_1, Z up; R = Ry(theta)
 * Rx(psi) Rz(phi) (A3); s_i measured from A_i toward the centre; IK takes the
 * minus branch of (A13). Matrices are row-major double arrays.
 *
 * Every function that can fail returns a prs_status and fills a prs_error
 * whose message names what was wrong and the value; nothing aborts.
 */
#ifndef PRS_MODEL_H
#define PRS_MODEL_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

#include "prs_error.h" /* prs_status, prs_error, prs_fail: one error type for every layer */

typedef enum { PRS_ELASTIC_ENERGY = 0, PRS_ELASTIC_PAPER = 1 } prs_elastic;

/* Table 1, SI units, named as in the paper. */
typedef struct {
  double a, b, L;      /* m: base radius OA_i, platform radius PB_i, bar length */
  double Mb, IbG;      /* kg, kg m^2: bar mass and inertia about its centre */
  double Mplat;        /* kg: platform mass (centre of mass at P) */
  double alpha0;       /* rad: undeformed revolute angle (home) */
  double Iu, Iv, Iw;   /* kg m^2: platform principal inertias in UVW */
  double Mi;           /* kg: slider (coupling) mass */
  double kr;           /* N m/rad: revolute flexure bending stiffness */
  double ksf, kst;     /* N m/rad: spherical flexure bending, torsion */
  double g;            /* m/s^2 */
  prs_elastic elastic; /* counting convention of the elastic terms */
} prs_params;

#include "prs_names.h" /* prs_param_info: name tables of C structs */

extern const prs_param_info prs_param_table[];

void prs_params_default(prs_params *p);
prs_status prs_params_validate(const prs_params *p, prs_error *err);
const char *prs_elastic_name(prs_elastic e);
prs_status prs_elastic_parse(const char *name, prs_elastic *out, prs_error *err);

typedef struct {
  prs_params p;
  double OA[3][3];  /* OA_i (A8), rows i */
  double s0[3][3];  /* s_i0 = -OA_i/|OA_i| (A10) */
  double m0[3][3];  /* m_i0 (A19), normal of bar i's plane */
  double PBm[3][3]; /* PB_im (A2), platform frame */
  double nm[3][3];  /* n_im, l_im (A22) generalised to any alpha0: the bar */
  double lm[3][3];  /*   frame at home, in platform axes, so beta = 0 at home */
  double pz_home;   /* L sin(alpha0) */
  double s_home;    /* a - b - L cos(alpha0) */
  double elastic_factor; /* 1 (energy) or 2 (paper) */
} prs_model;

prs_status prs_model_init(prs_model *m, const prs_params *p, prs_error *err);

/* The platform pose: px, py, phi follow from psi, theta by (A6). */
typedef struct {
  double px, py, pz, psi, theta, phi;
} prs_pose;

/* (A6) */
void prs_parasitic(const prs_model *m, double psi, double theta, double *phi,
                   double *px, double *py);
/* Fills px, py, phi of a pose from its psi, theta. */
void prs_pose_complete(const prs_model *m, prs_pose *pose);
/* R = Ry(theta) Rx(psi) Rz(phi) (A3) */
void prs_rotation(double psi, double theta, double phi, double R[3][3]);

/* Inverse kinematics (A13), minus branch. Fails with PRS_EUNREACHABLE naming
 * the actuator when the discriminant is negative, PRS_EINVAL on NaN. */
prs_status prs_ik(const prs_model *m, double pz, double psi, double theta,
                  double s[3], prs_error *err);

/* Direct kinematics (A17) by Newton with the analytic Jacobian. guess may be
 * NULL (home). iters (may be NULL) receives the number of Newton steps. */
prs_status prs_fk(const prs_model *m, const double s[3], const prs_pose *guess,
                  prs_pose *out, int *iters, prs_error *err);

typedef struct {
  double s[3], sd[3];
  prs_pose pose;
  double R[3][3];
  double PB[3][3];   /* R PB_im, rows i */
  double B[3][3];    /* OB_i */
  double l[3][3];    /* l_i0 (A11) */
  double n0[3][3];   /* n_i0 = l_i0 x m_i0 (A20) */
  double alpha[3];   /* (A18) */
  double beta[3][3]; /* (A26): beta_mi, beta_ni, beta_li */
  double zG[3];      /* height of the bar centres */

  /* Jacobians (row-major, along s) and their time derivatives along sd */
  double Jplat[6][3], dJplat[6][3]; /* (v_P, omega_world) = Jplat sd   (10) */
  double Jalpha[3][3], dJalpha[3][3]; /* alpha_dot = Jalpha sd          (15) */
  double Jbar[3][4][3], dJbar[3][4][3]; /* (v_Gi, alpha_dot_i) = Jbar_i sd (20) */
  double Jbeta[3][3][3], dJbeta[3][3][3]; /* beta_dot_j = Jbeta_j sd   (28) */
  double Jq[3][3], dJq[3][3]; /* (psi,theta,phi)_dot = Jq sd            (41) */

  /* rates at sd */
  double vp[3], wp[3];  /* platform twist, world */
  double wb[3];         /* platform angular velocity in UVW (40) */
  double alphad[3];
  double betad[3][3];

  int fk_iters;
  int valid;   /* set once a configuration has been computed (warm start) */
  int rates;   /* derivatives were computed (sd given) */
} prs_state;

/* Computes everything at (s, sd). sd may be NULL (zero; derivatives skipped
 * and left zero). guess: initial pose for the direct kinematics; NULL uses
 * the state's previous pose when valid, home otherwise. */
prs_status prs_state_update(const prs_model *m, prs_state *st, const double s[3],
                            const double sd[3], const prs_pose *guess,
                            prs_error *err);

/* External wrench on the platform: force f in platform axes (UVW) applied at
 * point D, PD = at (platform axes, relative to P). (34) */
typedef struct {
  double f[3];
  double at[3];
} prs_wrench;

/* The separate contributions of (59). Their sum is F. */
typedef struct {
  double sliders[3];    /* M_i sdd                                  (52) */
  double bars[3];       /* inertia of the bars                      (58) */
  double plat_trans[3]; /* platform translation inertia             (39) */
  double plat_rot[3];   /* platform rotation inertia + gyroscopic   (47) */
  double revolute[3];   /* revolute flexures (x2 with elastic=paper) */
  double spherical[3];  /* spherical flexures (x2 with elastic=paper) */
  double gravity[3];    /* platform and bars                        */
  double external[3];   /* -(J^T wrench)                            (34) */
} prs_id_terms;
#define PRS_ID_NTERMS 8
extern const char *const prs_id_term_names[PRS_ID_NTERMS];

/* Inverse dynamics (59): slider forces F (N) at the state's (s, sd) for the
 * acceleration sdd. ext and terms may be NULL. The state must have rates
 * (prs_state_update with sd, possibly zero). */
void prs_inverse_dynamics(const prs_model *m, const prs_state *st,
                          const double sdd[3], const prs_wrench *ext,
                          double F[3], prs_id_terms *terms);

/* Mass matrix M(s), symmetric positive definite. */
void prs_mass(const prs_model *m, const prs_state *st, double M[3][3]);

/* Kinetic and potential energy (J). V counts gravity from z = 0 and the
 * flexures with the model's elastic convention (twice with "paper"). */
void prs_energy(const prs_model *m, const prs_state *st, double *T, double *V);

/* Forward dynamics: sdd = M^-1 (F - h(s, sd)). ext may be NULL. */
prs_status prs_forward_dynamics(const prs_model *m, const prs_state *st,
                                const double F[3], const prs_wrench *ext,
                                double sdd[3], prs_error *err);

/* Stiffness K = d(elastic + gravity forces)/ds at s (exact, through the
 * Jacobian derivatives), N/m. */
prs_status prs_stiffness(const prs_model *m, const double s[3], double K[3][3],
                         prs_error *err);

/* Modes of the mechanism linearised about s with free sliders:
 * K v = w^2 M v. freq in Hz ascending, shapes columns (M-normalised, sign
 * fixed so the largest component is positive). */
prs_status prs_modes(const prs_model *m, const double s[3], double freq[3],
                     double shapes[3][3], prs_error *err);

const char *prs_version(void);

#ifdef __cplusplus
}
#endif
#endif
