/* prs_model.h — the model of the compliant 3PRS manipulator.
 *
 * Two structs, as Pinocchio splits Model and Data:
 *   prs_model  constants: parameters (Table 1), the per-leg geometry of the
 *              as-built machine, and everything derived from them once
 *              (the flexures' rest angles and frames, the home pose).
 *   prs_state  a workspace for one configuration (s, sd): the pose from the
 *              direct kinematics, the passive coordinates, every Jacobian and
 *              its time derivative along sd. Filled by prs_state_update();
 *              read by the dynamics functions. No allocation anywhere.
 *
 * Conventions (see README "Conventions"): SI units; fixed frame XYZ at the
 * centre of the revolute-joint plane, X along OA_1, Z up (gravity along -Z);
 * R = Ry(theta) Rx(psi) Rz(phi) (A3); s_i measured from A_i along s_i0
 * (toward the centre); IK takes the minus branch of (A13). Matrices are
 * row-major double arrays.
 *
 * Geometry (issue 12). Leg i is A_i (the point of slider i's line where
 * s_i = 0, base frame), the slider's unit direction s_i0, the revolute axis
 * m_i0, the bar length L_i and the spherical-joint centre PB_i in the
 * platform frame UVW. With C_i = A_i + s_i s_i0 and B_i = P + R PB_i the
 * mechanism is the six constraints
 *     |B_i - C_i| = L_i                 (A15) per leg: the bar's length
 *     (B_i - C_i) . m_i0 = 0            (A5)  per leg: the bar lies in the
 *                                             plane through C_i normal to m_i0
 * Table 1's geometry (prs_geometry_nominal) is symmetric: then the planarity
 * conditions are (A5) and give px, py, phi in closed form (A6), and the
 * solvers are the paper's (A13), (A17) in three unknowns ("symmetric", the
 * fast path, flag computed at init). Any other geometry takes the general
 * path: the IK solves the three planarity conditions for px, py, phi by
 * Newton with s_i from (A13) inside; the FK solves all six constraints for
 * the six pose coordinates by Newton. The Jacobians and the dynamics are the
 * same code on both paths, built from the constraint matrix J_P (4, 8), whose
 * right-hand side J_S gains the term (m_i0 . s_i0) in its planarity rows when
 * the revolute axis is not perpendicular to the slider (see jacobians.c for
 * the three other places the symmetry had hidden).
 *
 * Passive angles. alpha_i is the revolute angle of bar i in its plane,
 * measured from the slider direction projected into that plane (the paper's
 * (A18) when m_i0 is perpendicular to s_i0). The flexures are undeformed at
 * the as-built machine's assembly configuration (prs_geometry.s_rest, by
 * default Table 1's home s on every slider), NOT at nominal angles: the rest
 * angles alpha_rest_i and the spherical joints' rest frames (m_im, n_im,
 * l_im, platform axes) are computed at init from the as-built geometry at
 * that configuration, so alpha = alpha_rest and beta = 0 there.
 *
 * Parameterisation (prs_geometry, names in prs_geometry_table). Per leg
 * 11 numbers: A_i (3), s_i0 (2: a direction, normalised at init), m_i0
 * (2, likewise), L_i (1), PB_i (3); 33 in all. C_i is the point where the
 * revolute axis meets the bar's plane, so A_i + s s_i0 is the path of that
 * point (not of the slider's centre line): an axis offset of the bar from
 * the slider is A_i's component along m_i0. s_rest (3) moves no kinematics,
 * only the flexures' rest state. Redundant by construction:
 *  - the base frame (6): a rigid motion of all A_i, s_i0, m_i0 together is
 *    the same machine seen from another base frame; likewise the platform
 *    frame (6): a rigid motion of all PB_i is the same platform with another
 *    reference point P and axes UVW. When poses are measured in frames fixed
 *    by the instrument and the target, these 12 are what the measurement
 *    defines (identifiable); when those frames are free (identified with the
 *    rest), 12 combinations of the geometry are not, and a convention must
 *    fix them (e.g. P at the centroid of the B_i, U toward B_1, W normal to
 *    their plane; X, Y, Z likewise from the A_i and the s_i0). Gravity is
 *    along -Z of the base frame: a tilt of the base frame is seen by the
 *    dynamics (its gravity terms), never by the kinematics;
 *  - A_i's component along s_i0 (3) is an encoder offset: s_i -> s_i + d
 *    with A_i -> A_i - d s_i0 is the same machine, so it and the encoder
 *    zero cannot both be identified;
 *  - the lengths of s_i0 and m_i0 (6 of the 39 numbers of the table) are
 *    not parameters: the vectors are normalised.
 * That leaves 33 - 12 - 3 = 18 identifiable combinations when both frames
 * and the encoder zeros are free, 21 with the encoder zeros known; 30 and 33
 * when both frames are fixed by the measurement. The scale between encoder and slider
 * (i_R) is the actuator's (prs_actuator_params), not the core's.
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

/* The platform pose: P in the base frame, R = Ry(theta) Rx(psi) Rz(phi).
 * px, py, phi follow from pz, psi, theta by the planarity conditions ((A6)
 * when symmetric). */
typedef struct {
  double px, py, pz, psi, theta, phi;
} prs_pose;

/* The as-built geometry, by name (prs_geometry_table: "A1.x", "s0_2.y",
 * "m0_3.z", "L1", "PB2.u", "s_rest3", "force_general"). Directions need
 * not be unit vectors (normalised at init, within 10% of unit length). */
typedef struct {
  double A[3][3];    /* m, base XYZ: A_i, where C_i is at s_i = 0 */
  double s0[3][3];   /* -, base: slider i's direction (s_i grows along it) */
  double m0[3][3];   /* -, base: revolute axis i, normal of bar i's plane */
  double L[3];       /* m: bar length C_i B_i */
  double PB[3][3];   /* m, platform UVW: spherical-joint centre B_i from P */
  double s_rest[3];  /* m: sliders at the assembly configuration (flexures at rest) */
  int force_general; /* 1: the general path even for Table 1's geometry (tests, benchmarks) */
} prs_geometry;

extern const prs_param_info prs_geometry_table[];

/* Table 1's geometry for parameters p: A_i = a (cos, sin, 0) at 0, +-120 deg
 * (A8), s_i0 = -A_i/a (A10), m_i0 = ez x s_i0 (A19), L_i = L, PB_i (A2),
 * s_rest_i = a - b - L cos(alpha0). */
void prs_geometry_nominal(const prs_params *p, prs_geometry *g);

typedef struct {
  prs_params p;
  prs_geometry g;   /* the geometry as given (Table 1's by default) */
  int symmetric;    /* g is Table 1's exactly: closed forms (A6, A13, A17) */
  double OA[3][3];  /* A_i (A8 when symmetric), rows i */
  double s0[3][3];  /* s_i0, unit (A10) */
  double m0[3][3];  /* m_i0, unit (A19), normal of bar i's plane */
  double PBm[3][3]; /* PB_im (A2), platform frame */
  double Lb[3];     /* bar lengths L_i */
  double ms[3];     /* m_i0 . s_i0 (0 when the axis is perpendicular to the slider) */
  double sp[3][3];  /* s_i0 projected into bar i's plane, unit: alpha = 0 along it */
  double up[3][3];  /* sp_i x m_i0: alpha = 90 deg along it (ez when symmetric) */
  double mm[3][3];  /* the spherical joints' rest frames: the bar frame at the */
  double nm[3][3];  /*   assembly configuration in platform axes, so beta = 0 */
  double lm[3][3];  /*   there (m_im, n_im, l_im of A22 generalised) */
  double alpha_rest[3]; /* rad: revolute angles at the assembly configuration */
  double alpha_rest_cs[3][2]; /* their cosines and sines (the state update measures alpha from them) */
  prs_pose home;    /* the assembly configuration's pose (FK at g.s_rest) */
  double pz_home;   /* home.pz (L sin(alpha0) when symmetric) */
  double s_home;    /* Table 1's home slider position a - b - L cos(alpha0) */
  double elastic_factor; /* 1 (energy) or 2 (paper) */
} prs_model;

/* Table 1's geometry (symmetric). */
prs_status prs_model_init(prs_model *m, const prs_params *p, prs_error *err);
/* An as-built geometry g (NULL: Table 1's). Fails with PRS_EINVAL naming
 * the entry (non-finite, zero direction, axis more than 10 deg from
 * perpendicular to its slider, L_i <= 0) or with the FK's error when the
 * assembly configuration s_rest cannot be assembled in the IK's mode. */
prs_status prs_model_init_geometry(prs_model *m, const prs_params *p, const prs_geometry *g, prs_error *err);


/* Parasitic motions phi, px, py at (psi, theta): (A6) when symmetric. With
 * an as-built geometry they depend on pz too and are evaluated at the home
 * height pz_home (use prs_ik_pose for another pz); NaN when unreachable. */
void prs_parasitic(const prs_model *m, double psi, double theta, double *phi,
                   double *px, double *py);
/* Fills px, py, phi of a pose from its pz, psi, theta (NaN when the pose is
 * unreachable with an as-built geometry; prs_ik_pose says why). */
void prs_pose_complete(const prs_model *m, prs_pose *pose);
/* R = Ry(theta) Rx(psi) Rz(phi) (A3) */
void prs_rotation(double psi, double theta, double phi, double R[3][3]);

/* Inverse kinematics (A13), minus branch. Fails with PRS_EUNREACHABLE naming
 * the actuator when the discriminant is negative or when the pose belongs to
 * the other assembly mode (a bar pointing down: the mirror configuration
 * below the base, e.g. pz < 0); PRS_EINVAL on NaN. */
prs_status prs_ik(const prs_model *m, double pz, double psi, double theta,
                  double s[3], prs_error *err);
/* The same from pose->pz, psi, theta; also fills pose->px, py, phi. */
prs_status prs_ik_pose(const prs_model *m, prs_pose *pose, double s[3], prs_error *err);

/* Direct kinematics by Newton with the analytic Jacobian: (A17) in (pz,
 * psi, theta) when symmetric, all six constraints in the six pose
 * coordinates otherwise. guess may be NULL (home). iters (may be NULL)
 * receives the number of Newton steps. */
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
  double alpha[3];   /* revolute angles (A18), in the bar's plane */
  double beta[3][3]; /* (A26): beta_mi, beta_ni, beta_li */
  double zG[3];      /* height of the bar centres (C_i + B_i)/2 */

  /* Jacobians (row-major, along s) and their time derivatives along sd */
  double Jplat[6][3], dJplat[6][3]; /* (v_P, omega_world) = Jplat sd   (10) */
  double Jalpha[3][3], dJalpha[3][3]; /* alpha_dot = Jalpha sd          (15) */
  double Jbar[3][4][3], dJbar[3][4][3]; /* (v_Gi, alpha_dot_i) = Jbar_i sd (20) */
  double Jbeta[3][3][3], dJbeta[3][3][3]; /* beta_dot_j = Jbeta_j sd   (28) */
  double Jq[3][3], dJq[3][3]; /* (psi,theta,phi)_dot = Jq sd            (41) */
  double JRb[3][3]; /* R^T J_plat,R: the angular velocity in UVW per sd (40) */

  /* rates at sd */
  double vp[3], wp[3];  /* platform twist, world */
  double wb[3];         /* platform angular velocity in UVW (40) */
  double alphad[3];
  double betad[3][3];
  /* velocity-product accelerations: dJplat sd and dJbar_i sd, what the
   * dynamics read of the derivatives (zero without sd) */
  double aplat[6];
  double abar[3][4];

  int fk_iters;
  int valid;   /* set once a configuration has been computed (warm start) */
  int rates;   /* derivatives were computed (sd given) */
  unsigned parts; /* the optional parts computed (PRS_STATE_*) */
} prs_state;

/* Computes everything at (s, sd). sd may be NULL (zero; derivatives skipped
 * and left zero). guess: initial pose for the direct kinematics; NULL uses
 * the state's previous pose when valid, home otherwise. Fails with
 * PRS_EINVAL naming sd when the rates overflow (|sd| ~ 1e154 and above). */
prs_status prs_state_update(const prs_model *m, prs_state *st, const double s[3],
                            const double sd[3], const prs_pose *guess,
                            prs_error *err);

/* The optional parts of a state update. What the dynamics read
 * (prs_inverse_dynamics, prs_mass, prs_energy, prs_forward_dynamics: the
 * pose, passive coordinates, Jacobians, rates and aplat, abar) and the warm
 * start of the next step (pose, Jplat, Jq) are always computed; the
 * Jacobians' time derivatives, which only prs_stiffness and the Lua state
 * read, are optional:
 *   PRS_STATE_DJ      dJplat, dJalpha, dJbar
 *   PRS_STATE_DJBETA  dJbeta (implies PRS_STATE_DJ)
 *   PRS_STATE_DJQ     dJq (implies PRS_STATE_DJ)
 * PRS_STATE_DYNAMICS (none of them) is what a simulation step needs. */
#define PRS_STATE_DJBETA 1u
#define PRS_STATE_DJQ 2u
#define PRS_STATE_DJ 4u
#define PRS_STATE_ALL (PRS_STATE_DJ | PRS_STATE_DJBETA | PRS_STATE_DJQ)
#define PRS_STATE_DYNAMICS 0u

/* prs_state_update computing only the given parts beyond the dynamics'
 * (PRS_STATE_ALL: prs_state_update itself). Every field computed is
 * bit-identical to prs_state_update's; an optional part not computed is
 * NaN (so that a reader that needed it fails loudly), zero when sd is NULL
 * as every derivative; st->parts says which were. The check of a huge sd
 * covers the derivatives computed: the matrices (linear in sd, |sd| ~ 1e305)
 * when any is asked for, as prs_state_update, else aplat and abar
 * (quadratic, |sd| ~ 1e154), whose overflow the dynamics would otherwise
 * meet as forces that are not finite (prs_id_check). */
prs_status prs_state_update_parts(const prs_model *m, prs_state *st, const double s[3], const double sd[3],
                                  const prs_pose *guess, unsigned parts, prs_error *err);

/* The first order of the kinematics about st: q += [J_plat,T; J_q] ds, the
 * pose ds of slider travel away moved along st's Jacobians (every warm
 * start and between-evaluation pose of the plant, and prs_fk_near's first
 * guess). st must be valid. */
void prs_state_move(const prs_state *st, const double ds[3], prs_pose *q);

/* Direct kinematics at sliders s near a computed state st (micrometres to
 * a millimetre from st->s: the encoder's sliders beside the true ones, a
 * belt's stretch away), prs_fk's result to rounding at a fraction of its
 * cost: started from guess, or (NULL) from st's pose moved along its
 * Jacobians, a chord
 * iteration on them (no Jacobian evaluated: the loop-closure Jacobian's
 * inverse is dq/ds diag(1 / l_i.s_i0) at st), stopped after a step below
 * 1e-13 that contracted; anything else (no convergence, the general
 * geometry, st not valid) is prs_fk from the best point reached. Same
 * errors as prs_fk. iters (may be NULL): the chord steps taken (prs_fk's
 * Newton steps added when it fell back). */
prs_status prs_fk_near(const prs_model *m, const prs_state *st, const double s[3], const prs_pose *guess,
                       prs_pose *out, int *iters, prs_error *err);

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
 * (prs_state_update with sd, possibly zero). F is not finite when sdd or the
 * wrench is (or overflows, |sdd| ~ 1e300): prs_id_check says so. */
void prs_inverse_dynamics(const prs_model *m, const prs_state *st,
                          const double sdd[3], const prs_wrench *ext,
                          double F[3], prs_id_terms *terms);

/* h(s, sd) of (59): the slider forces at sdd = 0 without a wrench (the
 * velocity-product, elastic and gravity forces), what a simulation step
 * reads beside M(s). Bit-identical to prs_inverse_dynamics(m, st, zero,
 * NULL, h, NULL), without its products by the zero sdd. */
void prs_bias(const prs_model *m, const prs_state *st, double h[3]);

/* PRS_EINVAL naming the inputs (s, sd, sdd, wrench) when F is not finite. */
prs_status prs_id_check(const prs_state *st, const double sdd[3], const prs_wrench *ext, const double F[3],
                        prs_error *err);

/* Mass matrix M(s), symmetric positive definite. */
void prs_mass(const prs_model *m, const prs_state *st, double M[3][3]);

/* Kinetic and potential energy (J). V counts gravity from z = 0 and the
 * flexures with the model's elastic convention (twice with "paper"). */
void prs_energy(const prs_model *m, const prs_state *st, double *T, double *V);

/* Forward dynamics: sdd = M^-1 (F - h(s, sd)). ext may be NULL. Fails with
 * PRS_EINVAL naming F or the state when sdd is not finite. */
prs_status prs_forward_dynamics(const prs_model *m, const prs_state *st,
                                const double F[3], const prs_wrench *ext,
                                double sdd[3], prs_error *err);

/* Stiffness K = d(elastic + gravity forces)/ds at s (exact, through the
 * Jacobian derivatives), N/m. */
prs_status prs_stiffness(const prs_model *m, const double s[3], double K[3][3],
                         prs_error *err);

/* Modes of the mechanism linearised about s with free sliders:
 * K v = w^2 M v. freq in Hz ascending, shapes columns (M-normalised, sign
 * fixed so the largest component is positive). A negative eigenvalue means
 * the configuration is unstable (gravity beats the flexures, e.g. kr = ksf
 * = kst = 0): that is PRS_ESINGULAR with the divergence rate in the message,
 * never a negative frequency (eigenvalues above -1e-9 of the largest are
 * rounding and count as 0). */
prs_status prs_modes(const prs_model *m, const double s[3], double freq[3],
                     double shapes[3][3], prs_error *err);

const char *prs_version(void);

#ifdef __cplusplus
}
#endif
#endif
