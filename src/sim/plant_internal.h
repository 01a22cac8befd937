/* plant_internal.h — what plant_core.c (the plant of Fig. 4 and its step)
 * and plant_stability.c (the step analysed at init) share. Not an API: the
 * plant's interface is prs_actuator.h. */
#ifndef PRS_PLANT_INTERNAL_H
#define PRS_PLANT_INTERNAL_H

#include "prs_actuator.h"

/* the largest mass mismatch |Mbar M(s)^-1 - I| the coupled check covers */
#define PRS_PLANT_MU_MAX 0.2

/* the coupled plant's LTI part, continuous (12 states, inputs tau_m, q) */
void prs_plant_coupled_ss(const prs_plant *pl, double A[12][12], double B[12][6]);
/* its ZOH at pl->h into pl->Ad, Bd, ABt */
prs_status prs_plant_coupled_discretise(prs_plant *pl, prs_error *err);
/* the decoupled per-axis models at step h (pl->disc, or a trial step's) */
prs_status prs_plant_decoupled_discretise(const prs_plant *pl, double h, prs_actuator_disc disc[3], prs_error *err);
/* at init: the coupled scheme's levels and step hint; the decoupled step's
 * refusal where it grows (plant_stability.c) */
prs_status prs_plant_coupled_stability(prs_plant *pl, prs_error *err);
prs_status prs_plant_decoupled_stability(prs_plant *pl, prs_error *err);

#endif
