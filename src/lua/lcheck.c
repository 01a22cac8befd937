/* lcheck.c — the virtual move from Lua: m:check (one pose or slider set)
 * and p:check (a whole profile) against the limits (src/sim/prs_check.h).
 *
 * Both answer the same way (true, or false with one line per reason and a
 * table of details), so a script can print the reasons or act on them.
 * Limits are prs.sim.params().limits overridden key by key through the one
 * option reader (prs_limits_table). */
#include "lcheck.h"

#include <math.h>
#include <string.h>

#define PRS_PROFILE_MT "prs.profile"

/* limits: defaults overridden by the table at idx (may be none) */
void prs_lua_readlimits(lua_State *L, int idx, prs_limits *lim, const char *fn) {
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
    /* an unreachable pose has no value and no limit: absent, not NaN */
    if (isfinite(v[k].value)) {
      lua_pushnumber(L, v[k].value);
      lua_setfield(L, -2, "value");
    }
    if (isfinite(v[k].limit)) {
      lua_pushnumber(L, v[k].limit);
      lua_setfield(L, -2, "limit");
    }
    lua_pushstring(L, v[k].msg);
    lua_setfield(L, -2, "msg");
    lua_rawseti(L, -2, k + 1);
  }
  return 3;
}


static int l_profile_check(lua_State *L) {
  prs_profile *p = prs_lua_checkprofile(L, 1);
  const prs_model *m = prs_lua_checkmodel(L, 2);
  prs_limits lim;
  prs_lua_readlimits(L, 3, &lim, "p:check");
  prs_check_opts o = {0, 0, NULL, NULL};
  prs_lua_readparams(L, 4, prs_check_opts_table, &o, "p:check", NULL);
  prs_lua_cancel cancel;
  prs_lua_cancel_init(&cancel);
  o.cancel = prs_lua_cancelled;
  o.cancel_ud = &cancel;
  prs_violation v[PRS_LUA_MAXV];
  prs_error e;
  prs_profile_ref(p); /* a Lua function profile could drop the last Lua reference */
  int n = prs_check_profile_opts(m, &lim, p, &o, v, PRS_LUA_MAXV, &e);
  prs_profile_free(p);
  if (n < 0) return prs_lua_raise(L, "p:check", &e);
  return push_verdict(L, v, n < PRS_LUA_MAXV ? n : PRS_LUA_MAXV, n);
}

/* m:check(pose | s [, limits]) */
static int l_model_check(lua_State *L) {
  const prs_model *m = prs_lua_checkmodel(L, 1);
  prs_limits lim;
  prs_lua_readlimits(L, 3, &lim, "m:check");
  prs_violation v[PRS_LUA_MAXV];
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
    prs_pose q;
    prs_lua_checkpose(L, 2, m, &q, "m:check");
    double pz = q.pz, psi = q.psi, th = q.theta;
    n = prs_check_pose(m, &lim, pz, psi, th, v, PRS_LUA_MAXV);
  } else {
    double s[3];
    prs_lua_checkvec3(L, 2, s, "s (slider positions, m) or a pose {pz =, psi =, theta =}");
    n = prs_check_joint(m, &lim, s, v, PRS_LUA_MAXV);
  }
  if (n < 0) return luaL_error(L, "m:check: bad arguments");
  return push_verdict(L, v, n < PRS_LUA_MAXV ? n : PRS_LUA_MAXV, n);
}

static const prs_lua_fn profile_check_methods[] = {
    {"check", l_profile_check,
     "p:check(m [, limits] [, {dt = 1*ms, max_samples = 1e7}]) -> true | false, reasons, details",
     "The virtual move: samples the profile every dt (at most max_samples samples, default 1e7 = 10^4 s at 1 ms, "
     "the same limit as p:sample: a longer profile is refused, raise max_samples to check it; Ctrl-C stops the "
     "check), runs IK and the pose checks (stroke, revolute and spherical "
     "flexure deflection, closeness to a singularity) and slider speed and acceleration (central differences, "
     "starting and ending at rest). reasons: one line per limit and axis naming the first time and the limit; "
     "details: {kind, axis, t, t_worst, value, limit, msg} (value and limit absent when the pose is not reachable). limits overrides prs.sim.params().limits.\n"
     "  ok, why = p:check(m); if not ok then print(table.concat(why, '\\n')) end"},
    {NULL, NULL, NULL, NULL}};

static const prs_lua_fn model_methods[] = {
    {"check", l_model_check, "m:check(pose | s [, limits]) -> true | false, reasons, details",
     "Would this pose be refused? pose = {pz=, psi=, theta=} (workspace) or s (3 slider positions, m). Checks "
     "reachability, actuator stroke, revolute flexure |alpha - alpha_rest| (alpha0 for Table 1), spherical flexure bending and torsion, "
     "and cond(J_plat) (angular rows scaled by b) against prs.sim.params().limits overridden by limits.\n"
     "  ok, why = m:check{pz = 80*mm}; print(ok, why and why[1])"},
    {NULL, NULL, NULL, NULL}};

/* p:check joins the profile's methods, m:check the model's (both
 * metatables exist: lprofile.c and lmodel.c open first) */
void prs_lua_open_check(lua_State *L) {
  luaL_getmetatable(L, PRS_PROFILE_MT);
  if (lua_getfield(L, -1, "__index") == LUA_TTABLE) prs_lua_register(L, -1, "p:", profile_check_methods);
  lua_pop(L, 2);
  luaL_getmetatable(L, PRS_MODEL_MT);
  if (lua_getfield(L, -1, "methods") == LUA_TTABLE) prs_lua_register(L, -1, "m:", model_methods);
  lua_pop(L, 2);
}
