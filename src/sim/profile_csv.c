/* profile_csv.c — prs.profile.csv: a motion profile read from a CSV file
 * (a saved log or a hand-written table of t and three positions).
 *
 * Its own file because reading files is its own concern: the profile kinds
 * and their evaluation live in profile.c, this file only turns text into
 * the arrays that prs_profile_table takes. Lines come from the bounded
 * reader (prs_text_lines.h) that prs.log.load uses, and are classified as
 * it classifies them ('#' in column 1 is a comment, a line of blanks and
 * tabs is empty, anything else is a row), so a row prs.log.load refuses is
 * refused here too, never silently dropped. */
#include "prs_profile.h"
#include "prs_text_lines.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- CSV ------------------------------------------------------------- */

/* Which profile axis a header name is, in which space, with what
 * priority: a log's commanded columns (s_cmd_i: exact replay; then pz_cmd,
 * ...) win over reached ones, so a saved simulation or rig log replays
 * what was commanded. */
typedef struct {
  const char *name;
  prs_space sp;
  int axis, prio;
} colname;
static const colname known_cols[] = {
    {"s_cmd_1", PRS_JOINT, 0, 4},     {"s_cmd_2", PRS_JOINT, 1, 4},     {"s_cmd_3", PRS_JOINT, 2, 4},
    {"pz_cmd", PRS_WORKSPACE, 0, 3},  {"psi_cmd", PRS_WORKSPACE, 1, 3}, {"theta_cmd", PRS_WORKSPACE, 2, 3},
    {"s_1", PRS_JOINT, 0, 2},         {"s_2", PRS_JOINT, 1, 2},         {"s_3", PRS_JOINT, 2, 2},
    {"s1", PRS_JOINT, 0, 2},          {"s2", PRS_JOINT, 1, 2},          {"s3", PRS_JOINT, 2, 2},
    {"pz", PRS_WORKSPACE, 0, 1},      {"psi", PRS_WORKSPACE, 1, 1},     {"theta", PRS_WORKSPACE, 2, 1},
    {NULL, PRS_WORKSPACE, 0, 0}};

static int blank_line(const char *s) {
  for (; *s; s++)
    if (*s != ' ' && *s != '\t') return 0;
  return 1;
}

prs_profile *prs_profile_csv(const char *path, prs_error *err) {
  prs_text_lines *in = malloc(sizeof *in);
  if (!in) {
    prs_fail(err, PRS_ENOMEM, "%s: out of memory", path);
    return NULL;
  }
  if (prs_text_open(in, path, "profile CSV file", err)) {
    free(in);
    return NULL;
  }
  char *line;
  size_t len;
  int got, ncol = 0, capcol = 0, tcol = -1, found_space = -1;
  int *map = NULL;  /* profile axis per column, -1 = ignored */
  int *cand = NULL; /* index into known_cols per column, -1 = ignored */
  size_t lineno = 0, cap = 0, n = 0;
  double *tt = NULL, *tq = NULL;
  prs_profile *res = NULL;
  int header = 0;
  while ((got = prs_text_next(in, &line, &len)) > 0) {
    lineno = in->line;
    char *c = line;
    if (*c == '#' || blank_line(c)) continue;
    if (!header) {
      header = 1;
      /* every comma separates a column, so the columns of the header are
       * those of the rows (an empty name is refused, not skipped) */
      for (char *tok = c, *next; tok; tok = next) {
        char *comma = strchr(tok, ',');
        next = comma ? comma + 1 : NULL;
        if (comma) *comma = 0;
        while (isspace((unsigned char)*tok) || *tok == '"') tok++;
        char *e = tok + strlen(tok);
        while (e > tok && (isspace((unsigned char)e[-1]) || e[-1] == '"')) *--e = 0;
        char *br = strchr(tok, '['); /* "pz [m]" style units */
        if (br) {
          *br = 0;
          for (e = br; e > tok && isspace((unsigned char)e[-1]);) *--e = 0;
        }
        if (!*tok) {
          prs_fail(err, PRS_EINVAL, "%s:%zu: column %d has an empty name", path, lineno, ncol + 1);
          goto done;
        }
        if (ncol == capcol) {
          capcol = capcol ? 2 * capcol : 16;
          int *m = realloc(map, sizeof(int) * (size_t)capcol), *k = m ? realloc(cand, sizeof(int) * (size_t)capcol) : NULL;
          if (m) map = m;
          if (k) cand = k;
          if (!m || !k) {
            prs_fail(err, PRS_ENOMEM, "%s:%zu: out of memory", path, lineno);
            goto done;
          }
        }
        cand[ncol] = -1;
        map[ncol] = -1;
        if (!strcmp(tok, "t")) {
          if (tcol >= 0) {
            prs_fail(err, PRS_EINVAL, "%s:%zu: column 't' given twice", path, lineno);
            goto done;
          }
          tcol = ncol;
        }
        for (int k = 0; known_cols[k].name; k++)
          if (!strcmp(tok, known_cols[k].name)) cand[ncol] = k;
        ncol++;
      }
      /* the complete set of highest priority */
      int best = 0;
      for (int prio = 4; prio >= 1 && !best; prio--) {
        int have[2][3] = {{0}}, dup = 0;
        for (int col = 0; col < ncol; col++) {
          if (cand[col] < 0 || known_cols[cand[col]].prio != prio) continue;
          const colname *k = &known_cols[cand[col]];
          if (have[k->sp][k->axis]) dup = 1;
          have[k->sp][k->axis] = 1;
        }
        int full[2] = {have[0][0] && have[0][1] && have[0][2], have[1][0] && have[1][1] && have[1][2]};
        if (!full[0] && !full[1]) continue;
        if (dup || (full[0] && full[1])) {
          prs_fail(err, PRS_EINVAL, "%s:%zu: ambiguous header: two sets of %s columns", path, lineno,
                   prio >= 3 ? "commanded" : "position");
          goto done;
        }
        best = prio;
        found_space = full[1] ? PRS_JOINT : PRS_WORKSPACE;
        for (int col = 0; col < ncol; col++)
          if (cand[col] >= 0 && known_cols[cand[col]].prio == prio && (int)known_cols[cand[col]].sp == found_space)
            map[col] = known_cols[cand[col]].axis;
      }
      if (tcol < 0 || !best) {
        prs_fail(err, PRS_EINVAL,
                 "%s:%zu: header needs t and either pz,psi,theta (workspace) or s_1,s_2,s_3 (joint)", path, lineno);
        goto done;
      }
      continue;
    }
    if (n == cap) {
      cap = cap ? 2 * cap : 256;
      double *a = realloc(tt, cap * sizeof(double)), *b = a ? realloc(tq, cap * 3 * sizeof(double)) : NULL;
      if (a) tt = a;
      if (b) tq = b;
      if (!a || !b) {
        prs_fail(err, PRS_ENOMEM, "%s:%zu: out of memory", path, lineno);
        goto done;
      }
    }
    char *p = c;
    for (int col = 0; col < ncol; col++) {
      char *end;
      errno = 0;
      double v = strtod(p, &end);
      int colpos = (int)(p - line) + 1;
      if (end == p || errno == ERANGE) {
        prs_fail(err, PRS_EINVAL, "%s:%zu:%d: column %d: expected a number", path, lineno, colpos, col + 1);
        goto done;
      }
      if (!isfinite(v)) {
        prs_fail(err, PRS_EINVAL, "%s:%zu:%d: column %d: %g is not finite", path, lineno, colpos, col + 1, v);
        goto done;
      }
      while (isspace((unsigned char)*end)) end++;
      if (col < ncol - 1) {
        if (*end != ',') {
          prs_fail(err, PRS_EINVAL, "%s:%zu:%d: expected ',' after column %d (%d columns in the header)", path, lineno,
                   (int)(end - line) + 1, col + 1, ncol);
          goto done;
        }
        end++;
      } else if (*end) {
        prs_fail(err, PRS_EINVAL, "%s:%zu:%d: more columns than the header's %d", path, lineno, (int)(end - line) + 1, ncol);
        goto done;
      }
      if (col == tcol) tt[n] = v;
      else if (map[col] >= 0) tq[3 * n + map[col]] = v;
      p = end;
    }
    if (n && !(tt[n] > tt[n - 1])) {
      prs_fail(err, PRS_EINVAL, "%s:%zu: t = %g s does not increase (previous %g s)", path, lineno, tt[n], tt[n - 1]);
      goto done;
    }
    n++;
  }
  if (got < 0) goto done; /* the reader said file:line what */
  if (!header || n == 0) {
    prs_fail(err, PRS_EINVAL, "%s: no %s", path, header ? "data rows" : "header");
    goto done;
  }
  if (tt[0] != 0) { /* a log's time may start anywhere: shift it to 0 */
    double t0 = tt[0];
    for (size_t k = 0; k < n; k++) tt[k] -= t0;
  }
  res = prs_profile_table((prs_space)found_space, (int)n, tt, tq, err);
  if (!res && err) {
    char m[sizeof err->msg];
    snprintf(m, sizeof m, "%s", err->msg);
    prs_fail(err, PRS_EINVAL, "%s: %s", path, m);
  }
done:
  free(tt);
  free(tq);
  free(map);
  free(cand);
  prs_text_close(in);
  free(in);
  return res;
}
