/* params.c — Table 1, the parameter name table, validation, and the
 * derived constants of a prs_model.
 *
 * The name table is the single source for parameter names, units and docs:
 * the Lua layer, help and serialisation iterate it instead of listing the
 * fields again. Validation is strict because every later computation trusts
 * the model: a NaN or a geometry that cannot reach home is refused here,
 * with the parameter and value in the message. */
#include "prs_model.h"
#include "small.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdint.h>
#include <string.h>

#define P(field, u_, d_) {.name = #field, .offset = offsetof(prs_params, field), .unit = u_, .doc = d_}
const prs_param_info prs_param_table[] = {
    P(a, "m", "radius of the actuator origins A_i (OA_i)"),
    P(b, "m", "radius of the spherical joints B_i on the platform (PB_i)"),
    P(L, "m", "bar length C_iB_i"),
    P(Mb, "kg", "mass of a bar"),
    P(IbG, "kg m^2", "inertia of a bar about its centre, in its plane"),
    P(Mplat, "kg", "platform mass (centre of mass at P)"),
    P(alpha0, "rad", "revolute angle at home, undeformed flexure"),
    P(Iu, "kg m^2", "platform inertia about U"),
    P(Iv, "kg m^2", "platform inertia about V"),
    P(Iw, "kg m^2", "platform inertia about W"),
    P(Mi, "kg", "mass of a slider (coupling)"),
    P(kr, "N m/rad", "revolute flexure stiffness"),
    P(ksf, "N m/rad", "spherical flexure bending stiffness (m and n axes)"),
    P(kst, "N m/rad", "spherical flexure torsional stiffness (l axis)"),
    P(g, "m/s^2", "gravity"),
    {.name = NULL}};
#undef P

const prs_param_info *prs_param_find(const prs_param_info *table, const char *name) {
  for (; table->name; table++)
    if (!strcmp(table->name, name)) return table;
  return NULL;
}

/* The range a type can hold, intersected with the entry's own. */
static void type_range(const prs_param_info *pi, double *lo, double *hi) {
  *lo = -INFINITY;
  *hi = INFINITY;
  switch (pi->type) {
  case PRS_PT_DOUBLE: *lo = -INFINITY; *hi = INFINITY; break;
  case PRS_PT_INT: *lo = -2147483648.0; *hi = 2147483647.0; break;
  case PRS_PT_U8: *lo = 0; *hi = 255; break;
  case PRS_PT_U16: *lo = 0; *hi = 65535; break;
  case PRS_PT_I32: *lo = -2147483648.0; *hi = 2147483647.0; break;
  case PRS_PT_U32: *lo = 0; *hi = 4294967295.0; break;
  case PRS_PT_BOOL: *lo = 0; *hi = 1; break;
  }
  if (pi->lo < pi->hi) {
    if (pi->lo > *lo) *lo = pi->lo;
    if (pi->hi < *hi) *hi = pi->hi;
  }
}

prs_status prs_param_set(const prs_param_info *pi, void *base, double v, const char *what, prs_error *err) {
  const char *sep = what && *what ? "." : "";
  if (!what) what = "";
  if (!isfinite(v)) return prs_fail(err, PRS_EINVAL, "%s%s%s = %g is not a finite number", what, sep, pi->name, v);
  if (pi->type != PRS_PT_DOUBLE && v != floor(v))
    return prs_fail(err, PRS_EINVAL, "%s%s%s = %.17g must be an integer", what, sep, pi->name, v);
  double lo, hi;
  type_range(pi, &lo, &hi);
  if (v < lo || v > hi)
    return prs_fail(err, PRS_EINVAL, "%s%s%s = %.17g is outside %.17g..%.17g%s%s", what, sep, pi->name, v, lo, hi,
                    pi->unit && *pi->unit ? " " : "", pi->unit ? pi->unit : "");
  char *f = (char *)base + pi->offset;
  switch (pi->type) {
  case PRS_PT_DOUBLE: *(double *)f = v; break;
  case PRS_PT_INT: case PRS_PT_BOOL: *(int *)f = (int)v; break;
  case PRS_PT_U8: *(uint8_t *)f = (uint8_t)v; break;
  case PRS_PT_U16: *(uint16_t *)f = (uint16_t)v; break;
  case PRS_PT_I32: *(int32_t *)f = (int32_t)v; break;
  case PRS_PT_U32: *(uint32_t *)f = (uint32_t)v; break;
  }
  return PRS_OK;
}

double prs_param_get(const prs_param_info *pi, const void *base) {
  const char *f = (const char *)base + pi->offset;
  switch (pi->type) {
  case PRS_PT_DOUBLE: return *(const double *)f;
  case PRS_PT_INT: case PRS_PT_BOOL: return *(const int *)f;
  case PRS_PT_U8: return *(const uint8_t *)f;
  case PRS_PT_U16: return *(const uint16_t *)f;
  case PRS_PT_I32: return *(const int32_t *)f;
  case PRS_PT_U32: return *(const uint32_t *)f;
  }
  return NAN;
}

const char *prs_version(void) { return "0.1.0"; }

void prs_params_default(prs_params *p) {
  const double mm = 1e-3;
  p->a = 125.137 * mm;
  p->b = 47.61 * mm;
  p->L = 109.215 * mm;
  p->Mb = 0.028;
  p->IbG = 2.36e-5;
  p->Mplat = 0.153;
  p->alpha0 = 45.0 * M_PI / 180.0;
  p->Iu = 6.834e-5;
  p->Iv = 6.834e-5;
  p->Iw = 1.309e-5;
  p->Mi = 0.204;
  p->kr = 98.37;
  p->ksf = 32.665;
  p->kst = 24.46;
  p->g = 9.81;
  p->elastic = PRS_ELASTIC_ENERGY;
}

const char *prs_elastic_name(prs_elastic e) {
  return e == PRS_ELASTIC_PAPER ? "paper" : "energy";
}

prs_status prs_elastic_parse(const char *name, prs_elastic *out, prs_error *err) {
  if (!strcmp(name, "energy")) *out = PRS_ELASTIC_ENERGY;
  else if (!strcmp(name, "paper")) *out = PRS_ELASTIC_PAPER;
  else
    return prs_fail(err, PRS_EINVAL, "elastic = '%s': expected 'energy' or 'paper'", name);
  return PRS_OK;
}

prs_status prs_params_validate(const prs_params *p, prs_error *err) {
  for (const prs_param_info *pi = prs_param_table; pi->name; pi++) {
    double v = *(const double *)((const char *)p + pi->offset);
    if (!isfinite(v))
      return prs_fail(err, PRS_EINVAL, "parameter %s = %g is not a finite number", pi->name, v);
  }
  static const char *const positive[] = {"a", "b", "L", "Mb", "Mplat", "Mi", NULL};
  for (const char *const *n = positive; *n; n++)
    for (const prs_param_info *pi = prs_param_table; pi->name; pi++)
      if (!strcmp(pi->name, *n)) {
        double v = *(const double *)((const char *)p + pi->offset);
        if (!(v > 0))
          return prs_fail(err, PRS_EINVAL, "parameter %s = %g %s must be positive", pi->name, v, pi->unit);
      }
  static const char *const nonneg[] = {"IbG", "Iu", "Iv", "Iw", "kr", "ksf", "kst", "g", NULL};
  for (const char *const *n = nonneg; *n; n++)
    for (const prs_param_info *pi = prs_param_table; pi->name; pi++)
      if (!strcmp(pi->name, *n)) {
        double v = *(const double *)((const char *)p + pi->offset);
        if (v < 0)
          return prs_fail(err, PRS_EINVAL, "parameter %s = %g %s must not be negative", pi->name, v, pi->unit);
      }
  if (!(p->Iu > 0 && p->Iv > 0 && p->Iw > 0))
    return prs_fail(err, PRS_EINVAL, "platform inertias Iu, Iv, Iw = %g, %g, %g kg m^2 must be positive",
                    p->Iu, p->Iv, p->Iw);
  if (!(p->alpha0 > 0 && p->alpha0 < M_PI / 2))
    return prs_fail(err, PRS_EINVAL, "parameter alpha0 = %g rad (%g deg) must lie in (0, 90) deg",
                    p->alpha0, p->alpha0 * 180 / M_PI);
  /* Home: the slider sits at s = a - b - L cos(alpha0), which must be ahead of
   * A_i (s >= 0 would be the natural stroke origin, but the paper's home is
   * 0.3 mm; we only demand that C_i stays between A_i and the centre). */
  double sh = p->a - p->b - p->L * cos(p->alpha0);
  if (!(sh > -p->a && sh < p->a))
    return prs_fail(err, PRS_EINVAL,
                    "geometry cannot reach home: slider at s = a - b - L cos(alpha0) = %g mm "
                    "puts C_i outside the base (a = %g mm)",
                    sh * 1e3, p->a * 1e3);
  if (p->elastic != PRS_ELASTIC_ENERGY && p->elastic != PRS_ELASTIC_PAPER)
    return prs_fail(err, PRS_EINVAL, "elastic convention %d is unknown", (int)p->elastic);
  return PRS_OK;
}
