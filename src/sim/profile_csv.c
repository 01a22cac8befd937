/* profile_csv.c — prs.profile.csv: a motion profile read from a CSV file
 * (a saved log or a hand-written table of t and three positions).
 *
 * Its own file because reading files is its own concern: the profile kinds
 * and their evaluation live in profile.c, this file only turns text into
 * the arrays that prs_profile_table takes. */
#include "prs_profile.h"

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

prs_profile *prs_profile_csv(const char *path, prs_error *err) {
  FILE *f = fopen(path, "r");
  if (!f) {
    prs_fail(err, PRS_EINVAL, "%s: cannot open: %s", path, strerror(errno));
    return NULL;
  }
  char line[4096];
  int lineno = 0, ncol = 0, tcol = -1, map[64], found_space = -1;
  int cand[64]; /* index into known_cols per column, -1 = ignored */
  size_t cap = 0, n = 0;
  double *tt = NULL, *tq = NULL;
  prs_profile *res = NULL;
  int header = 0;
  while (fgets(line, sizeof line, f)) {
    lineno++;
    size_t len = strlen(line);
    if (len == sizeof line - 1 && line[len - 1] != '\n') {
      prs_fail(err, PRS_EINVAL, "%s:%d: line longer than %zu characters", path, lineno, sizeof line - 2);
      goto done;
    }
    while (len && (line[len - 1] == '\n' || line[len - 1] == '\r')) line[--len] = 0;
    char *c = line;
    while (isspace((unsigned char)*c)) c++;
    if (!*c || *c == '#') continue;
    if (!header) {
      header = 1;
      char *save = NULL;
      for (char *tok = strtok_r(c, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        while (isspace((unsigned char)*tok) || *tok == '"') tok++;
        char *e = tok + strlen(tok);
        while (e > tok && (isspace((unsigned char)e[-1]) || e[-1] == '"')) *--e = 0;
        char *br = strchr(tok, '['); /* "pz [m]" style units */
        if (br) {
          *br = 0;
          for (e = br; e > tok && isspace((unsigned char)e[-1]);) *--e = 0;
        }
        if (ncol >= 64) {
          prs_fail(err, PRS_EINVAL, "%s:%d: more than 64 columns", path, lineno);
          goto done;
        }
        cand[ncol] = -1;
        map[ncol] = -1;
        if (!strcmp(tok, "t")) {
          if (tcol >= 0) {
            prs_fail(err, PRS_EINVAL, "%s:%d: column 't' given twice", path, lineno);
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
          prs_fail(err, PRS_EINVAL, "%s:%d: ambiguous header: two sets of %s columns", path, lineno,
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
                 "%s:%d: header needs t and either pz,psi,theta (workspace) or s_1,s_2,s_3 (joint)", path, lineno);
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
        prs_fail(err, PRS_EINVAL, "%s:%d: out of memory", path, lineno);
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
        prs_fail(err, PRS_EINVAL, "%s:%d:%d: column %d: expected a number", path, lineno, colpos, col + 1);
        goto done;
      }
      if (!isfinite(v)) {
        prs_fail(err, PRS_EINVAL, "%s:%d:%d: column %d: %g is not finite", path, lineno, colpos, col + 1, v);
        goto done;
      }
      while (isspace((unsigned char)*end)) end++;
      if (col < ncol - 1) {
        if (*end != ',') {
          prs_fail(err, PRS_EINVAL, "%s:%d:%d: expected ',' after column %d (%d columns in the header)", path, lineno,
                   (int)(end - line) + 1, col + 1, ncol);
          goto done;
        }
        end++;
      } else if (*end) {
        prs_fail(err, PRS_EINVAL, "%s:%d:%d: more columns than the header's %d", path, lineno, (int)(end - line) + 1, ncol);
        goto done;
      }
      if (col == tcol) tt[n] = v;
      else if (map[col] >= 0) tq[3 * n + map[col]] = v;
      p = end;
    }
    if (n && !(tt[n] > tt[n - 1])) {
      prs_fail(err, PRS_EINVAL, "%s:%d: t = %g s does not increase (previous %g s)", path, lineno, tt[n], tt[n - 1]);
      goto done;
    }
    n++;
  }
  if (ferror(f)) {
    prs_fail(err, PRS_EINVAL, "%s: read error", path);
    goto done;
  }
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
  fclose(f);
  return res;
}
