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

/* prs_lua_pushlog, prs_lua_checklog, prs_lua_testlog: prs_lua.h */
#include "prs_lua.h"

/* prs.log.schema (llog_schema.c), registered into prs.log by llog.c */
extern const prs_lua_fn prs_lua_log_schema_fns[];
extern const prs_lua_fn prs_lua_log_limits_fns[]; /* llog_limits.c */
/* prs.log.delay, prs.log.score (llog_compare.c) */
extern const prs_lua_fn prs_lua_log_compare_fns[];
/* what the llog*.c files share (the log's userdata itself is llog.c's) */
#define PRS_LOG_FREED_MSG \
  "the prs.log was closed or collected (a <close> variable went out of scope, or __gc ran): its rows are gone"
/* The column named by argument arg, or an error listing the log's columns. */
int prs_lua_log_checkcol(lua_State *L, prs_log *log, int arg);
/* log.meta[key] = the value at vidx (a string, number or boolean), key and
 * value checked (llog_meta.c). */
void prs_lua_log_set_meta(lua_State *L, prs_log *log, const char *key, int vidx);
/* Pushes the live log.meta view of the log at logidx (llog_meta.c). */
void prs_lua_log_push_meta(lua_State *L, int logidx);
/* methods of log:, by file, NULL-terminated */
extern const prs_lua_fn prs_lua_log_derive_methods[]; /* llog_derive.c */
extern const prs_lua_fn prs_lua_log_meta_methods[];   /* llog_meta.c */
/* Doubles of a prs.mat vector or a table of numbers at idx; valid while the
 * value at idx is (a table is copied into a prs.mat left on the stack;
 * llog_derive.c). */
const double *prs_lua_checkvector(lua_State *L, int idx, size_t *n, const char *what);

#endif
