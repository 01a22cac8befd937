/* lcan_sdo.c — typed SDO reads and writes of prs.can (bus:sdo_read,
 * bus:sdo_write, bus:sdo_timing, prs.can.abort_text). The bytes are
 * typed by the SDO value codec of src/can (prs_sdo_value.h); this file only
 * moves values between Lua and it. */
#include "lcan.h"

#include <string.h>

static int checkindex(lua_State *L, int i) {
  lua_Integer v = luaL_checkinteger(L, i);
  if (v < 0 || v > 0xFFFF) prs_lua_errorf(L, "object index 0x%X outside 0x0000..0xFFFF (argument #%d)", (unsigned)v, i - 1);
  return (int)v;
}
static int checksub(lua_State *L, int i) {
  lua_Integer v = luaL_checkinteger(L, i);
  if (v < 0 || v > 0xFF) prs_lua_errorf(L, "sub-index %d outside 0..255 (argument #%d)", (int)v, i - 1);
  return (int)v;
}

/* bus, node (1..127: node 0 is the NMT broadcast), index and sub of an
 * SDO call, the arguments sdo_read and sdo_write share */
typedef struct {
  prs_lcan_bus *b;
  uint8_t node;
  int index, sub;
} sdo_obj;

static sdo_obj check_obj(lua_State *L) {
  sdo_obj o;
  o.b = prs_lcan_checkbus(L, 1, 1);
  o.node = prs_lcan_checknode(L, 2, 0);
  o.index = checkindex(L, 3);
  o.sub = checksub(L, 4);
  return o;
}

/* a codec error in the object's context: "fn: node 1: 0x6060:00: ..." */
static int obj_raise(lua_State *L, const char *fn, const sdo_obj *o, prs_error *e) {
  prs_error_wrap(e, "node %d: 0x%04X:%02X: ", o->node, o->index, o->sub);
  return prs_lua_raise(L, fn, e);
}

static int l_sdo_read(lua_State *L) {
  sdo_obj o = check_obj(L);
  const prs_sdo_type *ty = lua_isnoneornil(L, 5) ? NULL : prs_lcan_checktype(L, 5, "bus:sdo_read");
  uint8_t buf[256];
  size_t n = 0;
  prs_error e;
  if (o.node == 0) return prs_lua_errorf(L, "bus:sdo_read: node 0 is the NMT broadcast, SDO needs a node 1..127");
  if (prs_co_sdo_read(o.b->m, o.node, (uint16_t)o.index, (uint8_t)o.sub, buf, sizeof buf, &n, &e)) return prs_lcan_raise(L, 1, "bus:sdo_read", &e);
  prs_lcan_dispatch(L, 1);
  if (!ty) {
    if (n == 1 || n == 2 || n == 4) lua_pushinteger(L, (lua_Integer)prs_sdo_le(buf, n));
    else lua_pushlstring(L, (const char *)buf, n);
    return 1;
  }
  if (ty->kind == PRS_SDO_STR || ty->kind == PRS_SDO_BYTES) {
    lua_pushlstring(L, (const char *)buf, prs_sdo_decode_len(ty, buf, n));
    return 1;
  }
  if (ty->kind == PRS_SDO_FLOAT) {
    double v;
    if (prs_sdo_decode_f32(buf, n, &v, &e)) goto bad;
    lua_pushnumber(L, v);
  } else {
    int64_t v;
    if (prs_sdo_decode_int(ty, buf, n, &v, &e)) goto bad;
    lua_pushinteger(L, (lua_Integer)v);
  }
  return 1;
bad:
  return obj_raise(L, "bus:sdo_read", &o, &e);
}

static int l_sdo_write(lua_State *L) {
  sdo_obj o = check_obj(L);
  luaL_checkany(L, 5);
  if (lua_isnoneornil(L, 6))
    return prs_lua_errorf(L, "bus:sdo_write: node %d: 0x%04X:%02X: the type is required (" PRS_SDO_TYPE_NAMES ")", o.node, o.index, o.sub);
  const prs_sdo_type *ty = prs_lcan_checktype(L, 6, "bus:sdo_write");
  if (o.node == 0) return prs_lua_errorf(L, "bus:sdo_write: node 0 is the NMT broadcast, SDO needs a node 1..127");
  uint8_t buf[256];
  size_t n;
  prs_error e;
  if (ty->kind == PRS_SDO_STR || ty->kind == PRS_SDO_BYTES) {
    const char *s = luaL_checklstring(L, 5, &n);
    if (n > sizeof buf) return prs_lua_errorf(L, "bus:sdo_write: node %d: 0x%04X:%02X: %d bytes (at most %d)", o.node, o.index, o.sub, (int)n, (int)sizeof buf);
    memcpy(buf, s, n);
  } else if (ty->kind == PRS_SDO_FLOAT) {
    if (prs_sdo_encode_f32(luaL_checknumber(L, 5), buf, &n, &e)) goto bad;
  } else {
    int isnum;
    lua_Integer v = lua_tointegerx(L, 5, &isnum);
    if (!isnum)
      return prs_lua_errorf(L, "bus:sdo_write: node %d: 0x%04X:%02X: value must be an integer for type %s, got %s", o.node, o.index, o.sub, ty->name,
                            lua_type(L, 5) == LUA_TNUMBER ? "a non-integral number" : luaL_typename(L, 5));
    if (prs_sdo_encode_int(ty, (int64_t)v, buf, &n, &e)) goto bad;
  }
  if (prs_co_sdo_write(o.b->m, o.node, (uint16_t)o.index, (uint8_t)o.sub, buf, n, &e)) return prs_lcan_raise(L, 1, "bus:sdo_write", &e);
  prs_lcan_dispatch(L, 1);
  return 0;
bad:
  return obj_raise(L, "bus:sdo_write", &o, &e);
}

static int l_sdo_timing(lua_State *L) {
  prs_lcan_bus *b = prs_lcan_checkbus(L, 1, 1);
  double t = luaL_checknumber(L, 2);
  lua_Integer r = luaL_optinteger(L, 3, 2);
  if (!(t > 0 && t <= 60) || r < 0 || r > 10) return prs_lua_errorf(L, "bus:sdo_timing: timeout %f s in (0, 60], retries %d in 0..10", t, (int)r);
  prs_co_set_sdo_timing(b->m, t, (int)r);
  return 0;
}

static int l_abort_text(lua_State *L) {
  lua_pushstring(L, prs_sdo_abort_text((uint32_t)luaL_checkinteger(L, 1)));
  return 1;
}

const prs_lua_fn prs_lcan_sdo_bus_fns[] = {
    {"sdo_read", l_sdo_read, "bus:sdo_read(node, index, sub [, type]) -> value",
     "Reads an object by SDO (expedited or segmented). type: u8 i8 u16 i16 u32 i32 u64 i64 f32 str bytes; without it 1/2/4-byte "
     "values are unsigned integers and others strings. Errors name node, object and cause (abort code and text, timeout). "
     "bus:sdo_read(1, 0x6041, 0) -> 0x0637"},
    {"sdo_write", l_sdo_write, "bus:sdo_write(node, index, sub, value, type)",
     "Writes an object by SDO; the type (u8 ... str bytes) is required and the value is range-checked against it. "
     "bus:sdo_write(1, 0x6060, 0, 9, \"i8\")"},
    {"sdo_timing", l_sdo_timing, "bus:sdo_timing(timeout [, retries])", "SDO timeout per request (default 0.1 s) and retries (default 2)."},
    {NULL, NULL, NULL, NULL}};

const prs_lua_fn prs_lcan_sdo_can_fns[] = {
    {"abort_text", l_abort_text, "prs.can.abort_text(code) -> text", "CiA 301 text of an SDO abort code."},
    {NULL, NULL, NULL, NULL}};
