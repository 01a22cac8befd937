/* llog.h — the "prs.log" userdata: a prs_log owned by Lua.
 *
 * The simulation and the rig build a prs_log in C and hand it to Lua with
 * prs_lua_pushlog; from then on Lua's garbage collector owns it (__gc frees),
 * so a binding never has to track who frees a log. */
#ifndef PRS_LLOG_H
#define PRS_LLOG_H

#include <lauxlib.h>
#include <lua.h>

#include "prs_log.h"

#define PRS_LOG_MT "prs.log"

/* Pushes a prs.log userdata that takes ownership of `owned` (freed by __gc,
 * also when this call raises a memory error). Returns `owned`. */
prs_log *prs_lua_pushlog(lua_State *L, prs_log *owned);
/* The prs_log at idx, or raises "bad argument #idx (prs.log expected, got X)". */
prs_log *prs_lua_checklog(lua_State *L, int idx);
/* The prs_log at idx, or NULL when idx is not a prs.log. */
prs_log *prs_lua_testlog(lua_State *L, int idx);

#endif
