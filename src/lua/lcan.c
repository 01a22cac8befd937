/* lcan.c — prs.can: the bus object (open/close, master events, sleep,
 * time, process, sync, stats) and the module's registration.
 *
 * A bus userdata owns a transport and a CANopen master; a drive userdata
 * keeps its bus alive through a user value. Every blocking call goes
 * through the master's timeouts, so a node that stops answering is a Lua
 * error naming the node, the object and the cause, never a hang. Master
 * events (boot-up, heartbeat lost/back, EMCY, bus errors) are queued by the
 * C callback and handed to the Lua callbacks after the C call returns, so a
 * Lua error in a callback cannot leave the master half-updated. The other
 * services live in lcan_sdo.c, lcan_nmt.c, lcan_pdo.c, lcan_drive.c and
 * lcan_candump.c (see lcan.h). */
#include "lcan.h"
#include "prs_interrupt.h"

#include <string.h>

prs_lcan_bus *prs_lcan_checkbus(lua_State *L, int i, int need_open) {
  prs_lcan_bus *b = luaL_checkudata(L, i, PRS_LCAN_BUS_MT);
  if (!need_open) return b;
  if (!b->m) prs_lua_errorf(L, "CAN bus is closed");
  b->intr_seen = prs_interrupt_count(); /* a Ctrl-C from now on cancels this call's waits */
  return b;
}

/* Ctrl-C in the shell ends a blocking wait in C (homing, a state change,

 * bus:sleep) instead of letting it run to its timeout */
static int cancel_check(void *ctx) {
  prs_lcan_bus *b = ctx;
  return prs_interrupt_count() != b->intr_seen;
}

uint8_t prs_lcan_checknode(lua_State *L, int i, int allow0) {
  lua_Integer n = luaL_checkinteger(L, i);
  if (n < (allow0 ? 0 : 1) || n > 127)
    prs_lua_errorf(L, "node %d: CANopen node ids are %s..127 (argument #%d)", (int)n, allow0 ? "0" : "1", i - 1);
  return (uint8_t)n;
}

static void on_event(void *ctx, const prs_co_event *ev) {
  prs_lcan_bus *b = ctx;
  if (b->nev < PRS_LCAN_NEV) b->ev[b->nev++] = *ev;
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
  case PRS_CO_EV_FOREIGN: return "foreign";
  case PRS_CO_EV_UNKNOWN_NODE: return "unknown_node";
  default: return "?";
  }
}

void prs_lcan_push_emcy(lua_State *L, uint8_t node, const prs_emcy *em) {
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
  if (ev->type == PRS_CO_EV_EMCY) prs_lcan_push_emcy(L, ev->node, &ev->emcy);
  else {
    lua_createtable(L, 0, 5);
    lua_pushinteger(L, ev->node);
    lua_setfield(L, -2, "node");
    lua_pushnumber(L, ev->t);
    lua_setfield(L, -2, "t");
    if (ev->type == PRS_CO_EV_FOREIGN || ev->type == PRS_CO_EV_UNKNOWN_NODE) {
      char txt[200];
      prs_can_frame f = {0};
      f.id = ev->cob;
      prs_co_describe(&f, txt, sizeof txt);
      lua_pushinteger(L, ev->cob);
      lua_setfield(L, -2, "cob");
      char msg[320];
      if (ev->type == PRS_CO_EV_FOREIGN) {
        lua_pushinteger(L, ev->count);
        lua_setfield(L, -2, "count");
        snprintf(msg, sizeof msg, "%s (COB-ID 0x%03X) from another sender: a second master on the bus (%u frames so far)", txt,
                 (unsigned)ev->cob, (unsigned)ev->count);
      } else
        snprintf(msg, sizeof msg, "node %d is not known to the master (%s, COB-ID 0x%03X)", (int)ev->node,
                 prs_cob_function(ev->cob) == PRS_CO_HEARTBEAT ? "heartbeat"
                 : prs_cob_function(ev->cob) == PRS_CO_SDO_TX  ? "SDO answer"
                                                               : "EMCY",
                 (unsigned)ev->cob);
      lua_pushstring(L, msg);
      lua_setfield(L, -2, "text");
    } else if (ev->type == PRS_CO_EV_BUS_ERROR) {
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

/* user value 1 of the bus: {on = fn, hb = {[node] = fn}}; a heartbeat
 * event goes to the node's watcher first, then every event to bus:on's fn */
void prs_lcan_dispatch(lua_State *L, int bi) {
  prs_lcan_bus *b = lua_touserdata(L, bi);
  while (b->nev) {
    prs_co_event ev = b->ev[0];
    memmove(b->ev, b->ev + 1, (size_t)(b->nev - 1) * sizeof b->ev[0]);
    b->nev--;
    lua_getiuservalue(L, bi, 1);
    int cb = lua_gettop(L);
    if (ev.type == PRS_CO_EV_HB_LOST || ev.type == PRS_CO_EV_HB_BACK || ev.type == PRS_CO_EV_BOOTUP) {
      if (lua_getfield(L, cb, "hb") == LUA_TTABLE) {
        if (lua_rawgeti(L, -1, ev.node) == LUA_TFUNCTION) {
          push_event(L, &ev);
          lua_call(L, 1, 0);
        } else
          lua_pop(L, 1);
      }
      lua_pop(L, 1);
    }
    if (lua_getfield(L, cb, "on") == LUA_TFUNCTION) {
      push_event(L, &ev);
      lua_call(L, 1, 0);
    } else
      lua_pop(L, 1);
    lua_pop(L, 1);
  }
}

int prs_lcan_raise(lua_State *L, int bi, const char *fn, const prs_error *e) {
  prs_lcan_dispatch(L, bi);
  return prs_lua_raise(L, fn, e);
}

const prs_sdo_type *prs_lcan_checktype(lua_State *L, int i, const char *fn) {
  const char *t = luaL_checkstring(L, i);
  const prs_sdo_type *ty = prs_sdo_type_find(t);
  if (!ty) prs_lua_errorf(L, "%s: unknown type '%s' (" PRS_SDO_TYPE_NAMES ")", fn, t);
  return ty;
}

/* a bus userdata on transport t (NULL: open spec) */
static int new_bus(lua_State *L, const char *fn, const char *spec, prs_vbus *vb) {
  prs_lcan_bus *b = lua_newuserdatauv(L, sizeof *b, 1);
  memset(b, 0, sizeof *b);
  luaL_setmetatable(L, PRS_LCAN_BUS_MT);
  lua_newtable(L);
  lua_setiuservalue(L, -2, 1);
  prs_error e;
  b->t = vb ? prs_vbus_endpoint(vb, &e) : prs_can_open(spec, &e);
  if (!b->t) return prs_lua_raise(L, fn, &e);
  b->m = prs_co_new(b->t, &e);
  if (!b->m) {
    prs_can_close(b->t);
    b->t = NULL;
    return prs_lua_raise(L, fn, &e);
  }
  prs_co_set_event_fn(b->m, on_event, b);
  prs_co_set_cancel(b->m, cancel_check, b);
  return 1;
}

/* prs.can.open(spec) */
static int l_open(lua_State *L) { return new_bus(L, "prs.can.open", luaL_checkstring(L, 1), NULL); }

/* bus:peer(): another sender on the same virtual bus */
static int l_peer(lua_State *L) {
  prs_lcan_bus *b = prs_lcan_checkbus(L, 1, 1);
  prs_vbus *vb = prs_vbus_of(b->t);
  if (!vb) return prs_lua_errorf(L, "bus:peer: %s is not a virtual bus (on a real bus, another process is the peer: cansend)", b->t->name);
  return new_bus(L, "bus:peer", NULL, vb); /* the endpoint holds the virtual bus (refcounted) */
}

static int l_close(lua_State *L) {
  prs_lcan_bus *b = prs_lcan_checkbus(L, 1, 0);
  if (b->m) prs_co_free(b->m);
  if (b->t) prs_can_close(b->t);
  if (b->trace) fclose(b->trace);
  b->m = NULL;
  b->t = NULL;
  b->trace = NULL;
  return 0;
}

static int l_tostring(lua_State *L) {
  prs_lcan_bus *b = prs_lcan_checkbus(L, 1, 0);
  if (!b->t) lua_pushstring(L, "prs.can.bus (closed)");
  else lua_pushfstring(L, "prs.can.bus %s", b->t->name);
  return 1;
}

static int l_sync(lua_State *L) {
  prs_lcan_bus *b = prs_lcan_checkbus(L, 1, 1);
  prs_error e;
  if (prs_co_sync(b->m, &e) || prs_co_process(b->m, &e) < 0) return prs_lcan_raise(L, 1, "bus:sync", &e);
  prs_lcan_dispatch(L, 1);
  return 0;
}

static int l_sleep(lua_State *L) {
  prs_lcan_bus *b = prs_lcan_checkbus(L, 1, 1);
  double dt = luaL_checknumber(L, 2);
  if (!(dt >= 0) || dt > 3600) return prs_lua_errorf(L, "bus:sleep: %f s is not a duration in [0, 3600]", dt);
  prs_error e;
  /* in slices of 50 ms of bus time: on the virtual bus a quiet wait is
   * simulated in one go inside the transport, so the master's cancel check
   * (Ctrl-C) is polled between slices; at least every 50 ms on a real bus */
  double end = prs_can_now(b->t) + dt;
  for (;;) {
    double left = end - prs_can_now(b->t);
    if (prs_co_sleep(b->m, left < 0.05 ? left : 0.05, &e)) return prs_lcan_raise(L, 1, "bus:sleep", &e);
    if (cancel_check(b)) {
      prs_error_set(&e, PRS_DOM_CAN, PRS_EINTR, "interrupted with %.3f s left", end - prs_can_now(b->t));
      return prs_lcan_raise(L, 1, "bus:sleep", &e);
    }
    if (!(left > 0.05)) break;
  }
  prs_lcan_dispatch(L, 1);
  return 0;
}

static int l_time(lua_State *L) {
  prs_lcan_bus *b = prs_lcan_checkbus(L, 1, 1);
  lua_pushnumber(L, prs_can_now(b->t));
  return 1;
}

static int l_process(lua_State *L) {
  prs_lcan_bus *b = prs_lcan_checkbus(L, 1, 1);
  prs_error e;
  int n = prs_co_process(b->m, &e);
  if (n < 0) return prs_lcan_raise(L, 1, "bus:process", &e);
  prs_lcan_dispatch(L, 1);
  lua_pushinteger(L, n);
  return 1;
}

static int l_on(lua_State *L) {
  prs_lcan_checkbus(L, 1, 1);
  if (!lua_isnil(L, 2)) luaL_checktype(L, 2, LUA_TFUNCTION);
  lua_getiuservalue(L, 1, 1);
  lua_pushvalue(L, 2);
  lua_setfield(L, -2, "on");
  return 0;
}

static int l_stats(lua_State *L) {
  prs_lcan_bus *b = prs_lcan_checkbus(L, 1, 1);
  const prs_can_stats *s = &b->t->stats;
  const prs_co_stats *c = prs_co_get_stats(b->m);
  lua_createtable(L, 0, 18);
  prs_lua_setfields(L, -1, (const prs_lua_field[]){PRS_LUA_INT("tx", (lua_Integer)s->tx),
      PRS_LUA_INT("rx", (lua_Integer)s->rx), PRS_LUA_INT("tx_dropped", (lua_Integer)s->tx_dropped),
      PRS_LUA_INT("rx_dropped", (lua_Integer)s->rx_dropped), PRS_LUA_INT("error_frames", (lua_Integer)s->err_frames),
      PRS_LUA_BOOL("bus_off", s->bus_off), PRS_LUA_INT("tx_echo", (lua_Integer)s->tx_echo),
      PRS_LUA_INT("sdo_late", (lua_Integer)c->sdo_late), PRS_LUA_INT("sdo_timeouts", (lua_Integer)c->sdo_timeouts),
      PRS_LUA_INT("sdo_retries", (lua_Integer)c->sdo_retries),
      PRS_LUA_INT("sdo_cancelled", (lua_Integer)c->sdo_cancelled),
      PRS_LUA_INT("sdo_unconfirmed", (lua_Integer)c->sdo_unconfirmed),
      PRS_LUA_INT("sdo_readback_ok", (lua_Integer)c->sdo_readback_ok), PRS_LUA_INT("foreign", (lua_Integer)c->foreign),
      PRS_LUA_INT("unknown_node", (lua_Integer)c->unknown_node), PRS_LUA_INT("events_lost", b->lost_ev),
      PRS_LUA_STR("bus", b->t->name), {0}});
  return 1;
}

const prs_lua_fn bus_fns[] = {
    {"sync", l_sync, "bus:sync()", "Sends one SYNC and takes the frames that arrived."},
    {"sleep", l_sleep, "bus:sleep(dt)", "Processes frames while dt seconds pass (simulated seconds on the virtual bus)."},
    {"time", l_time, "bus:time() -> s", "The bus clock (monotonic seconds; simulated on the virtual bus)."},
    {"process", l_process, "bus:process() -> n", "Takes the received frames without waiting; returns how many."},
    {"on", l_on, "bus:on(fn | nil)",
     "fn(ev) for every master event; ev.event is one of bootup, heartbeat_lost, heartbeat_back, nmt_state (ev.node, ev.nmt), "
     "emcy (ev.code, ev.text), bus_error (ev.text), foreign (ev.cob, ev.count, ev.text: a frame with a COB-ID only this master "
     "produces — its NMT, SYNC, heartbeat, an RPDO it configured or sent — came from another sender, i.e. a second master; "
     "first frame, then at most once a second per COB-ID), unknown_node (ev.node, ev.cob, ev.text: heartbeat, EMCY or a late SDO "
     "answer from a node the master does not know — not watched, configured, found by a scan or answering an SDO; once per node)."},
    {"stats", l_stats,
     "bus:stats() -> {tx=, rx=, tx_dropped=, rx_dropped=, error_frames=, bus_off=, tx_echo=, sdo_late=, sdo_timeouts=, sdo_retries=, "
     "sdo_cancelled=, sdo_unconfirmed=, sdo_readback_ok=, foreign=, unknown_node=, events_lost=}",
     "Transport and master counters. sdo_late: SDO answers ignored because they belong to no transfer in progress (a late answer "
     "to a timed-out request); sdo_unconfirmed: writes that got no answer (may have been applied), sdo_readback_ok: of those, "
     "read back holding the value written; foreign: frames of this master's own COB-IDs from another sender; unknown_node: frames "
     "from unknown nodes; tx_echo: own frames confirmed by the kernel (SocketCAN); events_lost: events past the queue of 64."},
    {"close", l_close, "bus:close()", "Closes the bus (also done by the garbage collector)."},
    {"peer", l_peer, "bus:peer() -> bus",
     "Another endpoint, with a master of its own, on the same virtual bus: a second sender for tests (a second master's SYNC, "
     "a stray RPDO: bus2:sync(), bus2:send(...)). The virtual bus only."},
    {NULL, NULL, NULL, NULL}};

const prs_lua_fn can_fns[] = {
    {"open", l_open, "prs.can.open(\"virtual\" | \"socketcan:<ifname>\") -> bus",
     "Opens a CAN bus with a CANopen master. \"virtual\" is an in-process bus (attach simulated drives with prs.drivesim.attach)."},
    {NULL, NULL, NULL, NULL}};

static void register_all(lua_State *L, const char *prefix, const prs_lua_fn *const *groups) {
  for (; *groups; groups++) prs_lua_register(L, -1, prefix, *groups);
}

int luaopen_prs_can(lua_State *L) {
  static const prs_lua_fn *const bus_groups[] = {bus_fns, prs_lcan_sdo_bus_fns, prs_lcan_nmt_bus_fns, prs_lcan_pdo_bus_fns,
                                                 prs_lcan_drive_bus_fns, prs_lcan_candump_bus_fns, NULL};
  static const prs_lua_fn *const drive_groups[] = {prs_lcan_drive_fns, NULL};
  static const prs_lua_fn *const can_groups[] = {can_fns, prs_lcan_sdo_can_fns, prs_lcan_nmt_can_fns, prs_lcan_drive_can_fns,
                                                 prs_lcan_candump_can_fns, NULL};
  if (luaL_newmetatable(L, PRS_LCAN_BUS_MT)) {
    lua_newtable(L);
    register_all(L, "bus:", bus_groups);
    lua_setfield(L, -2, "__index");
    lua_pushcfunction(L, l_close);
    lua_setfield(L, -2, "__gc");
    lua_pushcfunction(L, l_tostring);
    lua_setfield(L, -2, "__tostring");
  }
  lua_pop(L, 1);
  if (luaL_newmetatable(L, PRS_LCAN_DRIVE_MT)) {
    lua_newtable(L);
    register_all(L, "drive:", drive_groups);
    lua_setfield(L, -2, "__index");
  }
  lua_pop(L, 1);
  lua_newtable(L);
  register_all(L, "prs.can.", can_groups);
  return 1;
}

/* for ldrivesim.c: the transport of a bus userdata at idx */
prs_can_transport *prs_lua_can_transport(lua_State *L, int idx) {
  prs_lcan_bus *b = prs_lcan_checkbus(L, idx, 1);
  return b->t;
}
