/* prs_names.h — name tables: the one way prsh maps names to C struct
 * fields (model parameters, actuator, controller, limits, homing, drive
 * simulator, rig options), with units, docs, types and ranges. Bindings,
 * help, serialisation and calibration files iterate these instead of
 * listing fields again. Implemented in params.c. */
#ifndef PRS_NAMES_H
#define PRS_NAMES_H

#include <stddef.h>

#include "prs_error.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Name table: the one place that maps names to the fields of a C struct
 * (parameters, options), used by the Lua layer, serialisation and help. The
 * last entry has name == NULL. Written positionally as {name, offset, unit,
 * doc} an entry is a double with any finite value; type and lo..hi (checked
 * when lo < hi) make it an integer of that C type or a bounded number. */
typedef enum {
  PRS_PT_DOUBLE = 0,
  PRS_PT_INT,  /* int */
  PRS_PT_U8,   /* uint8_t */
  PRS_PT_U16,  /* uint16_t */
  PRS_PT_I32,  /* int32_t */
  PRS_PT_U32,  /* uint32_t */
  PRS_PT_BOOL  /* int, 0 or 1; from a Lua boolean */
} prs_ptype;
typedef struct {
  const char *name;
  size_t offset; /* offsetof(struct, field) */
  const char *unit;
  const char *doc;
  prs_ptype type;
  double lo, hi; /* inclusive range, checked when lo < hi */
} prs_param_info;
/* An entry for field of struct st, named as the field:
 *   PRS_PARAM(prs_rig_recover_opts, speed, PRS_PT_DOUBLE, 1e-6, 0.1, "m/s", "slider speed") */
#define PRS_PARAM(st, field, ty, lo_, hi_, u_, d_) \
  {.name = #field, .offset = offsetof(st, field), .unit = u_, .doc = d_, .type = ty, .lo = lo_, .hi = hi_}
/* Find name in a table (NULL if absent); set a field from a number, checking
 * finiteness, integrality and range by the entry's type ("what" names the
 * table in the message: "homing.method = 1e12 is outside 0..65535"); read a
 * field as a double. */
const prs_param_info *prs_param_find(const prs_param_info *table, const char *name);
prs_status prs_param_set(const prs_param_info *pi, void *base, double v, const char *what, prs_error *err);
double prs_param_get(const prs_param_info *pi, const void *base);

#ifdef __cplusplus
}
#endif
#endif
