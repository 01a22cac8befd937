/* prs_plant_file.h — a plant (prs_plant.h) as a file of the machine's
 * parameter-file family (prs_calfile.h: [section] and key = value, read by
 * the calibration file's bounded parser, errors "file:line: what").
 *
 *   [kinematic]   the plant's as-built geometry as the 33 geometry
 *                 parameters of prs_kcal.h (so prs.model{calibration =
 *                 file} gives the same geometry), %.17g
 *   [dynamic]     model.<name> (prs_param_table, and model.elastic),
 *                 geometry.s_rest<i>, geometry.force_general,
 *                 axis<i>.<name> for the actuator (J1 J2 c1 ct kt iR) and
 *                 the effects (prs_plant_effects_table), i = 1..3
 *   [drive]       plant.encoder_counts, plant.torque_noise, plant.seed
 *
 * Loading starts from the plant that is Table 1's model and replaces what
 * the file gives. A key with one of these prefixes that is not known is an
 * error naming its line (a misspelt "axis1.backlsh" must not be read as
 * nothing); other keys of [dynamic] and [drive] (the identification's, the
 * drive set-up's) are left alone. Every value is range-checked as the name
 * tables say. */
#ifndef PRS_PLANT_FILE_H
#define PRS_PLANT_FILE_H

#include "prs_plant.h"

#ifdef __cplusplus
extern "C" {
#endif

prs_status prs_plant_save(const prs_plant_desc *d, const char *path, prs_error *err);
prs_status prs_plant_load(const char *path, prs_plant_desc *d, prs_error *err);

#ifdef __cplusplus
}
#endif
#endif
