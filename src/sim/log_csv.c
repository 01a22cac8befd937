/* log_csv.c — a prs_log as a CSV file that MATLAB, Octave, pandas and
 * gnuplot all read, and that prsh reads back bit for bit.
 *
 *   # prsh-log 1, 4 header lines (Octave: importdata(file, ',', 4))
 *   # meta date = 2026-12-13T07:50:00Z
 *   # units: s,m,rad
 *   t,s_1,motor_1
 *   0,0.0003,0
 *
 * Why this layout: one plain row of names is what every reader expects; the
 * metadata and units cannot go in that row (pandas would want them as data,
 * MATLAB would mangle names), so they go in '#' comment lines before it,
 * which gnuplot skips by default and pandas (comment='#'), MATLAB
 * (CommentStyle) and Octave (a header-line count, which line 1 states) skip
 * when told. Numbers are written with 15 significant digits when those read
 * back to the same bits, else 17 (which always do), so round values stay
 * readable ("0.1", not "0.10000000000000001") and every value round-trips.
 *
 * Both directions run in the C locale whatever the process locale is, so a
 * decimal comma can never sneak in. Saving goes to a temporary file renamed
 * over the target, so a failed save never destroys an existing log. */
#include "prs_log.h"
#include "prs_log_schema.h"
#include "prs_text_lines.h"

#include <errno.h>
#include <locale.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <linux/magic.h>
#include <sys/stat.h>
#include <sys/vfs.h>
#include <unistd.h>

#define FORMAT_VERSION 1

/* A file error: PRS_EIO with errno in detail when there is one, else code. */
static void seterr(prs_error *err, prs_status code, int errnum, const char *fmt, ...) __attribute__((format(printf, 4, 5)));
static void seterr(prs_error *err, prs_status code, int errnum, const char *fmt, ...) {
  if (!err) return;
  char m[PRS_ERROR_MSG];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(m, sizeof m, fmt, ap);
  va_end(ap);
  prs_error_set(err, errnum ? PRS_DOM_IO : PRS_DOM_SIM, code, "%s", m);
  err->detail = (uint32_t)errnum;
}

/* ---- writing ---- */

/* Writes v into buf (at least 32 bytes), returns the length. */
static int format_number(char *buf, double v) {
  if (isnan(v)) return (int)(memcpy(buf, "NaN", 4), 3);
  if (isinf(v)) return v > 0 ? (int)(memcpy(buf, "Inf", 4), 3) : (int)(memcpy(buf, "-Inf", 5), 4);
  /* 15 digits when they read back to the same bits (round values stay
   * short), else 17, which always do; 16 is skipped because trying it costs
   * more than the digit it saves */
  int n = snprintf(buf, 32, "%.15g", v);
  double back = strtod(buf, NULL);
  if (memcmp(&back, &v, sizeof v) == 0) return n;
  return snprintf(buf, 32, "%.17g", v);
}

/* Backslash escapes for what a line cannot hold; blanks at either end are
 * escaped too because editors strip trailing blanks. */
static void put_escaped(FILE *f, const char *s) {
  size_t n = strlen(s);
  for (size_t i = 0; i < n; i++) {
    unsigned char c = (unsigned char)s[i];
    if (c == '\\')
      fputs("\\\\", f);
    else if (c == '\n')
      fputs("\\n", f);
    else if (c == '\r')
      fputs("\\r", f);
    else if (c == '\t')
      fputs("\\t", f);
    else if (c < 0x20 || c == 0x7f || (c == ' ' && (i == 0 || i == n - 1)))
      fprintf(f, "\\x%02x", c);
    else
      fputc(c, f);
  }
}

static int write_all(const prs_log *log, FILE *f) {
  int nc = prs_log_cols(log);
  size_t nm = prs_log_meta_count(log), rows = prs_log_rows(log);
  /* line 1 states how many lines precede the data, for readers (Octave's
   * importdata, MATLAB's NumHeaderLines) that skip by count */
  size_t header_lines = 1 + nm + 1 + 1;
  fprintf(f, "# prsh-log %d, %zu header lines (Octave: importdata(file, ',', %zu))\n", FORMAT_VERSION, header_lines,
          header_lines);
  for (size_t k = 0; k < nm; k++) {
    const char *key = prs_log_meta_key(log, k);
    fprintf(f, "# meta %s = ", key);
    put_escaped(f, prs_log_get_meta(log, key));
    fputc('\n', f);
  }
  fputs("# units:", f);
  for (int c = 0; c < nc; c++) {
    fputc(c ? ',' : ' ', f);
    fputs(prs_log_unit(log, c), f);
  }
  fputc('\n', f);
  for (int c = 0; c < nc; c++) {
    if (c) fputc(',', f);
    fputs(prs_log_name(log, c), f);
  }
  fputc('\n', f);
  const double **cols = malloc(sizeof(double *) * (nc > 0 ? (size_t)nc : 1));
  /* one row is built in memory and written at once: per-character stdio
   * calls (each taking the stream lock) cost more than the formatting */
  char *line = malloc((size_t)nc * 33 + 2);
  if (!cols || !line) {
    free(cols);
    free(line);
    return -1;
  }
  for (int c = 0; c < nc; c++) cols[c] = prs_log_col(log, c);
  for (size_t r = 0; r < rows; r++) {
    size_t len = 0;
    for (int c = 0; c < nc; c++) {
      if (c) line[len++] = ',';
      len += (size_t)format_number(line + len, cols[c][r]);
    }
    line[len++] = '\n';
    if (fwrite(line, 1, len, f) != len) break;
  }
  free(line);
  free(cols);
  return ferror(f) ? -1 : 0;
}

/* Writes the log to f in the C locale and closes f: 0 or the errno. */
static int write_close(const prs_log *log, FILE *f) {
  locale_t cloc = newlocale(LC_NUMERIC_MASK, "C", (locale_t)0), old = (locale_t)0;
  if (cloc) old = uselocale(cloc);
  int rc = write_all(log, f);
  if (cloc) {
    uselocale(old);
    freelocale(cloc);
  }
  int werr = rc ? (errno ? errno : EIO) : 0;
  if (fclose(f) && !werr) werr = errno ? errno : EIO;
  return werr;
}

int prs_log_save_csv(const prs_log *log, const char *path, prs_error *err) {
  if (!log || !path || !*path) {
    seterr(err, PRS_EINVAL, 0, "no log or no file name");
    return -1;
  }
  if (prs_log_cols(log) == 0) {
    seterr(err, PRS_EINVAL, 0, "%s: the log has no columns; a CSV needs at least one", path);
    return -1;
  }
  /* why a save cannot work, said before the temporary file's error hides it */
  size_t n = strlen(path);
  char *dir = malloc(n + 2);
  if (!dir) {
    seterr(err, PRS_ENOMEM, 0, "%s: out of memory", path);
    return -1;
  }
  memcpy(dir, path, n + 1);
  char *slash = strrchr(dir, '/');
  if (!slash) strcpy(dir, ".");
  else if (slash == dir) dir[1] = 0;
  else *slash = 0;
  struct stat st;
  struct statfs fs;
  int exists = !stat(path, &st);
  if (exists && S_ISDIR(st.st_mode)) {
    seterr(err, PRS_EIO, EISDIR, "%s: is a directory; give a file name", path);
    free(dir);
    return -1;
  }
  if (!statfs(exists ? path : dir, &fs) && (fs.f_type == PROC_SUPER_MAGIC || fs.f_type == SYSFS_MAGIC)) {
    seterr(err, PRS_EIO, EPERM, "%s: is in the kernel's /proc or /sys file system, which holds no user files", path);
    free(dir);
    return -1;
  }
  if (exists && (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode))) {
    /* a device or pipe (/dev/stdout, a FIFO): written in place, there is
     * nothing to rename over */
    free(dir);
    FILE *f = fopen(path, "w");
    if (!f) {
      seterr(err, PRS_EIO, errno, "%s: cannot open for writing: %s", path, strerror(errno));
      return -1;
    }
    int werr = write_close(log, f);
    if (werr) {
      seterr(err, PRS_EIO, werr, "%s: write failed: %s", path, strerror(werr));
      return -1;
    }
    return 0;
  }
  if (!exists && errno != ENOENT) {
    seterr(err, PRS_EIO, errno, "%s: %s", path, strerror(errno));
    free(dir);
    return -1;
  }
  char *tmp = malloc(n + 16);
  if (!tmp) {
    seterr(err, PRS_ENOMEM, 0, "%s: out of memory", path);
    free(dir);
    return -1;
  }
  snprintf(tmp, n + 16, "%s.tmp-XXXXXX", path);
  int fd = mkstemp(tmp);
  if (fd < 0) {
    int e = errno;
    struct stat ds;
    if (stat(dir, &ds))
      seterr(err, PRS_EIO, errno, "%s: the folder %s: %s", path, dir, strerror(errno));
    else if (!S_ISDIR(ds.st_mode))
      seterr(err, PRS_EIO, ENOTDIR, "%s: %s is not a folder", path, dir);
    else
      seterr(err, PRS_EIO, e, "%s: cannot create a file in the folder %s: %s", path, dir, strerror(e));
    free(tmp);
    free(dir);
    return -1;
  }
  free(dir);
  mode_t um = umask(0);
  umask(um);
  /* mkstemp's 0600 would hide the log from others; best effort */
  int chmod_rc = fchmod(fd, 0666 & ~um);
  (void)chmod_rc;
  FILE *f = fdopen(fd, "w");
  if (!f) {
    seterr(err, PRS_EIO, errno, "%s: %s", path, strerror(errno));
    close(fd);
    unlink(tmp);
    free(tmp);
    return -1;
  }
  int werr = write_close(log, f);
  if (!werr && rename(tmp, path)) werr = errno;
  if (werr) {
    seterr(err, PRS_EIO, werr, "%s: write failed: %s (any previous file is untouched)", path, strerror(werr));
    unlink(tmp);
    free(tmp);
    return -1;
  }
  free(tmp);
  return 0;
}

/* ---- reading ---- */

typedef struct {
  const char *path;
  prs_error *err;
  size_t line;
} reader;

#define FAIL(rd, col, ...)                                                              \
  do {                                                                                  \
    char m_[512];                                                                       \
    snprintf(m_, sizeof m_, __VA_ARGS__);                                               \
    seterr((rd)->err, PRS_EINVAL, 0, "%s:%zu:%zu: %s", (rd)->path, (rd)->line, (size_t)(col), m_);    \
    goto fail;                                                                          \
  } while (0)

static int is_blank(const char *s, size_t n) {
  for (size_t i = 0; i < n; i++)
    if (s[i] != ' ' && s[i] != '\t') return 0;
  return 1;
}

/* One cell [b, e) trimmed of blanks. */
static void trim(const char **b, const char **e) {
  while (*b < *e && (**b == ' ' || **b == '\t')) (*b)++;
  while (*e > *b && ((*e)[-1] == ' ' || (*e)[-1] == '\t')) (*e)--;
}

/* 1 and *v when [b, e) is exactly one number. */
static int parse_number(const char *b, const char *e, double *v, int *range) {
  *range = 0;
  trim(&b, &e);
  if (b == e) return 0;
  char tmp[64];
  size_t n = (size_t)(e - b);
  if (n >= sizeof tmp) return 0;
  memcpy(tmp, b, n);
  tmp[n] = 0;
  char *end;
  errno = 0;
  double x = strtod(tmp, &end);
  if (end != tmp + n) return 0;
  /* ERANGE on underflow still gives the right subnormal or zero; only an
   * overflow to infinity of a finite spelling is out of range */
  if (errno == ERANGE && isinf(x)) {
    *range = 1;
    return 0;
  }
  *v = x;
  return 1;
}

static int unescape(char *s) {
  char *o = s;
  for (char *p = s; *p; p++) {
    if (*p != '\\') {
      *o++ = *p;
      continue;
    }
    p++;
    switch (*p) {
      case '\\': *o++ = '\\'; break;
      case 'n': *o++ = '\n'; break;
      case 'r': *o++ = '\r'; break;
      case 't': *o++ = '\t'; break;
      case 'x': {
        char h[3] = {p[1], p[2], 0};
        char *end;
        if (!p[1] || !p[2]) return -1;
        long c = strtol(h, &end, 16);
        if (*end || c == 0) return -1;
        *o++ = (char)c;
        p += 2;
        break;
      }
      default: return -1;
    }
  }
  *o = 0;
  return 0;
}

static prs_log *load(prs_text_lines *in, reader *rd) {
  prs_log *log = prs_log_new();
  char *line = NULL, *units = NULL;
  size_t units_line = 0;
  double *row = NULL;
  int ncols = -1;
  if (!log) {
    seterr(rd->err, PRS_ENOMEM, 0, "%s: out of memory", rd->path);
    return NULL;
  }
  size_t n;
  int got;
  /* the line reader checks NUL bytes, line length and file size */
  while ((got = prs_text_next(in, &line, &n)) > 0) {
    rd->line = in->line;
    if (n && line[0] == '#') {
      if (ncols >= 0) continue; /* comments among the data are skipped, as gnuplot and pandas do */
      if (!strncmp(line, "# meta ", 7)) {
        char *key = line + 7, *eq = strstr(key, " = ");
        if (!eq) FAIL(rd, 8, "metadata line without \" = \" between key and value");
        *eq = 0;
        if (!prs_log_valid_meta_key(key)) FAIL(rd, 8, "metadata key \"%s\" has blanks, '=' or control characters", key);
        if (unescape(eq + 3)) FAIL(rd, (size_t)(eq + 3 - line) + 1, "bad backslash escape in the value of \"%s\"", key);
        if (prs_log_set_meta(log, key, eq + 3)) FAIL(rd, 1, "out of memory");
      } else if (!strncmp(line, "# units:", 8)) {
        free(units);
        units = strdup(line + 8);
        if (!units) FAIL(rd, 1, "out of memory");
        units_line = rd->line;
      } else if (!strncmp(line, "# prsh-log ", 11)) {
        int v = atoi(line + 11);
        if (v < 1 || v > FORMAT_VERSION)
          FAIL(rd, 12, "prsh-log format %d: this prsh reads formats 1..%d (a newer prsh wrote it?)", v, FORMAT_VERSION);
      }
      continue; /* other comments: ignored */
    }
    if (is_blank(line, n)) continue;
    if (ncols < 0) {
      /* the header row */
      const char *p = line;
      int numeric = 1, cells = 0;
      for (;;) {
        const char *e = strchr(p, ',');
        if (!e) e = line + n;
        double v;
        int range;
        if (!parse_number(p, e, &v, &range)) numeric = 0;
        cells++;
        if (!*e) break;
        p = e + 1;
      }
      if (numeric)
        FAIL(rd, 1, "missing header: the first line that is not a comment holds numbers, not column names");
      p = line;
      for (int c = 0; c < cells; c++) {
        const char *e = strchr(p, ',');
        if (!e) e = line + n;
        const char *b = p, *ee = e;
        trim(&b, &ee);
        if (ee - b >= 2 && *b == '"' && ee[-1] == '"') b++, ee--;
        char name[PRS_LOG_NAME_MAX + 2];
        size_t nn = (size_t)(ee - b);
        if (nn > PRS_LOG_NAME_MAX) FAIL(rd, p - line + 1, "column %d: name longer than %d characters", c + 1, PRS_LOG_NAME_MAX);
        memcpy(name, b, nn);
        name[nn] = 0;
        if (!nn) FAIL(rd, p - line + 1, "column %d has an empty name", c + 1);
        if (!prs_log_valid_name(name))
          FAIL(rd, p - line + 1, "column %d: \"%s\" is not a valid column name (letters, digits and _, not starting with a digit)%s",
               c + 1, name, strpbrk(name, ";\t") ? "; the file seems to use ';' or tabs, prsh reads comma-separated values" : "");
        if (prs_log_find(log, name) >= 0) FAIL(rd, p - line + 1, "column %d: \"%s\" appears twice in the header", c + 1, name);
        if (prs_log_add_column(log, name, "") < 0) FAIL(rd, 1, "out of memory");
        p = e + 1;
      }
      ncols = cells;
      row = malloc(sizeof(double) * (size_t)ncols);
      if (!row) FAIL(rd, 1, "out of memory");
      if (units) {
        /* units are applied now that the columns exist; a wrong count is an
         * error rather than a silent shift of every unit */
        size_t hl = rd->line;
        rd->line = units_line;
        char *q = units;
        for (int c = 0; c < ncols; c++) {
          char *e = strchr(q, ',');
          if (!e && c < ncols - 1) FAIL(rd, 9, "%d units for %d columns (header on line %zu)", c + 1, ncols, hl);
          if (e) *e = 0;
          const char *b = q, *ee = q + strlen(q);
          trim(&b, &ee);
          char unit[PRS_LOG_NAME_MAX + 1];
          size_t un = (size_t)(ee - b);
          if (un > PRS_LOG_NAME_MAX) FAIL(rd, 9, "unit %d is longer than %d characters", c + 1, PRS_LOG_NAME_MAX);
          memcpy(unit, b, un);
          unit[un] = 0;
          /* set through the column table: add_column already took "" */
          if (prs_log_set_unit(log, c, unit)) FAIL(rd, 9, "unit %d \"%s\" is not valid", c + 1, unit);
          if (!e) {
            q = NULL;
            break;
          }
          q = e + 1;
        }
        if (q) FAIL(rd, 9, "more units than the %d columns of the header on line %zu", ncols, hl);
        rd->line = hl;
      }
      continue;
    }
    /* a data row */
    const char *p = line;
    int c = 0;
    for (;;) {
      const char *e = strchr(p, ',');
      if (!e) e = line + n;
      if (c >= ncols)
        FAIL(rd, p - line + 1, "more cells than the %d columns of the header (ragged row)", ncols);
      int range;
      if (!parse_number(p, e, &row[c], &range)) {
        const char *b = p, *ee = e;
        trim(&b, &ee);
        if (b == ee)
          FAIL(rd, p - line + 1, "column %d (%s): empty cell (write NaN for a missing value)", c + 1,
               prs_log_name(log, c));
        FAIL(rd, b - line + 1, "column %d (%s): \"%.*s\" is %s", c + 1, prs_log_name(log, c),
             (int)(ee - b > 40 ? 40 : ee - b), b, range ? "out of the range of a double" : "not a number");
      }
      c++;
      if (!*e) break;
      p = e + 1;
    }
    if (c < ncols)
      FAIL(rd, n + 1, "%d cells, but the header has %d columns (ragged row; missing %s)", c, ncols,
           prs_log_name(log, c));
    if (prs_log_append(log, row)) FAIL(rd, 1, "out of memory");
  }
  if (got < 0) goto fail;
  rd->line = in->line;
  if (ncols < 0) {
    seterr(rd->err, PRS_EINVAL, 0, "%s:%zu: %s", rd->path, rd->line ? rd->line : 1,
           rd->line ? "no header row of column names (only comments and blank lines)" : "empty file, expected a header row of column names");
    goto fail;
  }
  free(units);
  free(row);
  return log;
fail:
  free(units);
  free(row);
  prs_log_free(log);
  return NULL;
}

prs_log *prs_log_load_csv(const char *path, prs_error *err) {
  if (!path || !*path) {
    seterr(err, PRS_EINVAL, 0, "no file name");
    return NULL;
  }
  prs_text_lines *in = malloc(sizeof *in);
  if (!in) {
    seterr(err, PRS_ENOMEM, 0, "%s: out of memory", path);
    return NULL;
  }
  if (prs_text_open(in, path, "log file", err)) {
    free(in);
    return NULL;
  }
  reader rd = {path, err, 0};
  locale_t cloc = newlocale(LC_NUMERIC_MASK, "C", (locale_t)0), old = (locale_t)0;
  if (cloc) old = uselocale(cloc);
  prs_log *log = load(in, &rd);
  if (cloc) {
    uselocale(old);
    freelocale(cloc);
  }
  prs_text_close(in);
  free(in);
  /* a log written before the schema reads with today's names */
  if (log && prs_log_schema_upgrade(log, err)) {
    prs_error_wrap(err, "%s: ", path);
    prs_log_free(log);
    return NULL;
  }
  return log;
}
