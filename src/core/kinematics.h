/* kinematics.h — what the direct kinematics hands to the state update
 * (private to src/core).
 *
 * The FK's last residual evaluation, at the converged pose, has already
 * computed the rotation, its angles' sines and cosines and the bars' vectors
 * C_i -> B_i: exactly what prs_state_update needs first. Handing them over
 * saves the state update six sincos and one pass over the legs; its results
 * are those of recomputing them, to rounding. */
#ifndef PRS_KINEMATICS_H
#define PRS_KINEMATICS_H

#include "prs_model.h"

typedef struct {
  double cps, sps, cth, sth, cph, sph; /* cos, sin of psi, theta, phi of the pose */
  double R[3][3];                      /* Ry(theta) Rx(psi) Rz(phi) from them */
  double PB[3][3];                     /* R PB_im, rows i */
  double CB[3][3];                     /* C_i -> B_i, rows i */
} prs_fk_frame;

/* prs_fk, and the frame of the converged pose in fr. */
prs_status prs_fk_frame_solve(const prs_model *m, const double s[3], const prs_pose *guess, prs_pose *out, int *iters,
                              prs_fk_frame *fr, prs_error *err);

#endif
