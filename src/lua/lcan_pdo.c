/* lcan_pdo.c — PDOs from Lua: bus:pdo_map remaps a PDO by the CiA 301
 * sequence and remembers the map, so bus:pdo_write / bus:pdo_read pack and
 * unpack values with the master's PDO codec. For set-up and tests; the
 * rig's cyclic loop uses the codec directly. */
#include "lcan.h"

#include <math.h>
#include <string.h>

static int checkpdo(lua_State *L, int i) {
  lua_Integer n = luaL_checkinteger(L, i);
  if (n < 1 || n > 4) prs_lua_errorf(L, "PDO number %d (1..4)", (int)n);
  return (int)n;
}

/* bus:pdo_map(node, "rpdo"|"tpdo", num, {{index, sub, type}, ...}, {trans = 1, event_ms = 0}) */
static int l_pdo_map(lua_State *L) {
  prs_lcan_bus *b = prs_lcan_checkbus(L, 1, 1);
  uint8_t node = prs_lcan_checknode(L, 2, 0);
  const char *dir = luaL_checkstring(L, 3);
  int tx = !strcmp(dir, "tpdo") ? 1 : !strcmp(dir, "rpdo") ? 0 : -1;
  if (tx < 0) return prs_lua_errorf(L, "bus:pdo_map: direction '%s' must be \"rpdo\" (to the drive) or \"tpdo\" (from it)", dir);
  int num = checkpdo(L, 4);
  luaL_checktype(L, 5, LUA_TTABLE);
  prs_pdo_map map;
  memset(&map, 0, sizeof map);
  map.cob = tx ? prs_cob_tpdo(num, node) : prs_cob_rpdo(num, node);
  map.trans = 1;
  prs_lua_optset set = {prs_pdo_map_table, &map};
  prs_lua_readopts(L, 6, "bus:pdo_map", NULL, &set, 1, NULL);
  if (map.trans > 240 && map.trans < 254) return prs_lua_errorf(L, "bus:pdo_map: transmission type %d (0..240, 254, 255)", (int)map.trans);
  int n = (int)luaL_len(L, 5);
  if (n > PRS_PDO_MAX_ENTRIES) return prs_lua_errorf(L, "bus:pdo_map: %d entries (at most %d)", n, PRS_PDO_MAX_ENTRIES);
  for (int i = 0; i < n; i++) {
    lua_rawgeti(L, 5, i + 1);
    if (!lua_istable(L, -1)) return prs_lua_errorf(L, "bus:pdo_map: entry %d must be {index, sub, type}", i + 1);
    lua_rawgeti(L, -1, 1);
    lua_rawgeti(L, -2, 2);
    lua_rawgeti(L, -3, 3);
    lua_Integer ix = lua_tointeger(L, -3), sb = lua_tointeger(L, -2);
    if (ix < 1 || ix > 0xFFFF || sb < 0 || sb > 255 || lua_type(L, -1) != LUA_TSTRING)
      return prs_lua_errorf(L, "bus:pdo_map: entry %d must be {index, sub, type} with a type like \"i32\"", i + 1);
    const prs_sdo_type *ty = prs_lcan_checktype(L, -1, "bus:pdo_map");
    if (ty->kind != PRS_SDO_INT) return prs_lua_errorf(L, "bus:pdo_map: entry %d: type %s cannot be mapped here", i + 1, ty->name);
    map.e[i].index = (uint16_t)ix;
    map.e[i].sub = (uint8_t)sb;
    map.e[i].bits = (uint8_t)(ty->size * 8);
    map.e[i].is_signed = (uint8_t)ty->is_signed;
    lua_pop(L, 4);
  }
  map.n = n;
  prs_error e;
  if (prs_co_pdo_configure(b->m, node, tx, num, &map, &e)) return prs_lcan_raise(L, 1, "bus:pdo_map", &e);
  prs_lcan_pdo *p = tx ? &b->tpdo[node][num - 1] : &b->rpdo[node][num - 1];
  p->map = map;
  p->valid = n > 0;
  if (tx && n) {
    p->slot = prs_co_tpdo_watch(b->m, map.cob, &e);
    if (p->slot < 0) return prs_lua_raise(L, "bus:pdo_map", &e);
  }
  prs_lcan_dispatch(L, 1);
  return 0;
}

/* bus:pdo_write(node, num, {v1, v2, ...}) — sends RPDO num now */
static int l_pdo_write(lua_State *L) {
  prs_lcan_bus *b = prs_lcan_checkbus(L, 1, 1);
  uint8_t node = prs_lcan_checknode(L, 2, 0);
  int num = checkpdo(L, 3);
  luaL_checktype(L, 4, LUA_TTABLE);
  prs_lcan_pdo *p = &b->rpdo[node][num - 1];
  if (!p->valid) return prs_lua_errorf(L, "bus:pdo_write: node %d RPDO%d is not mapped (bus:pdo_map first)", node, num);
  int64_t v[PRS_PDO_MAX_ENTRIES];
  for (int i = 0; i < p->map.n; i++) {
    lua_rawgeti(L, 4, i + 1);
    int ok;
    lua_Integer x = lua_tointegerx(L, -1, &ok);
    if (!ok) {
      double d = lua_tonumber(L, -1);
      if (lua_type(L, -1) == LUA_TNUMBER && isfinite(d) && fabs(d) < 9e18) x = (lua_Integer)llround(d), ok = 1;
    }
    if (!ok)
      return prs_lua_errorf(L, "bus:pdo_write: node %d RPDO%d value %d (0x%04X:%02X) must be a number, got %s", node, num, i + 1,
                        p->map.e[i].index, p->map.e[i].sub, luaL_typename(L, -1));
    v[i] = x;
    lua_pop(L, 1);
  }
  prs_can_frame f;
  prs_error e;
  if (prs_pdo_pack(&p->map, v, &f, &e) || prs_co_send(b->m, &f, &e)) {
    prs_error_wrap(&e, "node %d RPDO%d: ", node, num);
    return prs_lua_raise(L, "bus:pdo_write", &e);
  }
  return 0;
}

/* bus:pdo_read(node, num) -> {values}, count, t */
static int l_pdo_read(lua_State *L) {
  prs_lcan_bus *b = prs_lcan_checkbus(L, 1, 1);
  uint8_t node = prs_lcan_checknode(L, 2, 0);
  int num = checkpdo(L, 3);
  prs_lcan_pdo *p = &b->tpdo[node][num - 1];
  if (!p->valid) return prs_lua_errorf(L, "bus:pdo_read: node %d TPDO%d is not mapped (bus:pdo_map first)", node, num);
  prs_error e;
  if (prs_co_process(b->m, &e) < 0) return prs_lcan_raise(L, 1, "bus:pdo_read", &e);
  prs_lcan_dispatch(L, 1);
  prs_can_frame f;
  uint32_t cnt = prs_co_tpdo_get(b->m, p->slot, &f);
  if (!cnt) {
    lua_pushnil(L);
    lua_pushinteger(L, 0);
    return 2;
  }
  int64_t v[PRS_PDO_MAX_ENTRIES];
  if (prs_pdo_unpack(&p->map, &f, v, &e)) {
    prs_error_wrap(&e, "node %d TPDO%d: ", node, num);
    return prs_lua_raise(L, "bus:pdo_read", &e);
  }
  lua_createtable(L, p->map.n, 0);
  for (int i = 0; i < p->map.n; i++) {
    lua_pushinteger(L, v[i]);
    lua_rawseti(L, -2, i + 1);
  }
  lua_pushinteger(L, cnt);
  lua_pushnumber(L, f.t);
  return 3;
}

const prs_lua_fn prs_lcan_pdo_bus_fns[] = {
    {"pdo_map", l_pdo_map, "bus:pdo_map(node, \"rpdo\"|\"tpdo\", num, {{index, sub, type}, ...} [, {trans = 1, event_ms = 0}])",
     "Remaps a PDO by the CiA 301 sequence (invalidate, count 0, entries, count, validate). Do it in pre-operational."},
    {"pdo_write", l_pdo_write, "bus:pdo_write(node, num, {values})", "Packs and sends RPDO num (applied by the drive at the next SYNC)."},
    {"pdo_read", l_pdo_read, "bus:pdo_read(node, num) -> {values}, count, t", "The newest TPDO num from the node (nil, 0 before the first)."},
    {NULL, NULL, NULL, NULL}};
