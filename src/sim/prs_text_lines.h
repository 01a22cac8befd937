/* prs_text_lines.h — the bounded line reader under prsh's text readers
 * (the log CSV of log_csv.c and the profile CSV of profile_csv.c).
 *
 * One reader so that every text file prsh loads obeys the same rules: it
 * is a file (not a directory, a device or a kernel pseudo-file), a line
 * has no NUL byte and at most max_line bytes, the file at most max_size
 * bytes. Whatever a file holds, reading it ends in time linear in its size
 * (or in the limits), with an error saying file:line:column. */
#ifndef PRS_TEXT_LINES_H
#define PRS_TEXT_LINES_H

#include <stdint.h>
#include <stdio.h>

#include "prs_error.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Defaults of the limits (prs.log.read_limits changes them at run time). */
#define PRS_TEXT_LINE_MAX ((size_t)16 << 20)   /* 16 MiB: a row of ~700,000 %.17g numbers */
#define PRS_TEXT_SIZE_MAX ((uint64_t)4 << 30)  /* 4 GiB: ~240 million values */

typedef struct {
  size_t max_line;   /* longest line accepted, bytes (without its newline) */
  uint64_t max_size; /* largest file accepted, bytes */
} prs_text_limits;

/* The process-wide limits every reader uses; set returns -1 on a zero. */
prs_text_limits prs_text_limits_get(void);
int prs_text_limits_set(prs_text_limits lim);

typedef struct {
  FILE *f;
  const char *path;
  prs_error *err;
  size_t line;   /* number of the line last returned, 1-based */
  uint64_t size; /* bytes consumed */
  prs_text_limits lim;
  char *buf;     /* the line */
  size_t cap;
  char chunk[65536];
  size_t pos, end;
} prs_text_lines;

/* Opens path for reading; what names the expected content in errors ("log
 * file"). -1 and err when it cannot be opened or is not a file: a
 * directory (PRS_EIO, EISDIR), a device, socket or /proc, /sys file
 * (PRS_EINVAL). FIFOs are read (a shell's <(...)), bounded like files. */
int prs_text_open(prs_text_lines *r, const char *path, const char *what, prs_error *err);
/* The next line in *line (NUL-terminated, without "\n" or "\r\n"; a UTF-8
 * byte order mark on line 1 removed) and its length: 1; 0 at the end; -1
 * and err on a NUL byte (file:line:column), a line over max_line or a file
 * over max_size (PRS_ELIMIT, naming the limit), a read error (PRS_EIO). */
int prs_text_next(prs_text_lines *r, char **line, size_t *n);
void prs_text_close(prs_text_lines *r);

#ifdef __cplusplus
}
#endif
#endif
