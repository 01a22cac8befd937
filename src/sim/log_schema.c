/* log_schema.c — the column and metadata tables of prs_log_schema.h, the
 * helpers writers use to add them, and the schema 1 -> 2 upgrade on load.
 *
 * The tables are the documentation: prs.log.schema() returns them to Lua,
 * and a writer adds columns only through prs_log_schema_add, so a column
 * cannot be written without a unit and a sentence saying what it is. */
#include "prs_log_schema.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { S = PRS_LOG_W_SIM, R = PRS_LOG_W_RIG, P = PRS_LOG_W_SAMPLE };

const prs_log_column_info prs_log_columns[] = {
    {"t", "s", PRS_LOG_GROUP_TIME, S | R | P, "time since the start of the run (the sample's scheduled instant)"},
    {"t_rx", "s", PRS_LOG_GROUP_RX, R, "when the rig's loop received the sample's TPDOs (t plus the bus latency)"},
    {"s_cmd_%d", "m", PRS_LOG_GROUP_CMD_JOINT, S | R | P, "commanded slider position of axis i (IK of the commanded pose)"},
    {"motor_cmd_%d", "rad", PRS_LOG_GROUP_CMD_JOINT, S | R, "commanded motor angle of axis i (i_R s_cmd_i)"},
    {"s_%d", "m", PRS_LOG_GROUP_TRUE_JOINT, S, "true slider position of axis i (load side of the belt; simulation only)"},
    {"load_%d", "rad", PRS_LOG_GROUP_TRUE_JOINT, S, "true load-side angle of axis i (i_R s_i; simulation only)"},
    {"force_%d", "N", PRS_LOG_GROUP_TRUE_JOINT, S, "force of the manipulator on slider i (simulation only)"},
    {"s_enc_%d", "m", PRS_LOG_GROUP_ENC_JOINT, S | R, "slider position of axis i from the motor encoder (motor_i / i_R)"},
    {"motor_%d", "rad", PRS_LOG_GROUP_MOTOR, S | R, "measured motor angle of axis i (the encoder, quantised when it has counts)"},
    {"motor_vel_%d", "rad/s", PRS_LOG_GROUP_MOTOR, S | R, "motor angular velocity of axis i"},
    {"current_%d", "A", PRS_LOG_GROUP_MOTOR, S | R, "motor current of axis i (torque_i / k_T; noisy when the sim adds noise)"},
    {"torque_%d", "N m", PRS_LOG_GROUP_MOTOR, S | R, "motor torque of axis i (commanded by the loop, or reported by the drive)"},
    {"status_%d", "-", PRS_LOG_GROUP_DRIVE, R, "CiA 402 statusword of drive i"},
    {"pz_cmd", "m", PRS_LOG_GROUP_CMD_POSE, S | R | P, "commanded platform height"},
    {"psi_cmd", "rad", PRS_LOG_GROUP_CMD_POSE, S | R | P, "commanded platform tilt psi"},
    {"theta_cmd", "rad", PRS_LOG_GROUP_CMD_POSE, S | R | P, "commanded platform tilt theta"},
    {"pz", "m", PRS_LOG_GROUP_TRUE_POSE, S, "true platform height (FK of the true sliders s_i; simulation only)"},
    {"psi", "rad", PRS_LOG_GROUP_TRUE_POSE, S, "true platform tilt psi (simulation only)"},
    {"theta", "rad", PRS_LOG_GROUP_TRUE_POSE, S, "true platform tilt theta (simulation only)"},
    {"px", "m", PRS_LOG_GROUP_TRUE_POSE, S, "true parasitic platform x (simulation only)"},
    {"py", "m", PRS_LOG_GROUP_TRUE_POSE, S, "true parasitic platform y (simulation only)"},
    {"phi", "rad", PRS_LOG_GROUP_TRUE_POSE, S, "true parasitic platform rotation phi (simulation only)"},
    {"pz_enc", "m", PRS_LOG_GROUP_ENC_POSE, S | R, "platform height by FK of the encoder sliders s_enc_i (what a rig measures)"},
    {"psi_enc", "rad", PRS_LOG_GROUP_ENC_POSE, S | R, "platform tilt psi by FK of s_enc_i"},
    {"theta_enc", "rad", PRS_LOG_GROUP_ENC_POSE, S | R, "platform tilt theta by FK of s_enc_i"},
    {"px_enc", "m", PRS_LOG_GROUP_ENC_POSE, S | R, "parasitic x by FK of s_enc_i"},
    {"py_enc", "m", PRS_LOG_GROUP_ENC_POSE, S | R, "parasitic y by FK of s_enc_i"},
    {"phi_enc", "rad", PRS_LOG_GROUP_ENC_POSE, S | R, "parasitic rotation phi by FK of s_enc_i"},
    {"target_%d", "", PRS_LOG_GROUP_TARGET, R,
     "set-point sent to drive i (rad/s in csv, rad in csp, N m in cst: the rig sets the unit)"},
    {NULL, NULL, 0, 0, NULL}};

const prs_log_meta_info prs_log_meta_keys[] = {
    {"schema", S | R | P, "the log schema version (this table); absent = 1, mapped on load"},
    {"schema_from", S | R | P, "the schema a loaded log was written in, when it was mapped on load"},
    {"source", S | R, "who wrote the log: \"simulation\", \"rig\", \"rig (virtual bus, simulated drives)\""},
    {"prsh_version", S | R, "the prsh that wrote the log"},
    {"date", S | R, "UTC time the log was made (ISO 8601), stamped by the Lua binding"},
    {"profile", S | R | P, "the profile, described (prs_profile_describe)"},
    {"coupling", S, "plant coupling: coupled or decoupled"},
    {"sim.h", S, "simulation step (s)"},
    {"sim.control", S, "1 = cascaded control, 0 = motor torque zero"},
    {"sim.seed", S, "noise seed"},
    {"sim.current_noise", S, "rms noise added to current_i (A)"},
    {"sim.encoder_counts", S, "encoder counts per motor turn quantising motor_i (0 = ideal)"},
    {"model.elastic", S, "the flexure model"},
    {"model.%s", S, "every model parameter (prs_param_table)"},
    {"actuator%d.%s", S | R, "every actuator parameter of axis i (prs_actuator_param_table); the rig writes iR"},
    {"controller.%s", S | R, "every controller parameter (prs_controller_param_table); the rig writes kV, kff, kT"},
    {"drive.counts_per_rev", R, "encoder counts per motor turn the rig converts the drives' positions with (when the three axes agree)"},
    {"drive%d.counts_per_rev", R, "the same for axis i, written instead when the axes differ (a calibration's encoder scales applied)"},
    {"drivesim.counts_per_rev", R, "virtual bus: encoder counts per motor turn of the simulated drives (the machine's; prs.rig.open{sim = {counts_per_rev =}})"},
    {"drive.rated_torque", R, "the drives' rated torque (N m), the unit of their torque objects"},
    {"bus", R, "the CAN interface (\"vcan\" or a SocketCAN name)"},
    {"mode", R, "the drives' operation mode: csp, csv or cst"},
    {"period", R, "the rig's cycle (s)"},
    {"nodes", R, "the three CANopen node ids"},
    {"drives", R, "identity of the three drives"},
    {"stats", R, "the real-time loop's statistics (cycles, jitter, ...)"},
    {"stopped", R, "why the run stopped early (absent when it ran to the end)"},
    {NULL, 0, NULL}};

/* Schema 1 -> 2. The rig measured only through the encoders, so its pose and
 * sliders were the encoder quantities; the simulation's were true. */
const prs_log_rename prs_log_schema_renames[] = {
    {"rig", "s_%d", "s_enc_%d"}, {"rig", "pz", "pz_enc"}, {"rig", "psi", "psi_enc"}, {"rig", "theta", "theta_enc"},
    {"rig", "px", "px_enc"},     {"rig", "py", "py_enc"}, {"rig", "phi", "phi_enc"}, {NULL, NULL, NULL}};

static int is_axis_pattern(const char *pat) { return strstr(pat, "%d") != NULL; }

/* name matches pattern "x_%d" with i in 1..3 (or equals it when no %d) */
static int match(const char *pat, const char *name, int *axis) {
  const char *d = strstr(pat, "%d");
  if (!d) return !strcmp(pat, name);
  size_t pre = (size_t)(d - pat);
  if (strncmp(pat, name, pre) || name[pre] < '1' || name[pre] > '3' || strcmp(name + pre + 1, d + 2)) return 0;
  if (axis) *axis = name[pre] - '0';
  return 1;
}

static void expand(char *out, size_t n, const char *pat, int axis) {
  const char *d = strstr(pat, "%d");
  if (!d)
    snprintf(out, n, "%s", pat);
  else
    snprintf(out, n, "%.*s%d%s", (int)(d - pat), pat, axis, d + 2);
}

int prs_log_schema_add(prs_log *log, prs_log_group group, unsigned writer) {
  int added = 0;
  for (const prs_log_column_info *c = prs_log_columns; c->name; c++) {
    if (c->group != group || !(c->writers & writer)) continue;
    int naxes = is_axis_pattern(c->name) ? 3 : 1;
    for (int i = 1; i <= naxes; i++) {
      char name[PRS_LOG_NAME_MAX + 1];
      expand(name, sizeof name, c->name, i);
      if (prs_log_add_column(log, name, c->unit) < 0) return -1;
      added++;
    }
  }
  return added;
}

int prs_log_schema_stamp(prs_log *log, const char *source) {
  char v[16];
  snprintf(v, sizeof v, "%d", PRS_LOG_SCHEMA_VERSION);
  if (prs_log_set_meta(log, "schema", v)) return -1;
  return source && prs_log_set_meta(log, "source", source) ? -1 : 0;
}

int prs_log_schema_params(prs_log *log, const char *prefix, const prs_param_info *t, const void *base) {
  for (; t->name; t++) {
    char k[96], v[40];
    snprintf(k, sizeof k, "%s%s", prefix, t->name);
    snprintf(v, sizeof v, "%.17g", prs_param_get(t, base));
    if (prs_log_set_meta(log, k, v)) return -1;
  }
  return 0;
}

const prs_log_column_info *prs_log_schema_find(const char *name) {
  for (const prs_log_column_info *c = prs_log_columns; c->name; c++)
    if (match(c->name, name, NULL)) return c;
  return NULL;
}

int prs_log_schema_version(const prs_log *log) {
  const char *v = prs_log_get_meta(log, "schema");
  if (!v) return 1;
  char *end;
  long n = strtol(v, &end, 10);
  return end != v && !*end && n > 0 && n < 1000000 ? (int)n : -1;
}

/* the rig's schema-1 "config" string: "kV=0.5 kff=1 counts_per_rev=4096 ..." */
static int split_config(prs_log *log, const char *cfg) {
  static const struct {
    const char *word, *key;
  } map[] = {{"kV", "controller.kV"},
             {"kff", "controller.kff"},
             {"counts_per_rev", "drive.counts_per_rev"},
             {"iR", "actuator%d.iR"},
             {"rated_torque", "drive.rated_torque"}};
  char *copy = malloc(strlen(cfg) + 1);
  if (!copy) return -1;
  strcpy(copy, cfg);
  int rc = 0;
  char *save = NULL;
  for (char *tok = strtok_r(copy, " ", &save); tok && !rc; tok = strtok_r(NULL, " ", &save)) {
    char *eq = strchr(tok, '=');
    if (!eq) continue;
    *eq = 0;
    for (size_t k = 0; k < sizeof map / sizeof map[0]; k++) {
      if (strcmp(tok, map[k].word)) continue;
      for (int i = 1; i <= (is_axis_pattern(map[k].key) ? 3 : 1) && !rc; i++) {
        char key[64];
        expand(key, sizeof key, map[k].key, i);
        rc = prs_log_set_meta(log, key, eq + 1);
      }
    }
  }
  free(copy);
  return rc;
}

prs_status prs_log_schema_upgrade(prs_log *log, prs_error *err) {
  int v = prs_log_schema_version(log);
  if (v < 0) return prs_fail(err, PRS_EINVAL, "schema = \"%s\" is not a version number", prs_log_get_meta(log, "schema"));
  if (v > PRS_LOG_SCHEMA_VERSION)
    return prs_fail(err, PRS_EINVAL, "schema %d is newer than this prsh reads (%d): upgrade prsh", v,
                    PRS_LOG_SCHEMA_VERSION);
  const char *source = prs_log_get_meta(log, "source");
  if (v == PRS_LOG_SCHEMA_VERSION || !source) return PRS_OK;
  /* renames first, all checked, so a log is either mapped whole or untouched */
  int from[64], n = 0;
  char to[64][PRS_LOG_NAME_MAX + 1];
  for (int c = 0; c < prs_log_cols(log); c++) {
    const char *name = prs_log_name(log, c);
    for (const prs_log_rename *r = prs_log_schema_renames; r->old_name; r++) {
      int axis = 1;
      if (r->source_prefix && strncmp(source, r->source_prefix, strlen(r->source_prefix))) continue;
      if (!match(r->old_name, name, &axis)) continue;
      if (n == 64) return prs_fail(err, PRS_EINVAL, "more than 64 columns to rename");
      expand(to[n], sizeof to[n], r->new_name, axis);
      if (prs_log_find(log, to[n]) >= 0)
        return prs_fail(err, PRS_EINVAL, "schema 1 column %s maps to %s, which the log already has", name, to[n]);
      from[n++] = c;
      break;
    }
  }
  for (int k = 0; k < n; k++)
    if (prs_log_rename_column(log, from[k], to[k])) return prs_fail(err, PRS_ENOMEM, "out of memory renaming columns");
  const char *cfg = prs_log_get_meta(log, "config");
  if (cfg && split_config(log, cfg)) return prs_fail(err, PRS_ENOMEM, "out of memory splitting config");
  if (prs_log_set_meta(log, "schema_from", "1") || prs_log_schema_stamp(log, NULL))
    return prs_fail(err, PRS_ENOMEM, "out of memory stamping the schema");
  return PRS_OK;
}
