/* lcheck.h — what lcheck.c shares with lsim.c: reading a limits table, the
 * same way for m:check, p:check and prs.sim.run{limits = ...}. */
#ifndef PRS_LCHECK_H
#define PRS_LCHECK_H

#include "prs_check.h"
#include "prs_lua.h"

/* violations a binding collects and reports at most */
#define PRS_LUA_MAXV 64

/* The defaults overridden by the table at idx (nil = defaults), validated;
 * errors name fn. */
void prs_lua_readlimits(lua_State *L, int idx, prs_limits *lim, const char *fn);

#endif
