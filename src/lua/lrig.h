/* lrig.h — what lrig.c shares with lrig_report.c: the tables rig:status()
 * and rig:check_drives() return print readably at the prompt (statuswords
 * in hex, one line per axis); lrig.c builds the values, lrig_report.c the
 * words. Split so that lrig.c stays the binding's control flow. */
#ifndef PRS_LRIG_H
#define PRS_LRIG_H

#include "prs_rig.h"

#include <lua.h>

#define LRIG_STATUS_MT "prs.rig.status"
#define LRIG_CHECKS_MT "prs.rig.checks"

/* Registers the two metatables (their __tostring). */
void lrig_report_open(lua_State *L);
/* Pushes rig:check_drives()'s table for p (live: read now, else at enable). */
void lrig_push_checks(lua_State *L, const prs_rig_cfg *c, const prs_rig_protection p[3], int live);

#endif
