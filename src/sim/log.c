/* log.c — the in-memory prs_log: columns, units, metadata, and the
 * operations that make new logs from old ones (slice, resample, select).
 *
 * Why column-major with one capacity for all columns: a writer in a hot
 * loop reserves once and then every append is a handful of stores with no
 * allocation; reading a channel (col, plot, compare) is a contiguous array.
 *
 * Names are restricted to identifiers ([A-Za-z_][A-Za-z0-9_]*) because the
 * CSV must mean the same in MATLAB (variable names), pandas, Octave and
 * gnuplot (column("name")); units may not hold commas or control characters
 * because they share one comma-separated header line. The checks live here
 * so that a log made in C, in Lua or loaded from a file obeys the same rules. */
#include "prs_log.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>

typedef struct {
  char *name, *unit;
  double *d;
  int own; /* d is its own allocation (else a part of the log's slab) */
} log_col;

/* A name -> index table (open addressing, linear probing; slot = index + 1,
 * 0 = empty) for the column names and for the metadata keys: a header of
 * 100,000 names or a file of 200,000 metadata lines must read in linear
 * time, and every add checks the name is new. */
typedef struct {
  size_t *slot;
  size_t mask; /* capacity - 1, capacity a power of two; 0 = no table yet */
} name_index;

struct prs_log {
  log_col *cols;
  int ncols, capcols;
  size_t rows, cap;
  double *slab; /* every column's rows in one block (grow), or NULL */
  char **mkey, **mval;
  size_t nmeta, capmeta;
  name_index colx, metax;
};

static size_t hash_str(const char *s) {
  size_t h = 1469598103934665603u; /* FNV-1a */
  for (; *s; s++) h = (h ^ (unsigned char)*s) * 1099511628211u;
  return h;
}

static const char *key_of(const prs_log *log, const name_index *x, size_t i) {
  return x == &log->colx ? log->cols[i].name : log->mkey[i];
}

/* Slot of key: its own when present, else the empty slot it would take. */
static size_t index_slot(const prs_log *log, const name_index *x, const char *key) {
  size_t j = hash_str(key) & x->mask;
  while (x->slot[j] && strcmp(key_of(log, x, x->slot[j] - 1), key)) j = (j + 1) & x->mask;
  return j;
}

static long index_find(const prs_log *log, const name_index *x, const char *key) {
  if (!x->mask) return -1;
  size_t s = x->slot[index_slot(log, x, key)];
  return s ? (long)(s - 1) : -1;
}

/* Makes room for n entries (entries 0..count-1 are re-inserted). */
static int index_grow(prs_log *log, name_index *x, size_t count, size_t n) {
  if (x->mask && 2 * n <= x->mask + 1) return 0;
  size_t cap = 16;
  while (cap < 2 * n) cap *= 2;
  size_t *slot = calloc(cap, sizeof *slot);
  if (!slot) return -1;
  free(x->slot);
  x->slot = slot;
  x->mask = cap - 1;
  for (size_t i = 0; i < count; i++) x->slot[index_slot(log, x, key_of(log, x, i))] = i + 1;
  return 0;
}

/* Removes the entry in slot j, moving later entries of its run back. */
static void index_remove(prs_log *log, name_index *x, size_t j) {
  size_t i = j;
  for (;;) {
    j = (j + 1) & x->mask;
    if (!x->slot[j]) break;
    size_t k = hash_str(key_of(log, x, x->slot[j] - 1)) & x->mask;
    /* can the entry at j move to the hole at i? only if its home k is not in (i, j] */
    if (i <= j ? (i < k && k <= j) : (i < k || k <= j)) continue;
    x->slot[i] = x->slot[j];
    i = j;
  }
  x->slot[i] = 0;
}

static char *dupstr(const char *s) {
  size_t n = strlen(s) + 1;
  char *d = malloc(n);
  if (d) memcpy(d, s, n);
  return d;
}

prs_log *prs_log_new(void) { return calloc(1, sizeof(prs_log)); }

void prs_log_free(prs_log *log) {
  if (!log) return;
  for (int c = 0; c < log->ncols; c++) {
    free(log->cols[c].name);
    free(log->cols[c].unit);
    if (log->cols[c].own) free(log->cols[c].d);
  }
  free(log->slab);
  free(log->cols);
  for (size_t k = 0; k < log->nmeta; k++) {
    free(log->mkey[k]);
    free(log->mval[k]);
  }
  free(log->mkey);
  free(log->mval);
  free(log->colx.slot);
  free(log->metax.slot);
  free(log);
}

int prs_log_valid_name(const char *name) {
  if (!name || !*name || strlen(name) > PRS_LOG_NAME_MAX) return 0;
  if (!((*name >= 'A' && *name <= 'Z') || (*name >= 'a' && *name <= 'z') || *name == '_')) return 0;
  for (const char *p = name; *p; p++)
    if (!((*p >= 'A' && *p <= 'Z') || (*p >= 'a' && *p <= 'z') || (*p >= '0' && *p <= '9') || *p == '_')) return 0;
  return 1;
}

int prs_log_valid_unit(const char *unit) {
  if (!unit) return 1;
  if (strlen(unit) > PRS_LOG_NAME_MAX) return 0;
  for (const unsigned char *p = (const unsigned char *)unit; *p; p++)
    if (*p < 0x20 || *p == 0x7f || *p == ',') return 0;
  /* leading or trailing blanks would not survive a reader that trims */
  size_t n = strlen(unit);
  if (n && (unit[0] == ' ' || unit[n - 1] == ' ')) return 0;
  return 1;
}

int prs_log_valid_meta_key(const char *key) {
  if (!key || !*key || strlen(key) > PRS_LOG_NAME_MAX) return 0;
  for (const unsigned char *p = (const unsigned char *)key; *p; p++)
    if (*p <= 0x20 || *p == 0x7f || *p == '=') return 0;
  return 1;
}

/* Rows of each of ncols columns that PRS_LOG_PREFAULT_MAX bytes cover. */
static size_t prefault_rows(int ncols) { return PRS_LOG_PREFAULT_MAX / sizeof(double) / (size_t)(ncols > 0 ? ncols : 1); }

int prs_log_add_column(prs_log *log, const char *name, const char *unit) {
  if (!log || log->rows || !prs_log_valid_name(name) || !prs_log_valid_unit(unit) || prs_log_find(log, name) >= 0)
    return -1;
  if (log->ncols == log->capcols) {
    int nc = log->capcols ? 2 * log->capcols : 16;
    log_col *n = realloc(log->cols, sizeof(log_col) * (size_t)nc);
    if (!n) return -1;
    log->cols = n;
    log->capcols = nc;
  }
  log_col col = {dupstr(name), dupstr(unit ? unit : ""), NULL, 1};
  size_t touch = prefault_rows(log->ncols + 1);
  if (log->cap && (col.d = malloc(sizeof(double) * log->cap))) /* pre-faulted, as in reserve */
    memset(col.d, 0, sizeof(double) * (log->cap < touch ? log->cap : touch));
  if (!col.name || !col.unit || (log->cap && !col.d)) {
    free(col.name);
    free(col.unit);
    free(col.d);
    return -1;
  }
  if (index_grow(log, &log->colx, (size_t)log->ncols, (size_t)log->ncols + 1)) {
    free(col.name);
    free(col.unit);
    free(col.d);
    return -1;
  }
  log->cols[log->ncols] = col;
  log->colx.slot[index_slot(log, &log->colx, col.name)] = (size_t)log->ncols + 1;
  return log->ncols++;
}

int prs_log_set_unit(prs_log *log, int c, const char *unit) {
  if (!log || c < 0 || c >= log->ncols || !prs_log_valid_unit(unit)) return -1;
  char *u = dupstr(unit ? unit : "");
  if (!u) return -1;
  free(log->cols[c].unit);
  log->cols[c].unit = u;
  return 0;
}

int prs_log_rename_column(prs_log *log, int c, const char *name) {
  if (!log || c < 0 || c >= log->ncols || !prs_log_valid_name(name)) return -1;
  int other = prs_log_find(log, name);
  if (other >= 0) return other == c ? 0 : -1;
  char *n = dupstr(name);
  if (!n) return -1;
  index_remove(log, &log->colx, index_slot(log, &log->colx, log->cols[c].name));
  free(log->cols[c].name);
  log->cols[c].name = n;
  log->colx.slot[index_slot(log, &log->colx, n)] = (size_t)c + 1;
  return 0;
}

/* One block for all columns, from 2 MiB up to the pre-faulted size: it is
 * aligned to 2 MiB and advised as transparent huge pages, so that a Fig. 8
 * log (46 columns of 8001 rows, 2.9 MB) takes a few page faults instead of
 * 720 of 4 KiB. Measured here (bench/sim_bench, the fresh log of "fig8
 * coupled (exact)" against "memory kept"): those faults were 40 % of a
 * fully logged Fig. 8 run. The columns are a whole number of cache lines
 * apart plus one (slab_stride), so that a row's stores, one per column, do
 * not all fall in one cache set when the rows make a power of two. The
 * advice is only advice: without huge pages the block is ordinary memory.
 * Smaller logs, and reserves beyond the pre-faulted size (address space
 * the kernel maps as rows arrive), keep one allocation per column. */
#define SLAB_ALIGN ((size_t)2 << 20)
static size_t slab_stride(size_t rows) { return (rows + 7) / 8 * 8 + 8; } /* doubles */

static int grow_slab(prs_log *log, size_t rows, int prefault) {
  size_t stride = slab_stride(rows), bytes = sizeof(double) * stride * (size_t)log->ncols;
  /* the whole 2 MiB pages inside take huge pages, a tail ordinary ones,
   * which fault at ~25 us each here (a 0.5 MB tail: 2.4 ms of a Fig. 8
   * run): rounded up to whole huge pages where that adds at most half the
   * size (a log of 2.1 MB must not hold 4) */
  size_t alloc = (bytes + SLAB_ALIGN - 1) / SLAB_ALIGN * SLAB_ALIGN;
  if (alloc - bytes > bytes / 2) alloc = (bytes + 4095) / 4096 * 4096;
  void *p;
  if (posix_memalign(&p, SLAB_ALIGN, alloc)) return -1;
#ifdef MADV_HUGEPAGE
  (void)madvise(p, alloc, MADV_HUGEPAGE); /* advice: refused (EINVAL without THP) is fine */
#endif
  double *slab = p;
  for (int c = 0; c < log->ncols; c++) {
    double *n = slab + stride * (size_t)c;
    if (log->rows) memcpy(n, log->cols[c].d, sizeof(double) * log->rows);
    if (prefault) memset(n + log->rows, 0, sizeof(double) * (rows - log->rows)); /* see grow */
  }
  for (int c = 0; c < log->ncols; c++) {
    if (log->cols[c].own) free(log->cols[c].d);
    log->cols[c].d = slab + stride * (size_t)c;
    log->cols[c].own = 0;
  }
  free(log->slab);
  log->slab = slab;
  log->cap = rows;
  return 0;
}

/* Room for rows; prefault: touch the new memory (reserve), or not (append's
 * own growth, which allocates anyway and would only pay twice). */
static int grow(prs_log *log, size_t rows, int prefault) {
  if (!log) return -1;
  if (rows <= log->cap) return 0;
  if (rows > PRS_LOG_ROWS_MAX) return -1;
  if (log->ncols > 1) {
    size_t stride = slab_stride(rows);
    if (stride <= PRS_LOG_PREFAULT_MAX / sizeof(double) / (size_t)log->ncols &&
        sizeof(double) * stride * (size_t)log->ncols >= SLAB_ALIGN)
      return grow_slab(log, rows, prefault);
  }
  size_t touch = prefault ? prefault_rows(log->ncols) : 0;
  /* grow every column; a failure leaves the columns already grown larger,
   * which is harmless because cap is only raised when all succeeded */
  for (int c = 0; c < log->ncols; c++) {
    log_col *col = &log->cols[c];
    double *n = col->own ? realloc(col->d, sizeof(double) * rows) : malloc(sizeof(double) * rows);
    if (!n) return -1; /* the slab stays while a column is in it */
    if (!col->own && log->rows) memcpy(n, col->d, sizeof(double) * log->rows);
    col->own = 1;
    /* touch the new memory now: a fresh mapping faults on first write (20 us
     * a page measured on this machine), which must happen here and not in
     * the real-time loop that appends. Only the first PRS_LOG_PREFAULT_MAX
     * bytes of the log are touched: a large reserve is address space the
     * kernel maps page by page as rows arrive, not gigabytes written now. */
    if (touch > log->cap) memset(n + log->cap, 0, sizeof(double) * ((rows < touch ? rows : touch) - log->cap));
    col->d = n;
  }
  free(log->slab); /* every column has left it */
  log->slab = NULL;
  log->cap = rows;
  return 0;
}

int prs_log_reserve(prs_log *log, size_t rows) { return grow(log, rows, 1); }

int prs_log_clear(prs_log *log) {
  if (!log) return -1;
  for (size_t k = 0; k < log->nmeta; k++) {
    free(log->mkey[k]);
    free(log->mval[k]);
  }
  log->nmeta = 0;
  if (log->metax.mask) memset(log->metax.slot, 0, sizeof(size_t) * (log->metax.mask + 1));
  log->rows = 0;
  return 0;
}

int prs_log_append(prs_log *log, const double *row) {
  if (!log || (log->ncols && !row) || log->rows >= PRS_LOG_ROWS_MAX) return -1;
  if (log->rows == log->cap) {
    /* the first block is 256 rows, or 64 KiB when the log is wide (a
     * file of 100,000 columns and three rows must not take 200 MB) */
    size_t wide = (size_t)65536 / sizeof(double) / (size_t)(log->ncols > 0 ? log->ncols : 1);
    size_t n = log->cap ? 2 * log->cap : (wide < 4 ? 4 : wide > 256 ? 256 : wide);
    if (n > PRS_LOG_ROWS_MAX) n = PRS_LOG_ROWS_MAX;
    if (grow(log, n, 0)) return -1;
  }
  size_t r = log->rows;
  for (int c = 0; c < log->ncols; c++) log->cols[c].d[r] = row[c];
  log->rows = r + 1;
  return 0;
}

int prs_log_set_meta(prs_log *log, const char *key, const char *value) {
  if (!log || !prs_log_valid_meta_key(key) || !value) return -1;
  char *v = dupstr(value);
  if (!v) return -1;
  long have = index_find(log, &log->metax, key);
  if (have >= 0) {
    free(log->mval[have]);
    log->mval[have] = v;
    return 0;
  }
  if (index_grow(log, &log->metax, log->nmeta, log->nmeta + 1)) goto fail;
  if (log->nmeta == log->capmeta) {
    size_t nc = log->capmeta ? 2 * log->capmeta : 8;
    char **nk = realloc(log->mkey, sizeof(char *) * nc);
    if (!nk) goto fail;
    log->mkey = nk;
    char **nv = realloc(log->mval, sizeof(char *) * nc);
    if (!nv) goto fail;
    log->mval = nv;
    log->capmeta = nc;
  }
  char *k = dupstr(key);
  if (!k) goto fail;
  log->mkey[log->nmeta] = k;
  log->mval[log->nmeta] = v;
  log->metax.slot[index_slot(log, &log->metax, k)] = log->nmeta + 1;
  log->nmeta++;
  return 0;
fail:
  free(v);
  return -1;
}

const char *prs_log_get_meta(const prs_log *log, const char *key) {
  long k = log && key ? index_find(log, &log->metax, key) : -1;
  return k >= 0 ? log->mval[k] : NULL;
}

long prs_log_meta_find(const prs_log *log, const char *key) { return log && key ? index_find(log, &log->metax, key) : -1; }

size_t prs_log_meta_count(const prs_log *log) { return log ? log->nmeta : 0; }
const char *prs_log_meta_key(const prs_log *log, size_t k) { return log && k < log->nmeta ? log->mkey[k] : NULL; }

size_t prs_log_rows(const prs_log *log) { return log ? log->rows : 0; }
int prs_log_cols(const prs_log *log) { return log ? log->ncols : 0; }

int prs_log_find(const prs_log *log, const char *name) {
  return log && name ? (int)index_find(log, &log->colx, name) : -1;
}

const char *prs_log_name(const prs_log *log, int c) { return log && c >= 0 && c < log->ncols ? log->cols[c].name : NULL; }
const char *prs_log_unit(const prs_log *log, int c) { return log && c >= 0 && c < log->ncols ? log->cols[c].unit : NULL; }

const double *prs_log_col(const prs_log *log, int c) {
  return log && c >= 0 && c < log->ncols ? log->cols[c].d : NULL;
}
double *prs_log_col_mut(prs_log *log, int c) { return log && c >= 0 && c < log->ncols ? log->cols[c].d : NULL; }

/* ---- derived logs ---- */

/* Same columns and metadata, no rows, room for `rows`. */
static prs_log *like(const prs_log *src, const int *cols, int ncols, size_t rows) {
  prs_log *o = prs_log_new();
  if (!o) return NULL;
  for (int i = 0; i < ncols; i++)
    if (prs_log_add_column(o, src->cols[cols[i]].name, src->cols[cols[i]].unit) < 0) goto fail;
  for (size_t k = 0; k < src->nmeta; k++)
    if (prs_log_set_meta(o, src->mkey[k], src->mval[k])) goto fail;
  if (prs_log_reserve(o, rows ? rows : 1)) goto fail;
  return o;
fail:
  prs_log_free(o);
  return NULL;
}

static prs_log *like_all(const prs_log *src, size_t rows) {
  int *all = malloc(sizeof(int) * (src->ncols > 0 ? (size_t)src->ncols : 1));
  if (!all) return NULL;
  for (int c = 0; c < src->ncols; c++) all[c] = c;
  prs_log *o = like(src, all, src->ncols, rows);
  free(all);
  return o;
}

prs_log *prs_log_copy(const prs_log *log) {
  if (!log) return NULL;
  prs_log *o = like_all(log, log->rows);
  if (!o) return NULL;
  for (int c = 0; c < log->ncols; c++)
    if (log->rows) memcpy(o->cols[c].d, log->cols[c].d, sizeof(double) * log->rows);
  o->rows = log->rows;
  return o;
}

prs_log *prs_log_select(const prs_log *log, const int *cols, int ncols) {
  if (!log || ncols < 0 || (ncols && !cols)) return NULL;
  for (int i = 0; i < ncols; i++)
    if (cols[i] < 0 || cols[i] >= log->ncols) return NULL;
  prs_log *o = like(log, cols, ncols, log->rows);
  if (!o) return NULL; /* also on a repeated column: add_column refuses the duplicate */
  for (int i = 0; i < ncols; i++)
    if (log->rows) memcpy(o->cols[i].d, log->cols[cols[i]].d, sizeof(double) * log->rows);
  o->rows = log->rows;
  return o;
}

int prs_log_time_check(const prs_log *log, prs_error *err) {
  int tc = prs_log_find(log, "t");
  if (tc < 0) {
    prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "the log has no time column \"t\"");
    return -1;
  }
  const double *t = log->cols[tc].d;
  for (size_t r = 0; r < log->rows; r++) {
    if (!isfinite(t[r])) {
      prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "t at row %zu is %g, not a finite time", r + 1, t[r]);
      return -1;
    }
    if (r && !(t[r] > t[r - 1])) {
      prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "t is not strictly increasing at row %zu (%.17g after %.17g)", r + 1, t[r], t[r - 1]);
      return -1;
    }
  }
  return tc;
}

prs_log *prs_log_slice(const prs_log *log, double t0, double t1, prs_error *err) {
  if (!log) return NULL;
  if (isnan(t0) || isnan(t1) || t1 < t0) {
    prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "need t0 <= t1, got %g, %g", t0, t1);
    return NULL;
  }
  int tc = prs_log_time_check(log, err);
  if (tc < 0) return NULL;
  const double *t = log->cols[tc].d;
  size_t a = 0, b;
  while (a < log->rows && t[a] < t0) a++;
  b = a;
  while (b < log->rows && t[b] <= t1) b++;
  prs_log *o = like_all(log, b - a);
  if (!o) {
    prs_error_set(err, PRS_DOM_SIM, PRS_ENOMEM, "out of memory");
    return NULL;
  }
  for (int c = 0; c < log->ncols; c++)
    if (b > a) memcpy(o->cols[c].d, log->cols[c].d + a, sizeof(double) * (b - a));
  o->rows = b - a;
  return o;
}

prs_log *prs_log_resample_at(const prs_log *log, const double *times, size_t n, prs_error *err) {
  if (!log || (n && !times)) return NULL;
  int tc = prs_log_time_check(log, err);
  if (tc < 0) return NULL;
  for (size_t k = 0; k < n; k++)
    if (isnan(times[k]) || (k && times[k] < times[k - 1])) {
      prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "the new times must be non-decreasing numbers (entry %zu)", k + 1);
      return NULL;
    }
  prs_log *o = like_all(log, n);
  if (!o) {
    prs_error_set(err, PRS_DOM_SIM, PRS_ENOMEM, "out of memory");
    return NULL;
  }
  const double *t = log->cols[tc].d;
  size_t N = log->rows, j = 0;
  for (size_t k = 0; k < n; k++) {
    double tk = times[k];
    /* times are sorted, so the bracketing interval only moves forward */
    while (j + 1 < N && t[j + 1] <= tk) j++;
    for (int c = 0; c < log->ncols; c++) {
      double v;
      if (c == tc)
        v = tk;
      else if (N == 0 || tk < t[0] || tk > t[N - 1])
        v = NAN; /* no extrapolation: outside the log is unknown */
      else if (t[j] == tk || j + 1 >= N)
        v = log->cols[c].d[j];
      else {
        double w = (tk - t[j]) / (t[j + 1] - t[j]);
        const double *d = log->cols[c].d;
        v = d[j] + w * (d[j + 1] - d[j]);
      }
      o->cols[c].d[k] = v;
    }
  }
  o->rows = n;
  return o;
}

prs_log *prs_log_resample(const prs_log *log, double dt, prs_error *err) {
  if (!log) return NULL;
  if (!(dt > 0) || !isfinite(dt)) {
    prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "dt must be a positive finite number of seconds, got %g", dt);
    return NULL;
  }
  int tc = prs_log_time_check(log, err);
  if (tc < 0) return NULL;
  size_t n = 0;
  double t0 = 0;
  if (log->rows) {
    const double *t = log->cols[tc].d;
    t0 = t[0];
    double span = t[log->rows - 1] - t0, steps = floor(span / dt * (1 + 1e-12) + 1e-9);
    if (steps > 1e8) {
      prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "dt = %g s over %g s gives more than 1e8 rows", dt, span);
      return NULL;
    }
    n = (size_t)steps + 1;
  }
  double *times = malloc(sizeof(double) * (n ? n : 1));
  if (!times) {
    prs_error_set(err, PRS_DOM_SIM, PRS_ENOMEM, "out of memory");
    return NULL;
  }
  /* t0 + k*dt, not accumulated: no drift over long logs */
  for (size_t k = 0; k < n; k++) times[k] = t0 + (double)k * dt;
  if (n && times[n - 1] > log->cols[tc].d[log->rows - 1]) times[n - 1] = log->cols[tc].d[log->rows - 1];
  prs_log *o = prs_log_resample_at(log, times, n, err);
  free(times);
  return o;
}

prs_log *prs_log_with_column(const prs_log *log, const char *name, const char *unit, const double *values) {
  if (!log || (log->rows && !values) || prs_log_find(log, name) >= 0 || !prs_log_valid_name(name) ||
      !prs_log_valid_unit(unit))
    return NULL;
  /* a new log, because a column cannot join rows already appended */
  prs_log *o = prs_log_new();
  if (!o) return NULL;
  for (int c = 0; c < log->ncols; c++)
    if (prs_log_add_column(o, log->cols[c].name, log->cols[c].unit) < 0) goto fail;
  if (prs_log_add_column(o, name, unit) < 0) goto fail;
  for (size_t k = 0; k < log->nmeta; k++)
    if (prs_log_set_meta(o, log->mkey[k], log->mval[k])) goto fail;
  if (prs_log_reserve(o, log->rows ? log->rows : 1)) goto fail;
  for (int c = 0; c < log->ncols; c++)
    if (log->rows) memcpy(o->cols[c].d, log->cols[c].d, sizeof(double) * log->rows);
  if (log->rows) memcpy(o->cols[log->ncols].d, values, sizeof(double) * log->rows);
  o->rows = log->rows;
  return o;
fail:
  prs_log_free(o);
  return NULL;
}
