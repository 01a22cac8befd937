/* prs_controller.h — the cascaded control of one axis (paper Fig. 6).
 *
 *   position loop  P, k_V (1/s), on the motor encoder angle th1, sampled
 *                  every T_pos (5 ms, as the prototype's NI PXIe), with an
 *                  optional velocity feed-forward k_ff * w_cmd;
 *   velocity loop  PI, k_P (A s/rad), k_I (A/rad), on w1, sampled every
 *                  T_vel (default 0.5 ms, a 2 kHz drive velocity loop;
 *                  0 = every simulation step), output a current command;
 *   current loop   ideal (the drive's current loop is much faster): the
 *                  current is the command clamped to +-i_max, with
 *                  anti-windup by conditional integration; torque k_T i.
 * Every output is held (zero-order hold) until the next sample of its loop.
 *
 * The loops are separate functions because they run in different places:
 * a simulated CiA 402 drive (src/can/drivesim) runs the velocity loop and
 * the current limit itself at T_vel, and the position loop either on the
 * host (cyclic synchronous velocity: the host computes w_cmd every SYNC) or
 * on the drive (cyclic synchronous position: the drive calls
 * prs_ctl_position itself at its position period). The caller does the
 * scheduling by integer step counting, t = k h, a loop sampling when
 * k % n == 0 with n = T / h an exact integer (prs_ctl_ratio checks it), so
 * sampling instants never drift by float accumulation. Nothing allocates.
 */
#ifndef PRS_CONTROLLER_H
#define PRS_CONTROLLER_H

#include "prs_model.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
  double kV;    /* 1/s: position gain (Table 1: 65) */
  double kP;    /* A s/rad: velocity proportional gain (Table 1: 1) */
  double kI;    /* A/rad: velocity integral gain (Table 1: 8) */
  double kT;    /* N m/A: motor torque constant (Table 1: 0.0302) */
  double i_max; /* A: current limit (default 10 A, RE-40 class drive peak) */
  double T_pos; /* s: position loop period (default 5 ms) */
  double T_vel; /* s: velocity loop period (default 0.5 ms; 0 = every step) */
  double kff;   /* velocity feed-forward fraction, 0..1 (default 0) */
  double w_max; /* rad/s: velocity command limit (0 = none; default 0) */
} prs_controller_params;

extern const prs_param_info prs_controller_param_table[]; /* NULL-terminated */

void prs_controller_params_default(prs_controller_params *c);
prs_status prs_controller_params_validate(const prs_controller_params *c, prs_error *err);

typedef struct {
  double w_cmd;  /* rad/s: held output of the position loop */
  double integ;  /* rad: integral of the velocity error */
  double i_cmd;  /* A: held current (after the limit) */
  int saturated; /* the last velocity sample hit the current limit */
} prs_ctl_state;

/* Starts holding current i0 with zero velocity error (integrator preset),
 * so a run can start in equilibrium under a static load. */
void prs_ctl_reset(const prs_controller_params *c, prs_ctl_state *s, double i0);

/* Position loop sample: w_cmd = k_V (th_cmd - th_meas) + k_ff w_ff, limited
 * to +-w_max when w_max > 0. Held in s->w_cmd and returned. */
double prs_ctl_position(const prs_controller_params *c, prs_ctl_state *s, double th_cmd, double w_ff,
                        double th_meas);

/* Velocity loop sample over the period dt (T_vel, or the step when T_vel
 * = 0): e = w_cmd - w_meas, i = k_P e + k_I integ, clamped to +-i_max; the
 * integral advances by e dt unless that would push a saturated output
 * further into the limit. Held in s->i_cmd and returned (A). */
double prs_ctl_velocity(const prs_controller_params *c, prs_ctl_state *s, double w_meas, double dt);

/* Motor torque for the held current: k_T i (N m). */
double prs_ctl_torque(const prs_controller_params *c, const prs_ctl_state *s);

/* n = T / h as an integer when T is an integer multiple of h (relative
 * tolerance 1e-9); 1 when T == 0. Fails naming what when it is not. */
prs_status prs_ctl_ratio(double T, double h, const char *what, long *n, prs_error *err);

#ifdef __cplusplus
}
#endif
#endif
