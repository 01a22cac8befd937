/* lcan_drive.c — the CiA 402 drive object of prs.can (bus:drive and the
 * drive: methods): state machine, modes, homing, SI readings through the
 * drive's units. Every option table is read by prs_lua_readopts against the
 * name tables beside the C structs (prs_402_units_table, prs_402_drive_table,
 * prs_402_homing_table), so drive:home and rig:home share names and
 * defaults. */
#include "lcan.h"

#include <stdio.h>
#include <string.h>

static int l_drive(lua_State *L) {
  prs_lcan_bus *b = prs_lcan_checkbus(L, 1, 1);
  uint8_t node = prs_lcan_checknode(L, 2, 0);
  prs_lcan_drive opt;
  prs_402_drive_init(&opt.d, b->m, node);
  prs_402_units_default(&opt.u);
  const prs_lua_optset sets[] = {{prs_402_drive_table, &opt.d}, {prs_402_units_table, &opt.u}};
  prs_lua_readopts(L, 3, "bus:drive", NULL, sets, 2, NULL);
  if (opt.u.sign == 0) return prs_lua_errorf(L, "bus:drive: option sign = 0 must be +1 or -1");
  prs_lcan_drive *d = lua_newuserdatauv(L, sizeof *d, 1);
  *d = opt;
  lua_pushvalue(L, 1);
  lua_setiuservalue(L, -2, 1);
  luaL_setmetatable(L, PRS_LCAN_DRIVE_MT);
  return 1;
}

prs_lcan_drive *prs_lcan_checkdrive(lua_State *L, int need_bus) {
  prs_lcan_drive *d = luaL_checkudata(L, 1, PRS_LCAN_DRIVE_MT);
  if (need_bus) {
    lua_getiuservalue(L, 1, 1);
    prs_lcan_checkbus(L, lua_gettop(L), 1); /* the bus must still be open */
    lua_pop(L, 1);
  }
  return d;
}

/* fn is the method's name without "drive:" */
static int drive_fail(lua_State *L, const char *fn, const prs_error *e) {
  char name[32];
  snprintf(name, sizeof name, "drive:%s", fn);
  lua_getiuservalue(L, 1, 1);
  return prs_lcan_raise(L, lua_gettop(L), name, e);
}

static int d_state(lua_State *L) {
  prs_lcan_drive *d = prs_lcan_checkdrive(L, 1);
  prs_402_state s;
  prs_error e;
  if (prs_402_read_state(&d->d, &s, &e)) return drive_fail(L, "state", &e);
  lua_pushstring(L, prs_402_state_name(s));
  lua_pushinteger(L, d->d.statusword);
  return 2;
}

static int d_to(lua_State *L) {
  prs_lcan_drive *d = prs_lcan_checkdrive(L, 1);
  const char *n = luaL_checkstring(L, 2);
  prs_402_state s;
  if (prs_402_state_parse(n, &s))
    return prs_lua_errorf(L, "drive:to: node %d: unknown state '%s' (switch_on_disabled, ready_to_switch_on, switched_on, operation_enabled, quick_stop_active)",
                      d->d.node, n);
  prs_error e;
  if (prs_402_to(&d->d, s, &e)) return drive_fail(L, "to", &e);
  return 0;
}

static int d_mode(lua_State *L) {
  prs_lcan_drive *d = prs_lcan_checkdrive(L, 1);
  prs_error e;
  if (lua_isnoneornil(L, 2)) {
    int m;
    if (prs_402_get_mode(&d->d, &m, &e)) return drive_fail(L, "mode", &e);
    lua_pushstring(L, prs_402_mode_name(m));
    lua_pushinteger(L, m);
    return 2;
  }
  int m;
  if (lua_type(L, 2) == LUA_TNUMBER) m = (int)luaL_checkinteger(L, 2);
  else {
    const char *n = luaL_checkstring(L, 2);
    m = prs_402_mode_parse(n);
    if (m == -128) return prs_lua_errorf(L, "drive:mode: node %d: unknown mode '%s' (pp, pv, hm, csp, csv, cst)", d->d.node, n);
  }
  if (prs_402_set_mode(&d->d, m, &e)) return drive_fail(L, "mode", &e);
  return 0;
}

static int d_fault_reset(lua_State *L) {
  prs_lcan_drive *d = prs_lcan_checkdrive(L, 1);
  prs_error e;
  if (prs_402_fault_reset(&d->d, &e)) return drive_fail(L, "fault_reset", &e);
  return 0;
}

static int d_quick_stop(lua_State *L) {
  prs_lcan_drive *d = prs_lcan_checkdrive(L, 1);
  prs_error e;
  if (prs_402_quick_stop(&d->d, &e)) return drive_fail(L, "quick_stop", &e);
  return 0;
}

/* drive:home{...}: the names, ranges and defaults of prs_402_homing_table
 * (the same as rig:home's); an out-of-range value is an error, never a
 * wrapped integer written to the drive. */
static int d_home(lua_State *L) {
  prs_lcan_drive *d = prs_lcan_checkdrive(L, 1);
  prs_402_homing h;
  prs_402_homing_default(&h);
  prs_lua_optset set = {prs_402_homing_table, &h};
  prs_lua_readopts(L, 2, "drive:home", NULL, &set, 1, NULL);
  prs_error e;
  if (prs_402_home(&d->d, &h, &e)) return drive_fail(L, "home", &e);
  return 0;
}

static int d_controlword(lua_State *L) {
  prs_lcan_drive *d = prs_lcan_checkdrive(L, 1);
  lua_Integer cw = luaL_checkinteger(L, 2);
  if (cw < 0 || cw > 0xFFFF) return prs_lua_errorf(L, "drive:controlword: 0x%X is not a UINT16", (unsigned)cw);
  prs_error e;
  if (prs_402_write_cw(&d->d, (uint16_t)cw, &e)) return drive_fail(L, "controlword", &e);
  return 0;
}

/* SI readings through the drive's units: position rad, velocity rad/s, torque N m */
static int d_read_si(lua_State *L, uint16_t index, int size, int what, const char *fn) {
  prs_lcan_drive *d = prs_lcan_checkdrive(L, 1);
  uint32_t v;
  prs_error e;
  if (prs_co_sdo_read_uint(d->d.m, d->d.node, index, 0, size, &v, &e)) return drive_fail(L, fn, &e);
  double x = what == 0 ? prs_402_pos_to_si(&d->u, (int32_t)v) : what == 1 ? prs_402_vel_to_si(&d->u, (int32_t)v)
                                                                           : prs_402_torque_to_si(&d->u, (int16_t)(uint16_t)v);
  lua_pushnumber(L, x);
  lua_pushinteger(L, size == 2 ? (lua_Integer)(int16_t)(uint16_t)v : (lua_Integer)(int32_t)v);
  return 2;
}
static int d_position(lua_State *L) { return d_read_si(L, 0x6064, 4, 0, "position"); }
static int d_velocity(lua_State *L) { return d_read_si(L, 0x606C, 4, 1, "velocity"); }
static int d_torque(lua_State *L) { return d_read_si(L, 0x6077, 2, 2, "torque"); }

/* drive:to_drive("position"|"velocity"|"torque", x) -> drive units (range-checked) */
static int d_to_drive(lua_State *L) {
  prs_lcan_drive *d = prs_lcan_checkdrive(L, 0); /* no bus needed */
  const char *q = luaL_checkstring(L, 2);
  double x = luaL_checknumber(L, 3);
  prs_error e;
  int32_t c = 0;
  int16_t pm = 0;
  int r;
  if (!strcmp(q, "position")) r = prs_402_pos_from_si(&d->u, x, &c, &e);
  else if (!strcmp(q, "velocity")) r = prs_402_vel_from_si(&d->u, x, &c, &e);
  else if (!strcmp(q, "torque")) r = prs_402_torque_from_si(&d->u, x, &pm, &e), c = pm;
  else return prs_lua_errorf(L, "drive:to_drive: '%s' is not position, velocity or torque", q);
  if (r) {
    prs_error_wrap(&e, "node %d: ", d->d.node);
    return prs_lua_raise(L, "drive:to_drive", &e);
  }
  lua_pushinteger(L, c);
  return 1;
}

static int d_node(lua_State *L) {
  prs_lcan_drive *d = prs_lcan_checkdrive(L, 0); /* no bus needed */
  lua_pushinteger(L, d->d.node);
  return 1;
}

static int l_state_of(lua_State *L) {
  lua_Integer sw = luaL_checkinteger(L, 1);
  if (sw < 0 || sw > 0xFFFF) return prs_lua_errorf(L, "prs.can.state: statusword 0x%X is not a UINT16", (unsigned)sw);
  lua_pushstring(L, prs_402_state_name(prs_402_decode((uint16_t)sw)));
  return 1;
}

const prs_lua_fn prs_lcan_drive_bus_fns[] = {
    {"drive", l_drive, "bus:drive(node [, {timeout =, counts_per_rev =, rated_torque =, sign =, offset =, vel_per_unit =}]) -> drive",
     "A CiA 402 drive on this bus; timeout per state transition (default 0.5 s); units for drive:position/velocity/torque "
     "(defaults 4096 counts/rev, 0.177 N m rated, sign +1, offset 0 rad, velocity in increments/s)."},
    {NULL, NULL, NULL, NULL}};

const prs_lua_fn prs_lcan_drive_fns[] = {
    {"state", d_state, "drive:state() -> name, statusword", "CiA 402 state from 0x6041: switch_on_disabled, operation_enabled, fault, ..."},
    {"to", d_to, "drive:to(state)",
     "Takes the drive to state through the CiA 402 graph (fault reset first from fault), waiting on the statusword after each step."},
    {"mode", d_mode, "drive:mode([\"csv\"|\"csp\"|\"cst\"|\"pp\"|\"pv\"|\"hm\"]) -> name, number",
     "Without argument reads 0x6061; with one writes 0x6060 and waits until 0x6061 confirms (the current mode succeeds at once)."},
    {"fault_reset", d_fault_reset, "drive:fault_reset()", "Rising edge of controlword bit 7; fails naming 0x603F if the fault stays."},
    {"home", d_home, "drive:home{method=, speed_switch=, speed_zero=, acceleration=, offset=, current_threshold=, timeout=}",
     "Homing (mode 6): writes the parameters, enables, starts, waits for attained or error. Methods 35/37 (here), -1..-4 (current threshold, mA). "
     "The options, their ranges and defaults are rig:home's (method 37, speed_switch 2000, speed_zero 500, timeout 20 s); a value outside "
     "its object's type is an error, as is an unknown option."},
    {"quick_stop", d_quick_stop, "drive:quick_stop()", "Quick stop from operation enabled, confirmed in the statusword."},
    {"controlword", d_controlword, "drive:controlword(cw)", "Writes 0x6040 directly."},
    {"node", d_node, "drive:node() -> id", "The node id."},
    {"position", d_position, "drive:position() -> rad, counts", "0x6064 in SI at the motor (counts_per_rev, sign, offset of bus:drive's options)."},
    {"velocity", d_velocity, "drive:velocity() -> rad/s, raw", "0x606C in SI (vel_per_unit rad/s per unit; 0 = increments/s)."},
    {"torque", d_torque, "drive:torque() -> N m, per mille", "0x6077 in SI (per mille of rated_torque, N m)."},
    {"to_drive", d_to_drive, "drive:to_drive(\"position\"|\"velocity\"|\"torque\", x) -> drive units",
     "SI to the drive's units, range-checked (INT32 / INT16)."},
    {NULL, NULL, NULL, NULL}};

const prs_lua_fn prs_lcan_drive_can_fns[] = {
    {"state", l_state_of, "prs.can.state(statusword) -> name", "CiA 402 state of a statusword."},
    {NULL, NULL, NULL, NULL}};
