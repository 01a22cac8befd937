/* ldrivesim.c — prs.drivesim: simulated CiA 402 drives attached to a
 * virtual bus from Lua.
 *
 * The simulator gets its own endpoint on the bus's virtual medium and runs
 * as an agent of it (lockstep with the master's waits), so a script that
 * talks to prs.can sees exactly what it would see from real drives, only
 * faster than real time. The simulator keeps the bus alive (user value) and
 * is detached by its garbage collection or sim:detach(). */
#include "prs_drivesim.h"
#include "prs_lua.h"

#include <math.h>
#include <string.h>
#include <stdarg.h>


#define DSIM_MT "prs.drivesim"

prs_can_transport *prs_lua_can_transport(lua_State *L, int idx); /* lcan.c */

typedef struct {
  prs_dsim *s;
  prs_can_transport *ep;
} ldsim;

static double optnum(lua_State *L, int t, const char *k, double def, double lo, double hi) {
  double v = def;
  if (lua_getfield(L, t, k) != LUA_TNIL) {
    if (lua_type(L, -1) != LUA_TNUMBER) prs_lua_errorf(L, "prs.drivesim.attach: option %s must be a number, got %s", k, luaL_typename(L, -1));
    v = lua_tonumber(L, -1);
    if (!(v >= lo && v <= hi)) prs_lua_errorf(L, "prs.drivesim.attach: option %s = %f outside [%g, %g]", k, v, lo, hi);
  }
  lua_pop(L, 1);
  return v;
}

static int l_attach(lua_State *L) {
  prs_can_transport *bt = prs_lua_can_transport(L, 1);
  prs_vbus *vb = prs_vbus_of(bt);
  if (!vb)
    return prs_lua_errorf(L, "prs.drivesim.attach: bus %s is not virtual; for a real bus run the standalone simulator: prsh-drivesim --bus %s --nodes 1,2,3",
                      bt->name, bt->name);
  prs_dsim_config c;
  prs_dsim_config_default(&c);
  if (!lua_isnoneornil(L, 2)) {
    luaL_checktype(L, 2, LUA_TTABLE);
    static const char *const known[] = {"nodes", "model", "h", "counts_per_rev", "rated_torque", "rated_current", "stroke", "heartbeat_ms",
                                        "coulomb", "kt_neg", "quantise", "torque_noise", "seed", "kt", "J1", "J2", "c1", "ct", "kV", "kP",
                                        "kI", "i_max", "T_vel", NULL};
    lua_pushnil(L);
    while (lua_next(L, 2)) {
      const char *k = lua_type(L, -2) == LUA_TSTRING ? lua_tostring(L, -2) : "?";
      int i = 0;
      while (known[i] && strcmp(known[i], k)) i++;
      if (!known[i]) return prs_lua_errorf(L, "prs.drivesim.attach: unknown option '%s'", k);
      lua_pop(L, 1);
    }
    if (lua_getfield(L, 2, "nodes") != LUA_TNIL) {
      luaL_checktype(L, -1, LUA_TTABLE);
      int n = (int)luaL_len(L, -1);
      if (n < 1 || n > 3) return prs_lua_errorf(L, "prs.drivesim.attach: nodes must list 1 to 3 node ids (one per axis), got %d", n);
      for (int i = 0; i < 3; i++) c.nodes[i] = 0;
      for (int i = 0; i < n; i++) {
        lua_rawgeti(L, -1, i + 1);
        lua_Integer v = lua_tointeger(L, -1);
        if (v < 0 || v > 127 || lua_type(L, -1) != LUA_TNUMBER)
          return prs_lua_errorf(L, "prs.drivesim.attach: nodes[%d] must be a node id 1..127 (0 = no drive on that axis)", i + 1);
        c.nodes[i] = (int)v;
        lua_pop(L, 1);
      }
    }
    lua_pop(L, 1);
    if (lua_getfield(L, 2, "model") != LUA_TNIL) c.model = prs_lua_checkmodel(L, -1);
    lua_pop(L, 1);
    c.h = optnum(L, 2, "h", c.h, 1e-6, 1e-3);
    c.counts_per_rev = optnum(L, 2, "counts_per_rev", c.counts_per_rev, 4, 1e9);
    c.rated_torque = (uint32_t)optnum(L, 2, "rated_torque", c.rated_torque, 1, 1e9);
    c.rated_current = (uint32_t)optnum(L, 2, "rated_current", c.rated_current, 1, 1e9);
    c.stroke = optnum(L, 2, "stroke", c.stroke, 1e-4, 0.05);
    c.heartbeat_ms = (uint16_t)optnum(L, 2, "heartbeat_ms", c.heartbeat_ms, 0, 65535);
    c.coulomb = optnum(L, 2, "coulomb", 0, 0, 10);
    c.kt_neg = optnum(L, 2, "kt_neg", 1, 0.01, 10);
    c.torque_noise = optnum(L, 2, "torque_noise", 0, 0, 10);
    c.seed = (uint64_t)optnum(L, 2, "seed", 1, 0, 9e15);
    lua_getfield(L, 2, "quantise");
    c.quantise = lua_toboolean(L, -1);
    lua_pop(L, 1);
    c.act.kt = optnum(L, 2, "kt", c.act.kt, 1e-9, 1e9);
    c.act.J1 = optnum(L, 2, "J1", c.act.J1, 1e-12, 1);
    c.act.J2 = optnum(L, 2, "J2", c.act.J2, 1e-12, 1);
    c.act.c1 = optnum(L, 2, "c1", c.act.c1, 0, 10);
    c.act.ct = optnum(L, 2, "ct", c.act.ct, 0, 10);
    c.ctl.kV = optnum(L, 2, "kV", c.ctl.kV, 0, 1e5);
    c.ctl.kP = optnum(L, 2, "kP", c.ctl.kP, 0, 1e5);
    c.ctl.kI = optnum(L, 2, "kI", c.ctl.kI, 0, 1e6);
    c.ctl.i_max = optnum(L, 2, "i_max", c.ctl.i_max, 1e-3, 1e3);
    c.ctl.T_vel = optnum(L, 2, "T_vel", c.ctl.T_vel, 0, 0.01);
  }
  ldsim *u = lua_newuserdatauv(L, sizeof *u, 1);
  memset(u, 0, sizeof *u);
  luaL_setmetatable(L, DSIM_MT);
  lua_pushvalue(L, 1);
  lua_setiuservalue(L, -2, 1);
  prs_can_err e;
  u->ep = prs_vbus_endpoint(vb, &e);
  if (!u->ep) return prs_lua_errorf(L, "prs.drivesim.attach: %s", e.msg);
  u->s = prs_dsim_new(&c, u->ep, &e);
  if (!u->s) return prs_lua_errorf(L, "prs.drivesim.attach: %s", e.msg);
  if (prs_dsim_attach_vbus(u->s, &e)) return prs_lua_errorf(L, "prs.drivesim.attach: %s", e.msg);
  prs_vbus_pump(vb); /* power on: boot-up messages at the current bus time */
  return 1;
}

static int l_detach(lua_State *L) {
  ldsim *u = luaL_checkudata(L, 1, DSIM_MT);
  if (u->s) prs_dsim_free(u->s);
  if (u->ep) prs_can_close(u->ep);
  u->s = NULL;
  u->ep = NULL;
  return 0;
}

static ldsim *checksim(lua_State *L) {
  ldsim *u = luaL_checkudata(L, 1, DSIM_MT);
  if (!u->s) prs_lua_errorf(L, "drive simulator is detached");
  return u;
}

static int l_inject(lua_State *L) {
  ldsim *u = checksim(L);
  lua_Integer node = luaL_checkinteger(L, 2);
  const char *what = luaL_checkstring(L, 3);
  lua_Integer code = luaL_optinteger(L, 4, 0);
  int f = prs_dsim_fault_parse(what);
  if (f < 0)
    return prs_lua_errorf(L, "sim:inject: unknown fault '%s' (no_heartbeat, no_sdo, silent, emcy, following_error, stuck_fault, clear)", what);
  if (code < 0 || code > 0xFFFF) return prs_lua_errorf(L, "sim:inject: EMCY code 0x%X is not a UINT16", (unsigned)code);
  prs_can_err e;
  if (prs_dsim_inject(u->s, (int)node, (prs_dsim_fault)f, (uint16_t)code, &e)) return prs_lua_errorf(L, "sim:inject: %s", e.msg);
  return 0;
}

static int l_axis(lua_State *L) {
  ldsim *u = checksim(L);
  lua_Integer i = luaL_checkinteger(L, 2);
  prs_dsim_axis a;
  if (i < 1 || i > 3 || prs_dsim_axis_get(u->s, (int)i - 1, &a)) return prs_lua_errorf(L, "sim:axis: axis %d (1..3)", (int)i);
  lua_createtable(L, 0, 8);
  lua_pushnumber(L, a.s); lua_setfield(L, -2, "s");
  lua_pushnumber(L, a.sd); lua_setfield(L, -2, "sd");
  lua_pushnumber(L, a.th1); lua_setfield(L, -2, "motor");
  lua_pushnumber(L, a.w1); lua_setfield(L, -2, "motor_vel");
  lua_pushnumber(L, a.torque); lua_setfield(L, -2, "torque");
  lua_pushnumber(L, a.force); lua_setfield(L, -2, "force");
  lua_pushinteger(L, a.mode); lua_setfield(L, -2, "mode");
  return 1;
}

static int l_time(lua_State *L) {
  ldsim *u = checksim(L);
  lua_pushnumber(L, prs_dsim_time(u->s));
  return 1;
}

static int l_error(lua_State *L) {
  ldsim *u = checksim(L);
  const char *m = prs_dsim_error(u->s);
  if (*m) lua_pushstring(L, m);
  else lua_pushnil(L);
  return 1;
}

static const prs_lua_fn sim_fns[] = {
    {"inject", l_inject, "sim:inject(node, fault [, emcy_code])",
     "Fault injection: no_heartbeat, no_sdo (stop answering SDO), silent (transmit nothing), emcy (raise EMCY code, default 0x2310, and "
     "fault), following_error (EMCY 0x8611, fault), stuck_fault (a fault reset cannot clear), clear (undo all)."},
    {"axis", l_axis, "sim:axis(i) -> {s=, sd=, motor=, motor_vel=, torque=, force=, mode=}",
     "The simulated truth of axis i (SI): slider, motor angle and velocity, motor torque, slider force from the manipulator."},
    {"time", l_time, "sim:time() -> s", "Simulated plant time."},
    {"error", l_error, "sim:error() -> msg | nil", "Why the plant stopped (mechanism left its workspace), if it did."},
    {"detach", l_detach, "sim:detach()", "Removes the simulated drives from the bus."},
    {NULL, NULL, NULL, NULL}};

static const prs_lua_fn fns[] = {
    {"attach", l_attach,
     "prs.drivesim.attach(bus, {nodes = {1,2,3}, model = m, heartbeat_ms =, stroke =, coulomb =, kt_neg =, quantise =, torque_noise =, seed =, ...}) -> sim",
     "Simulated CiA 402 drives (EPOS4-like) on a virtual bus, one per axis, sharing one manipulator (the model m, default Table 1) "
     "with the actuators (60) and drive loops of prs.sim; they run in lockstep with the bus clock. Perturbations are off by default: "
     "coulomb (N m at the motor), kt_neg (belt stiffness factor moving in -s), quantise (drive loops see whole encoder counts), "
     "torque_noise (N m std), seed. Units: 4096 counts/rev, velocities in counts/s, torques in per mille of 177 mN m."},
    {NULL, NULL, NULL, NULL}};

int luaopen_prs_drivesim(lua_State *L) {
  if (luaL_newmetatable(L, DSIM_MT)) {
    lua_newtable(L);
    prs_lua_register(L, -1, "sim:", sim_fns);
    lua_setfield(L, -2, "__index");
    lua_pushcfunction(L, l_detach);
    lua_setfield(L, -2, "__gc");
  }
  lua_pop(L, 1);
  lua_newtable(L);
  prs_lua_register(L, -1, "prs.drivesim.", fns);
  return 1;
}
