/* ldrivesim.c — prs.drivesim: simulated CiA 402 drives attached to a
 * virtual bus from Lua.
 *
 * The simulator gets its own endpoint on the bus's virtual medium and runs
 * as an agent of it (lockstep with the master's waits), so a script that
 * talks to prs.can sees exactly what it would see from real drives, only
 * faster than real time. The simulator keeps the bus alive (user value) and
 * is detached by its garbage collection or sim:detach().
 *
 * Options are the C name tables' (prs_dsim_param_table beside
 * prs_dsim_config, the actuator and controller tables of prs.sim), read by
 * prs_lua_readopts, so prs.rig.open{sim = {...}} and prsh-drivesim --opt
 * spell them the same; nodes, model, plant and seed are read here. */
#include "prs_cia402.h"
#include "prs_drivesim.h"
#include "prs_lua.h"

#include <string.h>

#define DSIM_MT "prs.drivesim"

prs_can_transport *prs_lua_can_transport(lua_State *L, int idx); /* lcan.c */

typedef struct {
  prs_dsim *s;
  prs_can_transport *ep;
} ldsim;

/* nodes = {a, b, c}: one node id per axis, 0 = no drive on that axis. A
 * value that is not a whole number (nan, 1.5) is an error, not a 0. */
static void read_nodes(lua_State *L, int t, prs_dsim_config *c) {
  const char *fn = "prs.drivesim.attach";
  if (lua_getfield(L, t, "nodes") == LUA_TNIL) {
    lua_pop(L, 1);
    return;
  }
  if (!lua_istable(L, -1)) luaL_error(L, "%s: nodes must be a table of node ids, got %s", fn, luaL_typename(L, -1));
  int n = (int)luaL_len(L, -1);
  if (n < 1 || n > 3) luaL_error(L, "%s: nodes must list 1 to 3 node ids (one per axis), got %d", fn, n);
  for (int i = 0; i < 3; i++) c->nodes[i] = 0;
  for (int i = 0; i < n; i++) {
    lua_rawgeti(L, -1, i + 1);
    int isint = 0;
    lua_Integer v = lua_tointegerx(L, -1, &isint);
    if (lua_type(L, -1) != LUA_TNUMBER || !isint || v < 0 || v > 127)
      luaL_error(L, "%s: nodes[%d] must be a node id 1..127 (0 = no drive on that axis), got %s", fn, i + 1,
                 lua_type(L, -1) == LUA_TNUMBER ? luaL_tolstring(L, -1, NULL) : luaL_typename(L, -1));
    c->nodes[i] = (int)v;
    lua_pop(L, 1);
  }
  lua_pop(L, 1);
}

static int l_attach(lua_State *L) {
  const char *fn = "prs.drivesim.attach";
  prs_can_transport *bt = prs_lua_can_transport(L, 1);
  prs_vbus *vb = prs_vbus_of(bt);
  if (!vb)
    return prs_lua_errorf(L, "%s: bus %s is not virtual; for a real bus run the standalone simulator: prsh-drivesim --bus %s --nodes 1,2,3",
                          fn, bt->name, bt->name);
  prs_dsim_config c;
  prs_dsim_config_default(&c);
  prs_plant_desc plant;
  if (!lua_isnoneornil(L, 2)) {
    luaL_checktype(L, 2, LUA_TTABLE);
    /* one name table per struct the options fill; the simulator's own,
     * the actuators' and the drive loops' (the names of prs.sim) */
    const prs_lua_optset sets[] = {{prs_dsim_param_table, &c}, {prs_actuator_param_table, &c.act}, {prs_controller_param_table, &c.ctl}};
    static const char *const extra[] = {"nodes", "model", "plant", "seed", NULL};
    prs_lua_readopts(L, 2, fn, NULL, sets, 3, extra);
    read_nodes(L, 2, &c);
    if (lua_getfield(L, 2, "model") != LUA_TNIL) c.model = prs_lua_checkmodel(L, -1);
    lua_pop(L, 1);
    if (lua_getfield(L, 2, "plant") != LUA_TNIL) {
      /* a prs.model is the as-built mechanism with attach's actuator; a prs.plant the whole machine */
      c.plant = prs_lua_testmodel(L, -1);
      if (!c.plant) {
        prs_lua_toplant(L, -1, NULL, &plant, fn, "plant");
        c.plant_desc = &plant;
        if (lua_getfield(L, 2, "seed") == LUA_TNIL) c.seed = plant.seed; /* the plant's noise seed unless given */
        lua_pop(L, 1);
      }
    }
    lua_pop(L, 1);
    if (lua_getfield(L, 2, "seed") != LUA_TNIL) {
      int isint = 0;
      lua_Integer v = lua_tointegerx(L, -1, &isint);
      if (!isint || v < 0) return prs_lua_errorf(L, "%s: seed must be a whole number >= 0, got %s", fn, luaL_tolstring(L, -1, NULL));
      c.seed = (uint64_t)v;
    }
    lua_pop(L, 1);
  }
  ldsim *u = lua_newuserdatauv(L, sizeof *u, 1);
  memset(u, 0, sizeof *u);
  luaL_setmetatable(L, DSIM_MT);
  lua_pushvalue(L, 1);
  lua_setiuservalue(L, -2, 1);
  prs_can_err e;
  u->ep = prs_vbus_endpoint(vb, &e);
  if (!u->ep) return prs_lua_raise(L, fn, &e);
  u->s = prs_dsim_new(&c, u->ep, &e);
  if (!u->s) return prs_lua_raise(L, fn, &e);
  if (prs_dsim_attach_vbus(u->s, &e)) return prs_lua_raise(L, fn, &e);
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
  if (f < 0) return prs_lua_errorf(L, "sim:inject: unknown fault '%s' (" PRS_DSIM_FAULT_NAMES ")", what);
  if (code < 0 || code > 0xFFFF) return prs_lua_errorf(L, "sim:inject: code %lld is not a UINT16 (0..65535)", (long long)code);
  prs_can_err e;
  if (prs_dsim_inject(u->s, (int)node, (prs_dsim_fault)f, (uint16_t)code, &e)) return prs_lua_raise(L, "sim:inject", &e);
  return 0;
}

static int l_axis(lua_State *L) {
  ldsim *u = checksim(L);
  lua_Integer i = luaL_checkinteger(L, 2);
  prs_dsim_axis a;
  if (i < 1 || i > 3 || prs_dsim_axis_get(u->s, (int)i - 1, &a)) return prs_lua_errorf(L, "sim:axis: axis %d (1..3)", (int)i);
  lua_createtable(L, 0, 10);
  prs_lua_setfields(L, -1, (const prs_lua_field[]){PRS_LUA_NUM("s", a.s), PRS_LUA_NUM("sd", a.sd),
      PRS_LUA_NUM("motor", a.th1), PRS_LUA_NUM("motor_vel", a.w1), PRS_LUA_NUM("torque", a.torque),
      PRS_LUA_NUM("force", a.force), PRS_LUA_INT("mode", a.mode), {0}});
  if (a.state >= 0) {
    lua_pushstring(L, prs_402_state_name((prs_402_state)a.state)); lua_setfield(L, -2, "state");
    lua_pushstring(L, prs_nmt_state_name(a.nmt)); lua_setfield(L, -2, "nmt");
  }
  return 1;
}

static int l_pose(lua_State *L) {
  ldsim *u = checksim(L);
  prs_pose q;
  if (prs_dsim_plant_pose(u->s, &q)) return prs_lua_errorf(L, "sim:pose: the plant has no valid state (%s)", prs_dsim_error(u->s));
  prs_lua_pushpose(L, &q);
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
    {"inject", l_inject, "sim:inject(node, fault [, code])",
     "Fault injection: no_heartbeat, no_sdo (stop answering SDO), silent (transmit nothing), emcy (raise EMCY code, default 0x2310, and "
     "fault), following_error (EMCY 0x8611, fault), stuck_fault (a fault reset cannot clear), sdo_late (answer SDO requests code ms "
     "late, default 200, applying writes when they arrive, as a busy device), clear (undo all)."},
    {"pose", l_pose, "sim:pose() -> pose",
     "The true platform pose: the plant's geometry (attach's plant, default its model) at the true slider positions, "
     "what a measuring instrument sees; it differs from m:fk(encoders) by the geometry the controller's model lacks."},
    {"axis", l_axis, "sim:axis(i) -> {s=, sd=, motor=, motor_vel=, torque=, force=, mode=, state=, nmt=}",
     "The simulated truth of axis i (SI): slider, motor angle and velocity, motor torque, slider force from the manipulator, and "
     "its drive's CiA 402 state and NMT state by name (absent for an axis without a drive), read without a frame on the bus."},
    {"time", l_time, "sim:time() -> s", "Simulated plant time."},
    {"error", l_error, "sim:error() -> msg | nil", "Why the plant stopped (mechanism left its workspace), if it did."},
    {"detach", l_detach, "sim:detach()", "Removes the simulated drives from the bus."},
    {NULL, NULL, NULL, NULL}};

static const prs_lua_fn fns[] = {
    {"attach", l_attach,
     "prs.drivesim.attach(bus, {nodes = {1,2,3}, model = m, plant = m2, heartbeat_ms =, stroke =, coulomb =, kt_neg =, quantise =, torque_noise =, seed =, ...}) -> sim",
     "Simulated CiA 402 drives (EPOS4-like) on a virtual bus, one per axis, sharing one manipulator (the model m, default Table 1) "
     "with the actuators (60) and drive loops of prs.sim; they run in lockstep with the bus clock. plant is the simulated machine "
     "the physics integrates, the same plant code as prs.sim{plant = ...}: a prs.plant (geometry, actuators and effects; "
     "coulomb, kt_neg, stroke, torque_noise and quantise here apply where the plant leaves that effect off, its seed "
     "unless seed is given) or a prs.model (the as-built mechanism with these actuator options); default m. Its "
     "geometry gives the forces, the hard stops at its s_rest -/+ stroke and the true pose of sim:pose(). The drives guard themselves as "
     "real ones: heartbeat consumer 0x1016 with 0x1029:1 and 0x6007, RPDO deadlines 0x1400+n:5, software limits 0x607D "
     "(doc/guide.md, the drive simulator). Perturbations are off by default: "
     "coulomb (N m at the motor), kt_neg (belt stiffness factor moving in -s), quantise (drive loops see whole encoder counts), "
     "torque_noise (N m std), seed. Also h, counts_per_rev, rated_torque, rated_current, stroke, and the actuator (J1, J2, c1, ct, kt, iR) "
     "and drive-loop (kV, kP, kI, kT, i_max, T_vel, ...) parameters by their prs.sim names. "
     "Units: 4096 counts/rev, velocities in counts/s, torques in per mille of 177 mN m."},
    {NULL, NULL, NULL, NULL}};

int luaopen_prs_drivesim(lua_State *L) {
  prs_lua_newclass(L, DSIM_MT, "sim:", sim_fns, (const luaL_Reg[]){{"__gc", l_detach}, {NULL, NULL}});
  lua_newtable(L);
  prs_lua_register(L, -1, "prs.drivesim.", fns);
  return 1;
}
