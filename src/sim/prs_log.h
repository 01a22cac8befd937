/* prs_log.h — the one log type of prsh: named columns of doubles with units,
 * plus string metadata. The simulation and the rig both write it, so that
 * "simulated versus measured" is a comparison of two logs.
 *
 * Storage is column-major (each column contiguous: cheap col(), slice and
 * plotting). Appending allocates only when the reserved capacity is
 * exceeded; a writer in a hot loop reserves first and appends without
 * allocating. Column names follow doc/COLLAB.md ("t", "s_cmd_1", ...).
 * All functions that can fail return 0 on success, -1 on failure. */
#ifndef PRS_LOG_H
#define PRS_LOG_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct prs_log prs_log;

prs_log *prs_log_new(void);
void prs_log_free(prs_log *log);

/* Adds a column (before any row is appended); returns its index or -1
 * (duplicate name, rows already present, out of memory). */
int prs_log_add_column(prs_log *log, const char *name, const char *unit);
int prs_log_reserve(prs_log *log, size_t rows);
/* Appends one row of prs_log_cols() values. */
int prs_log_append(prs_log *log, const double *row);
/* Metadata: key -> value strings (set replaces). */
int prs_log_set_meta(prs_log *log, const char *key, const char *value);
const char *prs_log_get_meta(const prs_log *log, const char *key);
size_t prs_log_meta_count(const prs_log *log);
const char *prs_log_meta_key(const prs_log *log, size_t k);

size_t prs_log_rows(const prs_log *log);
int prs_log_cols(const prs_log *log);
int prs_log_find(const prs_log *log, const char *name); /* -1 if absent */
const char *prs_log_name(const prs_log *log, int c);
const char *prs_log_unit(const prs_log *log, int c);
const double *prs_log_col(const prs_log *log, int c); /* rows values */
double *prs_log_col_mut(prs_log *log, int c);

#ifdef __cplusplus
}
#endif
#endif
