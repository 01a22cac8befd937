/* lcan.c — prs.can: CANopen buses and CiA 402 drives from Lua.
 *
 * A bus userdata owns a transport and a CANopen master; a drive userdata
 * keeps its bus alive through a user value. Every blocking call goes
 * through the master's timeouts, so a node that stops answering is a Lua
 * error naming the node, the object and the cause, never a hang. Master
 * events (boot-up, heartbeat lost/back, EMCY, bus errors) are queued by the
 * C callback and handed to the Lua callbacks after the C call returns, so a
 * Lua error in a callback cannot leave the master half-updated. */
#include "prs_canopen.h"
#include "prs_cia402.h"
#include "prs_interrupt.h"
#include "prs_lua.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <stdarg.h>


#define BUS_MT "prs.can.bus"
#define DRIVE_MT "prs.can.drive"
#define NEV 64

typedef struct {
  prs_pdo_map map;
  int valid;
  int slot; /* TPDO receive slot */
} lpdo;

typedef struct {
  prs_can_transport *t;
  prs_co_master *m;
  FILE *trace;
  prs_co_event ev[NEV];
  int nev, lost_ev;
  lpdo rpdo[128][4], tpdo[128][4];
  uint8_t scanbuf[128][8]; /* bus:scan's parallel uploads write here */
  unsigned long intr_seen; /* Ctrl-C count when the current call began */
} lbus;

typedef struct {
  prs_402_drive d;
  prs_402_units u;
} ldrive;

static lbus *checkbus(lua_State *L, int i) {
  lbus *b = luaL_checkudata(L, i, BUS_MT);
  if (!b->m) prs_lua_errorf(L, "CAN bus is closed");
  b->intr_seen = prs_interrupt_count(); /* a Ctrl-C from now on cancels this call's waits */
  return b;
}

/* Ctrl-C in the shell ends a blocking wait in C (homing, a state change,
 * bus:sleep) instead of letting it run to its timeout */
static int cancel_check(void *ctx) {
  lbus *b = ctx;
  return prs_interrupt_count() != b->intr_seen;
}

static uint8_t checknode(lua_State *L, int i, int allow0) {
  lua_Integer n = luaL_checkinteger(L, i);
  if (n < (allow0 ? 0 : 1) || n > 127)
    prs_lua_errorf(L, "node %d: CANopen node ids are %s..127 (argument #%d)", (int)n, allow0 ? "0" : "1", i - 1);
  return (uint8_t)n;
}

static void on_event(void *ctx, const prs_co_event *ev) {
  lbus *b = ctx;
  if (b->nev < NEV) b->ev[b->nev++] = *ev;
  else b->lost_ev++;
}

static const char *ev_name(int t) {
  switch (t) {
  case PRS_CO_EV_BOOTUP: return "bootup";
  case PRS_CO_EV_HB_LOST: return "heartbeat_lost";
  case PRS_CO_EV_HB_BACK: return "heartbeat_back";
  case PRS_CO_EV_NMT_STATE: return "nmt_state";
  case PRS_CO_EV_EMCY: return "emcy";
  case PRS_CO_EV_BUS_ERROR: return "bus_error";
  default: return "?";
  }
}

static void push_emcy(lua_State *L, uint8_t node, const prs_emcy *em) {
  char reg[96];
  lua_createtable(L, 0, 6);
  lua_pushinteger(L, node);
  lua_setfield(L, -2, "node");
  lua_pushinteger(L, em->code);
  lua_setfield(L, -2, "code");
  lua_pushstring(L, prs_emcy_text(em->code));
  lua_setfield(L, -2, "text");
  lua_pushinteger(L, em->reg);
  lua_setfield(L, -2, "register");
  prs_emcy_register_text(em->reg, reg, sizeof reg);
  lua_pushstring(L, reg);
  lua_setfield(L, -2, "register_text");
  lua_pushlstring(L, (const char *)em->msef, 5);
  lua_setfield(L, -2, "msef");
  lua_pushnumber(L, em->t);
  lua_setfield(L, -2, "t");
}

static void push_event(lua_State *L, const prs_co_event *ev) {
  if (ev->type == PRS_CO_EV_EMCY) push_emcy(L, ev->node, &ev->emcy);
  else {
    lua_createtable(L, 0, 5);
    lua_pushinteger(L, ev->node);
    lua_setfield(L, -2, "node");
    lua_pushnumber(L, ev->t);
    lua_setfield(L, -2, "t");
    if (ev->type == PRS_CO_EV_BUS_ERROR) {
      prs_can_frame f = {0};
      f.id = PRS_CAN_ERR | ev->err_class;
      char txt[200];
      prs_can_errframe_text(&f, txt, sizeof txt);
      lua_pushstring(L, txt);
      lua_setfield(L, -2, "text");
    } else {
      lua_pushstring(L, prs_nmt_state_name(ev->nmt));
      lua_setfield(L, -2, "nmt");
    }
  }
  lua_pushstring(L, ev_name(ev->type));
  lua_setfield(L, -2, "event");
}

/* user value 1 of the bus: {on = fn, hb = {[node] = fn}} */
static void dispatch_events(lua_State *L, int bi) {
  lbus *b = lua_touserdata(L, bi);
  while (b->nev) {
    prs_co_event ev = b->ev[0];
    memmove(b->ev, b->ev + 1, (size_t)(b->nev - 1) * sizeof b->ev[0]);
    b->nev--;
    lua_getiuservalue(L, bi, 1);
    int cb = lua_gettop(L);
    int called = 0;
    if (ev.type == PRS_CO_EV_HB_LOST || ev.type == PRS_CO_EV_HB_BACK || ev.type == PRS_CO_EV_BOOTUP) {
      if (lua_getfield(L, cb, "hb") == LUA_TTABLE) {
        if (lua_rawgeti(L, -1, ev.node) == LUA_TFUNCTION) {
          push_event(L, &ev);
          lua_call(L, 1, 0);
          called = 1;
        } else
          lua_pop(L, 1);
      }
      lua_pop(L, 1);
    }
    (void)called;
    if (lua_getfield(L, cb, "on") == LUA_TFUNCTION) {
      push_event(L, &ev);
      lua_call(L, 1, 0);
    } else
      lua_pop(L, 1);
    lua_pop(L, 1);
  }
}

static int raise_can(lua_State *L, int bi, const char *fn, const prs_can_err *e) {
  dispatch_events(L, bi);
  return prs_lua_errorf(L, "%s: %s", fn, e->msg);
}

/* prs.can.open(spec) */
static int l_open(lua_State *L) {
  const char *spec = luaL_checkstring(L, 1);
  lbus *b = lua_newuserdatauv(L, sizeof *b, 1);
  memset(b, 0, sizeof *b);
  luaL_setmetatable(L, BUS_MT);
  lua_newtable(L);
  lua_setiuservalue(L, -2, 1);
  prs_can_err e;
  b->t = prs_can_open(spec, &e);
  if (!b->t) return prs_lua_errorf(L, "prs.can.open: %s", e.msg);
  b->m = prs_co_new(b->t, &e);
  if (!b->m) {
    prs_can_close(b->t);
    b->t = NULL;
    return prs_lua_errorf(L, "prs.can.open: %s", e.msg);
  }
  prs_co_set_event_fn(b->m, on_event, b);
  prs_co_set_cancel(b->m, cancel_check, b);
  return 1;
}

static int l_close(lua_State *L) {
  lbus *b = luaL_checkudata(L, 1, BUS_MT);
  if (b->m) prs_co_free(b->m);
  if (b->t) prs_can_close(b->t);
  if (b->trace) fclose(b->trace);
  b->m = NULL;
  b->t = NULL;
  b->trace = NULL;
  return 0;
}

static int l_tostring(lua_State *L) {
  lbus *b = luaL_checkudata(L, 1, BUS_MT);
  if (!b->t) lua_pushstring(L, "prs.can.bus (closed)");
  else lua_pushfstring(L, "prs.can.bus %s", b->t->name);
  return 1;
}

/* ---- SDO --------------------------------------------------------------- */
typedef struct {
  const char *name;
  int size, is_signed, is_float, is_str;
} sdotype;
static const sdotype types[] = {{"u8", 1, 0, 0, 0},  {"i8", 1, 1, 0, 0},  {"u16", 2, 0, 0, 0},  {"i16", 2, 1, 0, 0},
                                {"u32", 4, 0, 0, 0}, {"i32", 4, 1, 0, 0}, {"u64", 8, 0, 0, 0},  {"i64", 8, 1, 0, 0},
                                {"f32", 4, 1, 1, 0}, {"str", 0, 0, 0, 1}, {"bytes", 0, 0, 0, 2}, {NULL, 0, 0, 0, 0}};

static const sdotype *checktype(lua_State *L, int i, const char *fn) {
  const char *t = luaL_checkstring(L, i);
  for (const sdotype *x = types; x->name; x++)
    if (!strcmp(x->name, t)) return x;
  prs_lua_errorf(L, "%s: unknown type '%s' (u8 i8 u16 i16 u32 i32 u64 i64 f32 str bytes)", fn, t);
  return NULL;
}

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

static int l_sdo_read(lua_State *L) {
  lbus *b = checkbus(L, 1);
  uint8_t node = checknode(L, 2, 0);
  int index = checkindex(L, 3), sub = checksub(L, 4);
  const sdotype *ty = lua_isnoneornil(L, 5) ? NULL : checktype(L, 5, "bus:sdo_read");
  uint8_t buf[256];
  size_t n = 0;
  prs_can_err e;
  if (node == 0) return prs_lua_errorf(L, "bus:sdo_read: node 0 is the NMT broadcast, SDO needs a node 1..127");
  if (prs_co_sdo_read(b->m, node, (uint16_t)index, (uint8_t)sub, buf, sizeof buf, &n, &e)) return raise_can(L, 1, "bus:sdo_read", &e);
  dispatch_events(L, 1);
  if (!ty) {
    if (n == 1 || n == 2 || n == 4) {
      uint32_t v = 0;
      for (size_t i = n; i-- > 0;) v = v << 8 | buf[i];
      lua_pushinteger(L, v);
    } else
      lua_pushlstring(L, (const char *)buf, n);
    return 1;
  }
  if (ty->is_str) {
    size_t k = n;
    if (ty->is_str == 1)
      while (k && buf[k - 1] == 0) k--;
    lua_pushlstring(L, (const char *)buf, k);
    return 1;
  }
  if ((int)n != ty->size)
    return prs_lua_errorf(L, "bus:sdo_read: node %d: 0x%04X:%02X: %d bytes received, type %s has %d", node, index, sub, (int)n, ty->name, ty->size);
  uint64_t u = 0;
  for (size_t i = n; i-- > 0;) u = u << 8 | buf[i];
  if (ty->is_float) {
    uint32_t w = (uint32_t)u;
    float f;
    memcpy(&f, &w, 4);
    lua_pushnumber(L, f);
  } else if (ty->is_signed && ty->size < 8 && (u >> (8 * ty->size - 1)) & 1)
    lua_pushinteger(L, (lua_Integer)(u | (~(uint64_t)0 << (8 * ty->size))));
  else
    lua_pushinteger(L, (lua_Integer)u);
  return 1;
}

static int l_sdo_write(lua_State *L) {
  lbus *b = checkbus(L, 1);
  uint8_t node = checknode(L, 2, 0);
  int index = checkindex(L, 3), sub = checksub(L, 4);
  luaL_checkany(L, 5);
  if (lua_isnoneornil(L, 6)) return prs_lua_errorf(L, "bus:sdo_write: node %d: 0x%04X:%02X: the type is required (u8 i8 u16 i16 u32 i32 u64 i64 f32 str bytes)", node, index, sub);
  const sdotype *ty = checktype(L, 6, "bus:sdo_write");
  if (node == 0) return prs_lua_errorf(L, "bus:sdo_write: node 0 is the NMT broadcast, SDO needs a node 1..127");
  uint8_t buf[256];
  size_t n;
  if (ty->is_str) {
    const char *s = luaL_checklstring(L, 5, &n);
    if (n > sizeof buf) return prs_lua_errorf(L, "bus:sdo_write: node %d: 0x%04X:%02X: %d bytes (at most %d)", node, index, sub, (int)n, (int)sizeof buf);
    memcpy(buf, s, n);
  } else if (ty->is_float) {
    double d = luaL_checknumber(L, 5);
    if (!isfinite(d)) return prs_lua_errorf(L, "bus:sdo_write: node %d: 0x%04X:%02X: value %f is not finite", node, index, sub, d);
    float f = (float)d;
    memcpy(buf, &f, 4);
    n = 4;
  } else {
    int isnum;
    lua_Integer v = lua_tointegerx(L, 5, &isnum);
    if (!isnum)
      return prs_lua_errorf(L, "bus:sdo_write: node %d: 0x%04X:%02X: value must be an integer for type %s, got %s", node, index, sub, ty->name,
                        lua_type(L, 5) == LUA_TNUMBER ? "a non-integral number" : luaL_typename(L, 5));
    int bits = ty->size * 8;
    int ok = bits == 64 || (ty->is_signed ? v >= -((lua_Integer)1 << (bits - 1)) && v < ((lua_Integer)1 << (bits - 1))
                                          : v >= 0 && v < ((lua_Integer)1 << bits));
    if (!ok) return prs_lua_errorf(L, "bus:sdo_write: node %d: 0x%04X:%02X: value %lld does not fit type %s", node, index, sub, (long long)v, ty->name);
    for (int i = 0; i < ty->size; i++) buf[i] = (uint8_t)((uint64_t)v >> (8 * i));
    n = (size_t)ty->size;
  }
  prs_can_err e;
  if (prs_co_sdo_write(b->m, node, (uint16_t)index, (uint8_t)sub, buf, n, &e)) return raise_can(L, 1, "bus:sdo_write", &e);
  dispatch_events(L, 1);
  return 0;
}

static int l_nmt(lua_State *L) {
  lbus *b = checkbus(L, 1);
  uint8_t node = checknode(L, 2, 1);
  const char *c = luaL_checkstring(L, 3);
  int cmd = prs_nmt_command_parse(c);
  if (cmd < 0) return prs_lua_errorf(L, "bus:nmt: unknown command '%s' (start, stop, preop, reset, reset_comm)", c);
  prs_can_err e;
  if (prs_co_nmt(b->m, node, (uint8_t)cmd, &e)) return raise_can(L, 1, "bus:nmt", &e);
  /* let the nodes act on it (and reset nodes boot) before the next request */
  if (prs_co_sleep(b->m, cmd == PRS_NMT_RESET || cmd == PRS_NMT_RESET_COMM ? 0.05 : 0.002, &e)) return raise_can(L, 1, "bus:nmt", &e);
  dispatch_events(L, 1);
  return 0;
}

/* bus:scan([{nodes = {...}, timeout = s}]) */
static int l_scan(lua_State *L) {
  lbus *b = checkbus(L, 1);
  uint8_t want[128] = {0};
  double timeout = 0.05;
  int any = 0;
  if (!lua_isnoneornil(L, 2)) {
    luaL_checktype(L, 2, LUA_TTABLE);
    if (lua_getfield(L, 2, "timeout") != LUA_TNIL) {
      timeout = luaL_checknumber(L, -1);
      if (!(timeout > 0 && timeout < 60)) return prs_lua_errorf(L, "bus:scan: timeout %f s must be in (0, 60)", timeout);
    }
    lua_pop(L, 1);
    if (lua_getfield(L, 2, "nodes") == LUA_TTABLE) {
      for (lua_Integer i = 1; lua_rawgeti(L, -1, i) != LUA_TNIL; i++) {
        lua_Integer n = lua_tointeger(L, -1);
        if (n < 1 || n > 127) return prs_lua_errorf(L, "bus:scan: nodes[%d] = %d is not a node id 1..127", (int)i, (int)n);
        want[n] = 1;
        any = 1;
        lua_pop(L, 1);
      }
      lua_pop(L, 1);
    }
    lua_pop(L, 1);
  }
  if (!any)
    for (int n = 1; n <= 127; n++) want[n] = 1;
  uint8_t (*buf)[8] = b->scanbuf;
  prs_can_err e;
  double old_timeout;
  int old_retries;
  prs_co_get_sdo_timing(b->m, &old_timeout, &old_retries);
  prs_co_set_sdo_timing(b->m, timeout, 0);
  uint8_t busy[128] = {0};
  for (int n = 1; n <= 127; n++)
    if (want[n] && !prs_co_sdo_upload_start(b->m, (uint8_t)n, 0x1000, 0, buf[n], 8, &e)) busy[n] = 1;
  uint32_t type[128];
  uint8_t found[128] = {0};
  double end = prs_can_now(b->t) + timeout * 2;
  for (;;) {
    if (prs_co_process(b->m, &e) < 0) {
      prs_co_set_sdo_timing(b->m, old_timeout, old_retries);
      return raise_can(L, 1, "bus:scan", &e);
    }
    int left = 0;
    for (int n = 1; n <= 127; n++) {
      if (!busy[n]) continue;
      size_t len = 0;
      prs_sdo_state s = prs_co_sdo_poll(b->m, (uint8_t)n, &len, &e);
      if (s == PRS_SDO_BUSY) { left++; continue; }
      busy[n] = 0;
      if (s == PRS_SDO_DONE && len == 4) {
        found[n] = 1;
        type[n] = (uint32_t)buf[n][0] | (uint32_t)buf[n][1] << 8 | (uint32_t)buf[n][2] << 16 | (uint32_t)buf[n][3] << 24;
      } else if (s == PRS_SDO_FAILED && e.code == PRS_CAN_EABORT) {
        found[n] = 1; /* it answered, without a device type */
        type[n] = 0;
      }
    }
    if (!left || prs_can_now(b->t) > end) break;
    prs_can_wait(b->t, end);
  }
  prs_co_set_sdo_timing(b->m, old_timeout, old_retries);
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
  dispatch_events(L, 1);
  return 1;
}

static int l_emcy(lua_State *L) {
  lbus *b = checkbus(L, 1);
  uint8_t node = checknode(L, 2, 0);
  int clear = lua_toboolean(L, 3); /* before the result table takes index 3 */
  prs_can_err e;
  if (prs_co_process(b->m, &e) < 0) return raise_can(L, 1, "bus:emcy", &e);
  dispatch_events(L, 1);
  int n = prs_co_emcy_count(b->m, node);
  lua_createtable(L, n, 0);
  for (int k = 0; k < n; k++) {
    push_emcy(L, node, prs_co_emcy_get(b->m, node, k));
    lua_rawseti(L, -2, k + 1);
  }
  if (clear) prs_co_emcy_clear(b->m, node);
  return 1;
}

static int l_error_field(lua_State *L) {
  lbus *b = checkbus(L, 1);
  uint8_t node = checknode(L, 2, 0);
  uint32_t codes[254];
  int n;
  prs_can_err e;
  if (prs_co_read_error_field(b->m, node, codes, 254, &n, &e)) return raise_can(L, 1, "bus:error_field", &e);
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

static int l_sync(lua_State *L) {
  lbus *b = checkbus(L, 1);
  prs_can_err e;
  if (prs_co_sync(b->m, &e) || prs_co_process(b->m, &e) < 0) return raise_can(L, 1, "bus:sync", &e);
  dispatch_events(L, 1);
  return 0;
}

static int l_sleep(lua_State *L) {
  lbus *b = checkbus(L, 1);
  double dt = luaL_checknumber(L, 2);
  if (!(dt >= 0) || dt > 3600) return prs_lua_errorf(L, "bus:sleep: %f s is not a duration in [0, 3600]", dt);
  prs_can_err e;
  if (prs_co_sleep(b->m, dt, &e)) return raise_can(L, 1, "bus:sleep", &e);
  dispatch_events(L, 1);
  return 0;
}

static int l_time(lua_State *L) {
  lbus *b = checkbus(L, 1);
  lua_pushnumber(L, prs_can_now(b->t));
  return 1;
}

static int l_process(lua_State *L) {
  lbus *b = checkbus(L, 1);
  prs_can_err e;
  int n = prs_co_process(b->m, &e);
  if (n < 0) return raise_can(L, 1, "bus:process", &e);
  dispatch_events(L, 1);
  lua_pushinteger(L, n);
  return 1;
}

static int l_heartbeat(lua_State *L) {
  lbus *b = checkbus(L, 1);
  uint8_t node = checknode(L, 2, 0);
  double t = luaL_checknumber(L, 3);
  if (!lua_isnoneornil(L, 4)) luaL_checktype(L, 4, LUA_TFUNCTION);
  prs_can_err e;
  if (prs_co_heartbeat_watch(b->m, node, t, &e)) return prs_lua_errorf(L, "bus:heartbeat: %s", e.msg);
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
  lbus *b = checkbus(L, 1);
  uint8_t id = checknode(L, 2, 0);
  double p = luaL_checknumber(L, 3);
  prs_can_err e;
  if (prs_co_heartbeat_produce(b->m, id, p, &e)) return prs_lua_errorf(L, "bus:heartbeat_produce: %s", e.msg);
  return 0;
}

static int l_alive(lua_State *L) {
  lbus *b = checkbus(L, 1);
  uint8_t node = checknode(L, 2, 0);
  prs_can_err e;
  if (prs_co_process(b->m, &e) < 0) return raise_can(L, 1, "bus:alive", &e);
  dispatch_events(L, 1);
  double last;
  int st = prs_co_node_state(b->m, node, &last);
  lua_pushboolean(L, prs_co_node_alive(b->m, node));
  lua_pushstring(L, prs_nmt_state_name(st));
  lua_pushnumber(L, last);
  return 3;
}

static int l_on(lua_State *L) {
  checkbus(L, 1);
  if (!lua_isnil(L, 2)) luaL_checktype(L, 2, LUA_TFUNCTION);
  lua_getiuservalue(L, 1, 1);
  lua_pushvalue(L, 2);
  lua_setfield(L, -2, "on");
  return 0;
}

/* ---- PDO --------------------------------------------------------------- */
static int checkpdo(lua_State *L, int i) {
  lua_Integer n = luaL_checkinteger(L, i);
  if (n < 1 || n > 4) prs_lua_errorf(L, "PDO number %d (1..4)", (int)n);
  return (int)n;
}

/* bus:pdo_map(node, "rpdo"|"tpdo", num, {{index, sub, type}, ...}, {trans = 1, event_ms = 0}) */
static int l_pdo_map(lua_State *L) {
  lbus *b = checkbus(L, 1);
  uint8_t node = checknode(L, 2, 0);
  const char *dir = luaL_checkstring(L, 3);
  int tx = !strcmp(dir, "tpdo") ? 1 : !strcmp(dir, "rpdo") ? 0 : -1;
  if (tx < 0) return prs_lua_errorf(L, "bus:pdo_map: direction '%s' must be \"rpdo\" (to the drive) or \"tpdo\" (from it)", dir);
  int num = checkpdo(L, 4);
  luaL_checktype(L, 5, LUA_TTABLE);
  prs_pdo_map map;
  memset(&map, 0, sizeof map);
  map.cob = (tx ? PRS_CO_TPDO(num) : PRS_CO_RPDO(num)) + node;
  map.trans = 1;
  if (!lua_isnoneornil(L, 6)) {
    luaL_checktype(L, 6, LUA_TTABLE);
    if (lua_getfield(L, 6, "trans") != LUA_TNIL) {
      lua_Integer t = luaL_checkinteger(L, -1);
      if (t < 0 || t > 255 || (t > 240 && t < 254)) return prs_lua_errorf(L, "bus:pdo_map: transmission type %d (0..240, 254, 255)", (int)t);
      map.trans = (uint8_t)t;
    }
    if (lua_getfield(L, 6, "event_ms") != LUA_TNIL) map.event_ms = (uint16_t)luaL_checkinteger(L, -1);
    if (lua_getfield(L, 6, "cob") != LUA_TNIL) map.cob = (uint32_t)luaL_checkinteger(L, -1);
    lua_pop(L, 3);
  }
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
    const sdotype *ty = checktype(L, -1, "bus:pdo_map");
    if (!ty->size || ty->is_float) return prs_lua_errorf(L, "bus:pdo_map: entry %d: type %s cannot be mapped here", i + 1, ty->name);
    map.e[i].index = (uint16_t)ix;
    map.e[i].sub = (uint8_t)sb;
    map.e[i].bits = (uint8_t)(ty->size * 8);
    map.e[i].is_signed = (uint8_t)ty->is_signed;
    lua_pop(L, 4);
  }
  map.n = n;
  prs_can_err e;
  if (prs_co_pdo_configure(b->m, node, tx, num, &map, &e)) return raise_can(L, 1, "bus:pdo_map", &e);
  lpdo *p = tx ? &b->tpdo[node][num - 1] : &b->rpdo[node][num - 1];
  p->map = map;
  p->valid = n > 0;
  if (tx && n) {
    p->slot = prs_co_tpdo_watch(b->m, map.cob, &e);
    if (p->slot < 0) return prs_lua_errorf(L, "bus:pdo_map: %s", e.msg);
  }
  dispatch_events(L, 1);
  return 0;
}

/* bus:pdo_write(node, num, {v1, v2, ...}) — sends RPDO num now */
static int l_pdo_write(lua_State *L) {
  lbus *b = checkbus(L, 1);
  uint8_t node = checknode(L, 2, 0);
  int num = checkpdo(L, 3);
  luaL_checktype(L, 4, LUA_TTABLE);
  lpdo *p = &b->rpdo[node][num - 1];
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
  prs_can_err e;
  if (prs_pdo_pack(&p->map, v, &f, &e) || prs_co_send(b->m, &f, &e))
    return prs_lua_errorf(L, "bus:pdo_write: node %d RPDO%d: %s", node, num, e.msg);
  return 0;
}

/* bus:pdo_read(node, num) -> {values}, count, t */
static int l_pdo_read(lua_State *L) {
  lbus *b = checkbus(L, 1);
  uint8_t node = checknode(L, 2, 0);
  int num = checkpdo(L, 3);
  lpdo *p = &b->tpdo[node][num - 1];
  if (!p->valid) return prs_lua_errorf(L, "bus:pdo_read: node %d TPDO%d is not mapped (bus:pdo_map first)", node, num);
  prs_can_err e;
  if (prs_co_process(b->m, &e) < 0) return raise_can(L, 1, "bus:pdo_read", &e);
  dispatch_events(L, 1);
  prs_can_frame f;
  uint32_t cnt = prs_co_tpdo_get(b->m, p->slot, &f);
  if (!cnt) {
    lua_pushnil(L);
    lua_pushinteger(L, 0);
    return 2;
  }
  int64_t v[PRS_PDO_MAX_ENTRIES];
  if (prs_pdo_unpack(&p->map, &f, v, &e)) return prs_lua_errorf(L, "bus:pdo_read: node %d TPDO%d: %s", node, num, e.msg);
  lua_createtable(L, p->map.n, 0);
  for (int i = 0; i < p->map.n; i++) {
    lua_pushinteger(L, v[i]);
    lua_rawseti(L, -2, i + 1);
  }
  lua_pushinteger(L, cnt);
  lua_pushnumber(L, f.t);
  return 3;
}

static int l_stats(lua_State *L) {
  lbus *b = checkbus(L, 1);
  const prs_can_stats *s = &b->t->stats;
  lua_createtable(L, 0, 7);
  lua_pushinteger(L, (lua_Integer)s->tx); lua_setfield(L, -2, "tx");
  lua_pushinteger(L, (lua_Integer)s->rx); lua_setfield(L, -2, "rx");
  lua_pushinteger(L, (lua_Integer)s->tx_dropped); lua_setfield(L, -2, "tx_dropped");
  lua_pushinteger(L, (lua_Integer)s->rx_dropped); lua_setfield(L, -2, "rx_dropped");
  lua_pushinteger(L, (lua_Integer)s->err_frames); lua_setfield(L, -2, "error_frames");
  lua_pushboolean(L, s->bus_off); lua_setfield(L, -2, "bus_off");
  lua_pushstring(L, b->t->name); lua_setfield(L, -2, "bus");
  return 1;
}

static int l_record(lua_State *L) {
  lbus *b = checkbus(L, 1);
  if (b->trace) {
    fclose(b->trace);
    b->trace = NULL;
    b->t->trace = NULL;
  }
  if (lua_isnoneornil(L, 2)) return 0;
  const char *path = luaL_checkstring(L, 2);
  b->trace = fopen(path, "w");
  if (!b->trace) return prs_lua_errorf(L, "bus:record: cannot write '%s': %s", path, strerror(errno));
  b->t->trace = b->trace;
  return 0;
}

static int l_sdo_timing(lua_State *L) {
  lbus *b = checkbus(L, 1);
  double t = luaL_checknumber(L, 2);
  lua_Integer r = luaL_optinteger(L, 3, 2);
  if (!(t > 0 && t <= 60) || r < 0 || r > 10) return prs_lua_errorf(L, "bus:sdo_timing: timeout %f s in (0, 60], retries %d in 0..10", t, (int)r);
  prs_co_set_sdo_timing(b->m, t, (int)r);
  return 0;
}

/* ---- drives ------------------------------------------------------------ */
static int l_drive(lua_State *L) {
  lbus *b = checkbus(L, 1);
  uint8_t node = checknode(L, 2, 0);
  ldrive *d = lua_newuserdatauv(L, sizeof *d, 1);
  prs_402_drive_init(&d->d, b->m, node);
  prs_402_units_default(&d->u);
  if (lua_istable(L, 3)) {
    static const char *const keys[] = {"timeout", "counts_per_rev", "rated_torque", "sign", "offset", "vel_per_unit", NULL};
    lua_pushnil(L);
    while (lua_next(L, 3)) {
      const char *k = lua_type(L, -2) == LUA_TSTRING ? lua_tostring(L, -2) : "?";
      int i = 0;
      while (keys[i] && strcmp(keys[i], k)) i++;
      if (!keys[i]) return prs_lua_errorf(L, "bus:drive: unknown option '%s' (timeout, counts_per_rev, rated_torque, sign, offset, vel_per_unit)", k);
      if (lua_type(L, -1) != LUA_TNUMBER) return prs_lua_errorf(L, "bus:drive: option %s must be a number", k);
      double v = lua_tonumber(L, -1);
      int ok = isfinite(v);
      switch (i) {
      case 0: ok = ok && v > 0 && v < 60; d->d.step_timeout = v; break;
      case 1: ok = ok && v >= 1; d->u.counts_per_rev = v; break;
      case 2: ok = ok && v > 0; d->u.rated_torque = v; break;
      case 3: ok = ok && (v == 1 || v == -1); d->u.sign = (int)v; break;
      case 4: d->u.offset = v; break;
      case 5: ok = ok && v >= 0; d->u.vel_per_unit = v; break;
      }
      if (!ok) return prs_lua_errorf(L, "bus:drive: option %s = %g is out of range", k, v);
      lua_pop(L, 1);
    }
  }
  lua_pushvalue(L, 1);
  lua_setiuservalue(L, -2, 1);
  luaL_setmetatable(L, DRIVE_MT);
  return 1;
}

static ldrive *checkdrive(lua_State *L) {
  ldrive *d = luaL_checkudata(L, 1, DRIVE_MT);
  lua_getiuservalue(L, 1, 1);
  checkbus(L, lua_gettop(L)); /* the bus must still be open */
  lua_pop(L, 1);
  return d;
}

static int drive_fail(lua_State *L, const char *fn, const prs_can_err *e) {
  lua_getiuservalue(L, 1, 1);
  dispatch_events(L, lua_gettop(L));
  return prs_lua_errorf(L, "drive:%s: %s", fn, e->msg);
}

static int d_state(lua_State *L) {
  ldrive *d = checkdrive(L);
  prs_402_state s;
  prs_can_err e;
  if (prs_402_read_state(&d->d, &s, &e)) return drive_fail(L, "state", &e);
  lua_pushstring(L, prs_402_state_name(s));
  lua_pushinteger(L, d->d.statusword);
  return 2;
}

static int d_to(lua_State *L) {
  ldrive *d = checkdrive(L);
  const char *n = luaL_checkstring(L, 2);
  prs_402_state s;
  if (prs_402_state_parse(n, &s))
    return prs_lua_errorf(L, "drive:to: node %d: unknown state '%s' (switch_on_disabled, ready_to_switch_on, switched_on, operation_enabled, quick_stop_active)",
                      d->d.node, n);
  prs_can_err e;
  if (prs_402_to(&d->d, s, &e)) return drive_fail(L, "to", &e);
  return 0;
}

static int d_mode(lua_State *L) {
  ldrive *d = checkdrive(L);
  prs_can_err e;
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
  ldrive *d = checkdrive(L);
  prs_can_err e;
  if (prs_402_fault_reset(&d->d, &e)) return drive_fail(L, "fault_reset", &e);
  return 0;
}

static int d_quick_stop(lua_State *L) {
  ldrive *d = checkdrive(L);
  prs_can_err e;
  if (prs_402_quick_stop(&d->d, &e)) return drive_fail(L, "quick_stop", &e);
  return 0;
}

static int d_home(lua_State *L) {
  ldrive *d = checkdrive(L);
  luaL_checktype(L, 2, LUA_TTABLE);
  prs_402_homing h;
  memset(&h, 0, sizeof h);
  h.method = 37;
  static const char *const keys[] = {"method", "speed_switch", "speed_zero", "acceleration", "offset", "current_threshold", "timeout", NULL};
  lua_pushnil(L);
  while (lua_next(L, 2)) {
    const char *k = lua_type(L, -2) == LUA_TSTRING ? lua_tostring(L, -2) : "?";
    int i = 0;
    while (keys[i] && strcmp(keys[i], k)) i++;
    if (!keys[i]) return prs_lua_errorf(L, "drive:home: unknown option '%s' (method, speed_switch, speed_zero, acceleration, offset, current_threshold, timeout)", k);
    if (lua_type(L, -1) != LUA_TNUMBER) return prs_lua_errorf(L, "drive:home: option %s must be a number", k);
    double v = lua_tonumber(L, -1);
    if (!isfinite(v)) return prs_lua_errorf(L, "drive:home: option %s is not finite", k);
    switch (i) {
    case 0: h.method = (int)v; break;
    case 1: h.speed_switch = (int32_t)v; break;
    case 2: h.speed_zero = (int32_t)v; break;
    case 3: h.acceleration = (uint32_t)v; break;
    case 4: h.offset = (int32_t)v; break;
    case 5: h.current_threshold_ma = (uint16_t)v; break;
    case 6: h.timeout = v; break;
    }
    lua_pop(L, 1);
  }
  prs_can_err e;
  if (prs_402_home(&d->d, &h, &e)) return drive_fail(L, "home", &e);
  return 0;
}

static int d_controlword(lua_State *L) {
  ldrive *d = checkdrive(L);
  lua_Integer cw = luaL_checkinteger(L, 2);
  if (cw < 0 || cw > 0xFFFF) return prs_lua_errorf(L, "drive:controlword: 0x%X is not a UINT16", (unsigned)cw);
  prs_can_err e;
  if (prs_402_write_cw(&d->d, (uint16_t)cw, &e)) return drive_fail(L, "controlword", &e);
  return 0;
}

/* SI readings through the drive's units: position rad, velocity rad/s, torque N m */
static int d_read_si(lua_State *L, uint16_t index, int size, int what, const char *fn) {
  ldrive *d = checkdrive(L);
  uint32_t v;
  prs_can_err e;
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
  ldrive *d = luaL_checkudata(L, 1, DRIVE_MT);
  const char *q = luaL_checkstring(L, 2);
  double x = luaL_checknumber(L, 3);
  prs_can_err e;
  int32_t c = 0;
  int16_t pm = 0;
  int r;
  if (!strcmp(q, "position")) r = prs_402_pos_from_si(&d->u, x, &c, &e);
  else if (!strcmp(q, "velocity")) r = prs_402_vel_from_si(&d->u, x, &c, &e);
  else if (!strcmp(q, "torque")) r = prs_402_torque_from_si(&d->u, x, &pm, &e), c = pm;
  else return prs_lua_errorf(L, "drive:to_drive: '%s' is not position, velocity or torque", q);
  if (r) return prs_lua_errorf(L, "drive:to_drive: node %d: %s", d->d.node, e.msg);
  lua_pushinteger(L, c);
  return 1;
}

static int d_node(lua_State *L) {
  ldrive *d = luaL_checkudata(L, 1, DRIVE_MT);
  lua_pushinteger(L, d->d.node);
  return 1;
}

/* ---- frames and candump ------------------------------------------------ */
static void push_frame(lua_State *L, const prs_can_frame *f) {
  lua_createtable(L, 0, 5);
  lua_pushinteger(L, f->id & PRS_CAN_EFF_MASK);
  lua_setfield(L, -2, "id");
  lua_pushlstring(L, (const char *)f->data, (f->id & PRS_CAN_RTR) ? 0 : f->len);
  lua_setfield(L, -2, "data");
  lua_pushboolean(L, (f->id & PRS_CAN_EFF) != 0);
  lua_setfield(L, -2, "extended");
  lua_pushboolean(L, (f->id & PRS_CAN_RTR) != 0);
  lua_setfield(L, -2, "rtr");
  lua_pushboolean(L, (f->id & PRS_CAN_ERR) != 0);
  lua_setfield(L, -2, "error");
  lua_pushnumber(L, f->t);
  lua_setfield(L, -2, "t");
  char txt[40];
  prs_can_format(f, txt, sizeof txt);
  lua_pushstring(L, txt);
  lua_setfield(L, -2, "text");
  char d[200];
  prs_co_describe(f, d, sizeof d);
  lua_pushstring(L, d);
  lua_setfield(L, -2, "canopen");
}

static int l_candump_read(lua_State *L) {
  const char *path = luaL_checkstring(L, 1);
  FILE *f = fopen(path, "r");
  if (!f) return prs_lua_errorf(L, "prs.can.candump_read: cannot open '%s': %s", path, strerror(errno));
  char line[512];
  int ln = 0, k = 0;
  lua_newtable(L);
  while (fgets(line, sizeof line, f)) {
    ln++;
    double t;
    char ifn[32];
    prs_can_frame fr;
    prs_can_err e;
    int r = prs_candump_parse(line, &t, ifn, sizeof ifn, &fr, &e);
    if (r < 0) {
      fclose(f);
      return prs_lua_errorf(L, "prs.can.candump_read: %s:%d: %s", path, ln, e.msg);
    }
    if (!r) continue;
    push_frame(L, &fr);
    lua_pushstring(L, ifn);
    lua_setfield(L, -2, "ifname");
    lua_rawseti(L, -2, ++k);
  }
  fclose(f);
  return 1;
}

/* prs.can.candump_write(path, frames [, ifname]): frames as returned by
 * candump_read (t, id, data, extended, rtr) or as text "123#DEAD" */
static int l_candump_write(lua_State *L) {
  const char *path = luaL_checkstring(L, 1);
  luaL_checktype(L, 2, LUA_TTABLE);
  const char *ifn = luaL_optstring(L, 3, "can0");
  FILE *f = fopen(path, "w");
  if (!f) return prs_lua_errorf(L, "prs.can.candump_write: cannot write '%s': %s", path, strerror(errno));
  lua_Integer n = luaL_len(L, 2);
  for (lua_Integer i = 1; i <= n; i++) {
    lua_rawgeti(L, 2, i);
    prs_can_frame fr;
    memset(&fr, 0, sizeof fr);
    double t = 0;
    const char *lifn = ifn;
    if (lua_type(L, -1) == LUA_TSTRING) {
      prs_can_err e;
      if (prs_can_parse(lua_tostring(L, -1), &fr, &e)) {
        fclose(f);
        return prs_lua_errorf(L, "prs.can.candump_write: frame %d: %s", (int)i, e.msg);
      }
    } else if (lua_istable(L, -1)) {
      lua_getfield(L, -1, "id");
      lua_getfield(L, -2, "data");
      lua_getfield(L, -3, "t");
      lua_getfield(L, -4, "extended");
      lua_getfield(L, -5, "rtr");
      lua_getfield(L, -6, "ifname");
      int ok;
      lua_Integer id = lua_tointegerx(L, -6, &ok);
      size_t len = 0;
      const char *d = lua_tolstring(L, -5, &len);
      int ext = lua_toboolean(L, -3);
      if (!ok || id < 0 || id > (ext ? 0x1FFFFFFF : 0x7FF) || (lua_type(L, -5) != LUA_TSTRING && !lua_isnil(L, -5)) || len > 8) {
        fclose(f);
        return prs_lua_errorf(L, "prs.can.candump_write: frame %d needs id (0..0x%X) and data (a string of at most 8 bytes)", (int)i, ext ? 0x1FFFFFFF : 0x7FF);
      }
      fr.id = (uint32_t)id | (ext ? PRS_CAN_EFF : 0) | (lua_toboolean(L, -2) ? PRS_CAN_RTR : 0);
      fr.len = (uint8_t)len;
      if (len) memcpy(fr.data, d, len);
      t = lua_tonumber(L, -4);
      if (lua_type(L, -1) == LUA_TSTRING) lifn = lua_tostring(L, -1);
      lua_pop(L, 6);
    } else {
      fclose(f);
      return prs_lua_errorf(L, "prs.can.candump_write: frame %d must be a table or frame text, got %s", (int)i, luaL_typename(L, -1));
    }
    if (prs_candump_write(f, t, lifn, &fr)) {
      fclose(f);
      return prs_lua_errorf(L, "prs.can.candump_write: writing '%s' failed", path);
    }
    lua_pop(L, 1);
  }
  if (fclose(f)) return prs_lua_errorf(L, "prs.can.candump_write: closing '%s': %s", path, strerror(errno));
  return 0;
}

static int l_parse_frame(lua_State *L) {
  const char *s = luaL_checkstring(L, 1);
  prs_can_frame f;
  prs_can_err e;
  if (prs_can_parse(s, &f, &e)) return prs_lua_errorf(L, "prs.can.frame: %s", e.msg);
  push_frame(L, &f);
  return 1;
}

static int l_abort_text(lua_State *L) {
  lua_pushstring(L, prs_sdo_abort_text((uint32_t)luaL_checkinteger(L, 1)));
  return 1;
}

static int l_emcy_text(lua_State *L) {
  lua_pushstring(L, prs_emcy_text((uint16_t)luaL_checkinteger(L, 1)));
  return 1;
}

static int l_state_of(lua_State *L) {
  lua_Integer sw = luaL_checkinteger(L, 1);
  if (sw < 0 || sw > 0xFFFF) return prs_lua_errorf(L, "prs.can.state: statusword 0x%X is not a UINT16", (unsigned)sw);
  lua_pushstring(L, prs_402_state_name(prs_402_decode((uint16_t)sw)));
  return 1;
}

static const prs_lua_fn bus_fns[] = {
    {"sdo_read", l_sdo_read, "bus:sdo_read(node, index, sub [, type]) -> value",
     "Reads an object by SDO (expedited or segmented). type: u8 i8 u16 i16 u32 i32 u64 i64 f32 str bytes; without it 1/2/4-byte "
     "values are unsigned integers and others strings. Errors name node, object and cause (abort code and text, timeout). "
     "bus:sdo_read(1, 0x6041, 0) -> 0x0637"},
    {"sdo_write", l_sdo_write, "bus:sdo_write(node, index, sub, value, type)",
     "Writes an object by SDO; the type (u8 ... str bytes) is required and the value is range-checked against it. "
     "bus:sdo_write(1, 0x6060, 0, 9, \"i8\")"},
    {"nmt", l_nmt, "bus:nmt(node, \"start\"|\"stop\"|\"preop\"|\"reset\"|\"reset_comm\")", "NMT command; node 0 = all nodes."},
    {"scan", l_scan, "bus:scan([{nodes = {...}, timeout = s}]) -> {{node=, device_type=, profile=, name=}, ...}",
     "Asks every node (or the listed ones) for 0x1000 in parallel, then reads 0x1008 of those that answered."},
    {"emcy", l_emcy, "bus:emcy(node [, clear]) -> {{code=, text=, register=, register_text=, t=}, ...}",
     "EMCY history of the node, newest first (up to 16); clear = true empties it."},
    {"error_field", l_error_field, "bus:error_field(node) -> {{code=, info=, text=}, ...}", "Reads 0x1003, the pre-defined error field, newest first."},
    {"drive", l_drive, "bus:drive(node [, {timeout =, counts_per_rev =, rated_torque =, sign =, offset =, vel_per_unit =}]) -> drive",
     "A CiA 402 drive on this bus; timeout per state transition (default 0.5 s); units for drive:position/velocity/torque "
     "(defaults 4096 counts/rev, 0.177 N m rated, sign +1, offset 0 rad, velocity in increments/s)."},
    {"sync", l_sync, "bus:sync()", "Sends one SYNC and takes the frames that arrived."},
    {"sleep", l_sleep, "bus:sleep(dt)", "Processes frames while dt seconds pass (simulated seconds on the virtual bus)."},
    {"time", l_time, "bus:time() -> s", "The bus clock (monotonic seconds; simulated on the virtual bus)."},
    {"process", l_process, "bus:process() -> n", "Takes the received frames without waiting; returns how many."},
    {"heartbeat", l_heartbeat, "bus:heartbeat(node, timeout [, fn])",
     "Watch node's heartbeat: fn(ev) is called with ev.event = \"heartbeat_lost\" | \"heartbeat_back\" | \"bootup\". timeout 0 stops watching."},
    {"heartbeat_produce", l_heartbeat_produce, "bus:heartbeat_produce(id, period)",
     "The host sends its own heartbeat as node id every period s (0 stops), from every bus call that processes frames; drives "
     "that consume it (0x1016 = id << 16 | ms) fault with EMCY 0x8130 when the host stops."},
    {"alive", l_alive, "bus:alive(node) -> bool, nmt_state, last_seen", "Whether a watched node's heartbeat is within its timeout."},
    {"on", l_on, "bus:on(fn | nil)", "fn(ev) for every master event: bootup, heartbeat_lost/back, nmt_state, emcy (ev.code, ev.text), bus_error."},
    {"pdo_map", l_pdo_map, "bus:pdo_map(node, \"rpdo\"|\"tpdo\", num, {{index, sub, type}, ...} [, {trans = 1, event_ms = 0}])",
     "Remaps a PDO by the CiA 301 sequence (invalidate, count 0, entries, count, validate). Do it in pre-operational."},
    {"pdo_write", l_pdo_write, "bus:pdo_write(node, num, {values})", "Packs and sends RPDO num (applied by the drive at the next SYNC)."},
    {"pdo_read", l_pdo_read, "bus:pdo_read(node, num) -> {values}, count, t", "The newest TPDO num from the node (nil, 0 before the first)."},
    {"stats", l_stats, "bus:stats() -> {tx=, rx=, tx_dropped=, rx_dropped=, error_frames=, bus_off=}", "Transport counters."},
    {"record", l_record, "bus:record(path | nil)", "Writes every frame sent and received to path in candump log format; nil stops."},
    {"sdo_timing", l_sdo_timing, "bus:sdo_timing(timeout [, retries])", "SDO timeout per request (default 0.1 s) and retries (default 2)."},
    {"close", l_close, "bus:close()", "Closes the bus (also done by the garbage collector)."},
    {NULL, NULL, NULL, NULL}};

static const prs_lua_fn drive_fns[] = {
    {"state", d_state, "drive:state() -> name, statusword", "CiA 402 state from 0x6041: switch_on_disabled, operation_enabled, fault, ..."},
    {"to", d_to, "drive:to(state)",
     "Takes the drive to state through the CiA 402 graph (fault reset first from fault), waiting on the statusword after each step."},
    {"mode", d_mode, "drive:mode([\"csv\"|\"csp\"|\"cst\"|\"pp\"|\"pv\"|\"hm\"]) -> name, number",
     "Without argument reads 0x6061; with one writes 0x6060 and waits until 0x6061 confirms (the current mode succeeds at once)."},
    {"fault_reset", d_fault_reset, "drive:fault_reset()", "Rising edge of controlword bit 7; fails naming 0x603F if the fault stays."},
    {"home", d_home, "drive:home{method=, speed_switch=, speed_zero=, acceleration=, offset=, current_threshold=, timeout=}",
     "Homing (mode 6): writes the parameters, enables, starts, waits for attained or error. Methods 35/37 (here), -1..-4 (current threshold, mA)."},
    {"quick_stop", d_quick_stop, "drive:quick_stop()", "Quick stop from operation enabled, confirmed in the statusword."},
    {"controlword", d_controlword, "drive:controlword(cw)", "Writes 0x6040 directly."},
    {"node", d_node, "drive:node() -> id", "The node id."},
    {"position", d_position, "drive:position() -> rad, counts", "0x6064 in SI at the motor (counts_per_rev, sign, offset of bus:drive's options)."},
    {"velocity", d_velocity, "drive:velocity() -> rad/s, raw", "0x606C in SI (vel_per_unit rad/s per unit; 0 = increments/s)."},
    {"torque", d_torque, "drive:torque() -> N m, per mille", "0x6077 in SI (per mille of rated_torque, N m)."},
    {"to_drive", d_to_drive, "drive:to_drive(\"position\"|\"velocity\"|\"torque\", x) -> drive units",
     "SI to the drive's units, range-checked (INT32 / INT16)."},
    {NULL, NULL, NULL, NULL}};

static const prs_lua_fn can_fns[] = {
    {"open", l_open, "prs.can.open(\"virtual\" | \"socketcan:<ifname>\") -> bus",
     "Opens a CAN bus with a CANopen master. \"virtual\" is an in-process bus (attach simulated drives with prs.drivesim.attach)."},
    {"candump_read", l_candump_read, "prs.can.candump_read(path) -> {{t=, ifname=, id=, data=, text=, canopen=, ...}, ...}",
     "Reads a candump -l log (lines not starting with '(' are skipped, as canplayer does); errors name file:line and column. "
     "canopen is the frame in words (\"SDO -> node 1 upload request 0x1000:00\")."},
    {"candump_write", l_candump_write, "prs.can.candump_write(path, frames [, ifname])",
     "Writes frames (tables as candump_read returns, or \"123#DEAD\" text) as a candump -l log that canplayer replays."},
    {"frame", l_parse_frame, "prs.can.frame(\"123#DEADBEEF\") -> {id=, data=, ...}", "Parses cansend frame text."},
    {"abort_text", l_abort_text, "prs.can.abort_text(code) -> text", "CiA 301 text of an SDO abort code."},
    {"emcy_text", l_emcy_text, "prs.can.emcy_text(code) -> text", "Text of an EMCY error code."},
    {"state", l_state_of, "prs.can.state(statusword) -> name", "CiA 402 state of a statusword."},
    {NULL, NULL, NULL, NULL}};

int luaopen_prs_can(lua_State *L) {
  if (luaL_newmetatable(L, BUS_MT)) {
    lua_newtable(L);
    prs_lua_register(L, -1, "bus:", bus_fns);
    lua_setfield(L, -2, "__index");
    lua_pushcfunction(L, l_close);
    lua_setfield(L, -2, "__gc");
    lua_pushcfunction(L, l_tostring);
    lua_setfield(L, -2, "__tostring");
  }
  lua_pop(L, 1);
  if (luaL_newmetatable(L, DRIVE_MT)) {
    lua_newtable(L);
    prs_lua_register(L, -1, "drive:", drive_fns);
    lua_setfield(L, -2, "__index");
  }
  lua_pop(L, 1);
  lua_newtable(L);
  prs_lua_register(L, -1, "prs.can.", can_fns);
  return 1;
}

/* for ldrivesim.c: the transport of a bus userdata at idx */
prs_can_transport *prs_lua_can_transport(lua_State *L, int idx) {
  lbus *b = checkbus(L, idx);
  return b->t;
}
