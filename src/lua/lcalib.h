/* lcalib.h — what the prs.calib binding files share (private to
 * src/lua/lcalib*.c).
 *
 * The readers of the options every calibration function takes the same
 * way (free, sigma, columns), the data set, and the values they return
 * alike (a pose column table, a geometry, the calibrated model), so that
 * kinematic, design, measure and residuals read "sigma" or a data set
 * with one piece of code and one set of messages. Each file exports its
 * documented functions as a prs_lua_fn array that prs_lua_open_calib
 * (lcalib.c) registers. */
#ifndef PRS_LCALIB_H
#define PRS_LCALIB_H

#include "prs_kcal.h"
#include "prs_lua.h"

#define PRS_LCALIB_REPORT_MT "prs.calib.report" /* a report table: __tostring prints its summary */
#define PRS_LCALIB_CTOR_KEY "prs.calib.model"   /* registry: the prs.model constructor */

/* free = "geometry offset" or {"L", "A1.x"} of the table at t into free
 * (prs_kcal_select's default when absent). */
void prs_lcalib_read_free(lua_State *L, int t, const char *fn, unsigned char free[PRS_KC_NPAR]);
/* The per-column standard deviations t[key] ({px = ..., psi = ...}; the
 * defaults 1 um, 5 urad when t is 0 or t[key] absent); zero_ok allows 0
 * (an instrument's noise). */
void prs_lcalib_read_sigma(lua_State *L, int t, const char *key, int zero_ok, const char *fn, double sigma[PRS_KC_NCOL]);
/* columns = {"pz", "psi", "theta"} of the table at t: the measured columns
 * into mask (left as it is when absent). */
void prs_lcalib_read_columns(lua_State *L, int t, const char *fn, unsigned char mask[PRS_KC_NCOL]);

/* A data set: encoders s and measured poses y (NaN = not measured). */
typedef struct {
  int n;
  double (*s)[3], (*y)[PRS_KC_NCOL];
  char name[256];
} prs_lcalib_data;
/* The data at idx: a prs.log or a CSV path (s_i or s_enc_i, and any of
 * px..phi). The arrays are owned by the userdata left on the stack (freed
 * when it is collected, also when this raises). */
prs_lcalib_data *prs_lcalib_read_data(lua_State *L, int idx, const char *fn);

/* {px = v[0], ..., phi = v[5]}, the finite ones */
void prs_lcalib_push_cols(lua_State *L, const double *v);
/* The geometry in the core's names (prs_geometry_table: A1.x, L1, ...) */
void prs_lcalib_push_geometry(lua_State *L, const prs_geometry *g);
/* The calibrated model: prs.model(model at midx's params + geometry = g),
 * by the model's own constructor (its userdata is lmodel.c's alone). */
void prs_lcalib_push_model(lua_State *L, int midx, const prs_geometry *g);

/* The full vector th with the [kinematic] values of the calibration file
 * at path (lcalib_file.c); th holds the values of what the file does not
 * give. Raises naming fn. */
void prs_lcalib_calfile_theta(lua_State *L, const char *path, double th[PRS_KC_NPAR], const char *fn);

/* the documented functions of each file, NULL-terminated */
extern const prs_lua_fn prs_lcalib_kinematic_fns[]; /* kinematic, residuals */
extern const prs_lua_fn prs_lcalib_design_fns[];    /* design */
extern const prs_lua_fn prs_lcalib_file_fns[];      /* save, load, rig_options */
extern const prs_lua_fn prs_lcalib_measure_fns[];   /* measure, perturb */

#endif
