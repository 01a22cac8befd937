/* lprofile.c — prs.profile: motion profiles (src/sim/prs_profile.h) from
 * Lua, and the p: methods that only need the profile (eval, duration, space,
 * sample).
 *
 * A profile userdata holds one reference to an immutable C profile; "..",
 * prs.profile.concat and running simulations take their own references, so
 * a part outlives the Lua value it came from. prs_lua_checkprofile is the
 * one accessor of the type. Checking a profile against a model (p:check)
 * is in lcheck.c; running it in lsim.c. */
#include "prs_log_schema.h"
#include "prs_lua.h"
#include "prs_profile.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PRS_PROFILE_MT "prs.profile"

static int optbool(lua_State *L, int t, const char *k, int def, const char *fn) {
  int ty = lua_getfield(L, t, k), v = def;
  if (ty == LUA_TBOOLEAN) v = lua_toboolean(L, -1);
  else if (ty != LUA_TNIL) luaL_error(L, "%s: %s must be a boolean, got %s", fn, k, luaL_typename(L, -1));
  lua_pop(L, 1);
  return v;
}

/* ---- profiles -------------------------------------------------------- */

typedef struct {
  prs_profile *p;
} lprofile;

prs_profile *prs_lua_checkprofile(lua_State *L, int idx) {
  lprofile *u = luaL_checkudata(L, idx, PRS_PROFILE_MT);
  if (!u->p) luaL_error(L, "prs.profile: used after it was freed (its __gc has run; keep a reference to it)");
  return u->p;
}

static int push_profile(lua_State *L, prs_profile *p, const prs_error *e, const char *fn) {
  if (!p) return prs_lua_raise(L, fn, e);
  lprofile *u = lua_newuserdatauv(L, sizeof *u, 0);
  u->p = p;
  luaL_setmetatable(L, PRS_PROFILE_MT);
  return 1;
}

/* For other bindings (prs.ident.excitation): takes ownership of owned. */
void prs_lua_pushprofile(lua_State *L, prs_profile *owned) {
  lprofile *u = lua_newuserdatauv(L, sizeof *u, 0);
  u->p = owned;
  luaL_setmetatable(L, PRS_PROFILE_MT);
}

static const char *const ws_names[3] = {"pz", "psi", "theta"};
static const char *const js_names[3] = {"s1", "s2", "s3"};

static prs_space opt_space(lua_State *L, int t, const char *fn) {
  int ty = lua_getfield(L, t, "space");
  prs_space sp = PRS_WORKSPACE;
  if (ty == LUA_TSTRING) {
    const char *s = lua_tostring(L, -1);
    if (!strcmp(s, "joint")) sp = PRS_JOINT;
    else if (strcmp(s, "workspace")) luaL_error(L, "%s: space = '%s': expected 'workspace' or 'joint'", fn, s);
  } else if (ty != LUA_TNIL) {
    luaL_error(L, "%s: space must be 'workspace' or 'joint', got %s", fn, luaL_typename(L, -1));
  }
  lua_pop(L, 1);
  return sp;
}

/* A per-axis value: a number (all axes), {a, b, c}, or named keys {pz =
 * ...} / {s1 = ...}; missing axes get def[i]. */
void prs_lua_optaxes(lua_State *L, int t, const char *k, int joint, const double def[3], double out[3],
                     const char *fn, int number_all) {
  const char *const *nm = joint ? js_names : ws_names;
  for (int i = 0; i < 3; i++) out[i] = def[i];
  int ty = lua_getfield(L, t, k);
  if (ty == LUA_TNIL) {
    lua_pop(L, 1);
    return;
  }
  if (ty == LUA_TNUMBER && number_all) {
    double v = lua_tonumber(L, -1);
    for (int i = 0; i < 3; i++) out[i] = v;
  } else if (ty == LUA_TTABLE || prs_mat_test(L, -1)) {
    if (prs_mat_test(L, -1)) {
      prs_lua_checkvec3(L, lua_gettop(L), out, k);
    } else {
      int idx = lua_gettop(L);
      lua_pushnil(L);
      while (lua_next(L, idx)) {
        int ax = -1;
        if (lua_type(L, -2) == LUA_TNUMBER && lua_isinteger(L, -2)) {
          lua_Integer n = lua_tointeger(L, -2);
          if (n >= 1 && n <= 3) ax = (int)n - 1;
        } else if (lua_type(L, -2) == LUA_TSTRING) {
          const char *key = lua_tostring(L, -2);
          for (int i = 0; i < 3; i++)
            if (!strcmp(key, nm[i])) ax = i;
        }
        if (ax < 0)
          luaL_error(L, "%s: %s has an unknown axis key (%s space axes: %s, %s, %s or 1..3)", fn, k,
                     joint ? "joint" : "workspace", nm[0], nm[1], nm[2]);
        if (lua_type(L, -1) != LUA_TNUMBER) luaL_error(L, "%s: %s.%s must be a number", fn, k, nm[ax]);
        out[ax] = lua_tonumber(L, -1);
        if (!isfinite(out[ax])) luaL_error(L, "%s: %s.%s is not finite", fn, k, nm[ax]);
        lua_pop(L, 1);
      }
    }
  } else {
    luaL_error(L, "%s: %s must be %sa table of axes ({%s = ..., ...}), got %s", fn, k, number_all ? "a number or " : "",
               nm[0], luaL_typename(L, -1));
  }
  lua_pop(L, 1);
}

/* the default offset: Table 1's home (a profile does not know a model) */
static void home_of(prs_space sp, double q[3]) {
  prs_params p;
  prs_params_default(&p);
  prs_model m;
  prs_model_init(&m, &p, NULL);
  q[0] = sp == PRS_JOINT ? m.s_home : m.pz_home;
  q[1] = sp == PRS_JOINT ? m.s_home : 0;
  q[2] = sp == PRS_JOINT ? m.s_home : 0;
}

static double req_duration(lua_State *L, int t, const char *fn) {
  if (lua_getfield(L, t, "duration") != LUA_TNUMBER) luaL_error(L, "%s: duration (s) is required", fn);
  double d = lua_tonumber(L, -1);
  lua_pop(L, 1);
  if (!(d >= 0) || !isfinite(d)) luaL_error(L, "%s: duration = %f s must be >= 0", fn, d);
  return d;
}

static int l_sine(lua_State *L) {
  const char *fn = "prs.profile.sine";
  luaL_checktype(L, 1, LUA_TTABLE);
  static const char *const keys[] = {"space", "amp", "offset", "phase", "freq", "duration", NULL};
  prs_lua_checkkeys(L, 1, fn, keys);
  prs_space sp = opt_space(L, 1, fn);
  double zero[3] = {0, 0, 0}, home[3], amp[3], off[3], ph[3], fr[3];
  home_of(sp, home);
  prs_lua_optaxes(L, 1, "amp", sp == PRS_JOINT, zero, amp, fn, 0);
  prs_lua_optaxes(L, 1, "offset", sp == PRS_JOINT, home, off, fn, 0);
  prs_lua_optaxes(L, 1, "phase", sp == PRS_JOINT, zero, ph, fn, 1);
  prs_lua_optaxes(L, 1, "freq", sp == PRS_JOINT, zero, fr, fn, 1);
  prs_error e;
  return push_profile(L, prs_profile_sine(sp, amp, off, ph, fr, req_duration(L, 1, fn), &e), &e, fn);
}

static int l_multisine(lua_State *L) {
  const char *fn = "prs.profile.multisine";
  luaL_checktype(L, 1, LUA_TTABLE);
  static const char *const keys[] = {"space", "offset", "components", "duration", NULL};
  prs_lua_checkkeys(L, 1, fn, keys);
  prs_space sp = opt_space(L, 1, fn);
  double home[3], off[3];
  home_of(sp, home);
  prs_lua_optaxes(L, 1, "offset", sp == PRS_JOINT, home, off, fn, 0);
  if (lua_getfield(L, 1, "components") != LUA_TTABLE) luaL_error(L, "%s: components = {{axis =, amp =, freq =, phase =}, ...} required", fn);
  int n = (int)luaL_len(L, -1);
  if (n < 1) luaL_error(L, "%s: components is empty", fn);
  prs_sine_comp *c = lua_newuserdatauv(L, (size_t)n * sizeof *c, 0); /* freed by the GC, even on error */
  const char *const *nm = sp == PRS_JOINT ? js_names : ws_names;
  for (int k = 0; k < n; k++) {
    lua_geti(L, -2, k + 1);
    if (!lua_istable(L, -1)) luaL_error(L, "%s: components[%d] must be a table", fn, k + 1);
    int t = lua_gettop(L);
    c[k].axis = -1;
    int ty = lua_getfield(L, t, "axis");
    if (ty == LUA_TSTRING) {
      for (int i = 0; i < 3; i++)
        if (!strcmp(lua_tostring(L, -1), nm[i])) c[k].axis = i;
    } else if (ty == LUA_TNUMBER && lua_isinteger(L, -1)) {
      c[k].axis = (int)lua_tointeger(L, -1) - 1;
    }
    if (c[k].axis < 0 || c[k].axis > 2)
      luaL_error(L, "%s: components[%d].axis must be %s, %s, %s or 1..3", fn, k + 1, nm[0], nm[1], nm[2]);
    lua_pop(L, 1);
    c[k].amp = c[k].freq = c[k].phase = 0;
    static const char *const extra[] = {"axis", NULL};
    prs_lua_optset set = {prs_sine_comp_table, &c[k]};
    prs_lua_readopts(L, t, fn, "component", &set, 1, extra);
    lua_pop(L, 1);
  }
  prs_error e;
  prs_profile *p = prs_profile_multisine(sp, off, n, c, req_duration(L, 1, fn), &e);
  return push_profile(L, p, &e, fn);
}

static int l_chirp(lua_State *L) {
  const char *fn = "prs.profile.chirp";
  luaL_checktype(L, 1, LUA_TTABLE);
  static const char *const keys[] = {"space", "amp", "offset", "f0", "f1", "duration", "log", NULL};
  prs_lua_checkkeys(L, 1, fn, keys);
  prs_space sp = opt_space(L, 1, fn);
  double zero[3] = {0, 0, 0}, home[3], amp[3], off[3];
  home_of(sp, home);
  prs_lua_optaxes(L, 1, "amp", sp == PRS_JOINT, zero, amp, fn, 0);
  prs_lua_optaxes(L, 1, "offset", sp == PRS_JOINT, home, off, fn, 0);
  prs_error e;
  lua_getfield(L, 1, "f0");
  lua_getfield(L, 1, "f1");
  if (lua_type(L, -1) != LUA_TNUMBER || lua_type(L, -2) != LUA_TNUMBER) luaL_error(L, "%s: f0 and f1 (Hz) are required numbers", fn);
  double f0 = lua_tonumber(L, -2), f1 = lua_tonumber(L, -1);
  lua_pop(L, 2);
  int lg = optbool(L, 1, "log", 0, fn);
  return push_profile(L, prs_profile_chirp(sp, amp, off, f0, f1, req_duration(L, 1, fn), lg, &e), &e, fn);
}

static int l_move(lua_State *L) {
  const char *fn = "prs.profile.move";
  luaL_checktype(L, 1, LUA_TTABLE);
  static const char *const keys[] = {"space", "from", "to", "shape", "vmax", "amax", "jmax", "duration", NULL};
  prs_lua_checkkeys(L, 1, fn, keys);
  prs_space sp = opt_space(L, 1, fn);
  double zero[3] = {0, 0, 0}, home[3], q0[3], q1[3], v[3], a[3], j[3];
  home_of(sp, home);
  prs_lua_optaxes(L, 1, "from", sp == PRS_JOINT, home, q0, fn, 0);
  prs_lua_optaxes(L, 1, "to", sp == PRS_JOINT, q0, q1, fn, 0);
  prs_lua_optaxes(L, 1, "vmax", sp == PRS_JOINT, zero, v, fn, 1);
  prs_lua_optaxes(L, 1, "amax", sp == PRS_JOINT, zero, a, fn, 1);
  prs_lua_optaxes(L, 1, "jmax", sp == PRS_JOINT, zero, j, fn, 1);
  prs_move_shape shape = PRS_MOVE_SCURVE;
  if (lua_getfield(L, 1, "shape") != LUA_TNIL) {
    const char *s = lua_tostring(L, -1);
    if (!s) luaL_error(L, "%s: shape must be a string", fn);
    if (!strcmp(s, "trapezoid")) shape = PRS_MOVE_TRAPEZOID;
    else if (!strcmp(s, "scurve")) shape = PRS_MOVE_SCURVE;
    else if (!strcmp(s, "quintic")) shape = PRS_MOVE_QUINTIC;
    else luaL_error(L, "%s: shape = '%s': expected 'trapezoid', 'scurve' or 'quintic'", fn, s);
  }
  lua_pop(L, 1);
  double d = prs_lua_optnumfield(L, 1, "duration", 0, fn);
  prs_error e;
  return push_profile(L, prs_profile_move(sp, q0, q1, shape, v, a, j, d, &e), &e, fn);
}

static int l_dwell(lua_State *L) {
  const char *fn = "prs.profile.dwell";
  if (lua_type(L, 1) == LUA_TNUMBER) { /* dwell(T): hold the previous end */
    prs_error e;
    return push_profile(L, prs_profile_dwell(PRS_WORKSPACE, NULL, lua_tonumber(L, 1), &e), &e, fn);
  }
  luaL_checktype(L, 1, LUA_TTABLE);
  static const char *const keys[] = {"space", "at", "duration", NULL};
  prs_lua_checkkeys(L, 1, fn, keys);
  prs_space sp = opt_space(L, 1, fn);
  double home[3], q[3];
  home_of(sp, home);
  lua_getfield(L, 1, "at");
  int has = !lua_isnil(L, -1);
  lua_pop(L, 1);
  prs_lua_optaxes(L, 1, "at", sp == PRS_JOINT, home, q, fn, 0);
  prs_error e;
  return push_profile(L, prs_profile_dwell(sp, has ? q : NULL, req_duration(L, 1, fn), &e), &e, fn);
}

static int l_table(lua_State *L) {
  const char *fn = "prs.profile.table";
  luaL_checktype(L, 1, LUA_TTABLE);
  static const char *const keys[] = {"space", "t", "q", NULL};
  prs_lua_checkkeys(L, 1, fn, keys);
  prs_space sp = opt_space(L, 1, fn);
  if (lua_getfield(L, 1, "t") != LUA_TTABLE) luaL_error(L, "%s: t = {t1, t2, ...} (s) required", fn);
  if (lua_getfield(L, 1, "q") != LUA_TTABLE) luaL_error(L, "%s: q = {{a, b, c}, ...} required", fn);
  int n = (int)luaL_len(L, -2);
  if ((int)luaL_len(L, -1) != n) luaL_error(L, "%s: t has %d rows but q has %d", fn, n, (int)luaL_len(L, -1));
  if (n < 1) luaL_error(L, "%s: empty table", fn);
  double *buf = lua_newuserdatauv(L, (size_t)n * 4 * sizeof(double), 0);
  double *tt = buf, *q = buf + n;
  for (int k = 0; k < n; k++) {
    lua_geti(L, -3, k + 1);
    if (!lua_isnumber(L, -1)) luaL_error(L, "%s: t[%d] must be a number", fn, k + 1);
    tt[k] = lua_tonumber(L, -1);
    lua_pop(L, 1);
    lua_geti(L, -2, k + 1);
    if (!lua_istable(L, -1) && !prs_mat_test(L, -1)) luaL_error(L, "%s: q[%d] must be {a, b, c}", fn, k + 1);
    char what[32];
    snprintf(what, sizeof what, "q[%d]", k + 1);
    prs_lua_checkvec3(L, lua_gettop(L), q + 3 * k, what);
    lua_pop(L, 1);
  }
  prs_error e;
  return push_profile(L, prs_profile_table(sp, n, tt, q, &e), &e, fn);
}

static int l_csv(lua_State *L) {
  prs_error e;
  return push_profile(L, prs_profile_csv(luaL_checkstring(L, 1), &e), &e, "prs.profile.csv");
}

static int concat_n(lua_State *L, int first, int n, const char *fn) {
  prs_profile **parts = lua_newuserdatauv(L, (size_t)(n > 0 ? n : 1) * sizeof *parts, 0);
  for (int k = 0; k < n; k++) parts[k] = prs_lua_checkprofile(L, first + k);
  prs_error e;
  return push_profile(L, prs_profile_concat(n, parts, &e), &e, fn);
}

static int l_concat(lua_State *L) {
  if (lua_istable(L, 1) && !luaL_testudata(L, 1, PRS_PROFILE_MT)) {
    lua_settop(L, 1); /* the parts go to 2..n+1 */
    int n = (int)luaL_len(L, 1);
    for (int k = 1; k <= n; k++) {
      lua_geti(L, 1, k);
      if (!luaL_testudata(L, -1, PRS_PROFILE_MT)) luaL_error(L, "prs.profile.concat: element %d is not a profile", k);
    }
    return concat_n(L, 2, n, "prs.profile.concat");
  }
  return concat_n(L, 1, lua_gettop(L), "prs.profile.concat");
}

static int l_profile_concat_mm(lua_State *L) {
  for (int i = 1; i <= 2; i++)
    if (!luaL_testudata(L, i, PRS_PROFILE_MT))
      return luaL_error(L, "profile .. profile: the %s operand is %s, not a prs.profile", i == 1 ? "left" : "right",
                        luaL_typename(L, i));
  prs_error e;
  prs_profile *a = prs_lua_checkprofile(L, 1), *b = prs_lua_checkprofile(L, 2);
  prs_profile *p = prs_profile_join(a, b, &e);
  if (!p) {
    /* no position prefix (luaL_where): Debian's Lua 5.4.4 reads freed
     * memory when it names the line of a failing __concat inside a
     * three-operand concatenation (valgrind, tests/sim/sim_api.lua) */
    lua_pushfstring(L, "profile .. profile: %s", e.msg);
    return lua_error(L);
  }
  return push_profile(L, p, &e, "profile .. profile");
}

/* Lua function profiles */
typedef struct {
  lua_State *L; /* the main thread: lives as long as the state */
  int ref;
  prs_space sp;
} luafn_ud;

static prs_status luafn_call(void *ud, double t, double q[3], prs_error *err) {
  luafn_ud *u = ud;
  lua_State *L = u->L;
  int top = lua_gettop(L);
  lua_rawgeti(L, LUA_REGISTRYINDEX, u->ref);
  lua_pushnumber(L, t);
  if (lua_pcall(L, 1, 3, 0) != LUA_OK) {
    prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "%s", lua_tostring(L, -1) ? lua_tostring(L, -1) : "error");
    lua_settop(L, top);
    return PRS_EINVAL;
  }
  prs_status rc = PRS_OK;
  if (lua_istable(L, -3)) {
    const char *const *nm = u->sp == PRS_JOINT ? js_names : ws_names;
    for (int i = 0; i < 3 && !rc; i++) {
      if (lua_getfield(L, -3 - i, nm[i]) != LUA_TNUMBER) lua_pop(L, 1), lua_geti(L, -3 - i, i + 1);
      if (!lua_isnumber(L, -1)) {
        prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "returned table has no number %s (or [%d])", nm[i], i + 1);
        rc = PRS_EINVAL;
      } else {
        q[i] = lua_tonumber(L, -1);
      }
      lua_pop(L, 1);
    }
  } else {
    for (int i = 0; i < 3 && !rc; i++) {
      if (!lua_isnumber(L, -3 + i)) {
        prs_error_set(err, PRS_DOM_SIM, PRS_EINVAL, "must return three numbers or a table, value %d is %s", i + 1, luaL_typename(L, -3 + i));
        rc = PRS_EINVAL;
      } else {
        q[i] = lua_tonumber(L, -3 + i);
      }
    }
  }
  lua_settop(L, top);
  return rc;
}

static void luafn_free(void *ud) {
  luafn_ud *u = ud;
  luaL_unref(u->L, LUA_REGISTRYINDEX, u->ref);
  free(u);
}

static int l_fn(lua_State *L) {
  const char *fn = "prs.profile.fn";
  luaL_checktype(L, 1, LUA_TFUNCTION);
  luaL_checktype(L, 2, LUA_TTABLE);
  static const char *const keys[] = {"space", "duration", NULL};
  prs_lua_checkkeys(L, 2, fn, keys);
  prs_space sp = opt_space(L, 2, fn);
  double d = req_duration(L, 2, fn);
  luafn_ud *u = malloc(sizeof *u);
  if (!u) return luaL_error(L, "%s: out of memory", fn);
  lua_rawgeti(L, LUA_REGISTRYINDEX, LUA_RIDX_MAINTHREAD);
  u->L = lua_tothread(L, -1);
  lua_pop(L, 1);
  lua_pushvalue(L, 1);
  u->ref = luaL_ref(L, LUA_REGISTRYINDEX);
  u->sp = sp;
  prs_error e;
  return push_profile(L, prs_profile_func(sp, d, luafn_call, u, luafn_free, &e), &e, fn);
}

static int l_profile_gc(lua_State *L) {
  lprofile *u = luaL_checkudata(L, 1, PRS_PROFILE_MT);
  prs_profile_free(u->p);
  u->p = NULL;
  return 0;
}

static int l_profile_tostring(lua_State *L) {
  char buf[600];
  lua_pushfstring(L, "prs.profile: %s", prs_profile_describe(prs_lua_checkprofile(L, 1), buf, sizeof buf));
  return 1;
}

static void push_q(lua_State *L, prs_space sp, const double q[3]) {
  const char *const *nm = sp == PRS_JOINT ? js_names : ws_names;
  lua_createtable(L, 0, 3);
  for (int i = 0; i < 3; i++) {
    lua_pushnumber(L, q[i]);
    lua_setfield(L, -2, nm[i]);
  }
}

static int l_profile_eval(lua_State *L) {
  prs_profile *p = prs_lua_checkprofile(L, 1);
  double t = luaL_checknumber(L, 2), q[3];
  prs_error e;
  if (prs_profile_eval(p, t, q, &e)) return prs_lua_raise(L, "p:eval", &e);
  push_q(L, prs_profile_space(p), q);
  return 1;
}

static int l_profile_duration(lua_State *L) {
  lua_pushnumber(L, prs_profile_duration(prs_lua_checkprofile(L, 1)));
  return 1;
}

static int l_profile_space(lua_State *L) {
  lua_pushstring(L, prs_profile_space(prs_lua_checkprofile(L, 1)) == PRS_JOINT ? "joint" : "workspace");
  return 1;
}

/* p:sample's options: the argument of prs_profile_nsamples (no struct in C) */
typedef struct {
  double max_samples;
} sample_opts;
static const prs_param_info sample_opts_table[] = {
    PRS_PARAM(sample_opts, max_samples, PRS_PT_DOUBLE, 0, 1e15, "", "refuse a profile of more samples (0 = 1e7)"),
    {.name = NULL}};

/* p:sample(dt) -> log of t and the commanded columns (pz_cmd, ... or
 * s_cmd_i), so a profile can be plotted, saved, and replayed as a CSV */
static int l_profile_sample(lua_State *L) {
  prs_profile *p = prs_lua_checkprofile(L, 1);
  double dt = luaL_optnumber(L, 2, 1e-3);
  sample_opts o = {0};
  prs_lua_readparams(L, 3, sample_opts_table, &o, "p:sample", NULL);
  long n;
  prs_error e;
  if (prs_profile_nsamples(p, dt, o.max_samples, &n, &e)) return prs_lua_raise(L, "p:sample", &e);
  prs_log *lg = prs_log_new();
  if (!lg) return luaL_error(L, "p:sample: out of memory");
  prs_lua_pushlog(L, lg);
  /* the schema's commanded columns: pz_cmd.. (workspace) or s_cmd_i (joint) */
  int ws = prs_profile_space(p) == PRS_WORKSPACE;
  int ok = prs_log_schema_add(lg, PRS_LOG_GROUP_TIME, PRS_LOG_W_SAMPLE) == 1 &&
           prs_log_schema_add(lg, ws ? PRS_LOG_GROUP_CMD_POSE : PRS_LOG_GROUP_CMD_JOINT, PRS_LOG_W_SAMPLE) == 3;
  ok = ok && !prs_log_reserve(lg, (size_t)n) && !prs_log_schema_stamp(lg, "p:sample");
  if (!ok) return luaL_error(L, "p:sample: cannot build the log (out of memory)");
  char buf[600];
  prs_log_set_meta(lg, "profile", prs_profile_describe(p, buf, sizeof buf));
  for (long k = 0; k < n; k++) {
    double row[4], t = (double)k * dt;
    prs_error e;
    if (prs_profile_eval(p, t, row + 1, &e)) return prs_lua_raise(L, "p:sample", &e);
    row[0] = t;
    if (prs_log_append(lg, row)) return luaL_error(L, "p:sample: append failed");
  }
  return 1;
}

static const prs_lua_fn profile_methods[] = {
    {"eval", l_profile_eval, "p:eval(t) -> {pz=, psi=, theta=} | {s1=, s2=, s3=}",
     "The commanded coordinates at t (s), held before 0 and after the end."},
    {"duration", l_profile_duration, "p:duration() -> s", "Length of the profile (s)."},
    {"space", l_profile_space, "p:space() -> \"workspace\" | \"joint\"", "The space the profile commands."},
    {"sample", l_profile_sample, "p:sample([dt = 1*ms] [, {max_samples = 1e7}]) -> log",
     "The profile sampled every dt as a log (t, pz_cmd, psi_cmd, theta_cmd or s_cmd_1..3): plot it before "
     "running, save it, replay it with prs.profile.csv. At most max_samples rows (default 1e7, the same limit "
     "as p:check).\n  p:sample():plot{}"},
    {NULL, NULL, NULL, NULL}};

static const prs_lua_fn profile_fns[] = {
    {"sine", l_sine, "prs.profile.sine{space=, amp=, offset=, phase=, freq=, duration=} -> p",
     "q_i = offset_i + amp_i sin(2 pi freq_i t + phase_i). space \"workspace\" (default; axes pz, psi, theta) or "
     "\"joint\" (s1, s2, s3). amp/offset/phase/freq: {pz = 2*mm} or {a, b, c}; phase and freq also a number for "
     "all axes. offset defaults to Table 1's home. Fig. 8:\n"
     "  p = prs.profile.sine{amp = {pz = 2*mm}, freq = 0.5, duration = 4}"},
    {"multisine", l_multisine,
     "prs.profile.multisine{space=, offset=, components = {{axis = \"pz\", amp=, freq=, phase=}, ...}, duration=} -> p",
     "Sum of sines per axis around offset."},
    {"chirp", l_chirp, "prs.profile.chirp{space=, amp=, offset=, f0=, f1=, duration=, log = false} -> p",
     "Swept sine from f0 to f1 (Hz) over duration, linear or logarithmic (log = true)."},
    {"move", l_move,
     "prs.profile.move{space=, from=, to=, shape = \"scurve\"|\"trapezoid\"|\"quintic\", vmax=, amax=, jmax=, duration=} -> p",
     "Point to point at rest, all axes synchronised. Limits per axis (or a number for all) in profile units per "
     "s, s^2, s^3; trapezoid needs vmax, amax; scurve (jerk-limited) vmax, amax, jmax; quintic a duration or limits.\n"
     "  p = prs.profile.move{to = {pz = 79*mm}, vmax = 0.01, amax = 0.1, jmax = 5}"},
    {"dwell", l_dwell, "prs.profile.dwell{space=, at=, duration=} | prs.profile.dwell(T) -> p",
     "Hold a position; without 'at' (or as dwell(T)) it holds the end of the previous part of a concatenation."},
    {"table", l_table, "prs.profile.table{space=, t = {...}, q = {{a, b, c}, ...}} -> p",
     "Linear interpolation through the rows; t starts at 0 and increases."},
    {"csv", l_csv, "prs.profile.csv(\"file.csv\") -> p",
     "A table from a CSV file with a header: t and pz,psi,theta (workspace) or s_1,s_2,s_3 / s1.. / s_cmd_i (joint); "
     "the commanded columns of a log (pz_cmd, ...) also work, so a log replays. Errors name file:line:column."},
    {"concat", l_concat, "prs.profile.concat{p1, p2, ...} | p1 .. p2 -> p",
     "One after the other; same space; each part must start where the previous ends."},
    {"fn", l_fn, "prs.profile.fn(function(t) return pz, psi, theta end, {space=, duration=}) -> p",
     "A Lua function as a profile (three numbers or a table). Called at every position sample of a simulation."},
    {NULL, NULL, NULL, NULL}};

void prs_lua_open_profile(lua_State *L, int t) {
  t = lua_absindex(L, t);
  static const luaL_Reg mm[] = {
      {"__gc", l_profile_gc}, {"__tostring", l_profile_tostring}, {"__concat", l_profile_concat_mm}, {NULL, NULL}};
  prs_lua_newclass(L, PRS_PROFILE_MT, "p:", profile_methods, mm);

  lua_newtable(L);
  prs_lua_register(L, -1, "prs.profile.", profile_fns);
  prs_lua_doc_value(L, -1, "prs.profile", "prs.profile.<kind>{...} -> p",
                    "Motion profiles: sine, multisine, chirp, move, dwell, table, csv, concat, fn. Methods p:eval(t), "
                    "p:check(m), p:duration(); p1 .. p2 concatenates.");
  lua_setfield(L, t, "profile");
}
