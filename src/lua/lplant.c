/* lplant.c — prs.plant: the simulated machine (prs_plant.h) as a Lua
 * value, for prs.sim{plant = p}, prs.drivesim.attach{plant = p} and
 * prs.rig.open{plant = p}.
 *
 * A plant is a constant: built once from options (or a file), read by the
 * one check function prs_lua_checkplant, never changed afterwards (a
 * different plant is a new prs.plant). The options are the C name tables
 * (prs_plant_effects_table, prs_actuator_param_table, prs_plant_desc_table)
 * through the one option reader, so a typo names the known keys. A
 * prs.model is accepted wherever a plant is (prs_lua_toplant): the machine
 * with that geometry and those masses and no effect. */
#include "prs_lua.h"
#include "prs_plant_file.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define PLANT_MT "prs.plant"

typedef struct {
  prs_plant_desc d;
} lplant;

const prs_plant_desc *prs_lua_checkplant(lua_State *L, int idx) {
  lplant *u = luaL_checkudata(L, idx, PLANT_MT);
  return &u->d;
}

const prs_plant_desc *prs_lua_testplant(lua_State *L, int idx) {
  lplant *u = luaL_testudata(L, idx, PLANT_MT);
  return u ? &u->d : NULL;
}

void prs_lua_readactuators(lua_State *L, int t, prs_actuator_params act[3], const char *fn) {
  if (lua_getfield(L, t, "actuators") != LUA_TNIL) {
    if (!lua_istable(L, -1) || luaL_len(L, -1) != 3)
      luaL_error(L, "%s: actuators must be {{...}, {...}, {...}} (one per axis)", fn);
    for (int i = 0; i < 3; i++) {
      lua_geti(L, -1, i + 1);
      char what[24];
      snprintf(what, sizeof what, "actuators[%d]", i + 1);
      prs_lua_readparams(L, -1, prs_actuator_param_table, &act[i], fn, what);
      lua_pop(L, 1);
    }
  }
  lua_pop(L, 1);
}

int prs_lua_toplant(lua_State *L, int idx, const prs_actuator_params act[3], prs_plant_desc *out, const char *fn,
                    const char *key) {
  const prs_plant_desc *d = prs_lua_testplant(L, idx);
  if (d) {
    *out = *d;
    return 1;
  }
  const prs_model *m = prs_lua_testmodel(L, idx);
  if (m) {
    prs_plant_desc_from_model(out, m, act);
    return 0;
  }
  return prs_lua_errorf(L, "%s: %s must be a prs.model or a prs.plant (the simulated machine), got %s", fn, key,
                        luaL_typename(L, idx));
}

/* friction = {motor = {coulomb =, stribeck =, vs =, viscous =, eps =}, slider = {...}} */
static void read_friction(lua_State *L, int t, prs_plant_effects *fx, const char *fn) {
  if (lua_getfield(L, t, "friction") == LUA_TNIL) {
    lua_pop(L, 1);
    return;
  }
  int ft = lua_gettop(L);
  if (!lua_istable(L, ft)) luaL_error(L, "%s: friction must be {motor = {...}, slider = {...}}", fn);
  lua_pushnil(L);
  while (lua_next(L, ft)) {
    const char *where = lua_type(L, -2) == LUA_TSTRING ? lua_tostring(L, -2) : NULL;
    if (!where || (strcmp(where, "motor") && strcmp(where, "slider")))
      luaL_error(L, "%s: friction.%s: unknown contact (known: motor, slider)", fn, where ? where : "?");
    if (!lua_istable(L, -1)) luaL_error(L, "%s: friction.%s must be a table {coulomb =, stribeck =, vs =, viscous =, eps =}", fn, where);
    int ct = lua_gettop(L);
    lua_pushnil(L);
    while (lua_next(L, ct)) {
      const char *k = lua_type(L, -2) == LUA_TSTRING ? lua_tostring(L, -2) : "?";
      char name[48];
      snprintf(name, sizeof name, "%s_%s", where, k);
      const prs_param_info *pi = prs_param_find(prs_plant_effects_table, name);
      if (!pi || strchr(k, '_'))
        luaL_error(L, "%s: friction.%s: unknown option '%s' (known: coulomb, stribeck, vs, viscous, eps)", fn, where, k);
      if (lua_type(L, -1) != LUA_TNUMBER) luaL_error(L, "%s: friction.%s.%s must be a number", fn, where, k);
      prs_error e;
      char what[40];
      snprintf(what, sizeof what, "friction.%s", where);
      prs_param_info alias = *pi;
      alias.name = k;
      if (prs_param_set(&alias, fx, lua_tonumber(L, -1), what, &e)) prs_lua_raise(L, fn, &e);
      lua_pop(L, 1);
    }
    lua_pop(L, 1);
  }
  lua_pop(L, 1);
}

static void read_axis_opts(lua_State *L, int t, prs_plant_effects *fx, prs_actuator_params *act, const char *fn,
                           const char *what) {
  const prs_lua_optset sets[] = {{prs_plant_effects_table, fx}, {prs_actuator_param_table, act}};
  static const char *const extra[] = {"friction", NULL};
  prs_lua_readopts(L, t, fn, what, sets, 2, extra);
  read_friction(L, t, fx, fn);
}

/* prs.plant{...} -> plant */
static int l_plant(lua_State *L) {
  const char *fn = "prs.plant";
  lplant *u = lua_newuserdatauv(L, sizeof *u, 0);
  memset(u, 0, sizeof *u);
  luaL_setmetatable(L, PLANT_MT);
  int ud = lua_gettop(L);
  prs_plant_desc *d = &u->d;
  prs_error e;
  prs_params pp;
  prs_params_default(&pp);
  prs_model m0;
  if (prs_model_init(&m0, &pp, &e)) return prs_lua_raise(L, fn, &e);
  prs_plant_desc_from_model(d, &m0, NULL);
  if (lua_isnoneornil(L, 1)) return 1;
  luaL_checktype(L, 1, LUA_TTABLE);
  if (lua_getfield(L, 1, "file") != LUA_TNIL) {
    if (lua_type(L, -1) != LUA_TSTRING) return luaL_error(L, "%s: file must be a path", fn);
    if (prs_plant_load(lua_tostring(L, -1), d, &e)) return prs_lua_raise(L, fn, &e);
  }
  lua_pop(L, 1);
  if (lua_getfield(L, 1, "model") != LUA_TNIL) d->model = *prs_lua_checkmodel(L, -1);
  lua_pop(L, 1);
  /* the common options apply to every axis, then axes[i] overrides */
  prs_plant_effects fx = d->fx[0];
  prs_actuator_params act = d->act[0];
  int fx_given = 0, act_given = 0;
  {
    static const char *const extra[] = {"model", "file", "actuator", "actuators", "friction", "axes", "seed", NULL};
    prs_plant_effects probe = fx;
    const prs_lua_optset sets[] = {{prs_plant_effects_table, &fx}, {prs_plant_desc_table, d}};
    prs_lua_readopts(L, 1, fn, NULL, sets, 2, extra);
    read_friction(L, 1, &fx, fn);
    fx_given = memcmp(&probe, &fx, sizeof fx) != 0;
  }
  if (lua_getfield(L, 1, "actuator") != LUA_TNIL) {
    prs_lua_readparams(L, -1, prs_actuator_param_table, &act, fn, "actuator");
    act_given = 1;
  }
  lua_pop(L, 1);
  for (int i = 0; i < 3; i++) {
    if (fx_given) d->fx[i] = fx;
    if (act_given) d->act[i] = act;
  }
  prs_lua_readactuators(L, 1, d->act, fn);
  if (lua_getfield(L, 1, "axes") != LUA_TNIL) {
    if (!lua_istable(L, -1) || luaL_len(L, -1) != 3)
      return luaL_error(L, "%s: axes must be {{...}, {...}, {...}} (the effects and actuator of each axis)", fn);
    for (int i = 0; i < 3; i++) {
      lua_geti(L, -1, i + 1);
      char what[24];
      snprintf(what, sizeof what, "axes[%d]", i + 1);
      if (!lua_istable(L, -1)) return luaL_error(L, "%s: %s must be a table", fn, what);
      read_axis_opts(L, lua_gettop(L), &d->fx[i], &d->act[i], fn, what);
      lua_pop(L, 1);
    }
  }
  lua_pop(L, 1);
  if (lua_getfield(L, 1, "seed") != LUA_TNIL) {
    int isint = 0;
    lua_Integer v = lua_tointegerx(L, -1, &isint);
    if (!isint || v < 0) return prs_lua_errorf(L, "%s: seed must be a whole number >= 0, got %s", fn, luaL_tolstring(L, -1, NULL));
    d->seed = (uint64_t)v;
  }
  lua_pop(L, 1);
  if (prs_plant_desc_validate(d, &e)) return prs_lua_raise(L, fn, &e);
  lua_settop(L, ud);
  return 1;
}

static int l_load(lua_State *L) {
  const char *path = luaL_checkstring(L, 1);
  lplant *u = lua_newuserdatauv(L, sizeof *u, 0);
  memset(u, 0, sizeof *u);
  luaL_setmetatable(L, PLANT_MT);
  prs_error e;
  if (prs_plant_load(path, &u->d, &e)) return prs_lua_raise(L, "prs.plant.load", &e);
  return 1;
}

static int l_save(lua_State *L) {
  const prs_plant_desc *d = prs_lua_checkplant(L, 1);
  const char *path = luaL_checkstring(L, 2);
  prs_error e;
  if (prs_plant_save(d, path, &e)) return prs_lua_raise(L, "plant:save", &e);
  return 0;
}

static int l_params(lua_State *L) {
  const prs_plant_desc *d = prs_lua_checkplant(L, 1);
  lua_newtable(L);
  prs_lua_pushparams(L, prs_param_table, &d->model.p);
  lua_pushstring(L, prs_elastic_name(d->model.p.elastic));
  lua_setfield(L, -2, "elastic");
  lua_setfield(L, -2, "model");
  prs_lua_pushparams(L, prs_geometry_table, &d->model.g);
  lua_setfield(L, -2, "geometry");
  lua_pushboolean(L, d->model.symmetric);
  lua_setfield(L, -2, "symmetric");
  lua_createtable(L, 3, 0);
  for (int i = 0; i < 3; i++) {
    prs_lua_pushparams(L, prs_plant_effects_table, &d->fx[i]);
    prs_lua_pushparams(L, prs_actuator_param_table, &d->act[i]);
    lua_setfield(L, -2, "actuator");
    lua_rawseti(L, -2, i + 1);
  }
  lua_setfield(L, -2, "axes");
  lua_pushnumber(L, d->encoder_counts);
  lua_setfield(L, -2, "encoder_counts");
  lua_pushnumber(L, d->torque_noise);
  lua_setfield(L, -2, "torque_noise");
  lua_pushinteger(L, (lua_Integer)d->seed);
  lua_setfield(L, -2, "seed");
  lua_pushboolean(L, prs_plant_desc_has_effects(d));
  lua_setfield(L, -2, "effects");
  return 1;
}

/* "backlash 0.01 rad, current_bw 500 Hz" for the effects that are on (axis 1, and "per axis" when they differ) */
static int l_tostring(lua_State *L) {
  const prs_plant_desc *d = prs_lua_checkplant(L, 1);
  prs_plant_effects off;
  prs_plant_effects_default(&off);
  luaL_Buffer b;
  luaL_buffinit(L, &b);
  lua_pushfstring(L, "prs.plant: %s geometry, ", d->model.symmetric ? "Table 1" : "as-built");
  luaL_addvalue(&b);
  int n = 0;
  for (const prs_param_info *pi = prs_plant_effects_table; pi->name; pi++) {
    double v = prs_param_get(pi, &d->fx[0]);
    int differs = prs_param_get(pi, &d->fx[1]) != v || prs_param_get(pi, &d->fx[2]) != v;
    if (v == prs_param_get(pi, &off) && !differs) continue;
    char buf[96];
    snprintf(buf, sizeof buf, "%s%s %.6g %s%s", n++ ? ", " : "effects: ", pi->name, v, pi->unit, differs ? " (axis 1)" : "");
    luaL_addstring(&b, buf);
  }
  if (d->encoder_counts > 0) {
    char buf[64];
    snprintf(buf, sizeof buf, "%sencoder_counts %.10g", n++ ? ", " : "effects: ", d->encoder_counts);
    luaL_addstring(&b, buf);
  }
  if (d->torque_noise > 0) {
    char buf[64];
    snprintf(buf, sizeof buf, "%storque_noise %.6g N m", n++ ? ", " : "effects: ", d->torque_noise);
    luaL_addstring(&b, buf);
  }
  if (!n) luaL_addstring(&b, "no effects (the model)");
  luaL_pushresult(&b);
  return 1;
}

static const prs_lua_fn methods[] = {
    {"params", l_params, "plant:params() -> {model = {...}, geometry = {...}, axes = {{effects..., actuator = {...}} x3}, encoder_counts, torque_noise, seed, effects}",
     "The plant's description as plain tables: the model's parameters and as-built geometry, per axis the effects "
     "(motor_coulomb, ..., backlash, current_bw, tau_max, stroke, ...; their units in help(\"prs.plant\")) and the "
     "actuator (J1, J2, c1, ct, kt, iR), the measurement and the seed; effects = true when any effect is on."},
    {"save", l_save, "plant:save(file)",
     "Writes the plant as a machine parameter file ([kinematic] the as-built geometry when not Table 1's, [dynamic] "
     "model.*, geometry.s_rest*, axis<i>.*, [drive] plant.*; 17 digits, so prs.plant.load gives the same plant back). "
     "The file is replaced whole (written to a temporary file and renamed). Example: p:save(\"truth.cal\")"},
    {NULL, NULL, NULL, NULL}};

static const prs_lua_fn module_fns[] = {
    {"load", l_load, "prs.plant.load(file) -> plant",
     "Reads a plant written by plant:save (or any machine parameter file: keys of other owners are left alone; an "
     "unknown model.*, geometry.*, axis<i>.* or plant.* key is an error naming file:line)."},
    {NULL, NULL, NULL, NULL}};

static int l_plant_call(lua_State *L) {
  lua_remove(L, 1); /* the prs.plant table */
  return l_plant(L);
}

void prs_lua_open_plant(lua_State *L, int prs_table) {
  prs_table = lua_absindex(L, prs_table);
  prs_lua_newclass(L, PLANT_MT, "plant:", methods, (const luaL_Reg[]){{"__tostring", l_tostring}, {NULL, NULL}});
  lua_newtable(L);
  prs_lua_register(L, lua_gettop(L), "prs.plant.", module_fns);
  prs_lua_setcall(L, -1, l_plant_call);
  prs_lua_doc_value(L, -1, "prs.plant",
                    "prs.plant{model = m, friction = {motor = {coulomb =, stribeck =, vs =, viscous =, eps =}, slider = {...}}, "
                    "kt_neg =, kt_k2 =, backlash =, current_bw =, tau_max =, stroke =, stop_k =, stop_c =, actuator = {...}, "
                    "actuators = {{...} x3}, axes = {{...} x3}, encoder_counts =, torque_noise =, seed =, file =} -> plant",
                    "The simulated machine, separate from the model the controller uses: a model (its geometry, as built, and "
                    "masses), the actuators (60) and the unmodelled effects, each off by default (doc/guide.md, \"A plant "
                    "that is not the model\", has each law and its source). friction: tanh-regularised Stribeck + viscous, "
                    "f(v) = [Fc + (Fs - Fc) exp(-(v/vs)^2)] tanh(v/eps) + Fv v, at the motor (N m, rad/s; eps default 0.05) "
                    "and the slider (N, m/s; eps default 0.005); kt_neg: belt stiffness factor moving in -s; kt_k2 (1/rad^2): "
                    "kt(d) = kt (1 + kt_k2 d^2); backlash (rad at the motor): total dead band between motor and belt; "
                    "current_bw (Hz): the current loop as a first-order lag; tau_max (N m): torque saturation; stroke (m): "
                    "hard stops at the plant's s_rest -/+ stroke (stop_k N/m, stop_c N s/m). The flat names (motor_coulomb, "
                    "slider_vs, ...) are accepted too; the common options apply to every axis, axes[i] overrides one. "
                    "file = path starts from a saved plant. Give it as plant = p to prs.sim, prs.drivesim.attach and "
                    "prs.rig.open (a prs.model is a plant without effects). Example: "
                    "p = prs.plant{model = m, friction = {motor = {coulomb = 0.005}}, backlash = 0.02, current_bw = 800}");
  lua_setfield(L, prs_table, "plant");
}
