/* plant_file.c — save and load a plant (prs_plant_file.h) through the
 * calibration file's reader and writer.
 *
 * Why the calibration file and not a new format: a plant is a machine's
 * parameters, and the machine already has one file an engineer diffs and
 * edits (prs_calfile.h); its parser is bounded and strict, and a plant
 * written here is a calibration file prs.model{calibration = ...} reads.
 * Values are written with 17 significant digits so that a load gives back
 * the same doubles; a Table 1 (symmetric) geometry writes no [kinematic]
 * section, so the loaded model is symmetric again (the same code paths,
 * the same bits). */
#include "prs_plant_file.h"

#include "prs_calfile.h"
#include "prs_kcal.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static prs_status put(prs_calfile *cf, prs_cal_section s, const char *key, double v, prs_error *err) {
  char buf[64];
  snprintf(buf, sizeof buf, "%.17g", v);
  return prs_calfile_set(cf, s, key, buf, err);
}

static prs_status put_table(prs_calfile *cf, prs_cal_section s, const char *prefix, const prs_param_info *t,
                            const void *base, prs_error *err) {
  for (const prs_param_info *pi = t; pi->name; pi++) {
    char key[64];
    snprintf(key, sizeof key, "%s%s", prefix, pi->name);
    prs_status rc = put(cf, s, key, prs_param_get(pi, base), err);
    if (rc) return rc;
  }
  return PRS_OK;
}

prs_status prs_plant_save(const prs_plant_desc *d, const char *path, prs_error *err) {
  prs_status rc = prs_plant_desc_validate(d, err);
  if (rc) return rc;
  prs_calfile *cf = prs_calfile_new();
  if (!cf) return prs_fail(err, PRS_ENOMEM, "out of memory");
  const prs_model *m = &d->model;
  if (!m->symmetric) {
    double th[PRS_KC_NPAR];
    prs_kcal_from_geometry(&m->p, &m->g, th);
    for (int k = 0; !rc && k < PRS_KC_NGEOM; k++) rc = put(cf, PRS_CAL_KINEMATIC, prs_kcal_name(k), th[k], err);
    for (int i = 0; !rc && i < 3; i++) {
      char key[32];
      snprintf(key, sizeof key, "geometry.s_rest%d", i + 1);
      rc = put(cf, PRS_CAL_DYNAMIC, key, m->g.s_rest[i], err);
    }
    if (!rc) rc = put(cf, PRS_CAL_DYNAMIC, "geometry.force_general", m->g.force_general, err);
  }
  if (!rc) rc = put_table(cf, PRS_CAL_DYNAMIC, "model.", prs_param_table, &m->p, err);
  if (!rc) rc = prs_calfile_set(cf, PRS_CAL_DYNAMIC, "model.elastic", prs_elastic_name(m->p.elastic), err);
  for (int i = 0; !rc && i < 3; i++) {
    char pre[16];
    snprintf(pre, sizeof pre, "axis%d.", i + 1);
    rc = put_table(cf, PRS_CAL_DYNAMIC, pre, prs_actuator_param_table, &d->act[i], err);
    if (!rc) rc = put_table(cf, PRS_CAL_DYNAMIC, pre, prs_plant_effects_table, &d->fx[i], err);
  }
  if (!rc) rc = put_table(cf, PRS_CAL_DRIVE, "plant.", prs_plant_desc_table, d, err);
  if (!rc) {
    char buf[32];
    snprintf(buf, sizeof buf, "%llu", (unsigned long long)d->seed);
    rc = prs_calfile_set(cf, PRS_CAL_DRIVE, "plant.seed", buf, err);
  }
  if (!rc) rc = prs_calfile_write(cf, path, err);
  prs_calfile_free(cf);
  return rc;
}

static int starts(const char *s, const char *p) { return !strncmp(s, p, strlen(p)); }

static prs_status num(const prs_cal_entry *e, const char *path, double *v, prs_error *err) {
  char *end;
  errno = 0;
  *v = strtod(e->value, &end);
  if (end == e->value || *end || errno == ERANGE)
    return prs_error_set(err, PRS_DOM_IO, PRS_EINVAL, "%s:%d: %s = '%s' is not a number", path, e->line, e->key,
                         e->value);
  return PRS_OK;
}

static prs_status set_by(const prs_param_info *t, void *base, const char *name, const prs_cal_entry *e,
                         const char *path, int *found, prs_error *err) {
  const prs_param_info *pi = prs_param_find(t, name);
  if (!pi) return PRS_OK;
  *found = 1;
  double v;
  prs_status rc = num(e, path, &v, err);
  if (!rc) rc = prs_param_set(pi, base, v, NULL, err);
  if (rc) return prs_error_wrap(err, "%s:%d: %s: ", path, e->line, e->key);
  return PRS_OK;
}

prs_status prs_plant_load(const char *path, prs_plant_desc *d, prs_error *err) {
  prs_calfile *cf;
  prs_status rc = prs_calfile_read(path, &cf, err);
  if (rc) return rc;
  prs_params p;
  prs_params_default(&p);
  prs_model m0;
  if ((rc = prs_model_init(&m0, &p, err))) {
    prs_calfile_free(cf);
    return rc;
  }
  prs_plant_desc_from_model(d, &m0, NULL); /* actuators and effects at their defaults */
  double s_rest[3] = {NAN, NAN, NAN}, force_general = 0;
  int has_geometry = 0;
  for (int k = 0; !rc && k < cf->n; k++) {
    const prs_cal_entry *e = &cf->e[k];
    int found = 0;
    if (e->section == PRS_CAL_KINEMATIC) {
      has_geometry = 1; /* read below by the calibration's own reader */
      continue;
    }
    if (e->section == PRS_CAL_DYNAMIC && starts(e->key, "model.")) {
      const char *n = e->key + 6;
      if (!strcmp(n, "elastic")) {
        found = 1;
        if ((rc = prs_elastic_parse(e->value, &p.elastic, err))) rc = prs_error_wrap(err, "%s:%d: ", path, e->line);
      } else rc = set_by(prs_param_table, &p, n, e, path, &found, err);
    } else if (e->section == PRS_CAL_DYNAMIC && starts(e->key, "geometry.")) {
      const char *n = e->key + 9;
      double v = 0;
      if (!strncmp(n, "s_rest", 6) && n[6] >= '1' && n[6] <= '3' && !n[7]) {
        found = 1;
        if (!(rc = num(e, path, &v, err))) s_rest[n[6] - '1'] = v;
      } else if (!strcmp(n, "force_general")) {
        found = 1;
        if (!(rc = num(e, path, &v, err))) force_general = v;
      }
      has_geometry = 1;
    } else if (e->section == PRS_CAL_DYNAMIC && starts(e->key, "axis") && e->key[4] >= '1' && e->key[4] <= '3' &&
               e->key[5] == '.') {
      int i = e->key[4] - '1';
      const char *n = e->key + 6;
      rc = set_by(prs_actuator_param_table, &d->act[i], n, e, path, &found, err);
      if (!rc && !found) rc = set_by(prs_plant_effects_table, &d->fx[i], n, e, path, &found, err);
    } else if (e->section == PRS_CAL_DRIVE && starts(e->key, "plant.")) {
      const char *n = e->key + 6;
      if (!strcmp(n, "seed")) {
        char *end;
        errno = 0;
        unsigned long long v = strtoull(e->value, &end, 10);
        found = 1;
        if (end == e->value || *end || errno || e->value[0] == '-')
          rc = prs_error_set(err, PRS_DOM_IO, PRS_EINVAL, "%s:%d: plant.seed = '%s' is not a whole number >= 0", path,
                             e->line, e->value);
        d->seed = v;
      } else rc = set_by(prs_plant_desc_table, d, n, e, path, &found, err);
    } else found = 1; /* somebody else's key */
    if (!rc && !found)
      rc = prs_error_set(err, PRS_DOM_IO, PRS_EINVAL, "%s:%d: unknown plant key '%s' in [%s]", path, e->line, e->key,
                         prs_cal_section_names[e->section]);
  }
  if (!rc && (rc = prs_params_validate(&p, err))) prs_error_wrap(err, "%s: ", path);
  if (!rc) {
    if (!has_geometry) rc = prs_model_init(&d->model, &p, err);
    else {
      prs_geometry nom, g;
      prs_geometry_nominal(&p, &nom);
      for (int i = 0; i < 3; i++)
        if (!isnan(s_rest[i])) nom.s_rest[i] = s_rest[i];
      nom.force_general = force_general != 0;
      double th[PRS_KC_NPAR];
      prs_kcal_from_geometry(&p, &nom, th);
      if (!(rc = prs_calfile_kinematic(cf, th, NULL, NULL, err))) {
        prs_kcal_to_geometry(&p, th, &nom, 1, &g);
        rc = prs_model_init_geometry(&d->model, &p, &g, err);
      }
    }
    if (rc) prs_error_wrap(err, "%s: ", path);
  }
  prs_calfile_free(cf);
  if (!rc && (rc = prs_plant_desc_validate(d, err))) prs_error_wrap(err, "%s: ", path);
  return rc;
}
