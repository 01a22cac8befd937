/* text_lines.c — the bounded line reader (prs_text_lines.h).
 *
 * Why not getline or fgets: getline grows its buffer without bound (a line
 * of /dev/zero never ends, and eats memory while it does not), and fgets
 * cannot see a NUL byte, so a binary file reads as short lines. Here a
 * chunk is read with fread and scanned with memchr for the newline and the
 * NUL, so reading stays linear and each limit is checked as bytes arrive. */
#include "prs_text_lines.h"

#include <errno.h>
#include <inttypes.h>
#include <linux/magic.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/vfs.h>

static prs_text_limits limits = {PRS_TEXT_LINE_MAX, PRS_TEXT_SIZE_MAX};

prs_text_limits prs_text_limits_get(void) { return limits; }

int prs_text_limits_set(prs_text_limits lim) {
  if (!lim.max_line || !lim.max_size || lim.max_line > (size_t)-1 / 2) return -1;
  limits = lim;
  return 0;
}

static int fail(prs_error *err, prs_status code, int errnum, const char *fmt, const char *path, const char *what) {
  prs_error_set(err, errnum ? PRS_DOM_IO : PRS_DOM_SIM, code, fmt, path, what);
  if (err) err->detail = (uint32_t)errnum;
  return -1;
}

int prs_text_open(prs_text_lines *r, const char *path, const char *what, prs_error *err) {
  memset(r, 0, offsetof(prs_text_lines, chunk));
  r->pos = r->end = 0;
  r->path = path;
  r->err = err;
  r->lim = limits;
  /* the type first: opening a FIFO with no writer would block */
  struct stat st;
  if (stat(path, &st)) {
    int e = errno;
    prs_error_set(err, PRS_DOM_IO, PRS_EIO, "%s: cannot open: %s", path, strerror(e));
    if (err) err->detail = (uint32_t)e;
    return -1;
  }
  if (S_ISDIR(st.st_mode)) return fail(err, PRS_EIO, EISDIR, "%s: is a directory, not a %s", path, what);
  if (S_ISCHR(st.st_mode)) return fail(err, PRS_EINVAL, 0, "%s: is a character device, not a %s", path, what);
  if (S_ISBLK(st.st_mode)) return fail(err, PRS_EINVAL, 0, "%s: is a block device, not a %s", path, what);
  if (S_ISSOCK(st.st_mode)) return fail(err, PRS_EINVAL, 0, "%s: is a socket, not a %s", path, what);
  struct statfs fs;
  if (!statfs(path, &fs) && (fs.f_type == PROC_SUPER_MAGIC || fs.f_type == SYSFS_MAGIC))
    return fail(err, PRS_EINVAL, 0, "%s: is a kernel pseudo-file (/proc or /sys), not a %s", path, what);
  r->f = fopen(path, "r");
  if (!r->f) {
    int e = errno;
    prs_error_set(err, PRS_DOM_IO, PRS_EIO, "%s: cannot open: %s", path, strerror(e));
    if (err) err->detail = (uint32_t)e;
    return -1;
  }
  return 0;
}

void prs_text_close(prs_text_lines *r) {
  if (r->f) fclose(r->f);
  free(r->buf);
  r->f = NULL;
  r->buf = NULL;
}

static int append(prs_text_lines *r, size_t len, const char *src, size_t n) {
  if (len + n + 1 > r->cap) {
    size_t cap = r->cap ? r->cap : 256;
    while (cap < len + n + 1) cap *= 2;
    char *b = realloc(r->buf, cap);
    if (!b) {
      prs_error_set(r->err, PRS_DOM_SIM, PRS_ENOMEM, "%s:%zu: out of memory", r->path, r->line);
      return -1;
    }
    r->buf = b;
    r->cap = cap;
  }
  memcpy(r->buf + len, src, n);
  return 0;
}

int prs_text_next(prs_text_lines *r, char **line, size_t *n) {
  size_t len = 0;
  int got = 0; /* bytes of this line seen, even an empty one ended by '\n' */
  r->line++;
  for (;;) {
    if (r->pos == r->end) {
      r->pos = 0;
      r->end = fread(r->chunk, 1, sizeof r->chunk, r->f);
      if (!r->end) {
        if (ferror(r->f)) {
          int e = errno;
          prs_error_set(r->err, PRS_DOM_IO, PRS_EIO, "%s:%zu: read error: %s", r->path, r->line, strerror(e));
          if (r->err) r->err->detail = (uint32_t)e;
          return -1;
        }
        if (!got) {
          r->line--; /* no such line */
          return 0;
        }
        break; /* a last line without its newline */
      }
    }
    const char *p = r->chunk + r->pos, *nl = memchr(p, '\n', r->end - r->pos);
    size_t seg = nl ? (size_t)(nl - p) : r->end - r->pos;
    const char *nul = memchr(p, 0, seg);
    if (nul) {
      prs_error_set(r->err, PRS_DOM_SIM, PRS_EINVAL, "%s:%zu:%zu: NUL byte: a binary file, not text", r->path, r->line,
                    len + (size_t)(nul - p) + 1);
      return -1;
    }
    r->size += seg + (nl != NULL);
    if (r->size > r->lim.max_size) {
      prs_error_set(r->err, PRS_DOM_SIM, PRS_ELIMIT,
                    "%s:%zu: the file is larger than %" PRIu64 " bytes, the limit (raise it: prs.log.read_limits{max_size = n})",
                    r->path, r->line, r->lim.max_size);
      return -1;
    }
    if (len + seg > r->lim.max_line + 1) { /* + 1: a '\r' before the newline */
      prs_error_set(r->err, PRS_DOM_SIM, PRS_ELIMIT,
                    "%s:%zu: line longer than %zu bytes, the limit (raise it: prs.log.read_limits{max_line = n})", r->path,
                    r->line, r->lim.max_line);
      return -1;
    }
    if (append(r, len, p, seg)) return -1;
    len += seg;
    got = 1;
    r->pos += seg;
    if (nl) {
      r->pos++;
      break;
    }
  }
  if (len && r->buf[len - 1] == '\r') len--; /* files that went through Windows */
  if (len > r->lim.max_line) {
    prs_error_set(r->err, PRS_DOM_SIM, PRS_ELIMIT,
                  "%s:%zu: line longer than %zu bytes, the limit (raise it: prs.log.read_limits{max_line = n})", r->path,
                  r->line, r->lim.max_line);
    return -1;
  }
  if (!r->buf && append(r, 0, "", 0)) return -1;
  r->buf[len] = 0;
  if (r->line == 1 && len >= 3 && !memcmp(r->buf, "\xef\xbb\xbf", 3)) { /* UTF-8 byte order mark (Excel) */
    memmove(r->buf, r->buf + 3, len - 2);
    len -= 3;
  }
  *line = r->buf;
  *n = len;
  return 1;
}
