/* lcan_candump.c — CAN frames as Lua tables and candump -l record files:
 * prs.can.frame, prs.can.candump_read/candump_write, bus:record. The text
 * formats are parsed and written by src/can (can_frame.c); this file only
 * converts frames to and from tables and owns the files it opens. */
#include "lcan.h"

#include <errno.h>
#include <string.h>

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
    prs_error e;
    int r = prs_candump_parse(line, &t, ifn, sizeof ifn, &fr, &e);
    if (r < 0) {
      fclose(f);
      prs_error_wrap(&e, "%s:%d: ", path, ln);
      return prs_lua_raise(L, "prs.can.candump_read", &e);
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
      prs_error e;
      if (prs_can_parse(lua_tostring(L, -1), &fr, &e)) {
        fclose(f);
        prs_error_wrap(&e, "frame %d: ", (int)i);
        return prs_lua_raise(L, "prs.can.candump_write", &e);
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
    prs_error e;
    if (prs_candump_write(f, t, lifn, &fr, &e)) {
      fclose(f);
      prs_error_wrap(&e, "writing '%s': ", path);
      return prs_lua_raise(L, "prs.can.candump_write", &e);
    }
    lua_pop(L, 1);
  }
  if (fclose(f)) return prs_lua_errorf(L, "prs.can.candump_write: closing '%s': %s", path, strerror(errno));
  return 0;
}

static int l_parse_frame(lua_State *L) {
  const char *s = luaL_checkstring(L, 1);
  prs_can_frame f;
  prs_error e;
  if (prs_can_parse(s, &f, &e)) return prs_lua_raise(L, "prs.can.frame", &e);
  push_frame(L, &f);
  return 1;
}

static int l_record(lua_State *L) {
  prs_lcan_bus *b = prs_lcan_checkbus(L, 1, 1);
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

const prs_lua_fn prs_lcan_candump_bus_fns[] = {
    {"record", l_record, "bus:record(path | nil)", "Writes every frame sent and received to path in candump log format; nil stops."},
    {NULL, NULL, NULL, NULL}};

const prs_lua_fn prs_lcan_candump_can_fns[] = {
    {"candump_read", l_candump_read, "prs.can.candump_read(path) -> {{t=, ifname=, id=, data=, text=, canopen=, ...}, ...}",
     "Reads a candump -l log (lines not starting with '(' are skipped, as canplayer does); errors name file:line and column. "
     "canopen is the frame in words (\"SDO -> node 1 upload request 0x1000:00\")."},
    {"candump_write", l_candump_write, "prs.can.candump_write(path, frames [, ifname])",
     "Writes frames (tables as candump_read returns, or \"123#DEAD\" text) as a candump -l log that canplayer replays."},
    {"frame", l_parse_frame, "prs.can.frame(\"123#DEADBEEF\") -> {id=, data=, ...}", "Parses cansend frame text."},
    {NULL, NULL, NULL, NULL}};
