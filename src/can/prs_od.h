/* prs_od.h — the slave side of CiA 301: an object dictionary over fields
 * the device owns, and an SDO server that answers from it.
 *
 * The dictionary is a sorted table of entries pointing into the device's
 * own struct (no copies, no allocation): reads and writes go straight to
 * the fields the device's logic uses. A single write hook lets the device
 * veto a write with an abort code (value range, PDO remapping rules,
 * device state) and react to it. The SDO server is a pure frame-in /
 * frame-out machine like the client, so it is tested byte for byte and
 * fuzzed. */
#ifndef PRS_OD_H
#define PRS_OD_H

#include "prs_can.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum { PRS_OD_U8 = 1, PRS_OD_I8, PRS_OD_U16, PRS_OD_I16, PRS_OD_U32, PRS_OD_I32, PRS_OD_STR } prs_od_type;
enum { PRS_OD_R = 1, PRS_OD_W = 2, PRS_OD_RW = 3, PRS_OD_MAP = 4 /* may be mapped to a PDO */ };

typedef struct {
  uint16_t index;
  uint8_t sub;
  uint8_t type;
  uint8_t access;
  uint16_t size; /* bytes: fixed for integers, capacity for strings */
  void *ptr;
} prs_od_entry;

/* Called before a write is stored: return 0 to accept (the value is then
 * stored and hook called again with stored = 1), or an SDO abort code. */
typedef uint32_t (*prs_od_hook)(void *ctx, const prs_od_entry *en, const uint8_t *data, size_t n, int stored);

typedef struct {
  prs_od_entry *e; /* sorted by (index, sub) */
  int n;
  prs_od_hook hook;
  void *ctx;
} prs_od;

int prs_od_type_size(int type); /* 0 for strings */
/* Sorts the entries; fails (naming it) on a duplicate (index, sub). */
int prs_od_init(prs_od *od, prs_od_entry *entries, int n, prs_od_hook hook, void *ctx, prs_can_err *e);
/* NULL when missing; *index_exists tells 0x06020000 from 0x06090011. */
const prs_od_entry *prs_od_find(const prs_od *od, uint16_t index, uint8_t sub, int *index_exists);
/* SDO semantics: return 0 or the abort code. Reads copy the little-endian
 * value (strings: their current length). */
uint32_t prs_od_read(const prs_od *od, uint16_t index, uint8_t sub, uint8_t *buf, size_t cap, size_t *n);
uint32_t prs_od_write(prs_od *od, uint16_t index, uint8_t sub, const uint8_t *data, size_t n);
/* Same, bypassing the access check (used when a PDO writes a mapped
 * object); the hook still runs. */
uint32_t prs_od_write_internal(prs_od *od, const prs_od_entry *en, const uint8_t *data, size_t n);

typedef struct {
  uint8_t active, upload, toggle;
  uint16_t index;
  uint8_t sub;
  size_t len, pos, size_indicated;
  uint8_t buf[256];
} prs_sdo_server;

/* Handles one request frame addressed to node (0x600 + node). Returns 1
 * when *rsp holds the response (or abort) to send on 0x580 + node. */
int prs_sdo_server_rx(prs_sdo_server *s, prs_od *od, uint8_t node, const prs_can_frame *req, prs_can_frame *rsp);

#ifdef __cplusplus
}
#endif
#endif
