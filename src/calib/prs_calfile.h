/* prs_calfile.h — the calibration file: one text file that describes one
 * machine, for a person to read and diff, and for prsh to load without
 * running any code.
 *
 *   # comment (anywhere after blanks; a value ends at '#')
 *   [kinematic]
 *   data = cmm-2026-12-15.csv
 *   L1 = 0.109312345 +- 8.1e-07
 *   A1.z = 0.000000000
 *   [dynamic]        reserved for the dynamic identification
 *   [drive]          reserved for the drive set-up
 *
 * Grammar: lines of at most PRS_CALFILE_LINE bytes; a section header
 * "[name]" with name one of kinematic, dynamic, drive; "key = value" with
 * key [A-Za-z_][A-Za-z0-9_.]* (at most 63 bytes) and value printable text
 * (at most 255 bytes, blanks trimmed); blank and comment lines. Anything
 * else, a key before any section, a duplicate key in a section, a NUL or
 * control byte, a file over PRS_CALFILE_SIZE is an error "file:line: what".
 * [dynamic] and [drive] keep any key verbatim (their owners give them
 * meaning) and are written back as read.
 *
 * [kinematic] holds the parameters of prs_kcal.h by name (SI units: m,
 * rad, -), each "value" or "value +- std", and these record keys: data,
 * date, prsh, rows, free, rank, cond, iters, folds, note, sigma.<col>,
 * rms_before.<col>, rms_after.<col>, rms_cv.<col> (<col> one of px py pz
 * psi theta phi, SI), null.<n> (an unidentifiable combination in words),
 * corr.<n>. Any other key there is an error (a misspelt "L4" must not be
 * read as nothing). */
#ifndef PRS_CALFILE_H
#define PRS_CALFILE_H

#include "prs_kcal.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PRS_CALFILE_LINE 512
#define PRS_CALFILE_SIZE (256 * 1024)
#define PRS_CALFILE_ENTRIES 1024

typedef enum { PRS_CAL_KINEMATIC = 0, PRS_CAL_DYNAMIC, PRS_CAL_DRIVE, PRS_CAL_NSECT } prs_cal_section;
extern const char *const prs_cal_section_names[PRS_CAL_NSECT];

typedef struct {
  int section, line;
  char key[64];
  char value[256];
} prs_cal_entry;

typedef struct {
  int n;
  prs_cal_entry e[PRS_CALFILE_ENTRIES];
} prs_calfile; /* ~330 kB: allocate it (prs_calfile_new) */

prs_calfile *prs_calfile_new(void); /* empty; NULL when out of memory */
void prs_calfile_free(prs_calfile *cf);

/* Parse text (len bytes; name for messages) into cf (appended). */
prs_status prs_calfile_parse(prs_calfile *cf, const char *text, size_t len, const char *name, prs_error *err);
/* Read and parse a file. *out is new (free it); NULL on failure. */
prs_status prs_calfile_read(const char *path, prs_calfile **out, prs_error *err);
/* Write cf to path (a temporary file renamed over it: never half a file). */
prs_status prs_calfile_write(const prs_calfile *cf, const char *path, prs_error *err);

const char *prs_calfile_get(const prs_calfile *cf, prs_cal_section s, const char *key); /* NULL if absent */
/* Sets (replaces) key in section; the key and value are checked as the
 * parser checks them. */
prs_status prs_calfile_set(prs_calfile *cf, prs_cal_section s, const char *key, const char *value, prs_error *err);

/* The [kinematic] parameters: theta and stdv get the file's values where
 * given (given[k] = 1; stdv 0 without "+-"), and are left alone elsewhere.
 * Errors name the line. */
prs_status prs_calfile_kinematic(const prs_calfile *cf, double theta[PRS_KC_NPAR], double stdv[PRS_KC_NPAR],
                                 unsigned char given[PRS_KC_NPAR], prs_error *err);
/* Sets the [kinematic] parameters (all 51, "+- std" where std > 0; the
 * frames only when non-zero or free). */
prs_status prs_calfile_set_kinematic(prs_calfile *cf, const double theta[PRS_KC_NPAR], const double stdv[PRS_KC_NPAR],
                                     const unsigned char free[PRS_KC_NPAR], prs_error *err);

/* What prs.model{calibration = path} does: g = Table 1's geometry for p,
 * then the file's geometry parameters, the encoder offsets folded into A_i
 * (the same machine with zero offsets). p is read, not changed. The
 * encoder scales and the frames are not geometry: read them with
 * prs_calfile_kinematic (a scale belongs with the actuator's i_R). */
prs_status prs_calfile_apply(const char *path, const prs_params *p, prs_geometry *g, prs_error *err);
/* The [dynamic] section's model.<name> (prs_param_table) and model.elastic
 * into p, range-checked, then prs_params_validate; a model.* key that is not
 * a parameter is an error naming file:line; other keys are left alone.
 * prs.model{calibration = path} calls it before prs_calfile_apply. */
prs_status prs_calfile_apply_params(const char *path, prs_params *p, prs_error *err);

#ifdef __cplusplus
}
#endif
#endif
