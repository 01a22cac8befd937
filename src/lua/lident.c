/* lident.c — prs.ident: the dynamic identification (src/ident) from Lua.
 * A thin binding: options in, C numerics, result tables out. The result of
 * prs.ident.dynamic carries its report (r:report(), tostring(r)), written
 * here because it is text for a person, not numerics. */
#include "prs_ident.h"
#include "prs_lua.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define RESULT_MT "prs.ident.result"
#define BASE_MT "prs.ident.base"
#define KT_MT "prs.ident.kt"

/* actuator = {...} (all axes) or actuators = {{...} x 3}: only iR matters
 * to the regressor; J1, J2, c1 give the nominal Ja, c */
static void read_actuators(lua_State *L, int t, prs_actuator_params act[3], const char *fn) {
  for (int i = 0; i < 3; i++) prs_actuator_params_default(&act[i]);
  if (lua_isnoneornil(L, t)) return;
  lua_getfield(L, t, "actuator");
  for (int i = 0; i < 3; i++) prs_lua_readparams(L, -1, prs_actuator_param_table, &act[i], fn, "actuator");
  lua_pop(L, 1);
  if (lua_getfield(L, t, "actuators") == LUA_TTABLE)
    for (int i = 0; i < 3; i++) {
      lua_rawgeti(L, -1, i + 1);
      prs_lua_readparams(L, -1, prs_actuator_param_table, &act[i], fn, "actuators[i]");
      lua_pop(L, 1);
    }
  lua_pop(L, 1);
}

static void read_limits(lua_State *L, int t, prs_limits *lim, const char *fn) {
  prs_limits_default(lim);
  if (lua_isnoneornil(L, t)) return;
  lua_getfield(L, t, "limits");
  prs_lua_readparams(L, -1, prs_limits_table, lim, fn, "limits");
  lua_pop(L, 1);
}

/* The arguments of prs_ident_base_compute (no struct in C: they are
 * arguments there), and the data's options: the names of the options that
 * are not fields of the src/ident option structs. */
typedef struct {
  int states;    /* random states stacked (200) */
  uint32_t seed; /* (1) */
  double tol;    /* rank tolerance (0 = 1e-8) */
} base_opts;
static const prs_param_info base_table[] = {
    PRS_PARAM(base_opts, states, PRS_PT_INT, -2147483647.0, 2147483647.0, "", "random states stacked"),
    PRS_PARAM(base_opts, seed, PRS_PT_U32, 0, 2147483647.0, "", "random states' seed"),
    PRS_PARAM(base_opts, tol, PRS_PT_DOUBLE, 0, 0, "", "rank tolerance on the scaled R diagonal (0 = 1e-8)"),
    {.name = NULL}};
typedef struct {
  double kT;        /* N m/A: torque from current_i when the log has no torque_i (0: torques) */
  double accel_tol; /* rad/s^2: friction plateaus (0 = 2 % of the largest) */
  int stribeck;
} data_opts;
static const prs_param_info kT_table[] = {
    PRS_PARAM(data_opts, kT, PRS_PT_DOUBLE, 0, 0, "N m/A", "torque constant for logs with current_i (0: torque_i)"),
    {.name = NULL}};
static const prs_param_info friction_table[] = {
    PRS_PARAM(data_opts, accel_tol, PRS_PT_DOUBLE, 0, 0, "rad/s^2", "plateau samples: |acceleration| below (0 = 2 % of the largest)"),
    PRS_PARAM(data_opts, stribeck, PRS_PT_BOOL, 0, 0, "", "fit the Stribeck excess too"),
    {.name = NULL}};

#define ACT_KEYS "actuator", "actuators"

/* Reads the options at t into the sets (their defaults set by the caller),
 * w_coulomb into c with the actuators' iR: the config every call needs. */
static void read_cfg(lua_State *L, int t, prs_actuator_params act[3], prs_ident_cfg *c, prs_lua_optset *sets, int n,
                     const char *const *extra, const char *fn) {
  read_actuators(L, t, act, fn);
  prs_ident_cfg_default(c, act);
  sets[0] = (prs_lua_optset){prs_ident_cfg_table, c};
  prs_lua_readopts(L, t, fn, NULL, sets, n, extra);
}

/* the model, its config, its base: everything a call needs */
typedef struct {
  const prs_model *m;
  prs_actuator_params act[3];
  prs_ident_cfg c;
  prs_limits lim;
  base_opts bo;
  prs_ident_base b;
  double nom[PRS_IDENT_NP];
} ictx;

/* sets[0] and sets[1] are filled here (w_coulomb, the base's options);
 * the caller's own sets follow. */
static void setup(lua_State *L, int t, ictx *x, prs_lua_optset *sets, int n, const char *const *extra, const char *fn) {
  read_limits(L, t, &x->lim, fn);
  x->bo = (base_opts){200, 1, 0};
  sets[1] = (prs_lua_optset){base_table, &x->bo};
  read_cfg(L, t, x->act, &x->c, sets, n, extra, fn);
  if (!(x->c.w_coulomb > 0)) luaL_error(L, "%s: w_coulomb = %f rad/s must be > 0", fn, x->c.w_coulomb);
  prs_ident_params_of(x->m, x->act, x->nom);
  prs_error e;
  if (prs_ident_base_compute(x->m, &x->c, &x->lim, x->bo.states, x->bo.seed, x->bo.tol, &x->b, &e))
    prs_lua_raise(L, fn, &e);
}

static void push_base(lua_State *L, const prs_ident_base *b) {
  lua_createtable(L, b->nb, 3);
  for (int j = 0; j < b->nb; j++) {
    char buf[512];
    lua_createtable(L, 0, 3);
    prs_lua_setfields(L, -1, (const prs_lua_field[]){
        PRS_LUA_STR("name", prs_ident_base_describe(b, j, buf, sizeof buf)),
        PRS_LUA_STR("unit", prs_ident_base_unit(b, j)), PRS_LUA_STR("lead", prs_ident_param_names[b->ind[j]]), {0}});
    lua_rawseti(L, -2, j + 1);
  }
  lua_pushinteger(L, b->nb);
  lua_setfield(L, -2, "rank");
  lua_pushinteger(L, PRS_IDENT_NP);
  lua_setfield(L, -2, "np");
  lua_createtable(L, b->nd, 0);
  for (int k = 0; k < b->nd; k++) {
    lua_pushstring(L, prs_ident_param_names[b->dep[k]]);
    lua_rawseti(L, -2, k + 1);
  }
  lua_setfield(L, -2, "dependent");
  luaL_setmetatable(L, BASE_MT);
}

static int base_tostring(lua_State *L) {
  luaL_Buffer B;
  luaL_buffinit(L, &B);
  lua_getfield(L, 1, "rank");
  lua_getfield(L, 1, "np");
  char line[640];
  snprintf(line, sizeof line, "%d base parameters of %d:\n", (int)lua_tointeger(L, -2), (int)lua_tointeger(L, -1));
  lua_pop(L, 2);
  luaL_addstring(&B, line);
  for (int j = 1; lua_rawgeti(L, 1, j) == LUA_TTABLE; j++) {
    lua_getfield(L, -1, "name");
    lua_getfield(L, -2, "unit");
    snprintf(line, sizeof line, "  %2d  %s  [%s]\n", j, lua_tostring(L, -2), lua_tostring(L, -1));
    lua_pop(L, 3);
    luaL_addstring(&B, line);
  }
  lua_pop(L, 1);
  luaL_pushresult(&B);
  return 1;
}

/* prs.ident.params(m [, opts]) */
static int l_params(lua_State *L) {
  const char *fn = "prs.ident.params";
  ictx x;
  x.m = prs_lua_checkmodel(L, 1);
  static const char *const keys[] = {ACT_KEYS, NULL};
  prs_lua_checkkeys(L, 2, fn, keys);
  read_actuators(L, 2, x.act, fn);
  prs_ident_params_of(x.m, x.act, x.nom);
  lua_createtable(L, 0, PRS_IDENT_NP);
  for (int j = 0; j < PRS_IDENT_NP; j++) {
    lua_pushnumber(L, x.nom[j]);
    lua_setfield(L, -2, prs_ident_param_names[j]);
  }
  return 1;
}

/* prs.ident.regressor(m, s, sd, sdd [, opts]) -> 3 x 22 prs.mat */
static int l_regressor(lua_State *L) {
  const char *fn = "prs.ident.regressor";
  const prs_model *m = prs_lua_checkmodel(L, 1);
  double s[3], sd[3], sdd[3];
  prs_lua_checkvec3(L, 2, s, "s");
  prs_lua_checkvec3(L, 3, sd, "sd");
  prs_lua_checkvec3(L, 4, sdd, "sdd");
  static const char *const keys[] = {ACT_KEYS, NULL};
  prs_actuator_params act[3];
  prs_ident_cfg c;
  prs_lua_optset sets[1];
  read_cfg(L, 5, act, &c, sets, 1, keys, fn);
  prs_state st;
  memset(&st, 0, sizeof st);
  prs_error e;
  if (prs_state_update(m, &st, s, sd, NULL, &e)) return prs_lua_raise(L, fn, &e);
  double Y[3][PRS_IDENT_NP];
  prs_ident_regressor(m, &c, &st, sdd, Y);
  prs_mat_pushrm(L, 3, PRS_IDENT_NP, &Y[0][0]);
  return 1;
}

/* prs.ident.base(m [, opts]) */
static int l_base(lua_State *L) {
  const char *fn = "prs.ident.base";
  ictx x;
  x.m = prs_lua_checkmodel(L, 1);
  static const char *const keys[] = {ACT_KEYS, "limits", NULL};
  prs_lua_optset sets[2];
  setup(L, 2, &x, sets, 2, keys, fn);
  push_base(L, &x.b);
  return 1;
}

/* prs.ident.excitation(m [, opts]) -> profile, info */
static int l_excitation(lua_State *L) {
  const char *fn = "prs.ident.excitation";
  ictx x;
  x.m = prs_lua_checkmodel(L, 1);
  static const char *const keys[] = {ACT_KEYS, "limits", "algorithm", NULL};
  prs_ident_excite_opts o;
  prs_ident_excite_opts_default(&o);
  prs_lua_optset sets[3] = {[2] = {prs_ident_excite_table, &o}};
  setup(L, 2, &x, sets, 3, keys, fn);
  o.lim = x.lim;
  o.seed = x.bo.seed; /* one seed: the base's states and the start point (read into the first set) */
  if (!lua_isnoneornil(L, 2)) {
    int ty = lua_getfield(L, 2, "algorithm");
    if (ty == LUA_TSTRING) o.algorithm = lua_tostring(L, -1);
    else if (ty != LUA_TNIL) return luaL_error(L, "%s: algorithm must be an NLopt name like 'LN_SBPLX', got %s", fn, luaL_typename(L, -1));
    lua_pop(L, 1); /* the string stays alive in the options table */
  }
  prs_ident_excite_result r;
  prs_error e;
  prs_profile *p = prs_ident_excitation(x.m, &x.c, &x.b, x.nom, &o, &r, &e);
  if (!p) return prs_lua_raise(L, fn, &e);
  prs_lua_pushprofile(L, p);
  lua_createtable(L, 0, 8);
  prs_lua_setfields(L, -1, (const prs_lua_field[]){PRS_LUA_NUM("cond0", r.cond0), PRS_LUA_NUM("cond", r.cond),
      PRS_LUA_NUM("tau_peak", r.tau_peak), PRS_LUA_INT("nevals", r.nevals), PRS_LUA_NUM("period", 1 / o.f0),
      PRS_LUA_INT("harmonics", o.harmonics), PRS_LUA_STR("reason", r.reason), {0}});
  return 2;
}

static void data_of(lua_State *L, const prs_log *log, double kT, prs_ident_data *d, const char *fn, const char *what) {
  prs_error e;
  if (prs_ident_data_from_log(log, kT, d, &e)) {
    prs_error_wrap(&e, what);
    prs_lua_raise(L, fn, &e);
  }
}

/* the physical-consistency check of base parameter j: when every term is a
 * parameter that must be positive, with a positive coefficient, the sum must
 * be positive too */
static int violation(const prs_ident_base *b, int j, double v, double sd, char *buf, size_t n) {
  int need = prs_ident_param_sign[b->ind[j]];
  if (!need) return 0;
  for (int k = 0; k < b->nd; k++)
    if (b->beta[j][k] != 0 && (b->beta[j][k] < 0 || !prs_ident_param_sign[b->dep[k]])) return 0;
  if ((need == 1 && v > 0) || (need == 2 && v >= 0)) return 0;
  char name[512];
  prs_ident_base_describe(b, j, name, sizeof name);
  snprintf(buf, n, "%s = %.4g +- %.2g %s must be %s (it sums positive quantities)%s", name, v, sd,
           prs_ident_base_unit(b, j), need == 1 ? "> 0" : ">= 0",
           fabs(v) < 2 * sd ? "; within 2 sigma of 0: not identified by this excitation" : "");
  return 1;
}

static void push_fit3(lua_State *L, const double f[3]) {
  lua_createtable(L, 3, 0);
  for (int i = 0; i < 3; i++) lua_pushnumber(L, f[i]), lua_rawseti(L, -2, i + 1);
}

/* prs.ident.dynamic(m, log [, opts]) -> result */
static int l_dynamic(lua_State *L) {
  const char *fn = "prs.ident.dynamic";
  ictx x;
  x.m = prs_lua_checkmodel(L, 1);
  const prs_log *log = prs_lua_checklog(L, 2);
  static const char *const keys[] = {ACT_KEYS, "limits", "sigma", "validate", NULL};
  prs_ident_opts o;
  prs_ident_opts_default(&o);
  data_opts dop = {0, 0, 0};
  prs_lua_optset sets[4] = {[2] = {prs_ident_opts_table, &o}, [3] = {kT_table, &dop}};
  setup(L, 3, &x, sets, 4, keys, fn);
  if (!lua_isnoneornil(L, 3)) prs_lua_optnum3(L, 3, "sigma", o.sigma, fn); /* N m per sample */
  double kT = dop.kT;
  prs_ident_data d;
  data_of(L, log, kT, &d, fn, "");
  prs_ident_result r;
  prs_error e;
  prs_status rc = prs_ident_dynamic(x.m, &x.c, &x.b, &d, &o, &r, &e);
  prs_ident_data_free(&d);
  if (rc) return prs_lua_raise(L, fn, &e);
  /* validation on a second log */
  double fv[3] = {NAN, NAN, NAN}, fn0[3] = {NAN, NAN, NAN};
  int have_val = 0;
  if (!lua_isnoneornil(L, 3) && lua_getfield(L, 3, "validate") != LUA_TNIL) {
    const prs_log *vl = prs_lua_checklog(L, lua_gettop(L));
    prs_ident_data dv;
    data_of(L, vl, kT, &dv, fn, "validate: ");
    double *buf = malloc(9 * dv.n * sizeof(double)), pibn[PRS_IDENT_NP];
    if (!buf) {
      prs_ident_data_free(&dv);
      return luaL_error(L, "%s: out of memory", fn);
    }
    double *pred[3], *used[3], *nom[3];
    for (int i = 0; i < 3; i++) pred[i] = buf + i * dv.n, used[i] = buf + (3 + i) * dv.n, nom[i] = buf + (6 + i) * dv.n;
    prs_ident_base_params(&x.b, x.nom, pibn);
    size_t rows;
    rc = prs_ident_predict(x.m, &x.c, &x.b, r.pib, &dv, &o, pred, used, &rows, &e);
    if (!rc) rc = prs_ident_predict(x.m, &x.c, &x.b, pibn, &dv, &o, nom, used, &rows, &e);
    prs_ident_data_free(&dv);
    if (rc) {
      free(buf);
      prs_error_wrap(&e, "validate: ");
      return prs_lua_raise(L, fn, &e);
    }
    for (int i = 0; i < 3; i++) {
      prs_fit a, b;
      prs_fit_score(used[i], pred[i], rows, &a);
      prs_fit_score(used[i], nom[i], rows, &b);
      fv[i] = a.fit, fn0[i] = b.fit;
    }
    free(buf);
    have_val = 1;
  }
  lua_settop(L, 3);
  /* the result */
  lua_createtable(L, 0, 16);
  int R = lua_gettop(L);
  lua_createtable(L, r.nb, 0);
  double pibn[PRS_IDENT_NP];
  prs_ident_base_params(&x.b, x.nom, pibn);
  for (int j = 0; j < r.nb; j++) {
    char buf[512];
    lua_createtable(L, 0, 6);
    prs_lua_setfields(L, -1, (const prs_lua_field[]){
        PRS_LUA_STR("name", prs_ident_base_describe(&x.b, j, buf, sizeof buf)), PRS_LUA_NUM("value", r.pib[j]),
        PRS_LUA_NUM("sd", r.sd[j]), PRS_LUA_NUM("nominal", pibn[j]), PRS_LUA_STR("unit", prs_ident_base_unit(&x.b, j)),
        PRS_LUA_BOOL("physical", r.physical[j]), {0}});
    lua_rawseti(L, -2, j + 1);
  }
  lua_setfield(L, R, "base");
  lua_newtable(L); /* physical parameters identified alone */
  for (int j = 0; j < r.nb; j++)
    if (r.physical[j]) {
      lua_createtable(L, 0, 2);
      lua_pushnumber(L, r.pib[j]);
      lua_setfield(L, -2, "value");
      lua_pushnumber(L, r.sd[j]);
      lua_setfield(L, -2, "sd");
      lua_setfield(L, -2, prs_ident_param_names[x.b.ind[j]]);
    }
  lua_setfield(L, R, "params");
  lua_newtable(L);
  int nv = 0;
  for (int j = 0; j < r.nb; j++) {
    char buf[800];
    if (violation(&x.b, j, r.pib[j], r.sd[j], buf, sizeof buf)) lua_pushstring(L, buf), lua_rawseti(L, -2, ++nv);
  }
  lua_setfield(L, R, "violations");
  push_fit3(L, r.sigma_raw);
  lua_setfield(L, R, "sigma");
  push_fit3(L, r.fit);
  lua_setfield(L, R, "fit");
  if (have_val) {
    lua_createtable(L, 0, 2);
    push_fit3(L, fv);
    lua_setfield(L, -2, "fit");
    push_fit3(L, fn0);
    lua_setfield(L, -2, "fit_nominal");
    lua_setfield(L, R, "validation");
  }
  prs_lua_setfields(L, R, (const prs_lua_field[]){PRS_LUA_NUM("cond", r.cond), PRS_LUA_INT("rows", (lua_Integer)r.rows),
      PRS_LUA_INT("periods", r.periods), PRS_LUA_INT("harmonics", r.harmonics),
      PRS_LUA_STR("method", r.periodic ? "periodic" : "gaussian"), {0}});
  /* the report */
  luaL_Buffer B;
  luaL_buffinit(L, &B);
  char line[1024];
  if (r.periodic)
    snprintf(line, sizeof line,
             "dynamic identification: %d periods of %g s averaged, %d harmonics differentiated spectrally, %zu rows x 3 "
             "axes\n",
             r.periods, o.period, r.harmonics, r.rows);
  else
    snprintf(line, sizeof line,
             "dynamic identification: zero-phase Gaussian smoothing at %g Hz, central differences, %zu rows x 3 axes\n",
             o.fcut, r.rows);
  luaL_addstring(&B, line);
  snprintf(line, sizeof line,
           "residual sigma per sample %.3g %.3g %.3g N m, fit %.1f %.1f %.1f %%, condition number %.3g\n",
           r.sigma_raw[0], r.sigma_raw[1], r.sigma_raw[2], r.fit[0], r.fit[1], r.fit[2], r.cond);
  luaL_addstring(&B, line);
  snprintf(line, sizeof line, "base parameters (%d of %d; the rest enter only through these):\n", r.nb, PRS_IDENT_NP);
  luaL_addstring(&B, line);
  for (int j = 0; j < r.nb; j++) {
    char name[512];
    prs_ident_base_describe(&x.b, j, name, sizeof name);
    double rel = r.pib[j] != 0 ? 100 * r.sd[j] / fabs(r.pib[j]) : INFINITY;
    snprintf(line, sizeof line, "  %2d  %-36s %12.5g +- %-9.2g %-10s (nominal %.4g)%s\n", j + 1, name, r.pib[j], r.sd[j],
             prs_ident_base_unit(&x.b, j), pibn[j], rel > 50 ? "  poorly determined" : "");
    luaL_addstring(&B, line);
  }
  if (nv) {
    luaL_addstring(&B, "physical consistency: VIOLATED\n");
    lua_getfield(L, R, "violations");
    for (int k = 1; k <= nv; k++) {
      lua_rawgeti(L, -1, k);
      snprintf(line, sizeof line, "  %s\n", lua_tostring(L, -1));
      lua_pop(L, 1);
      luaL_addstring(&B, line);
    }
    lua_pop(L, 1);
  } else {
    luaL_addstring(&B, "physical consistency: ok (every combination of positive quantities is positive)\n");
  }
  if (have_val) {
    snprintf(line, sizeof line, "validation: torque fit nominal %.1f %.1f %.1f %%, identified %.1f %.1f %.1f %%\n",
             fn0[0], fn0[1], fn0[2], fv[0], fv[1], fv[2]);
    luaL_addstring(&B, line);
  }
  luaL_pushresult(&B);
  lua_setfield(L, R, "text");
  luaL_setmetatable(L, RESULT_MT);
  return 1;
}

static int result_report(lua_State *L) {
  luaL_checktype(L, 1, LUA_TTABLE);
  lua_getfield(L, 1, "text");
  return 1;
}

/* prs.ident.friction(m, log [, opts]) -> {{fc=, c=, fs=, vs=, sd_fc=, sd_c=, plateaus=} x 3} */
static int l_friction(lua_State *L) {
  const char *fn = "prs.ident.friction";
  const prs_model *m = prs_lua_checkmodel(L, 1);
  const prs_log *log = prs_lua_checklog(L, 2);
  static const char *const keys[] = {ACT_KEYS, NULL};
  prs_actuator_params act[3];
  prs_ident_cfg c;
  data_opts dop = {0, 0, 0};
  prs_lua_optset sets[3] = {[1] = {kT_table, &dop}, [2] = {friction_table, &dop}};
  read_cfg(L, 3, act, &c, sets, 3, keys, fn);
  double atol = dop.accel_tol;
  int stribeck = dop.stribeck;
  prs_ident_data d;
  data_of(L, log, dop.kT, &d, fn, "");
  prs_ident_friction_result r;
  prs_error e;
  prs_status rc = prs_ident_friction(m, &c, &d, atol, stribeck, &r, &e);
  prs_ident_data_free(&d);
  if (rc) return prs_lua_raise(L, fn, &e);
  lua_createtable(L, 3, 0);
  for (int i = 0; i < 3; i++) {
    lua_createtable(L, 0, 7);
    const struct { const char *k; double v; } f[] = {{"fc", r.fc[i]}, {"c", r.c[i]}, {"sd_fc", r.sd_fc[i]},
                                                     {"sd_c", r.sd_c[i]}, {"fs", r.fs[i]}, {"vs", r.vs[i]}};
    for (size_t q = 0; q < sizeof f / sizeof f[0]; q++) {
      if (!stribeck && (q == 4 || q == 5)) continue;
      lua_pushnumber(L, f[q].v);
      lua_setfield(L, -2, f[q].k);
    }
    lua_pushinteger(L, r.plateaus[i]);
    lua_setfield(L, -2, "plateaus");
    lua_rawseti(L, -2, i + 1);
  }
  return 1;
}

/* prs.ident.kt_excitation(m [, opts]) -> profile */
static int l_kt_excitation(lua_State *L) {
  const char *fn = "prs.ident.kt_excitation";
  const prs_model *m = prs_lua_checkmodel(L, 1);
  prs_ident_kt_excite_opts o;
  prs_ident_kt_excite_opts_default(&o);
  prs_lua_readparams(L, 2, prs_ident_kt_excite_table, &o, fn, NULL);
  prs_error e;
  prs_profile *p = prs_ident_kt_excitation(m, &o, &e);
  if (!p) return prs_lua_raise(L, fn, &e);
  prs_lua_pushprofile(L, p);
  return 1;
}

static void push_axes(lua_State *L, const int fitted[3], const double v[3]) {
  lua_createtable(L, 3, 0);
  for (int i = 0; i < 3; i++)
    if (fitted[i]) lua_pushnumber(L, v[i]), lua_rawseti(L, -2, i + 1);
}

/* prs.ident.kt(m, log [, opts]) -> {kt=, sigma=, f_res=, f_anti=, coherence=, ..., report=} */
static int l_kt(lua_State *L) {
  const char *fn = "prs.ident.kt";
  const prs_model *m = prs_lua_checkmodel(L, 1);
  const prs_log *log = prs_lua_checklog(L, 2);
  static const char *const keys[] = {ACT_KEYS, NULL};
  prs_actuator_params act[3];
  read_actuators(L, 3, act, fn);
  prs_ident_kt_opts o;
  prs_ident_kt_opts_default(&o);
  data_opts dop = {0, 0, 0};
  prs_lua_optset sets[2] = {{prs_ident_kt_opts_table, &o}, {kT_table, &dop}};
  prs_lua_readopts(L, 3, fn, NULL, sets, 2, keys);
  prs_ident_data d;
  data_of(L, log, dop.kT, &d, fn, "");
  prs_ident_kt_result r;
  prs_error e;
  prs_status rc = prs_ident_kt(m, act, &d, &o, &r, &e);
  prs_ident_data_free(&d);
  if (rc) return prs_lua_raise(L, fn, &e);
  lua_createtable(L, 0, 16);
  const struct { const char *k; const double *v; } f[] = {
      {"kt", r.kt},       {"sigma", r.sd_kt},         {"f_res", r.f_res}, {"f_anti", r.f_anti},
      {"coherence", r.coherence}, {"coherence_res", r.coh_res}, {"JL", r.JL}, {"sigma_JL", r.sd_JL},
      {"J1", r.J1},       {"c1", r.c1}, {"ct", r.ct}, {"kL", r.kL}, {"rms", r.rms}};
  for (size_t q = 0; q < sizeof f / sizeof f[0]; q++) {
    push_axes(L, r.fitted, f[q].v);
    lua_setfield(L, -2, f[q].k);
  }
  double bins[3] = {r.bins[0], r.bins[1], r.bins[2]};
  push_axes(L, r.fitted, bins);
  lua_setfield(L, -2, "bins");
  prs_lua_setfields(L, -1, (const prs_lua_field[]){PRS_LUA_INT("segments", r.segments), PRS_LUA_NUM("df", r.df),
      PRS_LUA_NUM("f_nyquist", r.f_nyq), {0}});
  luaL_Buffer B;
  luaL_buffinit(L, &B);
  char line[512];
  snprintf(line, sizeof line,
           "belt stiffness from the frequency response torque -> motor angle: %s %d %s, %.3g Hz bins, "
           "Nyquist %g Hz\n",
           o.period > 0 ? "Y/U averaged over" : "H1 over", r.segments,
           o.period > 0 ? "whole periods" : "Welch segments (Hann, 50 %)", r.df, r.f_nyq);
  luaL_addstring(&B, line);
  for (int i = 0; i < 3; i++) {
    if (!r.fitted[i]) continue;
    snprintf(line, sizeof line,
             "  axis %d: kt = %.4g +- %.2g N m/rad (belt %.4g N/m at the slider), J_L = %.4g +- %.2g kg m^2, "
             "anti-resonance %.1f Hz, resonance %.1f Hz, coherence %.3f (%.3f at the resonance), %d bins, "
             "rms residual %.2g\n",
             i + 1, r.kt[i], r.sd_kt[i], r.kt[i] * act[i].iR * act[i].iR, r.JL[i], r.sd_JL[i], r.f_anti[i], r.f_res[i],
             r.coherence[i], r.coh_res[i], r.bins[i], r.rms[i]);
    luaL_addstring(&B, line);
  }
  luaL_pushresult(&B);
  lua_setfield(L, -2, "report");
  luaL_setmetatable(L, KT_MT);
  return 1;
}

static int kt_tostring(lua_State *L) {
  lua_getfield(L, 1, "report");
  return 1;
}

static const prs_lua_fn ident_fns[] = {
    {"params", l_params, "prs.ident.params(m [, {actuator=, actuators=}]) -> {Mplat=, ..., Ja_1=, c_1=, fc_1=, tau0_1=, ...}",
     "The 22 dynamic parameters of the model and its actuators as the regressor orders them: Mplat, Iu, Iv, Iw, Mb, "
     "IbG, Mi, kr, ksf, kst (Table 1) and per axis Ja_i = J1 + J2 (kg m^2, rigid transmission), c_i = c1 (N m s/rad), "
     "fc_i = 0 (Coulomb, N m), tau0_i = 0 (offset, N m). Example: prs.ident.params(prs.model()).Mplat"},
    {"regressor", l_regressor, "prs.ident.regressor(m, s, sd, sdd [, {actuator=, w_coulomb = 0.5}]) -> mat 3 x 22",
     "Y with motor torques tau = Y pi for a rigid transmission: tau_i = (Y_m pi_m)_i / iR + Ja_i iR sdd_i + c_i iR sd_i "
     "+ fc_i tanh(iR sd_i / w_coulomb) + tau0_i, where Y_m pi_m is the inverse dynamics (59) (see "
     "src/ident/prs_ident.h for each column's equation). s, sd, sdd in m, m/s, m/s^2; columns in the order of "
     "prs.ident.params. Example: Y = prs.ident.regressor(m, m:ik{}, {0.01, 0, 0}, {0, 0, 0})"},
    {"base", l_base, "prs.ident.base(m [, {states = 200, seed = 1, tol = 1e-8, limits=, actuator=}]) -> base",
     "The base parameters: the combinations of the 22 that the motor torques determine, from Y stacked on random "
     "states inside the limits (pivoted QR, columns scaled). base[j] = {name = 'Mplat + 3/2 Mb', unit=, lead=}; "
     "base.rank, base.dependent (the parameters that only enter through others). print(base) lists them."},
    {"excitation", l_excitation,
     "prs.ident.excitation(m [, {harmonics = 5, f0 = 0.5, periods = 5, nstates = 60, maxeval = 400, tau_max = 0.3, "
     "margin = 0.9, seed = 1, algorithm = 'LN_SBPLX', limits=, actuator=}]) -> profile, info",
     "An optimal periodic excitation: per slider a Fourier series of `harmonics` harmonics of f0 (Hz) about the "
     "assembly configuration, a joint-space multisine profile of periods/f0 s, its coefficients chosen by NLopt for "
     "the condition number of the stacked base regressor (columns scaled to unit norm) inside the checks (stroke, "
     "flexures, singularity, v_max, a_max of the limits, and the nominal motor torque <= tau_max N m), each at "
     "`margin`. The profile passes p:check. info = {cond0, cond, tau_peak, nevals, period, harmonics, reason}."},
    {"dynamic", l_dynamic,
     "prs.ident.dynamic(m, log [, {period=, harmonics=, skip = 0, fcut = 20, decimate = 1, sigma=, kT=, validate = "
     "log2, actuator=, limits=, states=, seed=}]) -> result",
     "Identifies the base parameters from a log with t, motor_1..3 (rad) and torque_1..3 (N m; or current_1..3 with "
     "kT). period (s) > 0: whole periods after skip are averaged and the motor angles differentiated spectrally up "
     "to `harmonics` (0 = from the spectrum); no period: zero-phase Gaussian smoothing at fcut Hz and central "
     "differences. Weighted least squares (weights from each axis's residual sigma, or sigma N m per sample). "
     "result.base[j] = {name, value, sd, nominal, unit, physical}, result.params (physical parameters identified "
     "alone), result.violations (physical consistency), result.sigma, result.fit (%), result.validation = {fit, "
     "fit_nominal} with validate = a second log. r:report() or tostring(r) is the report."},
    {"friction", l_friction, "prs.ident.friction(m, log [, {stribeck = false, accel_tol=, kT=, actuator=}]) -> {{fc=, c=, sd_fc=, sd_c=, plateaus=} x 3}",
     "The friction curve per axis from constant-velocity moves in both directions: on the samples whose motor "
     "acceleration is below accel_tol (rad/s^2, default 2 % of the largest), the torque minus the model's static and "
     "velocity forces is fitted as fc sign(w) + c w + offset (+ fs exp(-(w/vs)^2) sign(w) with stribeck = true)."},
    {"kt", l_kt,
     "prs.ident.kt(m, log [, {axis = 0, period=, resolution = 1, skip = 0, f_lo = 5, f_hi=, coherence_min = 0.9, "
     "kt0=, kT=, actuator=}]) -> {kt=, sigma=, f_res=, f_anti=, coherence=, JL=, report=, ...}",
     "The belt stiffness k_t per axis (N m/rad at the motor) from a log of a swept sine or multisine (t, motor_i, "
     "torque_i or current_i with kT): the frequency response torque -> motor angle (Y/U of the spectra averaged over "
     "whole periods without a window when period (s) is given, else H1 = S_yu/S_uu by Welch with Hann windows of "
     "1/resolution s), and a least-squares "
     "fit of the two-inertia model (60) with the manipulator's load (J1, J_L, c1, c_t, k_t; k_L = K/iR^2 of the "
     "model) discretised exactly at the log's period, over the bins in f_lo..f_hi (default 0.9 x Nyquist) whose "
     "coherence is >= coherence_min. axis = 0: all three axes were driven together (the load is the row sums of M "
     "and K); 1..3: only that axis (and only it is fitted). Per-axis tables kt, sigma (standard deviations from the "
     "residual scatter), f_anti, f_res (Hz, undamped, of the fitted model), coherence (mean over the fitted bins), "
     "coherence_res, JL, sigma_JL, J1, c1, ct, kL, rms, bins; report (also tostring(r)). Errors: no excitation, too "
     "short, missing columns, a pair outside the coherent band (the log is too slow: see doc/identification.md)."},
    {"kt_excitation", l_kt_excitation,
     "prs.ident.kt_excitation(m [, {axis = 0, f0 = 1, f1 = 95, period = 1, periods = 4, amp = 20e-6}]) -> profile",
     "The excitation for prs.ident.kt: a joint-space multisine set-point (Schroeder phases, lines every 1/period Hz "
     "from f0 to f1, amp m rms) about the assembly configuration on every slider (axis = 0, all in phase: a pz "
     "motion) or on one. A position set-point because the machine runs with its position loop closed; f1 stays "
     "below the 5 ms position loop's Nyquist frequency, and the loop's staircase carries the torque's spectrum up to "
     "three times higher. Example: prs.sim(m, prs.ident.kt_excitation(m), {check = false})"},
    {NULL, NULL, NULL, NULL}};

static const prs_lua_fn result_fns[] = {
    {"report", result_report, "r:report() -> string",
     "The identification report: method, residuals, the base parameters in words with values, standard deviations "
     "and nominal values, the physical-consistency check, the validation fit."},
    {NULL, NULL, NULL, NULL}};

void prs_lua_open_ident(lua_State *L, int t) {
  t = lua_absindex(L, t);
  prs_lua_newclass(L, RESULT_MT, "r:", result_fns, (const luaL_Reg[]){{"__tostring", result_report}, {NULL, NULL}});
  prs_lua_newclass(L, KT_MT, NULL, NULL, (const luaL_Reg[]){{"__tostring", kt_tostring}, {NULL, NULL}});
  prs_lua_newclass(L, BASE_MT, NULL, NULL, (const luaL_Reg[]){{"__tostring", base_tostring}, {NULL, NULL}});
  lua_newtable(L);
  prs_lua_register(L, -1, "prs.ident.", ident_fns);
  prs_lua_doc_value(L, -1, "prs.ident", "prs.ident.params, regressor, base, excitation, dynamic, friction, kt, kt_excitation",
                    "Dynamic identification: the regressor of (59) with the rigid actuator, the base parameters, an "
                    "optimal excitation, the parameters from a log with standard deviations, the friction curve, the belt stiffness from a swept sine. See "
                    "doc/identification.md.");
  lua_setfield(L, t, "ident");
}
