/* lsim.c — prs.sim, prs.profile and m:check: the mechatronic simulation
 * from Lua.
 *
 * Tables in, userdata and logs out. Every option and parameter table is
 * checked key by key against the C name tables (prs_actuator_param_table,
 * prs_controller_param_table, prs_limits_table), so a misspelt "kV" or
 * "i_mx" is an error naming the known keys, never a silent default. A
 * profile userdata holds one reference to an immutable C profile; "..",
 * prs.profile.concat and running simulations take their own references.
 * The simulation itself runs entirely in C (prs_sim_run); only a profile
 * made from a Lua function calls back into Lua, at each position sample.
 * The prs_model is rebuilt from m.params for each call (see
 * checkmodel_at), so nothing here depends on lmodel.c's internals. */
#include "llog.h"
#include "prs_interrupt.h"
#include "prs_lua.h"
#include "prs_sim.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define PRS_PROFILE_MT "prs.profile"

static void push_params(lua_State *L, const prs_param_info *t, const void *base) {
  lua_newtable(L);
  for (; t->name; t++) {
    lua_pushnumber(L, *(const double *)((const char *)base + t->offset));
    lua_setfield(L, -2, t->name);
  }
}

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
  if (!u->p) luaL_argerror(L, idx, "prs.profile already freed");
  return u->p;
}

static int push_profile(lua_State *L, prs_profile *p, const prs_error *e, const char *fn) {
  if (!p) return prs_lua_raise(L, fn, e);
  lprofile *u = lua_newuserdatauv(L, sizeof *u, 0);
  u->p = p;
  luaL_setmetatable(L, PRS_PROFILE_MT);
  return 1;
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
static void opt_axes(lua_State *L, int t, const char *k, prs_space sp, const double def[3], double out[3],
                     const char *fn, int number_all) {
  const char *const *nm = sp == PRS_JOINT ? js_names : ws_names;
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
                     sp == PRS_JOINT ? "joint" : "workspace", nm[0], nm[1], nm[2]);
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
  opt_axes(L, 1, "amp", sp, zero, amp, fn, 0);
  opt_axes(L, 1, "offset", sp, home, off, fn, 0);
  opt_axes(L, 1, "phase", sp, zero, ph, fn, 1);
  opt_axes(L, 1, "freq", sp, zero, fr, fn, 1);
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
  opt_axes(L, 1, "offset", sp, home, off, fn, 0);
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
    c[k].amp = prs_lua_optnumfield(L, t, "amp", 0, fn);
    c[k].freq = prs_lua_optnumfield(L, t, "freq", 0, fn);
    c[k].phase = prs_lua_optnumfield(L, t, "phase", 0, fn);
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
  opt_axes(L, 1, "amp", sp, zero, amp, fn, 0);
  opt_axes(L, 1, "offset", sp, home, off, fn, 0);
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
  opt_axes(L, 1, "from", sp, home, q0, fn, 0);
  opt_axes(L, 1, "to", sp, q0, q1, fn, 0);
  opt_axes(L, 1, "vmax", sp, zero, v, fn, 1);
  opt_axes(L, 1, "amax", sp, zero, a, fn, 1);
  opt_axes(L, 1, "jmax", sp, zero, j, fn, 1);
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
  opt_axes(L, 1, "at", sp, home, q, fn, 0);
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

static int l_profile_concat_mm(lua_State *L) { return concat_n(L, 1, 2, "profile .. profile"); }

/* Lua function profiles */
typedef struct {
  lua_State *L; /* the main thread: lives as long as the state */
  int ref;
  prs_space sp;
} luafn_ud;

static int luafn_call(void *ud, double t, double q[3], char *msg, size_t msglen) {
  luafn_ud *u = ud;
  lua_State *L = u->L;
  int top = lua_gettop(L);
  lua_rawgeti(L, LUA_REGISTRYINDEX, u->ref);
  lua_pushnumber(L, t);
  if (lua_pcall(L, 1, 3, 0) != LUA_OK) {
    snprintf(msg, msglen, "%s", lua_tostring(L, -1) ? lua_tostring(L, -1) : "error");
    lua_settop(L, top);
    return -1;
  }
  int rc = 0;
  if (lua_istable(L, -3)) {
    const char *const *nm = u->sp == PRS_JOINT ? js_names : ws_names;
    for (int i = 0; i < 3 && !rc; i++) {
      if (lua_getfield(L, -3 - i, nm[i]) != LUA_TNUMBER) lua_pop(L, 1), lua_geti(L, -3 - i, i + 1);
      if (!lua_isnumber(L, -1)) {
        snprintf(msg, msglen, "returned table has no number %s (or [%d])", nm[i], i + 1);
        rc = -1;
      } else {
        q[i] = lua_tonumber(L, -1);
      }
      lua_pop(L, 1);
    }
  } else {
    for (int i = 0; i < 3 && !rc; i++) {
      if (!lua_isnumber(L, -3 + i)) {
        snprintf(msg, msglen, "must return three numbers or a table, value %d is %s", i + 1, luaL_typename(L, -3 + i));
        rc = -1;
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

/* p:sample(dt) -> log of t and the commanded columns (pz_cmd, ... or
 * s_cmd_i), so a profile can be plotted, saved, and replayed as a CSV */
static int l_profile_sample(lua_State *L) {
  prs_profile *p = prs_lua_checkprofile(L, 1);
  double dt = luaL_optnumber(L, 2, 1e-3);
  double T = prs_profile_duration(p);
  if (!(dt > 0) || !isfinite(dt)) return luaL_argerror(L, 2, "dt (s) must be > 0");
  if (T / dt > 5e7) return luaL_error(L, "p:sample: %f s at dt = %f s is too many rows", T, dt);
  long n = (long)floor(T / dt + 1e-9) + 1;
  prs_log *lg = prs_log_new();
  if (!lg) return luaL_error(L, "p:sample: out of memory");
  prs_lua_pushlog(L, lg);
  int ws = prs_profile_space(p) == PRS_WORKSPACE;
  static const char *const wn[3] = {"pz_cmd", "psi_cmd", "theta_cmd"}, *const wu[3] = {"m", "rad", "rad"};
  static const char *const jn[3] = {"s_cmd_1", "s_cmd_2", "s_cmd_3"};
  int ok = prs_log_add_column(lg, "t", "s") >= 0;
  for (int i = 0; i < 3; i++) ok = ok && prs_log_add_column(lg, ws ? wn[i] : jn[i], ws ? wu[i] : "m") >= 0;
  ok = ok && !prs_log_reserve(lg, (size_t)n);
  if (!ok) return luaL_error(L, "p:sample: cannot build the log");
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

/* limits: defaults overridden by the table at idx (may be none) */
static void read_limits(lua_State *L, int idx, prs_limits *lim, const char *fn) {
  prs_limits_default(lim);
  prs_lua_readparams(L, idx, prs_limits_table, lim, fn, "limits");
  prs_error e;
  if (prs_limits_validate(lim, &e)) prs_lua_raise(L, fn, &e);
}

/* ok | false, {msg, ...}, {{kind=, axis=, t=, value=, limit=, msg=}, ...} */
static int push_verdict(lua_State *L, const prs_violation *v, int n, int total) {
  if (total == 0) {
    lua_pushboolean(L, 1);
    return 1;
  }
  lua_pushboolean(L, 0);
  lua_createtable(L, n, 0);
  lua_createtable(L, n, 0);
  for (int k = 0; k < n; k++) {
    lua_pushstring(L, v[k].msg);
    lua_rawseti(L, -3, k + 1);
    lua_createtable(L, 0, 7);
    lua_pushstring(L, prs_limit_names[v[k].kind]);
    lua_setfield(L, -2, "kind");
    lua_pushinteger(L, v[k].axis);
    lua_setfield(L, -2, "axis");
    lua_pushnumber(L, v[k].t);
    lua_setfield(L, -2, "t");
    lua_pushnumber(L, v[k].t_worst);
    lua_setfield(L, -2, "t_worst");
    lua_pushnumber(L, v[k].value);
    lua_setfield(L, -2, "value");
    lua_pushnumber(L, v[k].limit);
    lua_setfield(L, -2, "limit");
    lua_pushstring(L, v[k].msg);
    lua_setfield(L, -2, "msg");
    lua_rawseti(L, -2, k + 1);
  }
  return 3;
}

#define MAXV 64

static int l_profile_check(lua_State *L) {
  prs_profile *p = prs_lua_checkprofile(L, 1);
  const prs_model *m = prs_lua_checkmodel(L, 2);
  prs_limits lim;
  read_limits(L, 3, &lim, "p:check");
  double dt = 0;
  if (!lua_isnoneornil(L, 4)) {
    luaL_checktype(L, 4, LUA_TTABLE);
    static const char *const keys[] = {"dt", NULL};
    prs_lua_checkkeys(L, 4, "p:check", keys);
    dt = prs_lua_optnumfield(L, 4, "dt", 0, "p:check");
    if (dt < 0) luaL_error(L, "p:check: dt = %f s must be >= 0", dt);
  }
  prs_violation v[MAXV];
  int n = prs_check_profile(m, &lim, p, dt, v, MAXV);
  if (n < 0) return luaL_error(L, "p:check: bad arguments");
  return push_verdict(L, v, n < MAXV ? n : MAXV, n);
}

/* m:check(pose | s [, limits]) */
static int l_model_check(lua_State *L) {
  const prs_model *m = prs_lua_checkmodel(L, 1);
  prs_limits lim;
  read_limits(L, 3, &lim, "m:check");
  prs_violation v[MAXV];
  int n;
  int is_pose = 0;
  if (lua_istable(L, 2) && !prs_mat_test(L, 2)) {
    static const char *const pk[] = {"pz", "psi", "theta"};
    for (int k = 0; k < 3; k++) {
      if (lua_getfield(L, 2, pk[k]) != LUA_TNIL) is_pose = 1;
      lua_pop(L, 1);
    }
  }
  if (is_pose) {
    static const char *const keys[] = {"pz", "psi", "theta", "px", "py", "phi", NULL};
    prs_lua_checkkeys(L, 2, "m:check", keys);
    double pz = prs_lua_optnumfield(L, 2, "pz", m->pz_home, "m:check"), psi = prs_lua_optnumfield(L, 2, "psi", 0, "m:check"),
           th = prs_lua_optnumfield(L, 2, "theta", 0, "m:check");
    n = prs_check_pose(m, &lim, pz, psi, th, v, MAXV);
  } else {
    double s[3];
    prs_lua_checkvec3(L, 2, s, "s (slider positions, m) or a pose {pz =, psi =, theta =}");
    n = prs_check_joint(m, &lim, s, v, MAXV);
  }
  if (n < 0) return luaL_error(L, "m:check: bad arguments");
  return push_verdict(L, v, n < MAXV ? n : MAXV, n);
}

/* ---- simulation options ---------------------------------------------- */

typedef struct {
  prs_actuator_params act[3];
  prs_controller_params c;
  prs_sim_opts o;
} sim_setup;

static void read_setup(lua_State *L, int t, sim_setup *s, const char *fn, const char *const *extra_keys) {
  for (int i = 0; i < 3; i++) prs_actuator_params_default(&s->act[i]);
  prs_controller_params_default(&s->c);
  prs_sim_opts_default(&s->o);
  if (lua_isnoneornil(L, t)) return;
  luaL_checktype(L, t, LUA_TTABLE);
  static const char *const base[] = {"coupling", "h", "t_end", "log_dt", "control", "check", "limits", "seed",
                                     "current_noise", "encoder_counts", "actuator", "actuators", "controller"};
  const char *keys[40];
  int nk = 0;
  for (size_t k = 0; k < sizeof base / sizeof base[0]; k++) keys[nk++] = base[k];
  for (const char *const *e = extra_keys; e && *e && nk < 39; e++) keys[nk++] = *e;
  keys[nk] = NULL;
  prs_lua_checkkeys(L, t, fn, keys);
  if (lua_getfield(L, t, "coupling") != LUA_TNIL) {
    const char *c = lua_tostring(L, -1);
    prs_error e;
    if (!c) luaL_error(L, "%s: coupling must be 'coupled' or 'decoupled'", fn);
    if (prs_coupling_parse(c, &s->o.coupling, &e)) prs_lua_raise(L, fn, &e);
  }
  lua_pop(L, 1);
  s->o.h = prs_lua_optnumfield(L, t, "h", s->o.h, fn);
  s->o.t_end = prs_lua_optnumfield(L, t, "t_end", 0, fn);
  s->o.log_dt = prs_lua_optnumfield(L, t, "log_dt", 0, fn);
  s->o.control = optbool(L, t, "control", 1, fn);
  s->o.check = optbool(L, t, "check", 1, fn);
  double seed = prs_lua_optnumfield(L, t, "seed", 1, fn);
  if (seed < 0 || seed != floor(seed) || seed > 9007199254740992.0) luaL_error(L, "%s: seed must be a non-negative integer", fn);
  s->o.seed = (unsigned long long)seed;
  s->o.current_noise = prs_lua_optnumfield(L, t, "current_noise", 0, fn);
  s->o.encoder_counts = prs_lua_optnumfield(L, t, "encoder_counts", 0, fn);
  lua_getfield(L, t, "limits");
  read_limits(L, -1, &s->o.limits, fn);
  lua_pop(L, 1);
  lua_getfield(L, t, "actuator");
  for (int i = 0; i < 3; i++) prs_lua_readparams(L, -1, prs_actuator_param_table, &s->act[i], fn, "actuator");
  lua_pop(L, 1);
  if (lua_getfield(L, t, "actuators") != LUA_TNIL) {
    if (!lua_istable(L, -1) || luaL_len(L, -1) != 3) luaL_error(L, "%s: actuators must be {{...}, {...}, {...}} (one per axis)", fn);
    for (int i = 0; i < 3; i++) {
      lua_geti(L, -1, i + 1);
      char what[24];
      snprintf(what, sizeof what, "actuators[%d]", i + 1);
      prs_lua_readparams(L, -1, prs_actuator_param_table, &s->act[i], fn, what);
      lua_pop(L, 1);
    }
  }
  lua_pop(L, 1);
  lua_getfield(L, t, "controller");
  prs_lua_readparams(L, -1, prs_controller_param_table, &s->c, fn, "controller");
  lua_pop(L, 1);
  prs_error e;
  for (int i = 0; i < 3; i++)
    if (prs_actuator_params_validate(&s->act[i], &e)) prs_lua_raise(L, fn, &e);
  if (prs_controller_params_validate(&s->c, &e)) prs_lua_raise(L, fn, &e);
}

static void stamp_date(prs_log *lg) {
  char buf[40];
  time_t now = time(NULL);
  struct tm tm;
  if (gmtime_r(&now, &tm) && strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm)) prs_log_set_meta(lg, "date", buf);
}

/* Ctrl-C: prsh counts interrupts; a run stops when the count moves */
static int interrupted(void *ud) { return prs_interrupt_count() != *(unsigned long *)ud; }

/* prs.sim.run(m, profile [, opts]) -> log */
static int l_run(lua_State *L) {
  const char *fn = "prs.sim.run";
  const prs_model *m = prs_lua_checkmodel(L, 1);
  prs_profile *p = prs_lua_checkprofile(L, 2);
  sim_setup s;
  read_setup(L, 3, &s, fn, NULL);
  prs_log *lg = NULL;
  prs_error e;
  prs_violation v[MAXV];
  int nv = 0;
  unsigned long seen = prs_interrupt_count();
  s.o.cancel = interrupted;
  s.o.cancel_ud = &seen;
  prs_profile_ref(p); /* a Lua callback could drop the last Lua reference */
  prs_status rc = prs_sim_run(m, s.act, &s.c, p, &s.o, &lg, v, MAXV, &nv, &e);
  prs_profile_free(p);
  if (rc) {
    if (nv > 0) {
      luaL_Buffer b;
      luaL_buffinit(L, &b);
      lua_pushfstring(L, "%s: profile refused (%d reason%s):", fn, nv, nv > 1 ? "s" : "");
      luaL_addvalue(&b);
      for (int k = 0; k < nv && k < MAXV; k++) {
        luaL_addstring(&b, "\n  ");
        luaL_addstring(&b, v[k].msg);
      }
      luaL_pushresult(&b);
      return lua_error(L);
    }
    return prs_lua_raise(L, fn, &e);
  }
  stamp_date(lg);
  prs_lua_pushlog(L, lg);
  return 1;
}

static int l_sim_call(lua_State *L) {
  lua_remove(L, 1); /* the prs.sim table */
  return l_run(L);
}

static void opt_pose(lua_State *L, int t, const prs_model *m, double pose[3], const char *fn) {
  pose[0] = m->pz_home;
  pose[1] = pose[2] = 0;
  if (lua_getfield(L, t, "pose") == LUA_TTABLE) {
    int p = lua_gettop(L);
    static const char *const keys[] = {"pz", "psi", "theta", "px", "py", "phi", NULL};
    prs_lua_checkkeys(L, p, fn, keys);
    pose[0] = prs_lua_optnumfield(L, p, "pz", pose[0], fn);
    pose[1] = prs_lua_optnumfield(L, p, "psi", 0, fn);
    pose[2] = prs_lua_optnumfield(L, p, "theta", 0, fn);
  } else if (!lua_isnil(L, -1)) {
    luaL_error(L, "%s: pose must be {pz =, psi =, theta =}", fn);
  }
  lua_pop(L, 1);
}

/* prs.sim.bandwidth(m [, opts]) -> {pz, psi, theta, gain0 = {...}, method} */
static int l_bandwidth(lua_State *L) {
  const char *fn = "prs.sim.bandwidth";
  const prs_model *m = prs_lua_checkmodel(L, 1);
  static const char *const extra[] = {"method", "pose", "amp", NULL};
  sim_setup s;
  read_setup(L, 2, &s, fn, extra);
  double pose[3], amp[3] = {1e-6, 1e-5, 1e-5};
  const char *method = "linear";
  if (lua_istable(L, 2)) {
    opt_pose(L, 2, m, pose, fn);
    opt_axes(L, 2, "amp", PRS_WORKSPACE, amp, amp, fn, 0);
    if (lua_getfield(L, 2, "method") != LUA_TNIL) method = lua_tostring(L, -1);
    lua_pop(L, 1);
  } else {
    pose[0] = m->pz_home;
    pose[1] = pose[2] = 0;
  }
  if (!method || (strcmp(method, "linear") && strcmp(method, "sweep")))
    return luaL_error(L, "%s: method must be 'linear' or 'sweep'", fn);
  double bw[3], g0[3];
  prs_error e;
  unsigned long seen = prs_interrupt_count();
  s.o.cancel = interrupted;
  s.o.cancel_ud = &seen;
  prs_status rc = !strcmp(method, "linear") ? prs_bandwidth_linear(m, s.act, &s.c, pose, s.o.h, bw, g0, &e)
                                            : prs_bandwidth_sweep(m, s.act, &s.c, pose, &s.o, amp, bw, g0, &e);
  if (rc) return prs_lua_raise(L, fn, &e);
  lua_createtable(L, 0, 5);
  lua_createtable(L, 0, 3);
  for (int j = 0; j < 3; j++) {
    lua_pushnumber(L, bw[j]);
    lua_setfield(L, -3, ws_names[j]);
    lua_pushnumber(L, g0[j]);
    lua_setfield(L, -2, ws_names[j]);
  }
  lua_setfield(L, -2, "gain0");
  lua_pushstring(L, method);
  lua_setfield(L, -2, "method");
  return 1;
}

/* prs.sim.freqresp(m [, {f = {...} | fmin=, fmax=, n=, pose=, ...}]) -> log */
static int l_freqresp(lua_State *L) {
  const char *fn = "prs.sim.freqresp";
  const prs_model *m = prs_lua_checkmodel(L, 1);
  static const char *const extra[] = {"pose", "f", "fmin", "fmax", "n", NULL};
  sim_setup s;
  read_setup(L, 2, &s, fn, extra);
  double pose[3] = {m->pz_home, 0, 0};
  double fmin = 0.5, fmax = 0, nn = 200;
  int nf = 0;
  double *f = NULL;
  if (lua_istable(L, 2)) {
    opt_pose(L, 2, m, pose, fn);
    fmin = prs_lua_optnumfield(L, 2, "fmin", fmin, fn);
    fmax = prs_lua_optnumfield(L, 2, "fmax", 0, fn);
    nn = prs_lua_optnumfield(L, 2, "n", nn, fn);
    if (lua_getfield(L, 2, "f") == LUA_TTABLE) {
      nf = (int)luaL_len(L, -1);
      f = lua_newuserdatauv(L, (size_t)(nf > 0 ? nf : 1) * sizeof(double), 0);
      for (int k = 0; k < nf; k++) {
        lua_geti(L, -2, k + 1);
        if (!lua_isnumber(L, -1)) luaL_error(L, "%s: f[%d] must be a number (Hz)", fn, k + 1);
        f[k] = lua_tonumber(L, -1);
        lua_pop(L, 1);
      }
    } else if (!lua_isnil(L, -1)) {
      luaL_error(L, "%s: f must be a table of frequencies (Hz)", fn);
    }
  }
  if (!f) {
    if (fmax == 0) fmax = 0.45 / s.c.T_pos; /* below the position loop's Nyquist */
    if (!(fmin > 0) || !(fmax > fmin) || nn < 2 || nn > 100000 || nn != floor(nn))
      return luaL_error(L, "%s: need 0 < fmin < fmax and an integer n >= 2 (got %f, %f, %f)", fn, fmin, fmax, nn);
    nf = (int)nn;
    f = lua_newuserdatauv(L, (size_t)nf * sizeof(double), 0);
    for (int k = 0; k < nf; k++) f[k] = fmin * pow(fmax / fmin, (double)k / (nf - 1));
  }
  double *H = lua_newuserdatauv(L, (size_t)(nf > 0 ? nf : 1) * 18 * sizeof(double), 0);
  prs_error e;
  if (prs_freqresp(m, s.act, &s.c, pose, s.o.h, nf, f, H, H + 9 * nf, &e)) return prs_lua_raise(L, fn, &e);
  prs_log *lg = prs_log_new();
  if (!lg) return luaL_error(L, "%s: out of memory", fn);
  prs_lua_pushlog(L, lg); /* Lua owns it from here, also on error */
  int ok = prs_log_add_column(lg, "f", "Hz") >= 0;
  for (int j = 0; j < 3; j++) {
    char n1[32], n2[32];
    snprintf(n1, sizeof n1, "mag_%s", ws_names[j]);
    snprintf(n2, sizeof n2, "phase_%s", ws_names[j]);
    ok = ok && prs_log_add_column(lg, n1, "dB") >= 0 && prs_log_add_column(lg, n2, "deg") >= 0;
  }
  ok = ok && !prs_log_reserve(lg, (size_t)nf);
  double prev[3] = {0, 0, 0};
  for (int k = 0; k < nf && ok; k++) {
    double row[7];
    row[0] = f[k];
    for (int j = 0; j < 3; j++) {
      double re = H[9 * k + 4 * j], im = H[9 * nf + 9 * k + 4 * j];
      double ph = atan2(im, re) * 180 / 3.14159265358979323846;
      /* unwrap along frequency so the phase plot has no 360 deg jumps */
      if (k) ph += 360.0 * round((prev[j] - ph) / 360.0);
      prev[j] = ph;
      row[1 + 2 * j] = 20 * log10(hypot(re, im));
      row[2 + 2 * j] = ph;
    }
    ok = !prs_log_append(lg, row);
  }
  if (!ok) return luaL_error(L, "%s: cannot build the log", fn);
  prs_log_set_meta(lg, "source", "prs.sim.freqresp (linearised sampled-data loop, coupled)");
  char buf[64];
  snprintf(buf, sizeof buf, "%.9g %.9g %.9g", pose[0], pose[1], pose[2]);
  prs_log_set_meta(lg, "pose", buf);
  stamp_date(lg);
  return 1;
}

/* prs.sim.params() -> {actuator = {...}, controller = {...}, limits = {...}} */
static int l_params(lua_State *L) {
  prs_actuator_params a;
  prs_controller_params c;
  prs_limits l;
  prs_actuator_params_default(&a);
  prs_controller_params_default(&c);
  prs_limits_default(&l);
  lua_createtable(L, 0, 3);
  push_params(L, prs_actuator_param_table, &a);
  lua_setfield(L, -2, "actuator");
  push_params(L, prs_controller_param_table, &c);
  lua_setfield(L, -2, "controller");
  push_params(L, prs_limits_table, &l);
  lua_setfield(L, -2, "limits");
  return 1;
}

/* prs.sim.describe() -> text: every parameter with unit and doc */
static int l_describe(lua_State *L) {
  luaL_Buffer b;
  luaL_buffinit(L, &b);
  prs_actuator_params a;
  prs_controller_params c;
  prs_limits l;
  prs_actuator_params_default(&a);
  prs_controller_params_default(&c);
  prs_limits_default(&l);
  const struct {
    const char *title;
    const prs_param_info *t;
    const void *base;
  } groups[] = {{"actuator (per axis)", prs_actuator_param_table, &a},
                {"controller", prs_controller_param_table, &c},
                {"limits", prs_limits_table, &l}};
  for (size_t g = 0; g < 3; g++) {
    lua_pushfstring(L, "%s:\n", groups[g].title);
    luaL_addvalue(&b);
    for (const prs_param_info *pi = groups[g].t; pi->name; pi++) {
      char line[300];
      snprintf(line, sizeof line, "  %-14s %-12.6g %-10s %s\n", pi->name,
               *(const double *)((const char *)groups[g].base + pi->offset), pi->unit, pi->doc);
      luaL_addstring(&b, line);
    }
  }
  luaL_pushresult(&b);
  return 1;
}

static const prs_lua_fn profile_methods[] = {
    {"eval", l_profile_eval, "p:eval(t) -> {pz=, psi=, theta=} | {s1=, s2=, s3=}",
     "The commanded coordinates at t (s), held before 0 and after the end."},
    {"duration", l_profile_duration, "p:duration() -> s", "Length of the profile (s)."},
    {"space", l_profile_space, "p:space() -> \"workspace\" | \"joint\"", "The space the profile commands."},
    {"sample", l_profile_sample, "p:sample([dt = 1*ms]) -> log",
     "The profile sampled every dt as a log (t, pz_cmd, psi_cmd, theta_cmd or s_cmd_1..3): plot it before "
     "running, save it, replay it with prs.profile.csv.\n  p:sample():plot{}"},
    {"check", l_profile_check, "p:check(m [, limits] [, {dt = 1*ms}]) -> true | false, reasons, details",
     "The virtual move: samples the profile every dt, runs IK and the pose checks (stroke, revolute and spherical "
     "flexure deflection, closeness to a singularity) and slider speed and acceleration (central differences, "
     "starting and ending at rest). reasons: one line per limit and axis naming the first time and the limit; "
     "details: {kind, axis, t, t_worst, value, limit, msg}. limits overrides prs.sim.params().limits.\n"
     "  ok, why = p:check(m); if not ok then print(table.concat(why, '\\n')) end"},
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

static const prs_lua_fn sim_fns[] = {
    {"run", l_run,
     "prs.sim.run(m, profile [, {coupling = \"coupled\"|\"decoupled\", h = 0.5*ms, t_end=, log_dt=, control = true, "
     "check = true, limits = {...}, seed = 1, current_noise = 0, encoder_counts = 0, actuator = {...}, "
     "actuators = {{...} x3}, controller = {...}}]) -> log",
     "The mechatronic simulation of Fig. 4: profile -> IK -> cascaded control (Fig. 6) -> actuators (60) with the "
     "manipulator's forces -> DK. Returns a prs.log with the shared columns (t, s_cmd_i, motor_cmd_i, s_i, "
     "motor_i, load_i, motor_vel_i, current_i, torque_i, force_i, pz_cmd.., pz, psi, theta, px, py, phi) and "
     "metadata. The profile is checked first (p:check) and refused with the reasons. Deterministic: the same "
     "inputs give the same log. prs.sim(m, p, opts) is the same.\n"
     "  L = prs.sim(m, prs.profile.sine{amp = {pz = 2*mm}, freq = 0.5, duration = 4})"},
    {"bandwidth", l_bandwidth,
     "prs.sim.bandwidth(m [, {method = \"linear\"|\"sweep\", pose = {pz=, psi=, theta=}, amp = {...}, h=, "
     "actuator=, controller=, coupling=}]) -> {pz=, psi=, theta= (Hz), gain0 = {...}}",
     "-3 dB bandwidth of each DOF, commanded to reached, relative to the static gain gain0: from the linearised "
     "sampled-data loop (exact ZOH, lifted over the position period) or from simulated small sines (amp default "
     "1 um / 10 urad). The two agree within 0.1 % with Table 1's values."},
    {"freqresp", l_freqresp,
     "prs.sim.freqresp(m [, {f = {...} | fmin = 0.5, fmax = 0.45/T_pos, n = 200, pose=, actuator=, controller=}]) -> log",
     "Frequency response of the linearised closed loop as a log: f (Hz), mag_pz, mag_psi, mag_theta (dB), "
     "phase_pz, ... (deg): the fundamental of the sampled loop's response, as a sine fit to a simulation "
     "measures it (meaningless at the position loop's Nyquist 1/(2 T_pos), where aliases coincide). "
     "prs.plot.bode(log) draws it."},
    {"params", l_params, "prs.sim.params() -> {actuator = {...}, controller = {...}, limits = {...}}",
     "The defaults (SI). Actuator kt is ASSUMED (not in Table 1): belt 2e5 N/m reflected to the motor."},
    {"describe", l_describe, "prs.sim.describe() -> text", "Every simulation parameter with its default, unit and meaning."},
    {NULL, NULL, NULL, NULL}};

static const prs_lua_fn model_methods[] = {
    {"check", l_model_check, "m:check(pose | s [, limits]) -> true | false, reasons, details",
     "Would this pose be refused? pose = {pz=, psi=, theta=} (workspace) or s (3 slider positions, m). Checks "
     "reachability, actuator stroke, revolute flexure |alpha - alpha0|, spherical flexure bending and torsion, "
     "and cond(J_plat) (angular rows scaled by b) against prs.sim.params().limits overridden by limits.\n"
     "  ok, why = m:check{pz = 80*mm}; print(ok, why and why[1])"},
    {NULL, NULL, NULL, NULL}};

void prs_lua_open_sim(lua_State *L, int t) {
  t = lua_absindex(L, t);
  /* profile userdata */
  luaL_newmetatable(L, PRS_PROFILE_MT);
  lua_newtable(L);
  prs_lua_register(L, -1, "p:", profile_methods);
  lua_setfield(L, -2, "__index");
  lua_pushcfunction(L, l_profile_gc);
  lua_setfield(L, -2, "__gc");
  lua_pushcfunction(L, l_profile_tostring);
  lua_setfield(L, -2, "__tostring");
  lua_pushcfunction(L, l_profile_concat_mm);
  lua_setfield(L, -2, "__concat");
  lua_pop(L, 1);

  lua_newtable(L);
  prs_lua_register(L, -1, "prs.profile.", profile_fns);
  prs_lua_doc_value(L, -1, "prs.profile", "prs.profile.<kind>{...} -> p",
                    "Motion profiles: sine, multisine, chirp, move, dwell, table, csv, concat, fn. Methods p:eval(t), "
                    "p:check(m), p:duration(); p1 .. p2 concatenates.");
  lua_setfield(L, t, "profile");

  lua_newtable(L);
  prs_lua_register(L, -1, "prs.sim.", sim_fns);
  lua_newtable(L);
  lua_pushcfunction(L, l_sim_call);
  lua_setfield(L, -2, "__call");
  lua_setmetatable(L, -2);
  prs_lua_doc_value(L, -1, "prs.sim", "prs.sim(m, profile [, opts]) -> log",
                    "The mechatronic simulation (prs.sim.run), its bandwidth, frequency response and parameters.");
  lua_setfield(L, t, "sim");

  /* m:check joins the model's methods */
  luaL_getmetatable(L, PRS_MODEL_MT);
  if (lua_getfield(L, -1, "methods") == LUA_TTABLE) prs_lua_register(L, -1, "m:", model_methods);
  lua_pop(L, 2);
}
