/* lcan_nmt.c — network management of prs.can: bus:scan (who is on the
 * bus), NMT commands, heartbeat consumer and producer, EMCY history and
 * the pre-defined error field. */
#include "lcan.h"

static int l_nmt(lua_State *L) {
  prs_lcan_bus *b = prs_lcan_checkbus(L, 1, 1);
  uint8_t node = prs_lcan_checknode(L, 2, 1);
  const char *c = luaL_checkstring(L, 3);
  int cmd = prs_nmt_command_parse(c);
  if (cmd < 0) return prs_lua_errorf(L, "bus:nmt: unknown command '%s' (start, stop, preop, reset, reset_comm)", c);
  prs_error e;
  if (prs_co_nmt(b->m, node, (uint8_t)cmd, &e)) return prs_lcan_raise(L, 1, "bus:nmt", &e);
  /* let the nodes act on it (and reset nodes boot) before the next request */
  if (prs_co_sleep(b->m, cmd == PRS_NMT_RESET || cmd == PRS_NMT_RESET_COMM ? 0.05 : 0.002, &e)) return prs_lcan_raise(L, 1, "bus:nmt", &e);
  prs_lcan_dispatch(L, 1);
  return 0;
}

/* bus:scan([{nodes = {...}, timeout = s, retries = n}]): prs_co_scan, then
 * the names (0x1008) of the nodes found */
static int l_scan(lua_State *L) {
  prs_lcan_bus *b = prs_lcan_checkbus(L, 1, 1);
  uint8_t want[128] = {0};
  int any = 0;
  struct { double timeout; int retries; } opt = {PRS_CO_SCAN_TIMEOUT, PRS_CO_SCAN_RETRIES};
  static const prs_param_info scan_table[] = {
      {.name = "timeout", .offset = 0, .unit = "s", .doc = "SDO timeout per try and node", .type = PRS_PT_DOUBLE, .lo = 1e-6, .hi = 60},
      {.name = "retries", .offset = sizeof(double), .unit = "", .doc = "tries after the first", .type = PRS_PT_INT, .lo = 0, .hi = 10},
      {.name = NULL}};
  static const char *const extra[] = {"nodes", NULL};
  prs_lua_optset set = {scan_table, &opt};
  prs_lua_readopts(L, 2, "bus:scan", NULL, &set, 1, extra);
  if (lua_istable(L, 2)) {
    if (lua_getfield(L, 2, "nodes") == LUA_TTABLE) {
      for (lua_Integer i = 1; lua_rawgeti(L, -1, i) != LUA_TNIL; i++) {
        lua_Integer n = lua_tointeger(L, -1);
        if (n < 1 || n > 127) return prs_lua_errorf(L, "bus:scan: nodes[%d] = %d is not a node id 1..127", (int)i, (int)n);
        want[n] = 1;
        any = 1;
        lua_pop(L, 1);
      }
      lua_pop(L, 1);
    } else if (!lua_isnil(L, -1))
      return prs_lua_errorf(L, "bus:scan: nodes must be a list of node ids, got %s", luaL_typename(L, -1));
    lua_pop(L, 1);
  }
  if (!any)
    for (int n = 1; n <= 127; n++) want[n] = 1;
  uint32_t type[128];
  uint8_t found[128] = {0};
  prs_error e;
  if (prs_co_scan(b->m, want, opt.timeout, opt.retries, found, type, &e)) return prs_lcan_raise(L, 1, "bus:scan", &e);
  lua_newtable(L);
  int k = 0;
  for (int n = 1; n <= 127; n++) {
    if (!found[n]) continue;
    lua_createtable(L, 0, 3);
    lua_pushinteger(L, n);
    lua_setfield(L, -2, "node");
    lua_pushinteger(L, type[n]);
    lua_setfield(L, -2, "device_type");
    lua_pushinteger(L, type[n] & 0xFFFF);
    lua_setfield(L, -2, "profile");
    char name[128];
    size_t len = 0;
    if (!prs_co_sdo_read(b->m, (uint8_t)n, 0x1008, 0, (uint8_t *)name, sizeof name, &len, &e)) {
      while (len && name[len - 1] == 0) len--;
      lua_pushlstring(L, name, len);
      lua_setfield(L, -2, "name");
    }
    lua_rawseti(L, -2, ++k);
  }
  prs_lcan_dispatch(L, 1);
  return 1;
}

static int l_emcy(lua_State *L) {
  prs_lcan_bus *b = prs_lcan_checkbus(L, 1, 1);
  uint8_t node = prs_lcan_checknode(L, 2, 0);
  int clear = lua_toboolean(L, 3); /* before the result table takes index 3 */
  prs_error e;
  if (prs_co_process(b->m, &e) < 0) return prs_lcan_raise(L, 1, "bus:emcy", &e);
  prs_lcan_dispatch(L, 1);
  int n = prs_co_emcy_count(b->m, node);
  lua_createtable(L, n, 0);
  for (int k = 0; k < n; k++) {
    prs_lcan_push_emcy(L, node, prs_co_emcy_get(b->m, node, k));
    lua_rawseti(L, -2, k + 1);
  }
  if (clear) prs_co_emcy_clear(b->m, node);
  return 1;
}

static int l_error_field(lua_State *L) {
  prs_lcan_bus *b = prs_lcan_checkbus(L, 1, 1);
  uint8_t node = prs_lcan_checknode(L, 2, 0);
  uint32_t codes[254];
  int n;
  prs_error e;
  if (prs_co_read_error_field(b->m, node, codes, 254, &n, &e)) return prs_lcan_raise(L, 1, "bus:error_field", &e);
  lua_createtable(L, n, 0);
  for (int i = 0; i < n; i++) {
    lua_createtable(L, 0, 3);
    lua_pushinteger(L, codes[i] & 0xFFFF);
    lua_setfield(L, -2, "code");
    lua_pushinteger(L, codes[i] >> 16);
    lua_setfield(L, -2, "info");
    lua_pushstring(L, prs_emcy_text((uint16_t)codes[i]));
    lua_setfield(L, -2, "text");
    lua_rawseti(L, -2, i + 1);
  }
  return 1;
}

static int l_heartbeat(lua_State *L) {
  prs_lcan_bus *b = prs_lcan_checkbus(L, 1, 1);
  uint8_t node = prs_lcan_checknode(L, 2, 0);
  double t = luaL_checknumber(L, 3);
  if (!lua_isnoneornil(L, 4)) luaL_checktype(L, 4, LUA_TFUNCTION);
  prs_error e;
  if (prs_co_heartbeat_watch(b->m, node, t, &e)) return prs_lua_raise(L, "bus:heartbeat", &e);
  lua_getiuservalue(L, 1, 1);
  if (lua_getfield(L, -1, "hb") != LUA_TTABLE) {
    lua_pop(L, 1);
    lua_newtable(L);
    lua_pushvalue(L, -1);
    lua_setfield(L, -3, "hb");
  }
  lua_pushvalue(L, 4);
  lua_rawseti(L, -2, node);
  return 0;
}

static int l_heartbeat_produce(lua_State *L) {
  prs_lcan_bus *b = prs_lcan_checkbus(L, 1, 1);
  uint8_t id = prs_lcan_checknode(L, 2, 0);
  double p = luaL_checknumber(L, 3);
  prs_error e;
  if (prs_co_heartbeat_produce(b->m, id, p, &e)) return prs_lua_raise(L, "bus:heartbeat_produce", &e);
  return 0;
}

static int l_alive(lua_State *L) {
  prs_lcan_bus *b = prs_lcan_checkbus(L, 1, 1);
  uint8_t node = prs_lcan_checknode(L, 2, 0);
  prs_error e;
  if (prs_co_process(b->m, &e) < 0) return prs_lcan_raise(L, 1, "bus:alive", &e);
  prs_lcan_dispatch(L, 1);
  double last;
  int st = prs_co_node_state(b->m, node, &last);
  lua_pushboolean(L, prs_co_node_alive(b->m, node));
  lua_pushstring(L, prs_nmt_state_name(st));
  lua_pushnumber(L, last);
  return 3;
}

static int l_emcy_text(lua_State *L) {
  lua_pushstring(L, prs_emcy_text((uint16_t)luaL_checkinteger(L, 1)));
  return 1;
}

const prs_lua_fn prs_lcan_nmt_bus_fns[] = {
    {"nmt", l_nmt, "bus:nmt(node, \"start\"|\"stop\"|\"preop\"|\"reset\"|\"reset_comm\")", "NMT command; node 0 = all nodes."},
    {"scan", l_scan, "bus:scan([{nodes = {...}, timeout = 0.1, retries = 2}]) -> {{node=, device_type=, profile=, name=}, ...}",
     "Asks every node (or the listed ones) for 0x1000 in parallel, then reads 0x1008 of those that answered. Each node gets "
     "timeout s per try (default 0.1) and retries more tries (default 2; each try aborts and re-sends the request), so the scan "
     "takes at most (retries + 1) x timeout (0.3 s) plus one 0x1008 read per node found. A node that answers after that is not "
     "missed silently: its late answer (or its boot-up, heartbeat, EMCY) is an unknown_node event of bus:on. Nodes found become "
     "nodes the master knows."},
    {"emcy", l_emcy, "bus:emcy(node [, clear]) -> {{code=, text=, register=, register_text=, t=}, ...}",
     "EMCY history of the node, newest first (up to 16); clear = true empties it."},
    {"error_field", l_error_field, "bus:error_field(node) -> {{code=, info=, text=}, ...}", "Reads 0x1003, the pre-defined error field, newest first."},
    {"heartbeat", l_heartbeat, "bus:heartbeat(node, timeout [, fn])",
     "Watch node's heartbeat: fn(ev) is called with ev.event = \"heartbeat_lost\" | \"heartbeat_back\" | \"bootup\". timeout 0 stops watching."},
    {"heartbeat_produce", l_heartbeat_produce, "bus:heartbeat_produce(id, period)",
     "The host sends its own heartbeat as node id every period s (0 stops), from every bus call that processes frames; drives "
     "that consume it (0x1016 = id << 16 | ms) fault with EMCY 0x8130 when the host stops."},
    {"alive", l_alive, "bus:alive(node) -> bool, nmt_state, last_seen", "Whether a watched node's heartbeat is within its timeout."},
    {NULL, NULL, NULL, NULL}};

const prs_lua_fn prs_lcan_nmt_can_fns[] = {
    {"emcy_text", l_emcy_text, "prs.can.emcy_text(code) -> text", "Text of an EMCY error code."},
    {NULL, NULL, NULL, NULL}};
