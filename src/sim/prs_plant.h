/* prs_plant.h — the simulated machine: one plant, separate from the model
 * the controller uses, with the effects the paper's model leaves out.
 *
 * prs.sim, the drive simulator (prs.drivesim, prsh-drivesim) and the rig's
 * virtual bus all step THIS code: a plant description (prs_plant_desc: a
 * model with its as-built geometry, the three actuators (60), the effects
 * per axis, the measurement and a seed) is turned once into a constant
 * prs_plant_model (the exactly discretised linear cores of prs_actuator.h,
 * one per pattern of belt directions) and stepped with a per-run workspace
 * prs_plant_ws (Pinocchio's Model/Data split; nothing is allocated in the
 * step). A description made from a bare prs_model has every effect off:
 * stepping it is bit for bit the linear plant of prs_actuator.h.
 *
 * The effects, each off by default (0, or 1 for kt_neg):
 *
 *  Friction (motor: torque in N m against w1 in rad/s; slider: force in N
 *  against sd in m/s), a tanh-regularised Stribeck curve plus viscous,
 *    f(v) = [Fc + (Fs - Fc) exp(-(v/vs)^2)] tanh(v/eps) + Fv v
 *  (Coulomb Fc, static/breakaway Fs >= Fc, Stribeck velocity vs, viscous
 *  Fv, regularisation eps). Source: Stribeck's curve as in Armstrong-
 *  Helouvry, Dupont, Canudas de Wit, "A survey of models, analysis tools
 *  and compensation methods for the control of machines with friction",
 *  Automatica 30(7), 1994, eq. (2); the tanh regularisation as in Makkar et
 *  al., IEEE TAC 50(10), 2005. Why not LuGre (Canudas de Wit et al., IEEE
 *  TAC 40(3), 1995): its bristle state has a stiffness sigma0 ~ 1e5 per
 *  unit of force that an explicit step of 0.25-0.5 ms cannot carry, and the
 *  pre-sliding it adds (micrometres) is below the encoder's increment
 *  (1.2 um per count at 4096 counts); the static curve above is what a
 *  constant-velocity identification measures, and it is smooth at v = 0.
 *  Friction is evaluated at the start of each step and held over it
 *  (explicit): it settles without oscillation while h (Fs/eps + Fv) / J <= 1
 *  for the motor (J = J1) and h (Fs/eps + Fv) / m <= 1 for the slider
 *  (m = J2 iR^2 + M_ii at the reference pose); the model init refuses a
 *  steeper slope, naming it and what to change.
 *
 *  Belt stiffness by deflection and direction (the paper's "unexpected
 *  nonlinear behaviour of the linear belt drives"): with d = th1 - th2 the
 *  belt's deflection at the motor and d_e the deflection past the backlash,
 *    tau_belt = kt_dir (1 + k2 d_e^2) d_e + ct (w1 - w2)   (engaged)
 *    tau_belt = 0                                          (|d| <= b/2)
 *  kt_dir = kt, or kt kt_neg while the slider moves in -s. The direction
 *  part is piecewise linear and kept exact: one ZOH-discretised core per
 *  pattern of directions (8 when any kt_neg != 1). The rest, tau_belt
 *  minus the core's linear belt, acts on the motor (as a torque) and on
 *  the slider (as iR times it, through prs_plant_ws.f_ext, the external
 *  slider force the core's exact forward dynamics and its q remainder
 *  take in), held over the step.
 *
 *  Gearhead backlash: a dead band of total width b (rad at the motor)
 *  between the motor and the belt, the d_e above:
 *  d_e = d - b/2 (d > b/2), d + b/2 (d < -b/2), 0 inside (no contact, no
 *  damping). Source: the dead-zone model of Nordin & Gutman, "Controlling
 *  mechanical systems with backlash — a survey", Automatica 38, 2002,
 *  Section 2.1.
 *
 *  Current loop: a first-order lag of bandwidth f_c (Hz),
 *  tau' = 2 pi f_c (tau_cmd - tau), discretised exactly over the held step;
 *  the motor receives the lag's mean over the step. Phase -45 deg at f_c.
 *  Torque saturation: the command is clipped to +-tau_max before the lag
 *  (the drive limits its current set-point), so the torque never exceeds
 *  it.
 *
 *  Hard stops at s_rest -/+ stroke of the PLANT's geometry (its assembly
 *  configuration, not Table 1's nominal s_home): a spring-damper
 *  stop_k over + stop_c sd, seen through the motor shaft as before.
 *
 *  Measurement (not physics, applied where it is measured): the encoder's
 *  increments (encoder_counts per motor turn) and Gaussian noise on the
 *  reported torque (torque_noise, N m), from a generator seeded by seed. */
#ifndef PRS_PLANT_H
#define PRS_PLANT_H

#include <stdint.h>

#include "prs_actuator.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
  double coulomb;  /* Fc */
  double stribeck; /* Fs, the breakaway level (0: = Fc, no Stribeck peak) */
  double vs;       /* Stribeck velocity */
  double viscous;  /* Fv, on top of the actuator's c1 (motor) */
  double eps;      /* tanh regularisation velocity */
} prs_friction;

/* f(v) of the header, signed like v (a force opposing motion is -f(v)). */
double prs_friction_force(const prs_friction *f, double v);
/* Slope df/dv at v = 0 (the explicit step's stiffness): Fs/eps + Fv. */
double prs_friction_slope0(const prs_friction *f);

typedef struct {
  prs_friction motor;  /* N m vs rad/s */
  prs_friction slider; /* N vs m/s */
  double kt_neg;       /* -: belt stiffness factor while the slider moves in -s (1 = off) */
  double kt_k2;        /* 1/rad^2: kt(d) = kt (1 + k2 d^2) */
  double backlash;     /* rad at the motor: total dead band (0 = off) */
  double current_bw;   /* Hz: current loop bandwidth (0 = ideal) */
  double tau_max;      /* N m: torque saturation (0 = none) */
  double stroke;       /* m: hard stops at s_rest -/+ stroke (0 = none) */
  double stop_k;       /* N/m: hard stop stiffness */
  double stop_c;       /* N s/m: hard stop damping */
} prs_plant_effects;

/* The per-axis effects by name ("motor_coulomb", "slider_vs", "backlash",
 * ...), with units, docs and ranges. */
extern const prs_param_info prs_plant_effects_table[];
void prs_plant_effects_default(prs_plant_effects *fx); /* all off */

typedef struct {
  prs_model model;             /* geometry (as built) and masses */
  prs_actuator_params act[3];
  prs_plant_effects fx[3];
  double encoder_counts;       /* increments per motor turn seen by the loops (0 = ideal) */
  double torque_noise;         /* N m std of the reported torque (0 = off) */
  uint64_t seed;
} prs_plant_desc;

/* The plant-level fields by name: encoder_counts, torque_noise. */
extern const prs_param_info prs_plant_desc_table[];

/* The plant that is the model: m's geometry and masses, the actuators act
 * (NULL: Table 1's), no effect. */
void prs_plant_desc_from_model(prs_plant_desc *d, const prs_model *m, const prs_actuator_params act[3]);
prs_status prs_plant_desc_validate(const prs_plant_desc *d, prs_error *err);
int prs_plant_desc_has_effects(const prs_plant_desc *d); /* any effect or measurement on */

/* The constant plant. Holds the description by value and its cores point
 * into it: do not move a prs_plant_model after init (allocate it where it
 * stays). */
typedef struct {
  prs_plant_desc d;
  int ncores;          /* 1, or 8 (by direction pattern) when any kt_neg != 1 */
  prs_plant core[8];
  double lag_a[3];     /* exp(-2 pi f_c h) per axis (0 when ideal) */
  double lag_m[3];     /* (1 - lag_a) / (2 pi f_c h): the lag's mean over a step */
  int plain[3];        /* axis with no effect on its torque or slider: the torque passes */
} prs_plant_model;

/* Built once: validates d, discretises the cores (coupling c, step h,
 * linearised at s_ref, NULL = the plant's rest) and checks the explicit
 * friction slopes against h. */
prs_status prs_plant_model_init(prs_plant_model *pm, const prs_plant_desc *d, prs_coupling c, double h,
                                const double s_ref[3], prs_error *err);
/* At rest at s0 (NULL = the plant's rest) in static equilibrium (belt
 * preloaded through its backlash and nonlinearity, the lag settled on the
 * holding torque); tau0 (may be NULL) gets the holding motor torques. */
prs_status prs_plant_model_reset(const prs_plant_model *pm, prs_plant_ws *w, const double s0[3], double tau0[3],
                                 prs_error *err);
/* The slider positions s0 that a machine settled under motor-angle control
 * at th1 = iR s_cmd sits at: one fixed-point step s0 <- s_cmd - d(tau0)/iR
 * from the holding torques tau0 (the caller iterates with reset). */
void prs_plant_model_settle_step(const prs_plant_model *pm, const double s_cmd[3], const double tau0[3],
                                 double s0[3]);
/* One step h with the commanded motor torques tau_cmd held: saturation,
 * current lag, friction, belt nonlinearity and backlash, hard stops, then
 * the linear core of the present direction pattern. */
prs_status prs_plant_model_step(const prs_plant_model *pm, prs_plant_ws *w, const double tau_cmd[3],
                                prs_error *err);
/* The fast mode of every core (prs_plant_set_every: the manipulator
 * evaluated every n steps; n <= 1 = exact). Call before reset. */
void prs_plant_model_set_every(prs_plant_model *pm, int n);
/* The motor angle of axis i as its encoder reports it (whole increments
 * when encoder_counts > 0). counts > 0 overrides the plant's. */
double prs_plant_model_angle(const prs_plant_model *pm, const prs_plant_ws *w, int i, double counts);

/* ---- the effect laws (plant_effects.c) ------------------------------- */
/* Belt torque (motor side) at deflection d and rate dd for the direction's
 * stiffness kt_dir: the header's law. */
double prs_plant_belt_torque(const prs_plant_effects *fx, double kt_dir, double ct, double d, double dd);
/* Its static inverse: the deflection d >= b/2 (or <= -b/2) that carries
 * torque tau at rest (Newton on the cubic; exact tau/kt when linear). */
double prs_plant_belt_deflection(const prs_plant_effects *fx, double kt, double tau);

#ifdef __cplusplus
}
#endif
#endif
