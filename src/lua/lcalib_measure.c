/* lcalib_measure.c — prs.calib.measure and perturb: the machine with
 * hidden errors, for rehearsing a calibration without the machine.
 *
 * measure is a virtual instrument: the poses a machine whose geometry is
 * m's plus errors would show at the given configurations, with Gaussian
 * noise, as the data set prs.calib.kinematic reads. Its generator is its
 * own (xorshift and Box-Muller, seeded by a number), so that a rehearsal
 * is the same on every machine and does not move another generator.
 * perturb gives the same hidden machine as a model, a plant for the
 * simulated rig. */
#include "lcalib.h"

#include "prs_log.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

/* the configurations at idx: {{s = {..}}, ...} (design's) or {{s1, s2, s3}, ...} */
static double (*read_configs(lua_State *L, int idx, int *n, const char *fn))[3] {
  luaL_checktype(L, idx, LUA_TTABLE);
  int k = (int)lua_rawlen(L, idx);
  if (k < 1) luaL_argerror(L, idx, lua_pushfstring(L, "%s: no configuration", fn));
  double(*s)[3] = lua_newuserdatauv(L, sizeof(double[3]) * (size_t)k, 0);
  for (int q = 0; q < k; q++) {
    lua_rawgeti(L, idx, q + 1);
    if (lua_istable(L, -1)) { /* {s = {...}, pose = ...} or the triple itself */
      if (lua_getfield(L, -1, "s") == LUA_TNIL) lua_pop(L, 1);
      else lua_remove(L, -2);
    }
    char what[64];
    snprintf(what, sizeof what, "%s: configuration %d", fn, q + 1);
    prs_lua_checkvec3(L, -1, s[q], what);
    lua_pop(L, 1);
  }
  *n = k;
  return s;
}

static uint64_t xs(uint64_t *st) {
  *st ^= *st << 13, *st ^= *st >> 7, *st ^= *st << 17;
  return *st;
}
static double gauss(uint64_t *st) {
  double u1 = ((xs(st) >> 11) + 0.5) / 9007199254740992.0, u2 = ((xs(st) >> 11) + 0.5) / 9007199254740992.0;
  return sqrt(-2 * log(u1)) * cos(2 * M_PI * u2);
}

/* errors = {name = delta}: calibration parameter deltas (SI) added to th */
static void read_errors(lua_State *L, int idx, const char *fn, double th[PRS_KC_NPAR]) {
  idx = lua_absindex(L, idx);
  luaL_checktype(L, idx, LUA_TTABLE);
  lua_pushnil(L);
  while (lua_next(L, idx)) {
    int k = lua_type(L, -2) == LUA_TSTRING ? prs_kcal_find(lua_tostring(L, -2)) : -1;
    if (k < 0) luaL_error(L, "%s: errors: unknown parameter '%s' (see prs.calib.params())", fn, lua_tostring(L, -2));
    if (lua_type(L, -1) != LUA_TNUMBER || !isfinite(lua_tonumber(L, -1)))
      luaL_error(L, "%s: errors.%s must be a finite number (%s)", fn, prs_kcal_name(k), prs_kcal_unit(k));
    th[k] += lua_tonumber(L, -1);
    lua_pop(L, 1);
  }
}

/* prs.calib.measure's seed: mixed into the instrument's generator (no C struct) */
typedef struct {
  double seed;
} mopts;
static const prs_param_info mopts_table[] = {
    PRS_PARAM(mopts, seed, PRS_PT_DOUBLE, 0, 9007199254740992.0, "", "noise seed (a whole number)"), {.name = NULL}};

/* prs.calib.measure: a virtual instrument on a machine with hidden errors */
static int l_measure(lua_State *L) {
  static const char *fn = "prs.calib.measure";
  const prs_model *m = prs_lua_checkmodel(L, 1);
  static const char *const extra[] = {"errors", "noise", "columns", NULL};
  mopts mo = {0};
  prs_lua_optset set = {mopts_table, &mo};
  prs_lua_readopts(L, 3, fn, NULL, &set, 1, extra);
  int n;
  double(*s)[3] = read_configs(L, 2, &n, fn);
  double th[PRS_KC_NPAR], noise[PRS_KC_NCOL];
  unsigned char mask[PRS_KC_NCOL];
  memset(mask, 1, sizeof mask);
  prs_kcal_from_geometry(&m->p, &m->g, th);
  int has = lua_istable(L, 3);
  prs_lcalib_read_sigma(L, has ? 3 : 0, "noise", 1, fn, noise);
  uint64_t seed = 88172645463325252ull;
  if (has) {
    if (lua_getfield(L, 3, "errors") != LUA_TNIL) read_errors(L, -1, fn, th);
    lua_pop(L, 1);
    prs_lcalib_read_columns(L, 3, fn, mask);
    seed += (uint64_t)mo.seed * 0x9E3779B97F4A7C15ull;
  }
  double(*y)[PRS_KC_NCOL] = lua_newuserdatauv(L, sizeof(double[6]) * (size_t)n, 0);
  prs_error e;
  if (prs_kcal_predict(m, th, n, (const double(*)[3])s, y, &e)) return prs_lua_raise(L, fn, &e);
  prs_log *lg = prs_lua_pushlog(L, prs_log_new());
  if (!lg) return luaL_error(L, "%s: out of memory", fn);
  int ok = 1;
  for (int i = 0; i < 3; i++) {
    char nm[8];
    snprintf(nm, sizeof nm, "s_%d", i + 1);
    ok &= prs_log_add_column(lg, nm, "m") >= 0;
  }
  for (int c = 0; c < PRS_KC_NCOL; c++)
    if (mask[c]) ok &= prs_log_add_column(lg, prs_kcal_cols[c], c < 3 ? "m" : "rad") >= 0;
  ok &= prs_log_set_meta(lg, "name", "prs.calib.measure") == 0;
  for (int q = 0; q < n && ok; q++) {
    double row[9];
    int w = 0;
    for (int i = 0; i < 3; i++) row[w++] = s[q][i];
    for (int c = 0; c < PRS_KC_NCOL; c++)
      if (mask[c]) row[w++] = y[q][c] + noise[c] * gauss(&seed);
    ok &= prs_log_append(lg, row) == 0;
  }
  if (!ok) return luaL_error(L, "%s: out of memory", fn);
  return 1;
}

/* prs.calib.perturb(m, errors): the as-built machine of m plus errors */
static int l_perturb(lua_State *L) {
  static const char *fn = "prs.calib.perturb";
  const prs_model *m = prs_lua_checkmodel(L, 1);
  double th[PRS_KC_NPAR];
  prs_kcal_from_geometry(&m->p, &m->g, th);
  read_errors(L, 2, fn, th);
  for (int k = PRS_KC_SCALE; k < PRS_KC_NPAR; k++)
    if (th[k] != (k < PRS_KC_WORLD ? 1 : 0))
      return luaL_error(L, "%s: %s is not geometry (an encoder scale belongs to the rig's counts-to-slider "
                           "conversion, a frame to the instrument)", fn, prs_kcal_name(k));
  prs_geometry g;
  prs_kcal_to_geometry(&m->p, th, &m->g, 1, &g);
  prs_lcalib_push_model(L, 1, &g);
  return 1;
}

const prs_lua_fn prs_lcalib_measure_fns[] = {
    {"measure", l_measure, "prs.calib.measure(m, configs [, {errors = {name = delta}, noise = {px = ...}, columns = {...}, seed = n}]) -> log",
     "A virtual instrument: the poses of a machine whose geometry is m's plus hidden errors (calibration parameter "
     "deltas by name, SI), at the configurations (design's list, or {s1, s2, s3} triples), with Gaussian noise "
     "(default 1 um, 5 urad; 0 allowed), as a data set for prs.calib.kinematic (columns s_1..s_3 and the measured "
     "ones). For rehearsing a calibration without the machine.\n"
     "  d = prs.calib.measure(m, c, {errors = {L1 = 0.2*mm, [\"A2.z\"] = -0.1*mm}})"},
    {"perturb", l_perturb, "prs.calib.perturb(m, errors) -> model",
     "The as-built machine of m plus errors (calibration parameter deltas by name, SI: prs.calib.params(); encoder "
     "offsets folded into A_i; scales and frames are not geometry and are refused): a plant for "
     "prs.rig.open{plant = ...} or prs.sim, hidden from the calibration.\n"
     "  hidden = prs.calib.perturb(m, {L1 = 0.3*mm, [\"PB2.w\"] = -0.2*mm})"},
    {NULL, NULL, NULL, NULL}};
