/* lcan.h — what the prs.can binding files share (private to src/lua/lcan*.c).
 *
 * prs.can is one module in six files, one concern each: lcan.c (the bus
 * object: open/close, master events, sleep/time/process/sync, stats),
 * lcan_sdo.c (typed SDO reads and writes), lcan_nmt.c (scan, NMT,
 * heartbeat, EMCY), lcan_pdo.c (PDO mapping and cyclic values),
 * lcan_drive.c (the CiA 402 drive object), lcan_candump.c (frames and
 * candump record files). Each file exports its documented functions as
 * prs_lua_fn arrays that luaopen_prs_can registers. */
#ifndef PRS_LCAN_H
#define PRS_LCAN_H

#include "prs_canopen.h"
#include "prs_cia402.h"
#include "prs_lua.h"
#include "prs_sdo_value.h"

#include <stdio.h>

#define PRS_LCAN_BUS_MT "prs.can.bus"
#define PRS_LCAN_DRIVE_MT "prs.can.drive"
#define PRS_LCAN_NEV 64

typedef struct {
  prs_pdo_map map;
  int valid;
  int slot; /* TPDO receive slot */
} prs_lcan_pdo;

typedef struct {
  prs_can_transport *t;
  prs_co_master *m;
  FILE *trace;
  prs_co_event ev[PRS_LCAN_NEV];
  int nev, lost_ev;
  prs_lcan_pdo rpdo[128][4], tpdo[128][4];
  unsigned long intr_seen; /* Ctrl-C count when the current call began */
} prs_lcan_bus;

typedef struct {
  prs_402_drive d;
  prs_402_units u;
} prs_lcan_drive;

/* The one check of each userdata: a bus at i, open when need_open (then
 * this call's Ctrl-C starts counting here; only close and __tostring take a
 * closed one); a drive at 1, whose bus must still be open when need_bus
 * (unit conversions and the node id do without). */
prs_lcan_bus *prs_lcan_checkbus(lua_State *L, int i, int need_open);
prs_lcan_drive *prs_lcan_checkdrive(lua_State *L, int need_bus);
/* A node id argument: 1..127, or 0..127 with allow0 (NMT broadcast). */
uint8_t prs_lcan_checknode(lua_State *L, int i, int allow0);
/* A type name argument of the SDO value codec, or an error naming fn. */
const prs_sdo_type *prs_lcan_checktype(lua_State *L, int i, const char *fn);
/* Hand queued master events to the Lua callbacks of the bus at bi. */
void prs_lcan_dispatch(lua_State *L, int bi);
/* Dispatch the events the failed call queued, then raise e as "fn: msg". */
int prs_lcan_raise(lua_State *L, int bi, const char *fn, const prs_error *e);
void prs_lcan_push_emcy(lua_State *L, uint8_t node, const prs_emcy *em);

/* the documented functions of each file, NULL-terminated */
extern const prs_lua_fn prs_lcan_sdo_bus_fns[], prs_lcan_sdo_can_fns[];
extern const prs_lua_fn prs_lcan_nmt_bus_fns[], prs_lcan_nmt_can_fns[];
extern const prs_lua_fn prs_lcan_pdo_bus_fns[];
extern const prs_lua_fn prs_lcan_drive_bus_fns[], prs_lcan_drive_fns[], prs_lcan_drive_can_fns[];
extern const prs_lua_fn prs_lcan_candump_bus_fns[], prs_lcan_candump_can_fns[];

#endif
