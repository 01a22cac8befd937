/* prs_actuator.h — the actuator of one axis (paper (60)) and the three
 * actuators with the manipulator as their load (the plant of Fig. 4).
 *
 * One axis: motor inertia J1 with viscous friction c1, joined by a torsional
 * spring k_t and damper c_t to the transmission inertia J2 (motor side):
 *
 *   J1 th1'' = tau_m - c1 th1' - k_t (th1 - th2) - c_t (th1' - th2')
 *   J2 th2'' =       + k_t (th1 - th2) + c_t (th1' - th2') - tau      (60)
 *
 * with tau = F / i_R the manipulator's slider force seen at the motor and
 * s = th2 / i_R. State x = (th1, w1, th2, w2), inputs u = (tau_m, tau).
 * The state-space form is written here from (60), not copied from the
 * printed (61), which has typesetting errors (see prs_actuator_ss).
 *
 * k_t is not in Table 1. The default is ASSUMED (see actuator.c and the
 * table below): the Igus belt's axial stiffness reflected to the motor,
 * k_t = k_belt / i_R^2 with k_belt = 2e5 N/m. Every parameter can be
 * overridden, and k_t is meant to be identified from measured torques.
 *
 * The plant (prs_plant) is the three actuators driving one manipulator,
 * in either coupling of Fig. 4:
 *   PRS_DECOUPLED  as the paper: the manipulator force is a disturbance
 *                  computed by the inverse dynamics (59) of the previous
 *                  step's reached motion (each axis keeping its own
 *                  constant inertia and stiffness in its model, for
 *                  stability — see plant_core.c, plant_stability.c);
 *   PRS_COUPLED    the manipulator's M(s) joins the load inertia and all
 *                  forces are taken at the current state (no lag).
 *
 * A simulated CiA 402 drive (src/can/drivesim) embeds this file and
 * prs_controller.h: the three drives share one prs_plant (one manipulator),
 * each drive runs its own loops from prs_controller.h on its axis and the
 * plant is stepped once per fixed period h for all three axes with the
 * three motor torques. prs_plant and prs_actuator_disc are constants built
 * once (they may allocate nothing, but discretisation calls the Eigen unit);
 * prs_plant_ws is the per-run workspace; prs_plant_step allocates nothing
 * and takes no lock.
 */
#ifndef PRS_ACTUATOR_H
#define PRS_ACTUATOR_H

#include "prs_model.h"

#ifdef __cplusplus
extern "C" {
#endif

/* One axis, SI units. Damping constants act on angular rates (N m s/rad;
 * Table 1 prints "Ns/m"). */
typedef struct {
  double J1;  /* kg m^2: motor rotor + gearbox, motor side          (Table 1) */
  double J2;  /* kg m^2: transmission, motor side                   (Table 1) */
  double c1;  /* N m s/rad: motor viscous friction                  (Table 1) */
  double ct;  /* N m s/rad: transmission damping                    (Table 1) */
  double kt;  /* N m/rad: transmission stiffness, motor side        (ASSUMED) */
  double iR;  /* rad/m: motor angle per slider metre, 2 pi 14 / 0.07 (Table 1) */
} prs_actuator_params;

/* Name, offset, unit, doc — same layout as prs_param_table; NULL-terminated.
 * The doc of kt says "ASSUMED". */
extern const prs_param_info prs_actuator_param_table[];

void prs_actuator_params_default(prs_actuator_params *p);
prs_status prs_actuator_params_validate(const prs_actuator_params *p, prs_error *err);

/* x = (th1, w1, th2, w2) in rad, rad/s */
enum { PRS_TH1 = 0, PRS_W1 = 1, PRS_TH2 = 2, PRS_W2 = 3 };

/* (60) solved for the accelerations: xd = f(x, tau_m, tau). J2_load (kg m^2,
 * >= 0) adds a constant load inertia to J2 (0 for (60) as printed). */
void prs_actuator_deriv(const prs_actuator_params *p, double J2_load, const double x[4], double tau_m,
                        double tau, double xd[4]);

/* Continuous state space x' = A x + B (tau_m, tau)^T of (60) with J2 + J2_load. */
void prs_actuator_ss(const prs_actuator_params *p, double J2_load, double A[4][4], double B[4][2]);

/* Stored energy: J1 w1^2/2 + J2 w2^2/2 + k_t (th1 - th2)^2/2 (J). */
double prs_actuator_energy(const prs_actuator_params *p, const double x[4]);

/* Exact zero-order-hold discretisation of (60) for a fixed step h, built
 * once with prs_la_expm: x_{k+1} = Ad x_k + Bd u_k. */
typedef struct {
  prs_actuator_params p;
  double J2_load, h;
  double Ad[4][4], Bd[4][2];
} prs_actuator_disc;

prs_status prs_actuator_discretise(prs_actuator_disc *d, const prs_actuator_params *p, double J2_load, double h,
                                   prs_error *err);
void prs_actuator_step(const prs_actuator_disc *d, double x[4], double tau_m, double tau);

/* Exact ZOH of x' = A x + B u (n states, k inputs, row-major, n + k <= 24):
 * expm([[A B], [0 0]] h) = [[Ad Bd], [0 I]]; the actuator's and the coupled
 * plant's discretisation. */
prs_status prs_zoh(int n, int k, const double *A, const double *B, double h, double *Ad, double *Bd,
                   prs_error *err);

/* ---- the plant: three actuators + the manipulator ---------------------- */

typedef enum { PRS_DECOUPLED = 0, PRS_COUPLED = 1 } prs_coupling;
const char *prs_coupling_name(prs_coupling c);
prs_status prs_coupling_parse(const char *name, prs_coupling *out, prs_error *err);

typedef struct {
  const prs_model *m;          /* not owned; must outlive the plant */
  prs_actuator_params act[3];
  prs_coupling coupling;
  double h;                    /* s: integration step */
  double s_ref[3];             /* m: reference pose of the linear part */
  double Mbar[3][3];           /* kg: M(s_ref) + diag(J2 iR^2) */
  double Kref[3][3];           /* N/m: prs_stiffness at s_ref */
  double Mref_diag[3];         /* kg: diagonal of M(s_ref) */
  double J2r[3];               /* kg: J2 iR^2, the transmission's inertia at the slider */
  /* decoupled: per axis (60) with J2 + M_ii(s_ref)/iR^2 and a spring
   * K_ii(s_ref)/iR^2 to ground, exact ZOH (see plant_core.c for why) */
  prs_actuator_disc disc[3];
  /* coupled: the 12-state LTI part (dth1, w1, ds, sd), inputs (tau_m, q) */
  double Ad[12][12], Bd[12][6];
  /* the same operator by columns, ABt[c][r] = [Ad Bd][r][c], which the step
   * multiplies; th_ref = iR s_ref, the motor angle at the reference (rad) */
  double ABt[18][12];
  double th_ref[3];
  /* The fast mode (prs_plant_set_every): the manipulator's kinematics and
   * dynamics are evaluated every `every` steps (0 or 1 = every step, the
   * exact plant); see plant_core.c, "Fast mode", for what is held between. */
  int every;
  double Mbar_inv[3][3]; /* fast mode: Mbar^-1 (set by prs_plant_set_every) */
  /* coupled, exact mode: the remainder q carries (Mbar M(s)^-1 - I) times
   * the belt force, which the explicit extrapolation makes unstable for a
   * stiff belt (plant_stability.c, "Stability"). The step was analysed at init:
   * with the mass mismatch mu = |Mbar M(s)^-1 - I| (max row sum) up to
   * mu_explicit the explicit remainder adds no growth; up to mu_implicit
   * the step with the belt part taken implicitly (trapezoid) is stable;
   * beyond, the step fails, advising h_hint (s; 0 = none found). */
  double Gb[3][3];       /* belt forces at the step's end per unit remainder input */
  double mu_explicit, mu_implicit, h_hint, f_belt;  /* f_belt: the belt mode's estimate (Hz) */
} prs_plant;

typedef struct {
  double x[3][4];    /* per axis (th1, w1, th2, w2), absolute */
  double s[3], sd[3], sdd[3]; /* reached slider motion (m, m/s, m/s^2) */
  double F[3];       /* slider force the manipulator needs (N), (59) */
  double tau_m[3];   /* motor torque applied over the last step (N m) */
  double q[3], q_prev[3]; /* the part of the manipulator force outside the
                           * LTI model (N), last two (held by extrapolation) */
  int have_prev;
  prs_state st;      /* manipulator workspace at (s, sd) */
  /* set by the caller before a step, held over it (0 after reset): an
   * external force on each slider along +s (N) that the forward dynamics
   * take in beside the transmission's (prs_plant.h puts friction and the
   * belt's nonlinear part here) */
  double f_ext[3];
  /* prs_plant.h's effect state: the drive's torque after saturation and
   * current lag over the last step (N m), and the lag's state */
  double tau_drive[3], tau_lag[3];
  /* fast mode (every > 1): steps since the last full evaluation (0 = st is
   * at the present s), and the lines that evaluation and the one before
   * draw until the next: the remainder q_e and its change dq_e (coupled),
   * the forces h(s, sd) at zero sdd, hv_e and dhv_e, the slider positions
   * s_e and ds_e, with M(s_e) in Mh (decoupled) */
  int since;
  double q_e[3], dq_e[3], hv_e[3], dhv_e[3], s_e[3], ds_e[3], Mh[3][3];
  /* coupled, exact mode: the scheme in use (0 explicit remainder, 1 belt
   * part implicit, switched to once mu exceeds the plant's mu_explicit and
   * kept), the last evaluation's D = Mbar M(s)^-1 - I and the one before
   * (the step takes D at its middle, 1.5 D - 0.5 D_prev), the belt forces
   * fb (N) and mu = |D| */
  int implicit;
  double Dm[3][3], Dm_prev[3][3], fb[3], mu;
} prs_plant_ws;

/* s_ref: the reference slider position (the decoupled coupling's constant
 * inertia is taken there; NULL = home). The decoupled coupling fails with
 * PRS_ELIMIT, naming a step that holds, where its step linearised at s_ref
 * grows while the machine does not (a stiff belt); the coupled one checks
 * its mismatch at each step instead (prs_plant_step). */
prs_status prs_plant_init(prs_plant *pl, const prs_model *m, const prs_actuator_params act[3], prs_coupling c,
                          double h, const double s_ref[3], prs_error *err);

/* At rest at s0 in static equilibrium: the springs k_t are preloaded by the
 * manipulator's static forces. tau0 (may be NULL) receives the motor torques
 * that hold this equilibrium. */
prs_status prs_plant_reset(const prs_plant *pl, prs_plant_ws *w, const double s0[3], double tau0[3],
                           prs_error *err);

/* Re-evaluates the manipulator after the caller changed a state at rest
 * (prs_plant.h moves the motor through the belt's backlash): the
 * remainder's history restarts there. */
prs_status prs_plant_refresh(const prs_plant *pl, prs_plant_ws *w, prs_error *err);

/* One step h with the motor torques tau_m held (zero-order hold). Fails
 * (PRS_ENOCONV / PRS_EUNREACHABLE) if the manipulator leaves its workspace. */
prs_status prs_plant_step(const prs_plant *pl, prs_plant_ws *w, const double tau_m[3], prs_error *err);

/* The fast mode: evaluate the manipulator (kinematics, mass matrix,
 * inverse dynamics) only every n steps (n <= 1: every step, the exact
 * plant). Between two evaluations the step keeps the LTI core exact and
 * extrapolates the remainder q along the line through the last two
 * evaluations (plant_core.c, "Fast mode"). Set it after prs_plant_init,
 * before reset. */
void prs_plant_set_every(prs_plant *pl, int n);

/* The platform pose at the present s: the manipulator state's when it is
 * current (always in the exact plant), else moved from the last
 * evaluation along its Jacobians (first order in s - s_e). */
void prs_plant_pose(const prs_plant_ws *w, prs_pose *out);
/* The same linear map for other slider positions s near the present ones
 * (the encoder's sliders, th1/iR): the pose at s to first order. */
void prs_plant_pose_at(const prs_plant_ws *w, const double s[3], prs_pose *out);

/* Total energy: manipulator T + V (prs_energy) + the actuators' energies. */
double prs_plant_energy(const prs_plant *pl, const prs_plant_ws *w);

#ifdef __cplusplus
}
#endif
#endif
