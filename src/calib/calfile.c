/* calfile.c — the calibration file (prs_calfile.h): a strict line parser,
 * a writer that keeps sections in a fixed order, and the [kinematic]
 * section's parameters.
 *
 * Why not Lua: a calibration file travels with a machine and is loaded at
 * every start; executing it would make a data file a program. Why not JSON
 * or YAML: an engineer diffs two calibrations line by line and edits one
 * with any editor; "key = value" under [sections] is what INI, systemd and
 * git config taught everyone, and a parser this small is auditable. */
#include "prs_calfile.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *const prs_cal_section_names[PRS_CAL_NSECT] = {"kinematic", "dynamic", "drive"};

prs_calfile *prs_calfile_new(void) { return calloc(1, sizeof(prs_calfile)); }
void prs_calfile_free(prs_calfile *cf) { free(cf); }

static int valid_key(const char *k, size_t n) {
  if (n == 0 || n >= sizeof(((prs_cal_entry *)0)->key)) return 0;
  if (!(isalpha((unsigned char)k[0]) || k[0] == '_')) return 0;
  for (size_t i = 1; i < n; i++)
    if (!(isalnum((unsigned char)k[i]) || k[i] == '_' || k[i] == '.')) return 0;
  return 1;
}

static int valid_value(const char *v, size_t n) {
  if (n >= sizeof(((prs_cal_entry *)0)->value)) return 0;
  for (size_t i = 0; i < n; i++)
    if ((unsigned char)v[i] < 0x20 || v[i] == 0x7f || v[i] == '#') return 0;
  return 1;
}

static prs_cal_entry *find(prs_calfile *cf, int s, const char *key) {
  for (int i = 0; i < cf->n; i++)
    if (cf->e[i].section == s && !strcmp(cf->e[i].key, key)) return &cf->e[i];
  return NULL;
}

const char *prs_calfile_get(const prs_calfile *cf, prs_cal_section s, const char *key) {
  prs_cal_entry *e = find((prs_calfile *)cf, (int)s, key);
  return e ? e->value : NULL;
}

static prs_status add(prs_calfile *cf, int s, const char *key, size_t kn, const char *val, size_t vn, int line,
                      int replace, prs_error *err, const char *name) {
  char k[64];
  memcpy(k, key, kn);
  k[kn] = 0;
  prs_cal_entry *e = find(cf, s, k);
  if (e && !replace)
    return prs_error_set(err, PRS_DOM_IO, PRS_EINVAL, "%s:%d: '%s' is already set in [%s] at line %d", name, line, k,
                         prs_cal_section_names[s], e->line);
  if (!e) {
    if (cf->n >= PRS_CALFILE_ENTRIES)
      return prs_error_set(err, PRS_DOM_IO, PRS_ELIMIT, "%s:%d: more than %d entries", name, line, PRS_CALFILE_ENTRIES);
    e = &cf->e[cf->n++];
    e->section = s;
    memcpy(e->key, k, kn + 1);
  }
  e->line = line;
  memcpy(e->value, val, vn);
  e->value[vn] = 0;
  return PRS_OK;
}

prs_status prs_calfile_set(prs_calfile *cf, prs_cal_section s, const char *key, const char *value, prs_error *err) {
  size_t kn = strlen(key), vn = strlen(value);
  if ((int)s < 0 || s >= PRS_CAL_NSECT) return prs_error_set(err, PRS_DOM_IO, PRS_EINVAL, "no section %d", (int)s);
  if (!valid_key(key, kn))
    return prs_error_set(err, PRS_DOM_IO, PRS_EINVAL, "key '%.80s' is not [A-Za-z_][A-Za-z0-9_.]* of at most 63 bytes", key);
  while (vn && value[vn - 1] == ' ') vn--;
  while (vn && *value == ' ') value++, vn--;
  if (!valid_value(value, vn))
    return prs_error_set(err, PRS_DOM_IO, PRS_EINVAL,
                         "value of %s is longer than 255 bytes or holds '#' or a control character", key);
  return add(cf, (int)s, key, kn, value, vn, 0, 1, err, "");
}

prs_status prs_calfile_parse(prs_calfile *cf, const char *text, size_t len, const char *name, prs_error *err) {
  if (len > PRS_CALFILE_SIZE)
    return prs_error_set(err, PRS_DOM_IO, PRS_ELIMIT, "%s: %zu bytes, more than a calibration file may hold (%d)", name,
                         len, PRS_CALFILE_SIZE);
  int section = -1, line = 0;
  size_t pos = 0;
  while (pos < len) {
    line++;
    size_t end = pos;
    while (end < len && text[end] != '\n') end++;
    size_t n = end - pos;
    const char *l = text + pos;
    pos = end + 1;
    if (n && l[n - 1] == '\r') n--;
    if (n + 1 > PRS_CALFILE_LINE)
      return prs_error_set(err, PRS_DOM_IO, PRS_ELIMIT, "%s:%d: line longer than %d bytes", name, line, PRS_CALFILE_LINE - 1);
    for (size_t i = 0; i < n; i++)
      if ((unsigned char)l[i] < 0x20 && l[i] != '\t')
        return prs_error_set(err, PRS_DOM_IO, PRS_EINVAL, "%s:%d:%zu: control byte 0x%02x", name, line, i + 1,
                             (unsigned char)l[i]);
    /* strip the comment and the blanks */
    size_t c = 0;
    while (c < n && l[c] != '#') c++;
    n = c;
    while (n && (l[n - 1] == ' ' || l[n - 1] == '\t')) n--;
    while (n && (*l == ' ' || *l == '\t')) l++, n--;
    if (!n) continue;
    if (l[0] == '[') {
      if (l[n - 1] != ']')
        return prs_error_set(err, PRS_DOM_IO, PRS_EINVAL, "%s:%d: a section header is [name]", name, line);
      section = -1;
      for (int s = 0; s < PRS_CAL_NSECT; s++)
        if (strlen(prs_cal_section_names[s]) == n - 2 && !memcmp(l + 1, prs_cal_section_names[s], n - 2)) section = s;
      if (section < 0)
        return prs_error_set(err, PRS_DOM_IO, PRS_EINVAL, "%s:%d: unknown section [%.*s] (known: kinematic, dynamic, drive)",
                             name, line, (int)(n - 2 > 40 ? 40 : n - 2), l + 1);
      continue;
    }
    const char *eq = memchr(l, '=', n);
    if (!eq) return prs_error_set(err, PRS_DOM_IO, PRS_EINVAL, "%s:%d: expected 'key = value' or '[section]'", name, line);
    size_t kn = (size_t)(eq - l), vn = n - kn - 1;
    const char *v = eq + 1;
    while (kn && (l[kn - 1] == ' ' || l[kn - 1] == '\t')) kn--;
    while (vn && (*v == ' ' || *v == '\t')) v++, vn--;
    if (!valid_key(l, kn))
      return prs_error_set(err, PRS_DOM_IO, PRS_EINVAL, "%s:%d: key '%.*s' is not [A-Za-z_][A-Za-z0-9_.]* of at most 63 bytes",
                           name, line, (int)(kn > 40 ? 40 : kn), l);
    if (!valid_value(v, vn))
      return prs_error_set(err, PRS_DOM_IO, PRS_EINVAL, "%s:%d: value longer than 255 bytes", name, line);
    if (section < 0) return prs_error_set(err, PRS_DOM_IO, PRS_EINVAL, "%s:%d: a key before any [section]", name, line);
    prs_status rc = add(cf, section, l, kn, v, vn, line, 0, err, name);
    if (rc) return rc;
  }
  return PRS_OK;
}

prs_status prs_calfile_read(const char *path, prs_calfile **out, prs_error *err) {
  *out = NULL;
  FILE *f = fopen(path, "rb");
  if (!f) return prs_error_set(err, PRS_DOM_IO, PRS_EIO, "cannot open %s: %s", path, strerror(errno));
  char *buf = malloc(PRS_CALFILE_SIZE + 1);
  prs_calfile *cf = prs_calfile_new();
  if (!buf || !cf) {
    fclose(f), free(buf), prs_calfile_free(cf);
    return prs_error_set(err, PRS_DOM_IO, PRS_ENOMEM, "out of memory reading %s", path);
  }
  size_t n = fread(buf, 1, PRS_CALFILE_SIZE + 1, f);
  int bad = ferror(f);
  fclose(f);
  prs_status rc;
  if (bad) rc = prs_error_set(err, PRS_DOM_IO, PRS_EIO, "cannot read %s", path);
  else if (memchr(buf, 0, n)) rc = prs_error_set(err, PRS_DOM_IO, PRS_EINVAL, "%s: a NUL byte: not a text file", path);
  else rc = prs_calfile_parse(cf, buf, n, path, err);
  free(buf);
  if (rc) prs_calfile_free(cf);
  else *out = cf;
  return rc;
}

prs_status prs_calfile_write(const prs_calfile *cf, const char *path, prs_error *err) {
  char tmp[4096];
  if (snprintf(tmp, sizeof tmp, "%s.tmp", path) >= (int)sizeof tmp)
    return prs_error_set(err, PRS_DOM_IO, PRS_EINVAL, "path too long");
  FILE *f = fopen(tmp, "w");
  if (!f) return prs_error_set(err, PRS_DOM_IO, PRS_EIO, "cannot write %s: %s", tmp, strerror(errno));
  fprintf(f, "# prsh calibration file: one machine. SI units (m, rad). Loading it runs no code.\n"
             "# [kinematic] parameters: value [+- standard deviation]; see doc/calibration.md.\n");
  for (int s = 0; s < PRS_CAL_NSECT; s++) {
    fprintf(f, "\n[%s]\n", prs_cal_section_names[s]);
    for (int i = 0; i < cf->n; i++)
      if (cf->e[i].section == s) fprintf(f, "%s = %s\n", cf->e[i].key, cf->e[i].value);
  }
  int bad = ferror(f);
  if (fclose(f) || bad) {
    remove(tmp);
    return prs_error_set(err, PRS_DOM_IO, PRS_EIO, "cannot write %s", tmp);
  }
  if (rename(tmp, path)) {
    int e = errno;
    remove(tmp);
    return prs_error_set(err, PRS_DOM_IO, PRS_EIO, "cannot rename %s to %s: %s", tmp, path, strerror(e));
  }
  return PRS_OK;
}

/* ---- [kinematic] ----------------------------------------------------------- */

static int record_key(const char *k) {
  static const char *const plain[] = {"data", "date", "prsh", "rows", "free", "rank", "cond", "iters", "folds", "note", NULL};
  static const char *const per_col[] = {"sigma.", "rms_before.", "rms_after.", "rms_cv.", NULL};
  for (int i = 0; plain[i]; i++)
    if (!strcmp(k, plain[i])) return 1;
  for (int i = 0; per_col[i]; i++) {
    size_t n = strlen(per_col[i]);
    if (!strncmp(k, per_col[i], n))
      for (int c = 0; c < PRS_KC_NCOL; c++)
        if (!strcmp(k + n, prs_kcal_cols[c])) return 1;
  }
  if (!strncmp(k, "null.", 5) || !strncmp(k, "corr.", 5)) {
    const char *d = k + 5;
    if (!*d) return 0;
    while (isdigit((unsigned char)*d)) d++;
    return !*d;
  }
  return 0;
}

static int number(const char *s, double *v, const char **end) {
  char *e;
  errno = 0;
  *v = strtod(s, &e);
  if (e == s || errno == ERANGE || !isfinite(*v)) return 0;
  *end = e;
  return 1;
}

prs_status prs_calfile_kinematic(const prs_calfile *cf, double theta[PRS_KC_NPAR], double stdv[PRS_KC_NPAR],
                                 unsigned char given[PRS_KC_NPAR], prs_error *err) {
  if (given) memset(given, 0, PRS_KC_NPAR);
  for (int i = 0; i < cf->n; i++) {
    const prs_cal_entry *e = &cf->e[i];
    if (e->section != PRS_CAL_KINEMATIC) continue;
    int k = prs_kcal_find(e->key);
    if (k < 0) {
      if (record_key(e->key)) continue;
      return prs_error_set(err, PRS_DOM_IO, PRS_EINVAL,
                           "line %d: unknown key '%s' in [kinematic] (parameters like L1 A2.x s0_3.t1 m0_1.t2 PB1.u "
                           "offset1 scale1 world.x tool.rz; records data date prsh rows free rank cond iters folds note "
                           "sigma.px rms_before.pz rms_after.psi rms_cv.theta null.1 corr.1)",
                           e->line, e->key);
    }
    double v, sd = 0;
    const char *p;
    if (!number(e->value, &v, &p))
      return prs_error_set(err, PRS_DOM_IO, PRS_EINVAL, "line %d: %s = '%s' is not a finite number", e->line, e->key,
                           e->value);
    while (*p == ' ' || *p == '\t') p++;
    if (!strncmp(p, "+-", 2)) {
      p += 2;
      if (!number(p, &sd, &p) || sd < 0)
        return prs_error_set(err, PRS_DOM_IO, PRS_EINVAL, "line %d: %s: the standard deviation after '+-' is not a number >= 0",
                             e->line, e->key);
      while (*p == ' ' || *p == '\t') p++;
    }
    if (*p)
      return prs_error_set(err, PRS_DOM_IO, PRS_EINVAL, "line %d: %s: unexpected '%s' after the value (value [+- std], SI units)",
                           e->line, e->key, p);
    if (k >= PRS_KC_SCALE && k < PRS_KC_WORLD && !(v > 0.5 && v < 2))
      return prs_error_set(err, PRS_DOM_IO, PRS_EINVAL, "line %d: %s = %g: an encoder scale is near 1", e->line, e->key, v);
    theta[k] = v;
    if (stdv) stdv[k] = sd;
    if (given) given[k] = 1;
  }
  return PRS_OK;
}

prs_status prs_calfile_set_kinematic(prs_calfile *cf, const double theta[PRS_KC_NPAR], const double stdv[PRS_KC_NPAR],
                                     const unsigned char free[PRS_KC_NPAR], prs_error *err) {
  for (int k = 0; k < PRS_KC_NPAR; k++) {
    if (k >= PRS_KC_WORLD && theta[k] == 0 && !(free && free[k])) continue;
    char v[96];
    if (stdv && stdv[k] > 0) snprintf(v, sizeof v, "%.9f +- %.2e", theta[k], stdv[k]);
    else snprintf(v, sizeof v, "%.9f", theta[k]);
    prs_status rc = prs_calfile_set(cf, PRS_CAL_KINEMATIC, prs_kcal_name(k), v, err);
    if (rc) return rc;
  }
  return PRS_OK;
}

prs_status prs_calfile_apply(const char *path, const prs_params *p, prs_geometry *g, prs_error *err) {
  prs_calfile *cf;
  prs_status rc = prs_calfile_read(path, &cf, err);
  if (rc) return rc;
  prs_geometry nom;
  prs_geometry_nominal(p, &nom);
  double th[PRS_KC_NPAR];
  prs_kcal_from_geometry(p, &nom, th);
  rc = prs_calfile_kinematic(cf, th, NULL, NULL, err);
  prs_calfile_free(cf);
  if (rc) return prs_error_wrap(err, "%s: ", path);
  prs_kcal_to_geometry(p, th, &nom, 1, g);
  return PRS_OK;
}

/* ---- [dynamic] model.* ------------------------------------------------------
 * The machine's dynamic parameters as the plant file writes them
 * (src/plant/plant_file.c: model.<name> of prs_param_table, model.elastic):
 * a plant saved as the truth, or an identification (scripts/
 * identify_dynamics.lua), loads into a model with the same names. The other
 * keys of [dynamic] (axis<i>.* the actuators, geometry.*, ident.* the
 * identification's records) belong to the plant and are left alone here. */
prs_status prs_calfile_apply_params(const char *path, prs_params *p, prs_error *err) {
  prs_calfile *cf;
  prs_status rc = prs_calfile_read(path, &cf, err);
  if (rc) return rc;
  for (int i = 0; !rc && i < cf->n; i++) {
    const prs_cal_entry *e = &cf->e[i];
    if (e->section != PRS_CAL_DYNAMIC || strncmp(e->key, "model.", 6)) continue;
    const char *n = e->key + 6;
    if (!strcmp(n, "elastic")) {
      rc = prs_elastic_parse(e->value, &p->elastic, err);
      continue;
    }
    const prs_param_info *pi = prs_param_find(prs_param_table, n);
    double v;
    const char *end;
    if (!pi) rc = prs_error_set(err, PRS_DOM_IO, PRS_EINVAL, "unknown model parameter '%s' in [dynamic]", e->key);
    else if (!number(e->value, &v, &end) || *end)
      rc = prs_error_set(err, PRS_DOM_IO, PRS_EINVAL, "%s = '%s' is not a finite number", e->key, e->value);
    else rc = prs_param_set(pi, p, v, NULL, err);
    if (rc) prs_error_wrap(err, "%s:%d: ", path, e->line);
  }
  prs_calfile_free(cf);
  if (!rc && (rc = prs_params_validate(p, err))) prs_error_wrap(err, "%s: ", path);
  return rc;
}
