/* prs_cia402.h — the CiA 402 drive profile on top of the master.
 *
 * Pure parts (statusword decoding, the controlword that takes a drive one
 * step toward a target state, unit conversions) are separate from the
 * drive object that talks to a node, so the state graph is tested against
 * the standard's tables without a bus. The drive object's operations are
 * blocking with a timeout per step: every controlword is followed by
 * reading the statusword until it shows the expected state, never by a
 * sleep; a step that does not arrive names the state it is stuck in. */
#ifndef PRS_CIA402_H
#define PRS_CIA402_H

#include "prs_canopen.h"
#include "prs_names.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
  PRS_402_NOT_READY = 0,       /* not ready to switch on */
  PRS_402_SWITCH_ON_DISABLED,
  PRS_402_READY,               /* ready to switch on */
  PRS_402_SWITCHED_ON,
  PRS_402_OPERATION_ENABLED,
  PRS_402_QUICK_STOP,          /* quick stop active */
  PRS_402_FAULT_REACTION,      /* fault reaction active */
  PRS_402_FAULT,
  PRS_402_UNKNOWN              /* statusword matches no state */
} prs_402_state;

prs_402_state prs_402_decode(uint16_t statusword);
/* "operation_enabled", ... (Lua names) */
const char *prs_402_state_name(prs_402_state s);
int prs_402_state_parse(const char *name, prs_402_state *out);

/* Controlword commands (CiA 402) */
enum {
  PRS_402_CW_DISABLE_VOLTAGE = 0x0000,
  PRS_402_CW_SHUTDOWN = 0x0006,
  PRS_402_CW_SWITCH_ON = 0x0007,
  PRS_402_CW_ENABLE_OPERATION = 0x000F,
  PRS_402_CW_QUICK_STOP = 0x0002,
  PRS_402_CW_FAULT_RESET = 0x0080 /* on a rising edge of bit 7 */
};

/* The controlword for the next transition from cur toward target.
 * Returns 1 and *cw (and *next, the state it should lead to), 0 when cur
 * == target, -1 when cur moves on its own (not ready, fault reaction: wait)
 * and -2 when target cannot be commanded (fault, not ready, unknown). */
int prs_402_next(prs_402_state cur, prs_402_state target, uint16_t *cw, prs_402_state *next);

/* Modes of operation (0x6060 / 0x6061) */
enum { PRS_402_PP = 1, PRS_402_VL = 2, PRS_402_PV = 3, PRS_402_PT = 4, PRS_402_HM = 6, PRS_402_IP = 7,
       PRS_402_CSP = 8, PRS_402_CSV = 9, PRS_402_CST = 10 };
const char *prs_402_mode_name(int mode); /* "csv", ... or "mode N" */
int prs_402_mode_parse(const char *name); /* -128 if unknown */

/* Drive units <-> SI at the motor shaft. */
typedef struct {
  double counts_per_rev;  /* encoder increments per motor revolution (e.g. 4 * 1024) */
  double vel_per_unit;    /* rad/s per velocity unit; 0 = increments/s (CiA default) */
  double rated_torque;    /* N m (0x6076 / 1000) — torque objects are per mille of it */
  int sign;               /* +1 or -1: drive direction vs the model's */
  double offset;          /* rad: model angle at drive position 0 */
} prs_402_units;

void prs_402_units_default(prs_402_units *u);
/* Names of the units' fields (counts_per_rev, rated_torque, sign, offset,
 * vel_per_unit) with their ranges, for bus:drive's options. */
extern const prs_param_info prs_402_units_table[]; /* NULL-terminated */
double prs_402_pos_to_si(const prs_402_units *u, int32_t counts);
/* Fails when the result does not fit an INT32 or x is not finite. */
int prs_402_pos_from_si(const prs_402_units *u, double rad, int32_t *counts, prs_can_err *e);
double prs_402_vel_to_si(const prs_402_units *u, int32_t v);
int prs_402_vel_from_si(const prs_402_units *u, double rad_s, int32_t *v, prs_can_err *e);
double prs_402_torque_to_si(const prs_402_units *u, int16_t permille);
int prs_402_torque_from_si(const prs_402_units *u, double nm, int16_t *permille, prs_can_err *e);

/* ---- a drive on the bus ---------------------------------------------- */
typedef struct {
  prs_co_master *m;
  uint8_t node;
  double step_timeout; /* s per state transition / mode change (default 0.5) */
  double poll;         /* s between statusword reads while waiting (default 2 ms) */
  uint16_t statusword; /* last read */
  uint16_t controlword; /* last written */
} prs_402_drive;

void prs_402_drive_init(prs_402_drive *d, prs_co_master *m, uint8_t node);
/* "timeout" (step_timeout) by name, for bus:drive's options. */
extern const prs_param_info prs_402_drive_table[]; /* NULL-terminated */
int prs_402_read_state(prs_402_drive *d, prs_402_state *s, prs_can_err *e);
int prs_402_write_cw(prs_402_drive *d, uint16_t cw, prs_can_err *e);
/* Any state to any commandable state, through the graph of CiA 402 (from
 * fault: a fault reset first). Each step waits on the statusword. */
int prs_402_to(prs_402_drive *d, prs_402_state target, prs_can_err *e);
/* Rising edge on bit 7, then waits until the fault bit is clear; when it
 * stays set, the error names the drive's error code (0x603F) and text. */
int prs_402_fault_reset(prs_402_drive *d, prs_can_err *e);
/* Writes 0x6060 and waits until 0x6061 shows it; the current mode succeeds
 * at once. */
int prs_402_set_mode(prs_402_drive *d, int mode, prs_can_err *e);
int prs_402_get_mode(prs_402_drive *d, int *mode, prs_can_err *e);

typedef struct {
  int method;              /* 0x6098 (EPOS4 current-threshold methods -1..-4 allowed) */
  int32_t speed_switch;    /* 0x6099:01, velocity units */
  int32_t speed_zero;      /* 0x6099:02 */
  uint32_t acceleration;   /* 0x609A (0 = leave) */
  int32_t offset;          /* 0x607C home offset, increments */
  uint16_t current_threshold_ma; /* 0x30B2 for methods -1..-4 (0 = leave) */
  double timeout;          /* s for the whole homing (default 20) */
} prs_402_homing;

/* The one set of homing names and defaults, for drive:home and rig:home
 * alike: method 37 (home on the current position, CiA 402; the simulated
 * drives and EPOS4 support it), speeds 2000/500 units, timeout 20 s. The
 * table's ranges are the objects' types (0x6099 INT32 speeds > 0, 0x609A
 * UINT32, 0x30B2 UINT16 mA). */
extern const prs_param_info prs_402_homing_table[]; /* NULL-terminated */
void prs_402_homing_default(prs_402_homing *h);

/* Mode 6, parameters, operation enabled, controlword bit 4 rising; waits
 * for "homing attained + target reached" (0x1400 in mask 0x3400) or an
 * error (bit 13). Leaves the drive in operation enabled, mode homing. */
int prs_402_home(prs_402_drive *d, const prs_402_homing *h, prs_can_err *e);
/* Quick stop from operation enabled; waits until the drive reports quick
 * stop active or switch on disabled (depends on 0x605A). */
int prs_402_quick_stop(prs_402_drive *d, prs_can_err *e);

#ifdef __cplusplus
}
#endif
#endif
