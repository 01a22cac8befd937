/* prs_profile.h — motion profiles: what to command, as a function of time.
 *
 * A profile maps t (s) to three commanded coordinates in one of two spaces:
 *   PRS_WORKSPACE  (pz [m], psi [rad], theta [rad]) — through IK to s;
 *   PRS_JOINT      (s1, s2, s3) [m] — slider positions directly.
 * Profiles are immutable, reference-counted trees built once (building may
 * allocate); prs_profile_eval allocates nothing, so the simulation and the
 * rig (issue 6) evaluate them from C at any t without Lua — except the
 * PRS_PROF_FUNC kind, whose callback is whatever the caller supplied (the
 * Lua binding calls a Lua function; the rig samples such a profile into a
 * table before it runs). Before its start a profile holds its first value,
 * after its end its last value. Concatenation requires continuity: a jump
 * in position is an infinite velocity, so it is refused when built.
 */
#ifndef PRS_PROFILE_H
#define PRS_PROFILE_H

#include "prs_model.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum { PRS_WORKSPACE = 0, PRS_JOINT = 1 } prs_space;
typedef enum {
  PRS_PROF_SINE,
  PRS_PROF_MULTISINE,
  PRS_PROF_CHIRP,
  PRS_PROF_MOVE,
  PRS_PROF_DWELL,
  PRS_PROF_TABLE,
  PRS_PROF_CONCAT,
  PRS_PROF_FUNC
} prs_profile_kind;
typedef enum { PRS_MOVE_TRAPEZOID = 0, PRS_MOVE_SCURVE = 1, PRS_MOVE_QUINTIC = 2 } prs_move_shape;

typedef struct prs_profile prs_profile;

/* one multi-sine component: axis 0..2 */
typedef struct {
  int axis;
  double amp, freq, phase; /* profile units, Hz, rad */
} prs_sine_comp;
/* amp, freq, phase (prs_names.h); the axis is a name or 1..3, read by the caller */
extern const prs_param_info prs_sine_comp_table[];

/* Callback of a PRS_PROF_FUNC profile: fill q at t; on failure return the
 * code with err set (the profile adds the time). */
typedef prs_status (*prs_profile_fn)(void *ud, double t, double q[3], prs_error *err);

/* q_i = offset_i + amp_i sin(2 pi freq_i t + phase_i), 0 <= t <= duration */
prs_profile *prs_profile_sine(prs_space sp, const double amp[3], const double offset[3], const double phase[3],
                              const double freq[3], double duration, prs_error *err);
/* q_i = offset_i + sum over components on axis i */
prs_profile *prs_profile_multisine(prs_space sp, const double offset[3], int n, const prs_sine_comp *c,
                                   double duration, prs_error *err);
/* q_i = offset_i + amp_i sin(phi(t)), the frequency going from f0 to f1 over
 * duration, linearly or geometrically (logarithmic = 1). */
prs_profile *prs_profile_chirp(prs_space sp, const double amp[3], const double offset[3], double f0, double f1,
                               double duration, int logarithmic, prs_error *err);
/* Point to point from q0 to q1 at rest, all axes on one synchronised path.
 * vmax, amax, jmax (per axis, profile units per s^k; 0 = no limit on that
 * axis) bound the motion: trapezoid uses vmax, amax; scurve (jerk-limited,
 * 7 segments) vmax, amax, jmax; quintic takes duration if > 0, else the
 * shortest duration within the limits. */
prs_profile *prs_profile_move(prs_space sp, const double q0[3], const double q1[3], prs_move_shape shape,
                              const double vmax[3], const double amax[3], const double jmax[3], double duration,
                              prs_error *err);
/* Hold q for duration. q == NULL: hold the end of the previous part (only
 * meaningful inside prs_profile_concat, which resolves it). */
prs_profile *prs_profile_dwell(prs_space sp, const double q[3], double duration, prs_error *err);
/* n points (t strictly increasing, finite), q row-major n x 3, linear
 * interpolation. */
prs_profile *prs_profile_table(prs_space sp, int n, const double *t, const double *q, prs_error *err);
/* A CSV file with a header: t and either pz,psi,theta (workspace) or
 * s_1,s_2,s_3 (joint; also s1.. and the log names s_cmd_i, pz_cmd, ...).
 * Errors name file:line:column. */
prs_profile *prs_profile_csv(const char *path, prs_error *err);
/* Parts are referenced (not copied); same space; continuous at the joins. */
prs_profile *prs_profile_concat(int n, prs_profile *const *parts, prs_error *err);
/* a .. b: the concatenation of the parts of a and of b, flattened, so the
 * parts are numbered left to right as written whatever the grouping (Lua's
 * .. groups from the right). A dwell without a position at the start stays
 * open: it holds the end of whatever a later join puts before it (an open
 * profile fails when evaluated). */
prs_profile *prs_profile_join(prs_profile *a, prs_profile *b, prs_error *err);
/* free_ud (may be NULL) is called when the last reference goes. */
prs_profile *prs_profile_func(prs_space sp, double duration, prs_profile_fn fn, void *ud, void (*free_ud)(void *),
                              prs_error *err);

prs_profile *prs_profile_ref(prs_profile *p);
void prs_profile_free(prs_profile *p); /* drops one reference; NULL ok */

prs_space prs_profile_space(const prs_profile *p);
prs_profile_kind prs_profile_kind_of(const prs_profile *p);
double prs_profile_duration(const prs_profile *p);
/* A one-line description ("sine workspace 2 s: pz 2 mm @ 0.5 Hz ..."). */
const char *prs_profile_describe(const prs_profile *p, char *buf, size_t n);

/* The one limit on how many samples a profile is cut into (p:sample,
 * p:check, the simulation's pre-run check): 1e7 samples = 10^4 s at the
 * default 1 ms, ~20 s of checking and 320 MB as a sampled log. Raised per
 * call by a max_samples option, never silently. */
#define PRS_PROFILE_MAX_SAMPLES 1e7
/* A move whose limits give a longer duration is refused (1e9 s, ~32 years:
 * such a move comes from a mistyped limit, and its segment times overflow
 * long before they mean anything). */
#define PRS_PROFILE_MAX_DURATION 1e9
/* *n = floor(duration / dt) + 1, the samples of p every dt over
 * [0, duration]; PRS_ELIMIT when that is above max_samples (0 =
 * PRS_PROFILE_MAX_SAMPLES), PRS_EINVAL for dt not finite and > 0. */
prs_status prs_profile_nsamples(const prs_profile *p, double dt, double max_samples, long *n, prs_error *err);

/* q at t (clamped to [0, duration]). Fails only for PRS_PROF_FUNC (callback
 * error) or a non-finite result. */
prs_status prs_profile_eval(const prs_profile *p, double t, double q[3], prs_error *err);

#ifdef __cplusplus
}
#endif
#endif
