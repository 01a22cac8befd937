/* lrig_report.c — rig:status() and rig:check_drives() in words: their
 * tables' __tostring (one line per axis, statuswords in hex, what
 * protection a drive lacks) and the check_drives table itself. Lua stack
 * pieces are concatenated at the end (lua_concat), never a luaL_Buffer
 * with other values pushed in between. */
#include "lrig.h"
#include "prs_lua.h"

#include <lauxlib.h>
#include <stdio.h>

/* The fields keys of the per-axis table ax of the table at 1, pushed in
 * order above it (at t + 1, t + 2, ...); returns t, the axis table's index,
 * or 0 (nothing pushed) when the table has no axis ax. */
static int axis_fields(lua_State *L, int ax, const char *const *keys) {
  if (lua_rawgeti(L, 1, ax) != LUA_TTABLE) {
    lua_pop(L, 1);
    return 0;
  }
  int t = lua_gettop(L);
  for (; *keys; keys++) lua_getfield(L, t, *keys);
  return t;
}

/* rig:status() at the prompt: one line per axis, statuswords in hex. */
static int status_tostring(lua_State *L) {
  static const char *const keys[] = {"node", "state", "statusword", "s", "torque", "nmt", "last_emcy", NULL};
  lua_settop(L, 1);
  lua_getfield(L, 1, "enabled");
  lua_pushstring(L, lua_toboolean(L, -1) ? "rig status: enabled" : "rig status: disabled");
  lua_remove(L, -2);
  int pieces = 1;
  for (int ax = 1; ax <= 3; ax++) {
    int t = axis_fields(L, ax, keys);
    if (!t) continue;
    char line[256];
    snprintf(line, sizeof line, "\naxis %d  node %d  %-20s statusword 0x%04X  s = %+.4f mm  torque = %+.4f N m%s%s%s%s",
             ax, (int)lua_tointeger(L, t + 1), lua_tostring(L, t + 2) ? lua_tostring(L, t + 2) : "?",
             (unsigned)lua_tointeger(L, t + 3), lua_tonumber(L, t + 4) * 1e3, lua_tonumber(L, t + 5),
             lua_isstring(L, t + 6) ? "  nmt " : "", lua_isstring(L, t + 6) ? lua_tostring(L, t + 6) : "",
             lua_isstring(L, t + 7) ? "  last EMCY " : "", lua_isstring(L, t + 7) ? lua_tostring(L, t + 7) : "");
    lua_settop(L, t - 1);
    lua_pushstring(L, line);
    pieces++;
  }
  if (lua_getfield(L, 1, "unknown_nodes") == LUA_TTABLE) {
    lua_pushstring(L, "\nEMCY / heartbeat from nodes the rig does not drive:");
    int k = 0;
    for (lua_Integer i = 1; lua_rawgeti(L, -2 - k, i) == LUA_TNUMBER; i++) {
      lua_pushfstring(L, " %d", (int)lua_tointeger(L, -1));
      lua_remove(L, -2);
      k++;
    }
    lua_pop(L, 1);
    lua_concat(L, k + 1);
    lua_remove(L, -2);
    pieces++;
  } else {
    lua_pop(L, 1);
  }
  lua_getfield(L, 1, "fault");
  if (lua_isstring(L, -1)) {
    lua_pushstring(L, "\nfault: ");
    lua_insert(L, -2);
    pieces += 2;
  } else {
    lua_pop(L, 1);
  }
  lua_concat(L, pieces);
  return 1;
}

static int checks_tostring(lua_State *L) {
  static const char *const keys[] = {"node", "heartbeat_consumer", "comm_error", "abort_option", "rpdo_deadline_ms",
                                     "missing", NULL};
  lua_settop(L, 1);
  lua_getfield(L, 1, "source");
  lua_pushfstring(L, "drive protection (%s)", lua_tostring(L, -1) ? lua_tostring(L, -1) : "?");
  lua_remove(L, -2);
  int pieces = 1;
  for (int ax = 1; ax <= 3; ax++) {
    int t = axis_fields(L, ax, keys);
    if (!t) continue;
    lua_pushfstring(L, "\naxis %d (node %d): 0x1016 %s, 0x1029:01 %s, 0x6007 %s, 0x1400:05 %s%s -> %s", ax,
                    (int)lua_tointeger(L, t + 1), lua_isstring(L, t + 2) ? lua_tostring(L, t + 2) : "missing",
                    lua_isstring(L, t + 3) ? lua_tostring(L, t + 3) : "missing",
                    lua_isstring(L, t + 4) ? lua_tostring(L, t + 4) : "missing",
                    lua_isstring(L, t + 5) ? lua_tostring(L, t + 5) : "missing", lua_isstring(L, t + 5) ? " ms" : "",
                    lua_isstring(L, t + 6) ? lua_tostring(L, t + 6) : "protected");
    lua_replace(L, t);
    lua_settop(L, t);
    pieces++;
  }
  lua_concat(L, pieces);
  return 1;
}

void lrig_push_checks(lua_State *L, const prs_rig_cfg *c, const prs_rig_protection p[3], int live) {
  lua_createtable(L, 3, 2);
  int all = 1;
  for (int ax = 0; ax < 3; ax++) {
    const prs_rig_protection *q = &p[ax];
    lua_createtable(L, 0, 14);
    lua_pushinteger(L, c->nodes[ax]);
    lua_setfield(L, -2, "node");
    if (q->hb_ok >= 0 && q->hb_node) {
      lua_pushfstring(L, "node %d, %d ms", q->hb_node, q->hb_ms);
      lua_setfield(L, -2, "heartbeat_consumer");
    }
    if (q->comm_ok >= 0 && q->comm_error >= 0) {
      lua_pushfstring(L, "%d (%s)", q->comm_error,
                      q->comm_error == 0 ? "pre-operational" : q->comm_error == 1 ? "no change" : q->comm_error == 2 ? "stopped" : "?");
      lua_setfield(L, -2, "comm_error");
    }
    if (q->abort_ok >= 0 && q->abort_option != -1) {
      lua_pushfstring(L, "%d (%s)", q->abort_option,
                      q->abort_option == 0   ? "no action"
                      : q->abort_option == 1 ? "fault"
                      : q->abort_option == 2 ? "disable voltage"
                      : q->abort_option == 3 ? "quick stop"
                                             : "manufacturer-specific");
      lua_setfield(L, -2, "abort_option");
    }
    if (q->rpdo_ok >= 0 && q->rpdo_ms >= 0) {
      lua_pushfstring(L, "%d", q->rpdo_ms);
      lua_setfield(L, -2, "rpdo_deadline_ms");
    }
    if (q->producer_ms >= 0) {
      lua_pushinteger(L, q->producer_ms);
      lua_setfield(L, -2, "heartbeat_ms");
    }
    if (q->qs_option != -1000) {
      lua_pushinteger(L, q->qs_option);
      lua_setfield(L, -2, "quick_stop_option");
    }
    int ok = q->hb_ok == 1 && q->comm_ok == 1 && q->abort_ok == 1;
    all = all && ok;
    lua_pushboolean(L, ok);
    lua_setfield(L, -2, "ok");
    if (q->missing[0]) {
      lua_pushstring(L, q->missing);
      lua_setfield(L, -2, "missing");
    }
    lua_rawseti(L, -2, ax + 1);
  }
  lua_pushboolean(L, all);
  lua_setfield(L, -2, "ok");
  lua_pushstring(L, live ? "read now" : "read back at enable");
  lua_setfield(L, -2, "source");
  luaL_setmetatable(L, LRIG_CHECKS_MT);
}

void lrig_report_open(lua_State *L) {
  prs_lua_newclass(L, LRIG_STATUS_MT, NULL, NULL, (const luaL_Reg[]){{"__tostring", status_tostring}, {NULL, NULL}});
  prs_lua_newclass(L, LRIG_CHECKS_MT, NULL, NULL, (const luaL_Reg[]){{"__tostring", checks_tostring}, {NULL, NULL}});
}
