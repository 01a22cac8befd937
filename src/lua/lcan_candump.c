/* lcan_candump.c — CAN frames as Lua tables and candump -l record files:
 * prs.can.frame, prs.can.candump_read/candump_write, bus:record. The text
 * formats are parsed and written by src/can (can_frame.c); this file only
 * converts frames to and from tables and owns the files it opens. */
#include "lcan.h"

#include <errno.h>
#include <string.h>

/* A frame table holds what the frame is (id, data, flags, t); its text and
 * its meaning in words (text, canopen) are computed when asked for, by the
 * metatable: a 1M-line log then costs one 8-slot table and one data string
 * per frame, not two more strings. */
#define FRAME_MT "prs.can.frame"

static int frame_of_table(lua_State *L, int i, prs_can_frame *f) {
  memset(f, 0, sizeof *f);
  lua_getfield(L, i, "id");
  lua_getfield(L, i, "data");
  size_t len = 0;
  const char *d = lua_tolstring(L, -1, &len);
  f->id = (uint32_t)lua_tointeger(L, -2);
  if (len > 8) len = 8;
  f->len = (uint8_t)len;
  if (d) memcpy(f->data, d, len);
  lua_pop(L, 2);
  if (lua_getfield(L, i, "extended") == LUA_TBOOLEAN && lua_toboolean(L, -1)) f->id |= PRS_CAN_EFF;
  if (lua_getfield(L, i, "rtr") == LUA_TBOOLEAN && lua_toboolean(L, -1)) f->id |= PRS_CAN_RTR;
  if (lua_getfield(L, i, "error") == LUA_TBOOLEAN && lua_toboolean(L, -1)) f->id |= PRS_CAN_ERR;
  lua_getfield(L, i, "t");
  f->t = lua_tonumber(L, -1);
  lua_pop(L, 4);
  return 0;
}

static int frame_index(lua_State *L) {
  const char *k = lua_tostring(L, 2);
  if (!k || (strcmp(k, "text") && strcmp(k, "canopen"))) return 0;
  prs_can_frame f;
  frame_of_table(L, 1, &f);
  char buf[200];
  if (!strcmp(k, "text")) {
    if (prs_can_format(&f, buf, sizeof buf) < 0) return 0;
  } else
    prs_co_describe(&f, buf, sizeof buf);
  lua_pushstring(L, buf);
  return 1;
}

static void push_frame(lua_State *L, const prs_can_frame *f) {
  lua_createtable(L, 0, 7);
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
  if (luaL_newmetatable(L, FRAME_MT)) {
    lua_pushcfunction(L, frame_index);
    lua_setfield(L, -2, "__index");
  }
  lua_setmetatable(L, -2);
}

/* One line of at most PRS_CANDUMP_LINE characters into buf (NUL-terminated,
 * without the newline). 1 a line, 0 end of file, -1 error in e: a NUL byte
 * (a binary file: /dev/zero ends at its first byte), a line over the bound
 * (read no further, so any input ends in bounded time), a read error (a
 * directory: EISDIR). */
#define PRS_CANDUMP_LINE 512
static int read_line(FILE *f, char *buf, int ln, prs_error *e) {
  int n = 0, c;
  while ((c = getc(f)) != EOF && c != '\n') {
    if (c == 0) return prs_error_set(e, PRS_DOM_IO, PRS_EINVAL, "line %d: a NUL byte at column %d (not a candump text log)", ln, n + 1), -1;
    if (n == PRS_CANDUMP_LINE)
      return prs_error_set(e, PRS_DOM_IO, PRS_ELIMIT, "line %d is longer than %d characters (not a candump log?)", ln, PRS_CANDUMP_LINE), -1;
    buf[n++] = (char)c;
  }
  if (c == EOF && ferror(f)) {
    int er = errno;
    prs_error_set(e, PRS_DOM_IO, PRS_EIO, "reading line %d: %s", ln, strerror(er));
    e->detail = (uint32_t)er;
    return -1;
  }
  if (n && buf[n - 1] == '\r') n--;
  buf[n] = 0;
  return c != EOF || n > 0;
}

static int l_candump_read(lua_State *L) {
  const char *path = luaL_checkstring(L, 1);
  FILE *f = fopen(path, "r");
  if (!f) return prs_lua_errorf(L, "prs.can.candump_read: cannot open '%s': %s", path, strerror(errno));
  char line[PRS_CANDUMP_LINE + 1];
  int ln = 0, k = 0;
  lua_newtable(L);
  /* every frame stays alive until the table is returned: collecting now
   * would only walk the growing table again and again */
  int gc_was = lua_gc(L, LUA_GCISRUNNING);
  lua_gc(L, LUA_GCSTOP);
  prs_error e;
  int r;
  while ((r = read_line(f, line, ln + 1, &e)) > 0) {
    ln++;
    double t;
    char ifn[32];
    prs_can_frame fr;
    const char *p = line;
    while (*p == ' ' || *p == '\t') p++;
    if (!*p || *p == '#') continue; /* blank lines and comments */
    r = prs_candump_parse(line, &t, ifn, sizeof ifn, &fr, &e);
    if (r == 0) {
      r = -1;
      prs_error_set(&e, PRS_DOM_IO, PRS_EINVAL,
                    "line %d: no timestamp: '%.40s' (a candump -l log has lines '(seconds.micro) ifname frame'; record one with "
                    "candump -l or bus:record)", ln, line);
    }
    if (r < 0) break;
    push_frame(L, &fr);
    lua_pushstring(L, ifn);
    lua_setfield(L, -2, "ifname");
    lua_rawseti(L, -2, ++k);
  }
  if (gc_was) lua_gc(L, LUA_GCRESTART);
  fclose(f);
  if (r < 0) {
    /* the reader's own messages name the line; the parser's get file:line */
    if (e.domain != PRS_DOM_IO) prs_error_wrap(&e, "%s:%d: ", path, ln);
    else prs_error_wrap(&e, "%s: ", path);
    return prs_lua_raise(L, "prs.can.candump_read", &e);
  }
  return 1;
}

/* an interface name the reader takes back: 1..15 visible characters */
static int ifname_ok(const char *s) {
  size_t n = strlen(s);
  if (n < 1 || n > 15) return 0;
  for (; *s; s++)
    if ((unsigned char)*s <= ' ' || (unsigned char)*s >= 0x7F) return 0;
  return 1;
}

/* prs.can.candump_write(path, frames [, ifname]): frames as returned by
 * candump_read (t, id, data, extended, rtr) or as text "123#DEAD" */
static int l_candump_write(lua_State *L) {
  const char *path = luaL_checkstring(L, 1);
  luaL_checktype(L, 2, LUA_TTABLE);
  const char *ifn = luaL_optstring(L, 3, "can0");
  if (!ifname_ok(ifn))
    return prs_lua_errorf(L, "prs.can.candump_write: interface name '%s' must be 1 to 15 characters without blanks (argument #3)", ifn);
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
      if (!lua_isnil(L, -4) && !(lua_isnumber(L, -4) && t >= 0 && t < 1e12)) {
        fclose(f);
        return prs_lua_errorf(L, "prs.can.candump_write: frame %d: t = %s is not a time in [0, 1e12) s", (int)i, luaL_tolstring(L, -4, NULL));
      }
      if (!ifname_ok(lifn)) {
        fclose(f);
        return prs_lua_errorf(L, "prs.can.candump_write: frame %d: interface name '%s' must be 1 to 15 characters without blanks", (int)i, lifn);
      }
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

/* bus:send(frame): one raw frame, "123#DEAD" or a frame table */
static int l_send(lua_State *L) {
  prs_lcan_bus *b = prs_lcan_checkbus(L, 1, 1);
  prs_can_frame f;
  prs_error e;
  if (lua_type(L, 2) == LUA_TSTRING) {
    if (prs_can_parse(lua_tostring(L, 2), &f, &e)) return prs_lua_raise(L, "bus:send", &e);
  } else if (lua_istable(L, 2)) {
    frame_of_table(L, 2, &f);
    f.t = 0;
  } else
    return luaL_typeerror(L, 2, "frame text or table");
  if (prs_co_send(b->m, &f, &e) || prs_co_process(b->m, &e) < 0) return prs_lcan_raise(L, 1, "bus:send", &e);
  prs_lcan_dispatch(L, 1);
  return 0;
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
    {"send", l_send, "bus:send(\"123#DEAD\" | frame)",
     "Sends one raw frame (cansend text or a frame table). Its COB-ID becomes one this master produces: the same COB-ID "
     "from another sender is then a foreign event (SDO requests excepted)."},
    {"record", l_record, "bus:record(path | nil)", "Writes every frame sent and received to path in candump log format; nil stops."},
    {NULL, NULL, NULL, NULL}};

const prs_lua_fn prs_lcan_candump_can_fns[] = {
    {"candump_read", l_candump_read, "prs.can.candump_read(path) -> {{t=, ifname=, id=, data=, text=, canopen=, ...}, ...}",
     "Reads a candump -l log; errors name file:line and column. Blank lines and '#' comments are skipped; any other line must be "
     "'(seconds.micro) ifname frame' (a line without a timestamp, a NUL byte, a line over 512 characters, a directory are "
     "errors; CAN FD frames are not supported). canopen is the frame in words (\"SDO -> node 1 upload request 0x1000:00\"); "
     "text and canopen are computed when read. Memory: about 0.3 KB per frame."},
    {"candump_write", l_candump_write, "prs.can.candump_write(path, frames [, ifname])",
     "Writes frames (tables as candump_read returns, or \"123#DEAD\" text) as a candump -l log that canplayer replays. "
     "Refuses what it could not read back: an interface name with blanks or over 15 characters, t not a number in [0, 1e12)."},
    {"frame", l_parse_frame, "prs.can.frame(\"123#DEADBEEF\") -> {id=, data=, ...}", "Parses cansend frame text."},
    {NULL, NULL, NULL, NULL}};
