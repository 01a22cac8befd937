/* lrig.c — prs.rig: the three-axis machine from Lua.
 *
 *   rig = prs.rig.open{bus = "virtual" | "socketcan:can0", nodes = {1,2,3},
 *                      mode = "csv" | "csp" | "cst", period = 5*ms, model = m, ...}
 *
 * With no bus named the rig runs on the virtual bus with the drive
 * simulator attached, so every script runs on any machine; the real bus is
 * always named explicitly. Every option is checked by name. A rig registers
 * with the shell's interrupt registry: Ctrl-C quick-stops the machine from
 * the signal handler itself (prs_rig_halt is async-signal-safe), before Lua
 * even sees the interrupt, and a run in progress returns its log so far.
 * rig:run and rig:move_to return the log first and, when the run was
 * stopped, the reason second and its kind third ("emcy", "interrupted",
 * ...): the samples up to a stop are never lost.
 *
 * Every way the host stops is handled here: Ctrl-C, SIGTERM, SIGHUP,
 * SIGQUIT and os.exit reach on_signal (the quick stop, at once) and then
 * on_return (disable); a run they interrupt writes the log recorded so far
 * to the run directory ($PRSH_RUN_DIR, default ./prsh-runs/) as
 * <UTC time>-<why>.csv and says where on stderr. The garbage collector (a
 * script that ends or fails with the rig enabled, closing the shell) does
 * the same with the last run's log. */
#include "llog.h"
#include "lrig.h"
#include "prs_interrupt.h"
#include "prs_lua.h"
#include "prs_rig.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#define PRS_RIG_MT "prs.rig"

typedef struct {
  prs_rig *r;
  int intr; /* interrupt registry handle */
  unsigned long intr_seen;
  volatile int in_run, interrupted; /* for on_return's message */
  size_t last_rows;
  prs_log *last_log;  /* the last run's log, owned by the Lua log in user value 1 (valid until lua_close) */
  int last_saved;     /* it is on disk already */
  char last_path[512];
  prs_progress line;  /* the progress line of a run or move (rig_progress_*) */
  int line_on;
  uint64_t line_c0, line_missed0;
  double line_period;
} lrig;

static lrig *checkrig(lua_State *L) {
  lrig *u = luaL_checkudata(L, 1, PRS_RIG_MT);
  if (!u->r) luaL_error(L, "rig: already closed");
  return u;
}


/* ---- the run directory -------------------------------------------------- */

/* why the host stopped, as a file name part */
static const char *reason_word(int why) {
  return why == 0 ? "SIGINT" : why == PRS_INTERRUPT_EXIT ? "exit" : prs_interrupt_reason_name(why);
}

/* Writes lg to $PRSH_RUN_DIR (default ./prsh-runs) as <UTC>-<why>.csv and
 * says where on stderr. 0 on success. */
static int save_run_log(lrig *u, prs_log *lg, const char *why) {
  const char *dir = getenv("PRSH_RUN_DIR");
  if (!dir || !*dir) dir = "prsh-runs";
  if (mkdir(dir, 0777) && errno != EEXIST) {
    fprintf(stderr, "prsh rig: cannot create the run directory %s (%s): the log of the run is NOT saved\n", dir,
            strerror(errno));
    return -1;
  }
  char stamp[32];
  time_t now = time(NULL);
  struct tm tmv;
  gmtime_r(&now, &tmv);
  strftime(stamp, sizeof stamp, "%Y%m%dT%H%M%S", &tmv);
  char path[sizeof u->last_path];
  struct stat st;
  snprintf(path, sizeof path, "%s/%s-%s.csv", dir, stamp, why);
  for (int k = 2; k < 100 && stat(path, &st) == 0; k++) snprintf(path, sizeof path, "%s/%s-%s-%d.csv", dir, stamp, why, k);
  prs_error err;
  if (prs_log_save_csv(lg, path, &err)) {
    fprintf(stderr, "prsh rig: cannot write %s (%s): the log of the run is NOT saved\n", path, err.msg);
    return -1;
  }
  snprintf(u->last_path, sizeof u->last_path, "%s", path);
  u->last_saved = 1;
  fprintf(stderr, "prsh rig: %s: the log of the run (%zu samples) is saved in %s\n", why, prs_log_rows(lg), path);
  return 0;
}

static void on_signal(void *ctx) {
  lrig *u = ctx;
  if (u->r) prs_rig_halt_kind(u->r, PRS_RIG_STOP_INTERRUPTED);
  if (u->in_run) u->interrupted = 1;
}

/* After the interrupted chunk unwound (Ctrl-C, a signal, os.exit): the
 * drives disabled, the log on disk, and where it is said. */
static void on_return(void *ctx) {
  lrig *u = ctx;
  int why = prs_interrupt_reason();
  int was_enabled = u->r && prs_rig_enabled(u->r);
  if (was_enabled) {
    prs_error e;
    if (prs_rig_disable(u->r, &e)) fprintf(stderr, "prsh rig: disable after the stop: %s\n", e.msg);
  }
  /* a termination with the machine still in use: keep the last run's log */
  if (why && was_enabled && u->last_log && !u->last_saved) save_run_log(u, u->last_log, reason_word(why));
  if (!u->interrupted) {
    if (was_enabled) fprintf(stderr, "prsh rig: %s: quick stop on all axes, drives disabled\n", reason_word(why));
    return;
  }
  u->interrupted = 0;
  const char *msg = u->r ? prs_rig_stop_message(u->r) : "";
  fprintf(stderr, "rig: %s: %s\n", reason_word(why), *msg ? msg : "quick stop on all axes");
  fprintf(stderr, "rig: drives disabled; the log of the interrupted run (%zu samples) is rig:last_log()%s%s\n",
          u->last_rows, u->last_saved ? " and " : "", u->last_saved ? u->last_path : "");
}

/* ---- options ----------------------------------------------------------- */


static void read_sub(lua_State *L, int t, const char *k, const prs_param_info *table, void *base, const char *fn) {
  lua_getfield(L, t, k);
  prs_lua_optset set = {table, base};
  prs_lua_readopts(L, -1, fn, k, &set, 1, NULL);
  lua_pop(L, 1);
}

static int l_open(lua_State *L) {
  /* the options that are not scalars of prs_rig_cfg_table */
  static const char *const extra[] = {"bus", "nodes", "mode", "model", "counts_per_rev", "sign", "offset",
                                      "rated_torque", "limits", "sim", "quantise", "seed", "plant", NULL};
  const char *fn = "prs.rig.open";
  prs_rig_cfg c;
  prs_rig_cfg_default(&c);
  prs_model model;
  prs_params pp;
  prs_params_default(&pp);
  prs_model_init(&model, &pp, NULL);
  if (!lua_isnoneornil(L, 1)) {
    luaL_checktype(L, 1, LUA_TTABLE);
    prs_lua_optset set = {prs_rig_cfg_table, &c};
    prs_lua_readopts(L, 1, fn, NULL, &set, 1, extra);
    if (lua_getfield(L, 1, "bus") != LUA_TNIL) {
      if (lua_type(L, -1) != LUA_TSTRING) luaL_error(L, "%s: bus must be a string", fn);
      snprintf(c.bus, sizeof c.bus, "%s", lua_tostring(L, -1));
    }
    lua_pop(L, 1);
    if (lua_getfield(L, 1, "nodes") != LUA_TNIL) {
      double n[3];
      prs_lua_checkvec3(L, -1, n, "nodes");
      for (int i = 0; i < 3; i++) {
        if (n[i] != floor(n[i])) luaL_error(L, "%s: nodes must be integers", fn);
        c.nodes[i] = (int)n[i];
      }
    }
    lua_pop(L, 1);
    if (lua_getfield(L, 1, "mode") != LUA_TNIL) {
      const char *m = lua_tostring(L, -1);
      if (!m || prs_rig_mode_parse(m, &c.mode)) luaL_error(L, "%s: mode must be \"csv\", \"csp\" or \"cst\"", fn);
    }
    lua_pop(L, 1);
    if (lua_getfield(L, 1, "model") != LUA_TNIL) model = *prs_lua_checkmodel(L, -1);
    lua_pop(L, 1);
    double cpr[3] = {c.units[0].counts_per_rev, c.units[1].counts_per_rev, c.units[2].counts_per_rev};
    double sg[3] = {1, 1, 1}, off[3] = {0, 0, 0}, rt[3] = {c.units[0].rated_torque, c.units[1].rated_torque, c.units[2].rated_torque};
    prs_lua_optnum3(L, 1, "counts_per_rev", cpr, fn);
    prs_lua_optnum3(L, 1, "sign", sg, fn);
    prs_lua_optnum3(L, 1, "offset", off, fn);
    prs_lua_optnum3(L, 1, "rated_torque", rt, fn);
    for (int i = 0; i < 3; i++) {
      if (sg[i] != 1 && sg[i] != -1) luaL_error(L, "%s: sign[%d] must be 1 or -1", fn, i + 1);
      c.units[i].counts_per_rev = cpr[i];
      c.units[i].sign = (int)sg[i];
      c.units[i].offset = off[i];
      c.units[i].rated_torque = rt[i];
    }
    read_sub(L, 1, "limits", prs_limits_table, &c.limits, fn);
    read_sub(L, 1, "sim", prs_dsim_param_table, &c.sim, fn);
    c.sim.seed = (uint64_t)prs_lua_optnumfield(L, 1, "seed", (double)c.sim.seed, fn);
    if (lua_getfield(L, 1, "quantise") != LUA_TNIL) c.sim.quantise = lua_toboolean(L, -1);
    lua_pop(L, 1);
    /* after sim = {...}: a prs.model as plant takes the simulated actuator */
    if (lua_getfield(L, 1, "plant") != LUA_TNIL) {
      const prs_actuator_params act[3] = {c.sim.act, c.sim.act, c.sim.act};
      prs_lua_toplant(L, -1, act, &c.plant, fn, "plant");
      c.has_plant = 1;
    }
    lua_pop(L, 1);
  }
  lrig *u = lua_newuserdatauv(L, sizeof *u, 1); /* user value 1: the last run's log */
  memset(u, 0, sizeof *u);
  u->intr = -1;
  luaL_setmetatable(L, PRS_RIG_MT);
  prs_error e;
  u->r = prs_rig_open(&c, &model, &e);
  if (!u->r) return prs_lua_raise(L, fn, &e);
  prs_interrupt_handler h = {on_signal, on_return, u};
  u->intr = prs_interrupt_add(&h);
  return 1;
}

/* ---- operations -------------------------------------------------------- */

/* A rig call that retried an unconfirmed quick stop said so on stderr. */

static int l_enable(lua_State *L) {
  lrig *u = checkrig(L);
  prs_error e;
  if (prs_rig_enable(u->r, &e)) return prs_lua_raise(L, "rig:enable", &e);
  const char *w = prs_rig_warnings(u->r);
  if (!*w) return 0;
  lua_pushfstring(L, "rig:enable: warning: %s", w);
  return 1;
}

static int l_disable(lua_State *L) {
  lrig *u = checkrig(L);
  prs_error e;
  if (prs_rig_disable(u->r, &e)) return prs_lua_raise(L, "rig:disable", &e);
  return 0;
}

static int l_home(lua_State *L) {
  lrig *u = checkrig(L);
  prs_402_homing h;
  prs_402_homing_default(&h); /* method 37, as drive:home */
  prs_lua_optset set = {prs_402_homing_table, &h};
  prs_lua_readopts(L, 2, "rig:home", NULL, &set, 1, NULL);
  prs_error e;
  if (prs_rig_home(u->r, &h, &e)) return prs_lua_raise(L, "rig:home", &e);
  return 0;
}

/* The progress line of a run: the loop's cycles since the start at the
 * period are the run's own clock (on the lockstep virtual bus it runs
 * faster than the wall clock), and missed TPDOs are said as they come. */
static void rig_progress_begin(lrig *u, const char *what, double duration) {
  prs_rig_stats st;
  prs_rig_stats_get(u->r, &st);
  u->line_c0 = st.cycles;
  u->line_missed0 = st.missed_tpdo;
  u->line_period = prs_rig_config(u->r)->period;
  prs_progress_begin(&u->line, what, duration, "s");
  u->line_on = 1;
}

static void rig_progress_end(lrig *u) {
  if (u->line_on) prs_progress_end(&u->line);
  u->line_on = 0;
}

static int poll_interrupt(void *ud) {
  lrig *u = ud;
  if (u->line_on && u->line.on) {
    prs_rig_stats st;
    prs_rig_stats_get(u->r, &st);
    char extra[64] = "";
    if (st.missed_tpdo > u->line_missed0)
      snprintf(extra, sizeof extra, "%llu missed TPDO cycles", (unsigned long long)(st.missed_tpdo - u->line_missed0));
    prs_progress_update(&u->line, (double)(st.cycles - u->line_c0) * u->line_period, *extra ? extra : NULL);
  }
  return prs_interrupt_count() != u->intr_seen;
}

/* Keeps the columns named in opts.record (and t). */
static prs_log *select_columns(lua_State *L, prs_log *lg, int opts) {
  if (!opts || lua_getfield(L, opts, "record") == LUA_TNIL) {
    if (opts) lua_pop(L, 1);
    return lg;
  }
  int rt = lua_gettop(L);
  luaL_checktype(L, rt, LUA_TTABLE);
  int n = (int)luaL_len(L, rt), idx[256], m = 0;
  idx[m++] = 0;
  for (int i = 1; i <= n && m < 256; i++) {
    lua_geti(L, rt, i);
    const char *name = lua_tostring(L, -1);
    int c = name ? prs_log_find(lg, name) : -1;
    if (c < 0) {
      prs_log_free(lg);
      luaL_error(L, "rig:run: record: no column '%s' in the rig's log", name ? name : "?");
    }
    if (c != 0) idx[m++] = c;
    lua_pop(L, 1);
  }
  lua_pop(L, 1);
  prs_log *o = prs_log_new();
  for (int j = 0; j < m; j++) prs_log_add_column(o, prs_log_name(lg, idx[j]), prs_log_unit(lg, idx[j]));
  for (size_t k = 0; k < prs_log_meta_count(lg); k++)
    prs_log_set_meta(o, prs_log_meta_key(lg, k), prs_log_get_meta(lg, prs_log_meta_key(lg, k)));
  size_t rows = prs_log_rows(lg);
  prs_log_reserve(o, rows);
  double row[256];
  for (size_t k = 0; k < rows; k++) {
    for (int j = 0; j < m; j++) row[j] = prs_log_col(lg, idx[j])[k];
    prs_log_append(o, row);
  }
  prs_log_free(lg);
  return o;
}

static void stamp_date(prs_log *lg) {
  char buf[64];
  time_t now = time(NULL);
  struct tm tmv;
  gmtime_r(&now, &tmv);
  strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tmv);
  prs_log_set_meta(lg, "date", buf);
}

static int finish_run(lua_State *L, prs_status rc, prs_log *lg, const prs_error *e, const char *fn, int opts) {
  lrig *u = luaL_checkudata(L, 1, PRS_RIG_MT);
  u->in_run = 0;
  if (!lg) return prs_lua_raise(L, fn, e); /* refused before anything moved */
  stamp_date(lg);
  lg = select_columns(L, lg, opts);
  prs_lua_pushlog(L, lg); /* safe from an armed Ctrl-C hook (see llog.c) */
  u->last_rows = prs_log_rows(lg);
  u->last_log = lg;
  u->last_saved = 0;
  u->last_path[0] = 0;
  lua_pushvalue(L, -1);
  lua_setiuservalue(L, 1, 1); /* kept: Ctrl-C unwinds before the caller sees the result */
  if (rc == PRS_OK) return 1;
  prs_rig_stop_kind kind = prs_rig_stop_kind_get(u->r);
  /* interrupted (Ctrl-C, a signal, os.exit): the chunk unwinds next and
   * takes the returned log with it; on disk now */
  if (kind == PRS_RIG_STOP_INTERRUPTED) save_run_log(u, lg, reason_word(prs_interrupt_reason()));
  const char *msg = prs_rig_stop_message(u->r);
  lua_pushfstring(L, "%s: %s", fn, *msg ? msg : e->msg); /* the whole message, never cut */
  lua_pushstring(L, kind ? prs_rig_stop_kind_name(kind) : prs_status_name(e->code));
  return 3;
}

static int l_run(lua_State *L) {
  lrig *u = checkrig(L);
  prs_profile *p = prs_lua_checkprofile(L, 2);
  int opts = 0;
  if (!lua_isnoneornil(L, 3)) {
    static const char *const extra[] = {"record", NULL}; /* a path: no struct field */
    prs_lua_checkkeys(L, 3, "rig:run", extra);
    opts = 3;
  }
  prs_log *lg = NULL;
  prs_error e;
  u->intr_seen = prs_interrupt_count();
  u->in_run = 1;
  rig_progress_begin(u, "rig:run", prs_profile_duration(p));
  prs_status rc = prs_rig_run(u->r, p, poll_interrupt, u, &lg, &e);
  rig_progress_end(u);
  return finish_run(L, rc, lg, &e, "rig:run", opts);
}

static int l_move_to(lua_State *L) {
  lrig *u = checkrig(L);
  luaL_checktype(L, 2, LUA_TTABLE);
  prs_pose pose;
  prs_lua_checkpose(L, 2, prs_rig_model(u->r), &pose, "rig:move_to");
  double q[3] = {pose.pz, pose.psi, pose.theta};
  prs_rig_move_opts o;
  prs_rig_move_opts_default(&o);
  prs_lua_readparams(L, 3, prs_rig_move_table, &o, "rig:move_to", NULL);
  double time = o.time;
  if (!(time > 0)) return luaL_error(L, "rig:move_to: time = %f s, expected a positive number", time);
  prs_log *lg = NULL;
  prs_error e;
  u->intr_seen = prs_interrupt_count();
  u->in_run = 1;
  rig_progress_begin(u, "rig:move_to", time);
  prs_status rc = prs_rig_move_to(u->r, q, time, poll_interrupt, u, &lg, &e);
  rig_progress_end(u);
  return finish_run(L, rc, lg, &e, "rig:move_to", 0);
}

static int l_check(lua_State *L) {
  lrig *u = checkrig(L);
  prs_profile *p = prs_lua_checkprofile(L, 2);
  prs_violation v[64];
  int n = prs_rig_check(u->r, p, v, 64);
  if (n < 0) return luaL_error(L, "rig:check: the profile cannot be checked");
  lua_pushboolean(L, n == 0);
  if (n == 0) return 1;
  lua_createtable(L, n < 64 ? n : 64, 0);
  for (int i = 0; i < (n < 64 ? n : 64); i++) {
    lua_pushstring(L, v[i].msg);
    lua_rawseti(L, -2, i + 1);
  }
  return 2;
}

static int l_stop(lua_State *L) {
  lrig *u = checkrig(L);
  prs_error e;
  if (prs_rig_stop(u->r, &e) == PRS_OK) {
    lua_pushboolean(L, 1);
    return 1;
  }
  lua_pushboolean(L, 0);
  lua_pushfstring(L, "rig:stop: %s", *prs_rig_stop_message(u->r) ? prs_rig_stop_message(u->r) : e.msg);
  return 2;
}

static int l_status(lua_State *L) {
  lrig *u = checkrig(L);
  prs_rig_axis_status st[3];
  prs_error e;
  if (prs_rig_status(u->r, st, &e)) return prs_lua_raise(L, "rig:status", &e);
  const prs_rig_cfg *c = prs_rig_config(u->r);
  lua_createtable(L, 3, 2);
  for (int ax = 0; ax < 3; ax++) {
    lua_createtable(L, 0, 10);
    prs_lua_setfields(L, -1, (const prs_lua_field[]){PRS_LUA_INT("node", c->nodes[ax]),
        PRS_LUA_STR("state", prs_402_state_name((prs_402_state)st[ax].state)), PRS_LUA_INT("statusword", st[ax].status),
        PRS_LUA_NUM("s", st[ax].s), PRS_LUA_NUM("motor", st[ax].motor), PRS_LUA_NUM("motor_vel", st[ax].motor_vel),
        PRS_LUA_NUM("torque", st[ax].torque), PRS_LUA_INT("emcy_count", st[ax].emcy_count), {0}});
    if (st[ax].emcy_count) {
      char buf[96];
      snprintf(buf, sizeof buf, "0x%04X %s", st[ax].last_emcy.code, prs_emcy_text(st[ax].last_emcy.code));
      lua_pushstring(L, buf);
      lua_setfield(L, -2, "last_emcy");
    }
    if (st[ax].nmt >= 0) {
      lua_pushstring(L, prs_nmt_state_name(st[ax].nmt));
      lua_setfield(L, -2, "nmt");
    }
    lua_rawseti(L, -2, ax + 1);
  }
  lua_pushboolean(L, prs_rig_enabled(u->r));
  lua_setfield(L, -2, "enabled");
  const char *f = prs_rig_fault(u->r);
  if (*f) {
    lua_pushstring(L, f);
    lua_setfield(L, -2, "fault");
  }
  int unk[127];
  int nu = prs_rig_unknown_nodes(u->r, unk, 127);
  if (nu) {
    lua_createtable(L, nu, 0);
    for (int i = 0; i < nu; i++) {
      lua_pushinteger(L, unk[i]);
      lua_rawseti(L, -2, i + 1);
    }
    lua_setfield(L, -2, "unknown_nodes");
  }
  unsigned unc = prs_rig_unconfirmed(u->r);
  if (unc) {
    lua_newtable(L);
    int n = 0;
    for (int ax = 0; ax < 3; ax++)
      if (unc & 1u << ax) {
        lua_pushinteger(L, ax + 1);
        lua_rawseti(L, -2, ++n);
      }
    lua_setfield(L, -2, "unconfirmed");
  }
  luaL_setmetatable(L, LRIG_STATUS_MT);
  return 1;
}

static int l_pose(lua_State *L) {
  lrig *u = checkrig(L);
  prs_pose q;
  prs_error e;
  if (prs_rig_pose(u->r, &q, &e)) return prs_lua_raise(L, "rig:pose", &e);
  prs_lua_pushpose(L, &q);
  return 1;
}

/* Before the first cycle there is nothing to take a percentile of: n = 0
 * and the other fields nil (never NaN). */
static void histo_table(lua_State *L, const prs_histo *h) {
  lua_createtable(L, 0, 5);
  lua_pushinteger(L, (lua_Integer)h->n);
  lua_setfield(L, -2, "n");
  if (!h->n) return;
  lua_pushnumber(L, prs_histo_quantile(h, 0.5));
  lua_setfield(L, -2, "p50");
  lua_pushnumber(L, prs_histo_quantile(h, 0.99));
  lua_setfield(L, -2, "p99");
  lua_pushnumber(L, h->max);
  lua_setfield(L, -2, "max");
  lua_pushnumber(L, h->sum / (double)h->n);
  lua_setfield(L, -2, "mean");
}

static int l_stats(lua_State *L) {
  lrig *u = checkrig(L);
  prs_rig_stats s;
  prs_rig_stats_get(u->r, &s);
  lua_createtable(L, 0, 10);
  prs_lua_setfields(L, -1, (const prs_lua_field[]){PRS_LUA_INT("cycles", (lua_Integer)s.cycles),
      PRS_LUA_INT("missed_tpdo", (lua_Integer)s.missed_tpdo), PRS_LUA_INT("underruns", (lua_Integer)s.underruns),
      PRS_LUA_INT("missed_cycles", (lua_Integer)s.overruns),
      PRS_LUA_INT("samples_dropped", (lua_Integer)s.samples_dropped), {0}});
  histo_table(L, &s.jitter);
  lua_setfield(L, -2, "jitter");
  histo_table(L, &s.compute);
  lua_setfield(L, -2, "compute");
  lua_pushboolean(L, s.rt_fifo);
  lua_setfield(L, -2, "sched_fifo");
  lua_pushboolean(L, s.mem_locked);
  lua_setfield(L, -2, "mem_locked");
  lua_pushnumber(L, prs_rig_busload(u->r));
  lua_setfield(L, -2, "busload");
  return 1;
}

static int l_inject(lua_State *L) {
  lrig *u = checkrig(L);
  int node = (int)luaL_checkinteger(L, 2);
  const char *name = luaL_checkstring(L, 3);
  int f = prs_dsim_fault_parse(name);
  if (f < 0) return luaL_error(L, "rig:inject: unknown fault '%s' (no_heartbeat, no_sdo, silent, emcy, following_error, stuck_fault, clear)", name);
  prs_rig_inject_opts o;
  prs_rig_inject_opts_default(&o);
  prs_lua_readparams(L, 4, prs_rig_inject_table, &o, "rig:inject", NULL);
  prs_error e;
  if (prs_rig_inject_at(u->r, o.at, node, f, o.code, &e)) return prs_lua_raise(L, "rig:inject", &e);
  return 0;
}

static int l_measure(lua_State *L) {
  lrig *u = checkrig(L);
  prs_rig_measure_sigma sg;
  prs_rig_measure_sigma_default(&sg);
  uint64_t seed = 0;
  if (!lua_isnoneornil(L, 2)) {
    static const char *const allowed[] = {"sigma", "seed", NULL};
    prs_lua_checkkeys(L, 2, "rig:measure", allowed);
    if (lua_getfield(L, 2, "sigma") == LUA_TTABLE)
      prs_lua_readparams(L, -1, prs_rig_measure_sigma_table, &sg, "rig:measure", "sigma");
    else if (!lua_isnil(L, -1))
      return luaL_error(L, "rig:measure: sigma must be a table {pz=, psi=, theta=, px=, py=, phi=} (m, rad)");
    lua_pop(L, 1);
    double sd = prs_lua_optnumfield(L, 2, "seed", 0, "rig:measure");
    if (!(sd >= 0 && sd < 0x1p63) || sd != floor(sd)) return luaL_error(L, "rig:measure: seed must be an integer >= 0");
    seed = (uint64_t)sd;
  }
  const double sigma[6] = {sg.pz, sg.psi, sg.theta, sg.px, sg.py, sg.phi};
  prs_pose p;
  prs_error e;
  if (prs_rig_measure(u->r, sigma, seed, &p, &e)) return prs_lua_raise(L, "rig:measure", &e);
  prs_lua_pushpose(L, &p);
  return 1;
}

static int l_last_log(lua_State *L) {
  checkrig(L);
  lua_getiuservalue(L, 1, 1);
  return 1;
}

static int l_fault(lua_State *L) {
  lrig *u = checkrig(L);
  const char *f = prs_rig_fault(u->r);
  if (*f) lua_pushstring(L, f);
  else lua_pushnil(L);
  return 1;
}

static int l_close(lua_State *L) {
  lrig *u = luaL_checkudata(L, 1, PRS_RIG_MT);
  if (u->intr >= 0) prs_interrupt_remove(u->intr);
  u->intr = -1;
  if (u->r) prs_rig_close(u->r);
  u->r = NULL;
  u->last_log = NULL;
  return 0;
}

/* Collected (or a to-be-closed variable left, perhaps by an error) while
 * enabled: an unplanned end; the last run's log goes to disk first. The log
 * may have been finalized already (lua_close finalizes in reverse order of
 * creation): then its pointer is NULL and nothing is written. */
static int l_gc(lua_State *L) {
  lrig *u = luaL_checkudata(L, 1, PRS_RIG_MT);
  if (u->r && prs_rig_enabled(u->r)) {
    lua_getiuservalue(L, 1, 1);
    prs_log *lg = prs_lua_testlog(L, -1);
    lua_pop(L, 1);
    if (lg && lg == u->last_log && !u->last_saved) save_run_log(u, lg, "close");
    fprintf(stderr, "prsh rig: closed while enabled: drives disabled\n");
  }
  return l_close(L);
}

/* ---- rig:check_drives ---------------------------------------------------- */

static int l_check_drives(lua_State *L) {
  lrig *u = checkrig(L);
  prs_rig_protection p[3];
  int live = 0;
  prs_error e;
  if (prs_rig_check_drives(u->r, p, &live, &e)) return prs_lua_raise(L, "rig:check_drives", &e);
  lrig_push_checks(L, prs_rig_config(u->r), p, live);
  return 1;
}

static int l_recover(lua_State *L) {
  lrig *u = checkrig(L);
  prs_rig_recover_opts o;
  prs_rig_recover_opts_default(&o);
  prs_lua_readparams(L, 2, prs_rig_recover_table, &o, "rig:recover", NULL);
  prs_log *lg = NULL;
  prs_error e;
  u->intr_seen = prs_interrupt_count();
  u->in_run = 1;
  prs_status rc = prs_rig_recover(u->r, o.speed, o.margin, o.torque, poll_interrupt, u, &lg, &e);
  if (!lg) {
    u->in_run = 0;
    if (rc) return prs_lua_raise(L, "rig:recover", &e);
    return 0; /* nothing outside the stroke */
  }
  return finish_run(L, rc, lg, &e, "rig:recover", 0);
}

static int l_tostring(lua_State *L) {
  lrig *u = luaL_checkudata(L, 1, PRS_RIG_MT);
  if (!u->r) {
    lua_pushstring(L, "prs.rig (closed)");
    return 1;
  }
  const prs_rig_cfg *c = prs_rig_config(u->r);
  const char *f = prs_rig_fault(u->r);
  lua_pushfstring(L, "prs.rig %s, nodes %d %d %d, %s at %f ms, bus load %d%%, %s%s%s", c->bus, c->nodes[0],
                  c->nodes[1], c->nodes[2], prs_rig_mode_name(c->mode), c->period * 1e3,
                  (int)lround(prs_rig_busload(u->r) * 100), prs_rig_enabled(u->r) ? "enabled" : "disabled",
                  *f ? ", stopped: " : "", f);
  return 1;
}

static const prs_lua_fn methods[] = {
    {"enable", l_enable, "rig:enable() -> nil | warning",
     "Configures the drives by SDO (PDO mapping, mode, the model's limits as software position limits 0x607D and "
     "following-error window 0x6065, heartbeat 0x1017) and their own protection against a lost host: heartbeat "
     "consumer 0x1016 for the host's heartbeat (host_node, drive_hb_timeout_ms), 0x1029:01 = 0 (communication "
     "error -> pre-operational), 0x6007 = stop_option (3: quick stop) and the RPDO deadline 0x1400:05 "
     "(rpdo_timeout_ms) where the drive has it; reads every value back. Starts the host's heartbeat (its own "
     "thread, until close), enables the drives and starts the real-time loop holding position. Refused when an "
     "axis stands outside its stroke (rig:recover()) or a drive refuses a protection object (unless "
     "accept_unprotected = true: then the missing protection is returned as a warning)."},
    {"disable", l_disable, "rig:disable()", "Stops the loop and takes every drive to switch on disabled."},
    {"home", l_home, "rig:home([{method = 37, speed_switch=, speed_zero=, acceleration=, offset=, current_threshold=, timeout=}])",
     "CiA 402 homing (mode 6) on each axis, with drive:home's options and defaults (method 37: zero where it "
     "stands; EPOS4 current-threshold methods -1..-4 allowed). The homing zero is the model's home pose: afterwards "
     "rig:pose() is m:home(). Speeds in drive velocity units, offset in increments, current_threshold in mA, "
     "timeout in s."},
    {"move_to", l_move_to, "rig:move_to(pose, {time = 1}) -> log [, err, kind]",
     "Minimum-jerk (quintic) move from the measured pose to pose {pz=, psi=, theta=} (m, rad) in time s, checked "
     "with the model first; time up to max_duration (default 600 s, a prs.rig.open option). Ctrl-C stops it. It "
     "starts from the measured pose, so a move_to the pose the rig already holds is no hold: it moves again from "
     "a following error away; to hold, rig:run(prs.profile.dwell{at = pose, duration = T}).\n"
     "  rig:move_to{pz = 78*mm, psi = 0.2*deg}"},
    {"run", l_run, "rig:run(profile [, {record = {names}}]) -> log [, err, kind]",
     "Samples the profile once at the SYNC period (a prs.profile.fn is called once per sample), checks every "
     "sample with the model (stroke, flexures, speed, acceleration, singularity), refuses with the reasons, else "
     "streams exactly those samples and records. From a pose outside a flexure or singularity limit only a "
     "retreat runs: no exceedance grows or appears at any sample (the log's meta rig.retreat says so). Profiles longer than max_duration (default 600 s) are refused. A "
     "safety stop (following error, EMCY, heartbeat loss, NMT state change, bus-off, missed cycles, Ctrl-C, a "
     "signal) quick-stops all axes; the log up to that moment is returned with the reason (which axes confirmed "
     "the stop, which did not and what still protects them) and its kind: \"emcy\", \"heartbeat\", "
     "\"following_error\", \"drive_fault\", \"drive_state\", \"nmt\", \"link\", \"foreign_master\", "
     "\"missed_tpdo\", \"underrun\", \"overrun\", \"stroke\", \"profile\", \"interrupted\", \"stop\", "
     "\"range\". Interrupted by Ctrl-C or a signal, the log is also written to $PRSH_RUN_DIR "
     "(default ./prsh-runs) as <UTC time>-<why>.csv."},
    {"check", l_check, "rig:check(profile) -> true | false, reasons",
     "The virtual move alone: every pose of the profile against the rig's limits (stroke, flexures, speed, "
     "acceleration, singularity); each reason names the time, the axis, the value and the limit."},
    {"stop", l_stop, "rig:stop() -> true | false, msg",
     "Quick stop on all axes now; true when every drive confirmed it (statusword: quick stop active, switch on "
     "disabled or fault), else false and the axes that did not."},
    {"status", l_status, "rig:status() -> {{node, state, statusword, s, motor, motor_vel, torque, ...}, x3, enabled, fault, unconfirmed, unknown_nodes}",
     "Per-axis CiA 402 state, statusword (an integer; printed in hex), slider position (m, from the motor "
     "encoder), motor angle (rad), velocity (rad/s), torque (N m), EMCY count and last EMCY; unconfirmed lists "
     "the axes whose last quick stop was not confirmed (retried by this call); unknown_nodes the nodes the rig "
     "does not drive that sent EMCY, heartbeat or SDO frames."},
    {"pose", l_pose, "rig:pose() -> pose", "The measured pose through the direct kinematics."},
    {"stats", l_stats, "rig:stats() -> {cycles, missed_cycles, missed_tpdo, underruns, jitter = {n, p50, p99, max, mean}, compute = {...}, busload}",
     "The real-time loop's own measurements: wake-up jitter and compute time (s) as histogram percentiles, cycles "
     "missed, bus load. Before the first cycle jitter and compute have n = 0 and no other field (nil, never NaN)."},
    {"inject", l_inject, "rig:inject(node, fault [, {at = t, code = 0x2310}])",
     "Virtual rigs: schedules a fault in a simulated drive at time t (s) of the next run (at once when the rig is "
     "not enabled); any number may be pending: no_heartbeat, no_sdo, silent, emcy, following_error, stuck_fault, "
     "clear."},
    {"check_drives", l_check_drives, "rig:check_drives() -> {{node, heartbeat_consumer, comm_error, abort_option, rpdo_deadline_ms, heartbeat_ms, quick_stop_option, ok, missing}, x3, ok, source}",
     "Reads every drive's protection objects back (0x1016 entry for the host, 0x1029:01, 0x6007, 0x1400:05, 0x1017, "
     "0x605A) and says per axis what is missing. While the loop runs, the values read back at enable. Use it on a "
     "real drive to see what protects the machine when prsh or the link goes."},
    {"recover", l_recover, "rig:recover([{speed = 1*mm, margin = 0.1*mm, torque = 0.3}]) -> log [, err, kind]",
     "For an axis outside its stroke (enable refuses it): enables with the drives' torque limit 0x6072 at torque x "
     "rated, moves every axis that is outside back to margin inside its stroke at speed m/s (peak), allowing "
     "motion only toward the stroke, then disables and restores 0x6072. Nothing to do: returns nothing."},
    {"measure", l_measure, "rig:measure([{sigma = {pz=, psi=, theta=, px=, py=, phi=}, seed=}]) -> pose",
     "The platform pose as an instrument measures it. Virtual rig: the simulated machine's TRUE pose (the plant "
     "geometry of prs.rig.open{plant = model}, at the true slider positions), plus Gaussian noise of sigma per "
     "coordinate (m, rad; default 0) from a generator seeded by open's seed or by seed here. A real rig has no "
     "built-in instrument: an error says to supply the CMM's CSV.\n"
     "  pose = rig:measure{sigma = {pz = 1*um, psi = 2e-5, theta = 2e-5}}"},
    {"last_log", l_last_log, "rig:last_log() -> log | nil",
     "The log of the last run or move, also when Ctrl-C unwound the call that would have returned it."},
    {"fault", l_fault, "rig:fault() -> message | nil", "Why the loop last stopped, if it did."},
    {"close", l_close, "rig:close()",
     "Disables the drives, stops the host's heartbeat and closes the bus. Garbage collection does the same and, "
     "when the rig was still enabled, first writes the last run's log to $PRSH_RUN_DIR as <UTC time>-close.csv."},
    {NULL, NULL, NULL, NULL}};

static const prs_lua_fn funcs[] = {
    {"open", l_open,
     "prs.rig.open{bus=, nodes = {1,2,3}, mode = \"csv\"|\"csp\"|\"cst\", period = 5*ms, model = m, counts_per_rev=, gear=, "
     "pitch=, sign=, offset=, rated_torque=, kV=, kff=, limits = {...}, fe_window=, hb_ms=, hb_timeout=, bitrate=, busload_max=, max_missed=, tpdo_window=, sdo_timeout=, rt_priority=, realtime=, "
     "host_node = 127, host_hb_ms = 20, drive_hb_timeout_ms = 100, rpdo_timeout_ms = 100, stop_option = 3, accept_unprotected = false, stop_timeout = 0.5, max_duration = 600, sim = {...}, plant = p} -> rig",
     "Opens the machine. Without bus (or bus = \"virtual\") the drive simulator is attached on the virtual bus "
     "(sim = {coulomb=, kt_neg=, torque_noise=, stroke=, quantise=, h=, ...}: prs.drivesim.attach's names); the "
     "real bus is named explicitly (\"socketcan:can0\"). Drive position 0 is the model's home pose (offset = the "
     "encoder's offset from it, rad). counts_per_rev, sign, offset and rated_torque (one number or one per axis) are "
     "the host's conversion of the drives' counts, which a calibration's encoder scales change "
     "(prs.calib.rig_options); on the virtual bus the simulated drives are the machine and count with their own "
     "sim = {counts_per_rev = 4096}; a conversion more than 10% from it (not a calibration's scale) is refused, naming the "
     "fix. Refuses a period whose bus load exceeds 70%. The drives' own protection "
     "(rig:enable): the host heartbeats as node host_node every host_hb_ms; each drive stops by itself "
     "(stop_option: 0 none, 1 fault, 2 disable voltage, 3 quick stop) drive_hb_timeout_ms after the host's last "
     "heartbeat, and after rpdo_timeout_ms without a setpoint (0: not configured). A quick stop is confirmed "
     "within stop_timeout s. Runs longer than max_duration s are refused. plant (virtual bus): the simulated "
     "machine the drives move, hidden from the controller's model (rig:measure sees its true pose): a prs.plant "
     "(geometry, actuators, effects; the same plant code as prs.sim{plant = p}) or a prs.model (the as-built "
     "mechanism with sim's actuator).\n"
     "  rig = prs.rig.open{model = prs.model()}; rig:enable()"},
    {NULL, NULL, NULL, NULL}};

int luaopen_prs_rig(lua_State *L) {
  static const luaL_Reg mm[] = {{"__gc", l_gc}, {"__close", l_gc}, {"__tostring", l_tostring}, {NULL, NULL}};
  prs_lua_newclass(L, PRS_RIG_MT, "rig:", methods, mm);
  lrig_report_open(L);
  lua_newtable(L);
  prs_lua_register(L, -1, "prs.rig.", funcs);
  prs_lua_doc_value(L, -1, "prs.rig", "prs.rig.open{...}", "The three-axis machine over CANopen (or its simulator).");
  return 1;
}
