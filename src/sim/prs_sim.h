/* prs_sim.h — the mechatronic simulation of Fig. 4, as one pure function.
 *
 *   profile(t) -> [IK] -> s_cmd -> position loop (every T_pos) -> velocity
 *   loop (every T_vel) -> current limit -> k_T i -> plant (three actuators
 *   (60) + the manipulator, coupled or decoupled, step h) -> s -> [DK] -> pose
 *
 * prs_sim_run is a function of (model, actuators, controller, profile,
 * options incl. seed) -> log and nothing else: no globals, no clock, no
 * date (the Lua binding stamps the date into the metadata afterwards), so
 * the same inputs give the same log bit for bit, and a sweep can be sharded
 * across processes. The whole time loop runs in C; the log is reserved
 * before the loop, so the loop allocates nothing (a Lua-function profile
 * calls back into Lua at every position sample).
 *
 * Timing: step k is at t = k h exactly (integer counting). At a position
 * sample (k % n_pos == 0) the profile is evaluated at t, the IK gives
 * s_cmd, and w_cmd = k_V (i_R s_cmd - th1) + k_ff i_R (s_cmd - s_cmd,prev) /
 * T_pos; at a velocity sample the current is updated; both are then held.
 * Row k of the log is the state at t = k h together with the commands and
 * current held over [t, t + h). The run starts at rest in static
 * equilibrium at the profile's first pose (the integrators hold the
 * static load), as a machine that has settled there.
 *
 * With cia402_timing (the rig in CSV on CiA 402 drives: the host closes
 * the position loop on the TPDO feedback of a SYNC, the drive closes the
 * velocity loop), a position sample at t_j (a SYNC: T_pos is a multiple
 * of the SYNC period T_sync, default T_pos) computes
 *   w_j = k_V (i_R s_cmd(t_j) - th1(t_j)) + k_ff w_ff,j
 * and the velocity loop uses w_j from the next SYNC, t_j + T_sync, on: one
 * SYNC period later than Fig. 4's loop. Torque and current are logged as
 * the drive reports them at the SYNC: tau(t - h), the value held over the
 * step before t.
 */
#ifndef PRS_SIM_H
#define PRS_SIM_H

#include "prs_actuator.h"
#include "prs_plant.h"
#include "prs_check.h"
#include "prs_controller.h"
#include "prs_log.h"
#include "prs_profile.h"

#ifdef __cplusplus
extern "C" {
#endif

/* What a study asks of a run, computed in C at the instants the log would
 * hold a row (every log_dt), so that a metrics-only run needs no log. The
 * errors are the true pose minus the commanded (pz m, psi and theta rad),
 * the motor angle's as the encoder reports it minus the commanded; torque
 * and current as logged (the current with its noise). */
typedef struct {
  double t_end;                            /* s: time of the last sample */
  double samples;                          /* samples taken (= the log's rows) */
  double err_rms[3], err_max[3];           /* pz, psi, theta */
  double motor_err_rms[3], motor_err_max[3]; /* rad, per axis */
  double torque_rms[3], torque_peak[3];    /* N m, per axis */
  double current_rms[3], current_peak[3];  /* A, per axis */
  double force_peak[3];                    /* N: the slider force the manipulator needs */
} prs_sim_metrics;

typedef struct {
  prs_coupling coupling; /* default PRS_COUPLED */
  double h;              /* s: step (default 0.5 ms; divides T_vel and T_pos) */
  double t_end;          /* s: 0 = the profile's duration */
  double log_dt;         /* s: log period, multiple of h (0 = every step) */
  int control;           /* 1 = cascaded control; 0 = motor torque zero */
  int check;             /* 1 = refuse a profile that fails prs_check_profile */
  prs_limits limits;     /* used when check = 1 */
  unsigned long long seed;
  double current_noise;  /* A rms, added to the logged (measured) current */
  double encoder_counts; /* counts per motor turn quantising th1 (0 = ideal) */
  /* CiA 402 cyclic synchronous timing, as the rig drives the machine in
   * CSV (see the top of this file): the host's position loop runs at SYNC
   * k on the feedback sampled at SYNC k, its velocity set-point (a
   * synchronous RPDO) takes effect at SYNC k+1; torque and current are
   * logged as the drive reports them in the TPDO at the SYNC: the value
   * acting over the step before t. 0 = Fig. 4's loop (applied at once). */
  int cia402_timing;
  double sync_period; /* s: SYNC period with cia402_timing (0 = T_pos; T_pos is a multiple of it) */
  /* the simulated machine (prs_plant.h; copied at the start of the run):
   * NULL = the model m with the actuators act and no effect */
  const prs_plant_desc *plant;
  /* Work limits (0 = the default): a run is refused before it starts when
   * t_end / h is above max_steps or the log would hold more than max_rows
   * rows (46 columns of 8 bytes each). */
  double max_steps; /* default PRS_SIM_MAX_STEPS */
  double max_rows;  /* default PRS_SIM_MAX_ROWS */
  /* Fast mode (doc/guide.md "Fast mode", error measured there): the
   * manipulator's kinematics and dynamics evaluated every
   * manipulator_every steps (0 = T_pos / h) and held between
   * (prs_plant_set_every), the logged pose and encoder pose moved along
   * the last evaluation's Jacobians instead of a direct kinematics.
   * manipulator_every > 1 needs fast. */
  int fast;
  double manipulator_every;
  /* Metrics only: no log is kept (*out = NULL, max_rows does not apply),
   * the encoder pose is not computed, *metrics is filled. */
  int metrics_only;
  prs_sim_metrics *metrics; /* filled when not NULL (with or without a log) */
  /* Reuse this log's memory (a study's points): it must have the
   * simulation's columns (a log of an earlier run); its rows and metadata
   * are replaced and *out = into. NULL = a new log. Not with metrics_only. */
  prs_log *into;
  /* polled at every position sample; nonzero stops the run with an error
   * naming the time (Ctrl-C at the prompt). NULL = never. */
  int (*cancel)(void *ud);
  void *cancel_ud;
  /* called beside cancel with the simulated time reached and the end (a
   * progress line); it must not touch the run. NULL = never. */
  void (*progress)(void *ud, double t, double t_end);
  void *progress_ud;
} prs_sim_opts;

/* 1e7 steps = 5000 s at the default h = 0.5 ms, about a minute of CPU */
#define PRS_SIM_MAX_STEPS 1e7
/* 2e6 log rows = 1000 s logged every 0.5 ms (or 10^4 s at log_dt = 5 ms),
 * about 0.74 GB */
#define PRS_SIM_MAX_ROWS 2e6
/* the largest current noise accepted (A rms) */
#define PRS_SIM_MAX_NOISE 1e3

void prs_sim_opts_default(prs_sim_opts *o);
/* The numeric and boolean fields of prs_sim_opts by name (h, t_end, log_dt,
 * control, check, current_noise, encoder_counts, cia402_timing,
 * sync_period, max_steps, max_rows, fast, manipulator_every,
 * metrics_only) for option readers;
 * coupling, seed and limits are not plain numbers and are read by the
 * caller. */
extern const prs_param_info prs_sim_opts_table[];

/* Runs the simulation and returns a new log in *out (caller frees with
 * prs_log_free; with into, *out = into; with metrics_only, NULL). When the check refuses the profile, returns PRS_EINVAL
 * with the first reasons in err and, when viol != NULL, up to max_viol of
 * them in viol with their count in *nviol. */
prs_status prs_sim_run(const prs_model *m, const prs_actuator_params act[3], const prs_controller_params *c,
                       const prs_profile *p, const prs_sim_opts *o, prs_log **out, prs_violation *viol,
                       int max_viol, int *nviol, prs_error *err);

/* ---- frequency response and bandwidth (freqresp.c) ------------------ */

/* The closed loop linearised about the pose (pz, psi, theta), coupled
 * plant, exactly as the simulation samples it (plant step h, velocity loop
 * T_vel, position loop T_pos, zero-order holds, backward-difference
 * feed-forward): for each frequency f[k] (Hz) the 3x3 complex response
 * from commanded to reached (pz, psi, theta), as the fundamental component
 * of the output sampled every h. H_re/H_im are nf x 3 x 3 (row-major:
 * [k][out][in]). */
prs_status prs_freqresp(const prs_model *m, const prs_actuator_params act[3], const prs_controller_params *c,
                        const double pose[3], double h, int nf, const double *f, double *H_re, double *H_im,
                        prs_error *err);

/* prs_freqresp as a log: column f (Hz), then mag_pz, phase_pz, mag_psi,
 * phase_psi, mag_theta, phase_theta (dB, deg) of the diagonal of H, the
 * phase unwrapped along f (no 360 deg jumps), with metadata source and pose.
 * *out is NULL on failure. */
prs_status prs_freqresp_log(const prs_model *m, const prs_actuator_params act[3], const prs_controller_params *c,
                            const double pose[3], double h, int nf, const double *f, prs_log **out, prs_error *err);

/* -3 dB bandwidth (Hz) of pz, psi, theta (the diagonal of H): the first
 * frequency (scanning up from 1 Hz in steps of 30 %, then bisecting)
 * where |H_jj(f)| < |H_jj(0)| / sqrt(2), relative to the static gain g0
 * (below 1: the position loop holds the motor angle, and the belt k_t
 * stretches under the flexures' force). g0s (may be NULL) receives it.
 * From the linearised loop (prs_freqresp; H(0) exact) ... */
prs_status prs_bandwidth_linear(const prs_model *m, const prs_actuator_params act[3],
                                const prs_controller_params *c, const double pose[3], double h, double bw[3],
                                double g0s[3], prs_error *err);
/* ... or from simulations: the static gain from a small settled step
 * (prs_static_gain), the gains from sines of amplitude amp[j] about pose,
 * each fitted by least squares over whole periods after settling. */
prs_status prs_bandwidth_sweep(const prs_model *m, const prs_actuator_params act[3],
                               const prs_controller_params *c, const double pose[3], const prs_sim_opts *o,
                               const double amp[3], double bw[3], double g0s[3], prs_error *err);
prs_status prs_static_gain(const prs_model *m, const prs_actuator_params act[3], const prs_controller_params *c,
                           const double pose[3], const prs_sim_opts *o, int j, double amp, double *gain,
                           prs_error *err);
/* |H_jj| of DOF j at f from a simulated sine (the sweep's kernel). */
prs_status prs_sine_gain(const prs_model *m, const prs_actuator_params act[3], const prs_controller_params *c,
                         const double pose[3], const prs_sim_opts *o, int j, double amp, double f, double *gain,
                         double *phase, prs_error *err);

#ifdef __cplusplus
}
#endif
#endif
