/* prs_log_schema.h — the one definition of what a prsh log's columns and
 * metadata keys mean, for every writer (the simulation, the rig, p:sample).
 *
 * Why one table: a simulated log and a measured log are compared column by
 * column, so a name must mean the same quantity whoever wrote it. Schema 1
 * (no "schema" key; prsh before 0.2) used `pz` and `s_i` for the true pose
 * and slider in a simulation but for the direct kinematics of the motor
 * encoders in a rig log, and prs.compare scored one against the other. Here
 * the true quantities keep the short names (pz, s_1) and the quantities a
 * machine can measure carry `_enc` (pz_enc, s_enc_1: from the motor
 * encoders through the transmission and the FK). The simulation writes both;
 * the rig writes only what it measures. Each column says which writers
 * produce it (PRS_LOG_W_*), so prs_log_schema_add(log, group, writer) adds
 * exactly the columns that writer owns in that group.
 *
 * Logs written without a "schema" key load through prs_log_schema_upgrade
 * (called by prs_log_load_csv): old names are mapped to new ones by the
 * table prs_log_schema_renames (which depends on who wrote the log: meta
 * "source"), and the rig's packed "config" string is split into the keys
 * below. */
#ifndef PRS_LOG_SCHEMA_H
#define PRS_LOG_SCHEMA_H

#include "prs_error.h"
#include "prs_log.h"
#include "prs_names.h"

#ifdef __cplusplus
extern "C" {
#endif

/* stored as meta "schema" = "2" */
#define PRS_LOG_SCHEMA_VERSION 2

/* who writes a column (bit set) */
enum {
  PRS_LOG_W_SIM = 1,    /* prs.sim.run (src/sim/sim.c) */
  PRS_LOG_W_RIG = 2,    /* rig:run, rig:move_to (src/rig) */
  PRS_LOG_W_SAMPLE = 4, /* p:sample (the profile alone) */
};

/* column groups, in the order a log lists them */
typedef enum {
  PRS_LOG_GROUP_TIME,       /* t */
  PRS_LOG_GROUP_RX,         /* t_rx: when the rig received the sample */
  PRS_LOG_GROUP_CMD_JOINT,  /* s_cmd_i, motor_cmd_i */
  PRS_LOG_GROUP_TRUE_JOINT, /* s_i, load_i, force_i: only a simulation knows them */
  PRS_LOG_GROUP_ENC_JOINT,  /* s_enc_i: the slider as the motor encoder sees it */
  PRS_LOG_GROUP_MOTOR,      /* motor_i, motor_vel_i, current_i, torque_i */
  PRS_LOG_GROUP_DRIVE,      /* status_i (rig) */
  PRS_LOG_GROUP_CMD_POSE,   /* pz_cmd, psi_cmd, theta_cmd */
  PRS_LOG_GROUP_TRUE_POSE,  /* pz, psi, theta, px, py, phi */
  PRS_LOG_GROUP_ENC_POSE,   /* pz_enc, ... phi_enc: FK of s_enc_i */
  PRS_LOG_GROUP_TARGET,     /* target_i: the set-point sent to the drive (rig) */
  PRS_LOG_NGROUPS
} prs_log_group;

typedef struct {
  const char *name;    /* "pz", or a pattern "s_%d" for the three axes */
  const char *unit;    /* SI; "" = mode-dependent (target_i: the rig sets it) */
  prs_log_group group;
  unsigned writers;    /* PRS_LOG_W_* bits */
  const char *doc;     /* one sentence: what the quantity is */
} prs_log_column_info;

/* every column of the schema, ended by {NULL}. */
extern const prs_log_column_info prs_log_columns[];

typedef struct {
  const char *key; /* "controller.kV", or a pattern "actuator%d.iR" */
  unsigned writers;
  const char *doc;
} prs_log_meta_info;
/* every metadata key of the schema, ended by {NULL}. Parameter sets are
 * stamped whole by prs_log_schema_params ("model.<name>", "actuator<i>.<name>",
 * "controller.<name>" for every entry of their prs_param_info table). */
extern const prs_log_meta_info prs_log_meta_keys[];

/* Adds the columns of group that writer produces, in table order (per-axis
 * columns expanded _1.._3). Returns how many were added (0: the writer has
 * none in that group), or -1 (out of memory, rows already present, a name
 * taken). A writer adds its groups in prs_log_group order. */
int prs_log_schema_add(prs_log *log, prs_log_group group, unsigned writer);
/* Stamps "schema" = PRS_LOG_SCHEMA_VERSION and "source". 0 or -1. */
int prs_log_schema_stamp(prs_log *log, const char *source);
/* Stamps every entry of a double-valued parameter table as
 * "<prefix><name>" = %.17g (prefix "model.", "actuator1.", "controller.").
 * 0 or -1. */
int prs_log_schema_params(prs_log *log, const char *prefix, const prs_param_info *table, const void *base);

/* The schema entry for a column name (per-axis names matched against their
 * pattern), or NULL when the name is not a schema column (a user's own). */
const prs_log_column_info *prs_log_schema_find(const char *name);
/* The "schema" version of a log: the stored number, or 1 when absent. */
int prs_log_schema_version(const prs_log *log);

/* Schema 1 -> 2: old name -> new name, for logs whose meta "source" starts
 * with source_prefix (NULL = every log). Ended by {NULL}. */
typedef struct {
  const char *source_prefix;
  const char *old_name, *new_name; /* patterns "s_%d" -> "s_enc_%d" allowed */
} prs_log_rename;
extern const prs_log_rename prs_log_schema_renames[];

/* Brings a log without a "schema" key (written by prsh before the schema,
 * recognised by its "source" key) to the current schema in place: renames
 * columns by prs_log_schema_renames, splits the rig's "config" string into
 * controller.kV, controller.kff, drive.counts_per_rev, actuator<i>.iR,
 * drive.rated_torque, and stamps "schema" and "schema_from" = "1". A log
 * without "source" (any CSV) and a log already at the schema are left as
 * they are. A newer schema than this prsh knows is an error (PRS_EINVAL). */
prs_status prs_log_schema_upgrade(prs_log *log, prs_error *err);

#ifdef __cplusplus
}
#endif
#endif
