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

#include "prs_error.h"
#include "prs_names.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct prs_log prs_log;

prs_log *prs_log_new(void);
void prs_log_free(prs_log *log);

/* Most rows a log holds: a column must fit one prs.mat (int rows). */
#define PRS_LOG_ROWS_MAX ((size_t)2147483647)
/* reserve pre-faults (writes) at most this many bytes of the log, so that
 * the first 256 MiB of appends take no page fault; room beyond is address
 * space the kernel maps as rows arrive (a page fault per 512 rows of a
 * column). Raise it here (compile time) for a larger fault-free reserve. */
#define PRS_LOG_PREFAULT_MAX ((size_t)256 << 20)

/* Adds a column (before any row is appended); returns its index or -1
 * (duplicate name, rows already present, out of memory). Names are found
 * through a hash table: adding n columns is O(n). */
int prs_log_add_column(prs_log *log, const char *name, const char *unit);
/* Room for `rows` rows in every column (appends then do not allocate);
 * -1 when rows > PRS_LOG_ROWS_MAX or out of memory. */
int prs_log_reserve(prs_log *log, size_t rows);
/* Drops the rows and the metadata, keeping the columns, their units and
 * the reserved memory (a writer refills it without allocating). */
int prs_log_clear(prs_log *log);
/* Appends one row of prs_log_cols() values (-1 at PRS_LOG_ROWS_MAX rows). */
int prs_log_append(prs_log *log, const double *row);
/* Metadata: key -> value strings (set replaces). */
int prs_log_set_meta(prs_log *log, const char *key, const char *value);
const char *prs_log_get_meta(const prs_log *log, const char *key);
size_t prs_log_meta_count(const prs_log *log);
const char *prs_log_meta_key(const prs_log *log, size_t k);
long prs_log_meta_find(const prs_log *log, const char *key); /* its k, or -1 */

size_t prs_log_rows(const prs_log *log);
int prs_log_cols(const prs_log *log);
int prs_log_find(const prs_log *log, const char *name); /* -1 if absent */
const char *prs_log_name(const prs_log *log, int c);
const char *prs_log_unit(const prs_log *log, int c);
const double *prs_log_col(const prs_log *log, int c); /* rows values */
double *prs_log_col_mut(prs_log *log, int c);


/* ---- added by the log/compare/plot work (issue 4, items 5-7) ---- */

/* Longest column name, unit or metadata key accepted. */
#define PRS_LOG_NAME_MAX 64
/* Column names are identifiers [A-Za-z_][A-Za-z0-9_]* (MATLAB variable
 * names, pandas and gnuplot column names all agree on them); units hold no
 * comma or control character and no leading/trailing blank; metadata keys
 * hold no blank, '=' or control character. 1 if valid. add_column and
 * set_meta refuse what these refuse. */
int prs_log_valid_name(const char *name);
int prs_log_valid_unit(const char *unit);
int prs_log_valid_meta_key(const char *key);
/* Replaces the unit of column c (any time). */
int prs_log_set_unit(prs_log *log, int c, const char *unit);
/* Renames column c (any time); -1 if the name is invalid or taken. */
int prs_log_rename_column(prs_log *log, int c, const char *name);

/* New logs from old (NULL on failure; err, when given, says why: prs_error.h).
 * Metadata is copied. slice keeps rows with t0 <= t <= t1. resample puts
 * t = t_first + k*dt over the log's span and interpolates every column
 * linearly in t; resample_at does so at the given non-decreasing times, with
 * NaN outside the log's time span (no extrapolation). Both need a column "t"
 * of strictly increasing finite values. select takes the listed columns. */
prs_log *prs_log_copy(const prs_log *log);
prs_log *prs_log_select(const prs_log *log, const int *cols, int ncols);
/* A copy with one more column (rows values); NULL if the name is taken or invalid. */
prs_log *prs_log_with_column(const prs_log *log, const char *name, const char *unit, const double *values);
prs_log *prs_log_slice(const prs_log *log, double t0, double t1, prs_error *err);
prs_log *prs_log_resample(const prs_log *log, double dt, prs_error *err);
prs_log *prs_log_resample_at(const prs_log *log, const double *times, size_t n, prs_error *err);
/* Index of "t" when it is strictly increasing and finite, else -1 and err. */
int prs_log_time_check(const prs_log *log, prs_error *err);

/* CSV (format in README.md, "The CSV file"): '#' comment lines with the format,
 * metadata and units, one row of column names, then rows of %.17g numbers
 * (NaN, Inf, -Inf spelled so). save then load gives back every double bit
 * for bit (NaN as a NaN), every name, unit and metadata string. Errors
 * are "file:line:column: what" in err (PRS_EIO with errno in detail for the
 * system's refusals, PRS_EINVAL for a malformed file). load maps a log
 * written before the schema to today's names (prs_log_schema_upgrade).
 * load reads through the bounded line reader (prs_text_lines.h): regular
 * files and pipes only, no NUL byte, lines up to 16 MiB and files up to
 * 4 GiB by default (PRS_ELIMIT past them), time linear in the size. save
 * refuses a directory or a /proc, /sys path by name, and writes a device
 * or FIFO (/dev/stdout) in place instead of through a temporary file. */
int prs_log_save_csv(const prs_log *log, const char *path, prs_error *err);
prs_log *prs_log_load_csv(const char *path, prs_error *err);

/* ---- comparison kernels (log_compare.c) ---- */

/* Scores yhat (e.g. simulated) against y (e.g. measured), n samples; pairs
 * where either is NaN are skipped. fit = 100 (1 - |y - yhat| / |y - mean y|)
 * (NaN when y is constant). */
typedef struct {
  double rms, max_abs, fit;
  size_t n; /* pairs used */
} prs_fit;
int prs_fit_score(const double *y, const double *yhat, size_t n, prs_fit *out);

/* Delay of y relative to x, both sampled every dt, by normalised
 * cross-correlation over lags -max_lag..max_lag samples: y(t) ~ x(t - delay)
 * (positive: y lags x). Means are removed; NaNs count as the mean. */
typedef struct {
  double delay;    /* s, with sub-sample parabolic interpolation of the peak */
  double corr;     /* normalised correlation at the peak, -1..1 */
  double second;   /* best rival: the highest other local maximum of the correlation */
  double distinct; /* 1 - (1 - corr^2) / (1 - max(second, 0)^2), 0..1: 0 = ambiguous */
  double confidence; /* max(corr, 0) * distinct, 0..1 */
  int lag;         /* integer lag of the peak, samples */
  int at_edge;     /* peak on the edge of the lag window: true delay may be larger */
  double rival_delay; /* s, the lag of that rival (= delay when there is none) */
} prs_delay;
int prs_delay_estimate(const double *x, const double *y, size_t n, double dt, int max_lag, prs_delay *out);
/* The same with the lag window in seconds, as prs.log.delay takes it:
 * max_lag NaN = min(1 s, a quarter of the span), clipped to half the
 * samples; *max_lag_used (may be NULL) receives the window used (s).
 * Checks dt > 0, n >= 4 and max_lag >= 0 (PRS_EINVAL). */
prs_status prs_delay_find(const double *x, const double *y, size_t n, double dt, double max_lag, prs_delay *out,
                          double *max_lag_used, prs_error *err);

/* The work of one delay search is about n x (2 max_lag/dt + 1)
 * multiply-adds; above max_work it is refused (PRS_ELIMIT) before it
 * starts. 2e10 is ~6 s of CPU (a 600 s log at 1 kHz over +-1 s is 1.2e9). */
#define PRS_DELAY_MAX_WORK 2e10
typedef struct {
  double max_work;          /* 0 = PRS_DELAY_MAX_WORK */
  int (*cancel)(void *ud);  /* polled every 64 lags; nonzero: PRS_EINTR. NULL = never */
  void *cancel_ud;
} prs_delay_opts;
extern const prs_param_info prs_delay_opts_table[]; /* max_work (prs_names.h), for prs.log.delay */
/* prs_delay_find with options (o may be NULL: the defaults). */
prs_status prs_delay_find_opts(const double *x, const double *y, size_t n, double dt, double max_lag,
                               const prs_delay_opts *o, prs_delay *out, double *max_lag_used, prs_error *err);

#ifdef __cplusplus
}
#endif
#endif
