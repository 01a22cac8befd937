/* lsim.c — prs.sim: the mechatronic simulation, its bandwidth and
 * frequency response, and its parameters, from Lua.
 *
 * Tables in, logs out. The options of a run are read by the one option
 * reader against the C name tables (prs_sim_opts_table,
 * prs_actuator_param_table, prs_controller_param_table, prs_limits_table),
 * so a misspelt "kV" or "i_mx" is an error naming the known keys, never a
 * silent default. Everything numerical is C (prs_sim_run, prs_freqresp_log,
 * prs_bandwidth_*); only a profile made from a Lua function calls back into
 * Lua, at each position sample. Profiles are lprofile.c, checks lcheck.c. */
#include "lcheck.h"
#include "prs_lua.h"
#include "prs_sim.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static const char *const ws_names[3] = {"pz", "psi", "theta"};

/* ---- simulation options ---------------------------------------------- */

typedef struct {
  prs_actuator_params act[3];
  prs_controller_params c;
  prs_sim_opts o;
} sim_setup;

static void read_setup(lua_State *L, int t, sim_setup *s, const char *fn, const char *const *extra_keys) {
  for (int i = 0; i < 3; i++) prs_actuator_params_default(&s->act[i]);
  prs_controller_params_default(&s->c);
  prs_sim_opts_default(&s->o);
  if (lua_isnoneornil(L, t)) return;
  luaL_checktype(L, t, LUA_TTABLE);
  /* the plain numbers and booleans by the option table; the rest by hand */
  static const char *const base[] = {"coupling", "limits", "seed", "actuator", "actuators", "controller"};
  const char *keys[40];
  int nk = 0;
  for (size_t k = 0; k < sizeof base / sizeof base[0]; k++) keys[nk++] = base[k];
  for (const char *const *e = extra_keys; e && *e && nk < 39; e++) keys[nk++] = *e;
  keys[nk] = NULL;
  prs_lua_optset set = {prs_sim_opts_table, &s->o};
  prs_lua_readopts(L, t, fn, NULL, &set, 1, keys);
  if (lua_getfield(L, t, "coupling") != LUA_TNIL) {
    const char *c = lua_tostring(L, -1);
    prs_error e;
    if (!c) luaL_error(L, "%s: coupling must be 'coupled' or 'decoupled'", fn);
    if (prs_coupling_parse(c, &s->o.coupling, &e)) prs_lua_raise(L, fn, &e);
  }
  lua_pop(L, 1);
  double seed = prs_lua_optnumfield(L, t, "seed", 1, fn);
  if (seed < 0 || seed != floor(seed) || seed > 9007199254740992.0) luaL_error(L, "%s: seed must be a non-negative integer", fn);
  s->o.seed = (unsigned long long)seed;
  lua_getfield(L, t, "limits");
  prs_lua_readlimits(L, -1, &s->o.limits, fn);
  lua_pop(L, 1);
  lua_getfield(L, t, "actuator");
  for (int i = 0; i < 3; i++) prs_lua_readparams(L, -1, prs_actuator_param_table, &s->act[i], fn, "actuator");
  lua_pop(L, 1);
  prs_lua_readactuators(L, t, s->act, fn);
  lua_getfield(L, t, "controller");
  prs_lua_readparams(L, -1, prs_controller_param_table, &s->c, fn, "controller");
  lua_pop(L, 1);
  prs_error e;
  for (int i = 0; i < 3; i++)
    if (prs_actuator_params_validate(&s->act[i], &e)) prs_lua_raise(L, fn, &e);
  if (prs_controller_params_validate(&s->c, &e)) prs_lua_raise(L, fn, &e);
}

/* The linearised loop (freqresp.c) is Fig. 4's: it has no SYNC delay, so
 * it refuses cia402_timing rather than answer for another loop. */
static void refuse_timing(lua_State *L, const sim_setup *s, const char *fn, const char *what) {
  if (s->o.cia402_timing)
    luaL_error(L, "%s: cia402_timing is not modelled by %s (the linearised loop applies the set-point at once); "
               "use method = \"sweep\", which simulates it", fn, what);
}

static void stamp_date(prs_log *lg) {
  char buf[40];
  time_t now = time(NULL);
  struct tm tm;
  if (gmtime_r(&now, &tm) && strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm)) prs_log_set_meta(lg, "date", buf);
}


static void sim_progress(void *ud, double t, double t_end) {
  prs_progress *line = ud;
  line->total = t_end;
  prs_progress_update(line, t, NULL);
}

/* a metrics-only run's result: one flat table of numbers, so that a study's
 * point function can return it as its metrics (prs.sweep wants numbers) */
static void push_metrics(lua_State *L, const prs_sim_metrics *mt) {
  lua_createtable(L, 0, 40);
  lua_pushnumber(L, mt->t_end);
  lua_setfield(L, -2, "t_end");
  lua_pushinteger(L, (lua_Integer)mt->samples);
  lua_setfield(L, -2, "samples");
  char k[32];
  for (int j = 0; j < 3; j++) {
    snprintf(k, sizeof k, "err_rms_%s", ws_names[j]);
    lua_pushnumber(L, mt->err_rms[j]);
    lua_setfield(L, -2, k);
    snprintf(k, sizeof k, "err_max_%s", ws_names[j]);
    lua_pushnumber(L, mt->err_max[j]);
    lua_setfield(L, -2, k);
  }
  const struct {
    const char *name;
    const double *v;
  } ax[] = {{"motor_err_rms", mt->motor_err_rms}, {"motor_err_max", mt->motor_err_max},
            {"torque_rms", mt->torque_rms},       {"torque_peak", mt->torque_peak},
            {"current_rms", mt->current_rms},     {"current_peak", mt->current_peak},
            {"force_peak", mt->force_peak}};
  for (size_t a = 0; a < sizeof ax / sizeof ax[0]; a++)
    for (int i = 0; i < 3; i++) {
      snprintf(k, sizeof k, "%s_%d", ax[a].name, i + 1);
      lua_pushnumber(L, ax[a].v[i]);
      lua_setfield(L, -2, k);
    }
  /* the largest over the axes, as a study ranks them */
  lua_pushnumber(L, fmax(mt->torque_peak[0], fmax(mt->torque_peak[1], mt->torque_peak[2])));
  lua_setfield(L, -2, "torque_peak");
  lua_pushnumber(L, fmax(mt->current_peak[0], fmax(mt->current_peak[1], mt->current_peak[2])));
  lua_setfield(L, -2, "current_peak");
}

/* prs.sim.run(m, profile [, opts]) -> log | metrics */
static int l_run(lua_State *L) {
  const char *fn = "prs.sim.run";
  const prs_model *m = prs_lua_checkmodel(L, 1);
  prs_profile *p = prs_lua_checkprofile(L, 2);
  sim_setup s;
  static const char *const plant_key[] = {"plant", "into", NULL};
  read_setup(L, 3, &s, fn, plant_key);
  prs_plant_desc plant; /* plant = a prs.plant, or a prs.model with the run's actuators */
  if (lua_istable(L, 3) && lua_getfield(L, 3, "plant") != LUA_TNIL) {
    prs_lua_toplant(L, -1, s.act, &plant, fn, "plant");
    s.o.plant = &plant;
  }
  lua_settop(L, 3);
  /* into = L: the run refills L's memory (index 4 keeps it) */
  if (lua_istable(L, 3) && lua_getfield(L, 3, "into") != LUA_TNIL) {
    if (!(s.o.into = prs_lua_testlog(L, 4)))
      return luaL_error(L, "%s: into must be a prs.log of an earlier run (got %s)", fn, luaL_typename(L, 4));
  }
  prs_sim_metrics mt;
  if (s.o.metrics_only) s.o.metrics = &mt;
  prs_log *lg = NULL;
  prs_error e;
  prs_violation v[PRS_LUA_MAXV];
  int nv = 0;
  prs_lua_cancel cancel;
  prs_lua_cancel_init(&cancel);
  s.o.cancel = prs_lua_cancelled;
  s.o.cancel_ud = &cancel;
  prs_progress line;
  prs_progress_begin(&line, "prs.sim", 0, "s simulated");
  s.o.progress = sim_progress;
  s.o.progress_ud = &line;
  prs_profile_ref(p); /* a Lua callback could drop the last Lua reference */
  prs_status rc = prs_sim_run(m, s.act, &s.c, p, &s.o, &lg, v, PRS_LUA_MAXV, &nv, &e);
  prs_progress_end(&line);
  prs_profile_free(p);
  if (rc) {
    if (nv > 0) {
      luaL_Buffer b;
      luaL_buffinit(L, &b);
      lua_pushfstring(L, "%s: profile refused (%d reason%s):", fn, nv, nv > 1 ? "s" : "");
      luaL_addvalue(&b);
      for (int k = 0; k < nv && k < PRS_LUA_MAXV; k++) {
        luaL_addstring(&b, "\n  ");
        luaL_addstring(&b, v[k].msg);
      }
      luaL_pushresult(&b);
      return lua_error(L);
    }
    return prs_lua_raise(L, fn, &e);
  }
  if (s.o.metrics_only) {
    push_metrics(L, &mt);
    return 1;
  }
  stamp_date(lg);
  if (s.o.into) lua_pushvalue(L, 4);
  else prs_lua_pushlog(L, lg);
  return 1;
}

static int l_sim_call(lua_State *L) {
  lua_remove(L, 1); /* the prs.sim table */
  return l_run(L);
}

/* opts.pose: a pose table through the one pose reader; absent = home */
static void opt_pose(lua_State *L, int t, const prs_model *m, double pose[3], const char *fn) {
  pose[0] = m->pz_home;
  pose[1] = pose[2] = 0;
  if (lua_getfield(L, t, "pose") != LUA_TNIL) {
    prs_pose q;
    prs_lua_checkpose(L, lua_gettop(L), m, &q, fn);
    pose[0] = q.pz, pose[1] = q.psi, pose[2] = q.theta;
  }
  lua_pop(L, 1);
}

/* prs.sim.bandwidth(m [, opts]) -> {pz, psi, theta, gain0 = {...}, method} */
static int l_bandwidth(lua_State *L) {
  const char *fn = "prs.sim.bandwidth";
  const prs_model *m = prs_lua_checkmodel(L, 1);
  static const char *const extra[] = {"method", "pose", "amp", NULL};
  sim_setup s;
  read_setup(L, 2, &s, fn, extra);
  double pose[3], amp[3] = {1e-6, 1e-5, 1e-5};
  const char *method = "linear";
  if (lua_istable(L, 2)) {
    opt_pose(L, 2, m, pose, fn);
    prs_lua_optaxes(L, 2, "amp", 0, amp, amp, fn, 0);
    if (lua_getfield(L, 2, "method") != LUA_TNIL) method = lua_tostring(L, -1);
    lua_pop(L, 1);
  } else {
    pose[0] = m->pz_home;
    pose[1] = pose[2] = 0;
  }
  if (!method || (strcmp(method, "linear") && strcmp(method, "sweep")))
    return luaL_error(L, "%s: method must be 'linear' or 'sweep'", fn);
  if (!strcmp(method, "linear")) refuse_timing(L, &s, fn, "method = \"linear\"");
  double bw[3], g0[3];
  prs_error e;
  prs_lua_cancel cancel;
  prs_lua_cancel_init(&cancel);
  s.o.cancel = prs_lua_cancelled;
  s.o.cancel_ud = &cancel;
  prs_status rc = !strcmp(method, "linear") ? prs_bandwidth_linear(m, s.act, &s.c, pose, s.o.h, bw, g0, &e)
                                            : prs_bandwidth_sweep(m, s.act, &s.c, pose, &s.o, amp, bw, g0, &e);
  if (rc) return prs_lua_raise(L, fn, &e);
  lua_createtable(L, 0, 5);
  lua_createtable(L, 0, 3);
  for (int j = 0; j < 3; j++) {
    lua_pushnumber(L, bw[j]);
    lua_setfield(L, -3, ws_names[j]);
    lua_pushnumber(L, g0[j]);
    lua_setfield(L, -2, ws_names[j]);
  }
  lua_setfield(L, -2, "gain0");
  lua_pushstring(L, method);
  lua_setfield(L, -2, "method");
  return 1;
}

/* prs.sim.freqresp(m [, {f = {...} | fmin=, fmax=, n=, pose=, ...}]) -> log */
static int l_freqresp(lua_State *L) {
  const char *fn = "prs.sim.freqresp";
  const prs_model *m = prs_lua_checkmodel(L, 1);
  static const char *const extra[] = {"pose", "f", "fmin", "fmax", "n", NULL};
  sim_setup s;
  read_setup(L, 2, &s, fn, extra);
  refuse_timing(L, &s, fn, "the frequency response");
  double pose[3] = {m->pz_home, 0, 0};
  double fmin = 0.5, fmax = 0, nn = 200;
  int nf = 0;
  double *f = NULL;
  if (lua_istable(L, 2)) {
    opt_pose(L, 2, m, pose, fn);
    fmin = prs_lua_optnumfield(L, 2, "fmin", fmin, fn);
    fmax = prs_lua_optnumfield(L, 2, "fmax", 0, fn);
    nn = prs_lua_optnumfield(L, 2, "n", nn, fn);
    if (lua_getfield(L, 2, "f") == LUA_TTABLE) {
      nf = (int)luaL_len(L, -1);
      f = lua_newuserdatauv(L, (size_t)(nf > 0 ? nf : 1) * sizeof(double), 0);
      for (int k = 0; k < nf; k++) {
        lua_geti(L, -2, k + 1);
        if (!lua_isnumber(L, -1)) luaL_error(L, "%s: f[%d] must be a number (Hz)", fn, k + 1);
        f[k] = lua_tonumber(L, -1);
        lua_pop(L, 1);
      }
    } else if (!lua_isnil(L, -1)) {
      luaL_error(L, "%s: f must be a table of frequencies (Hz)", fn);
    }
  }
  if (!f) {
    if (fmax == 0) fmax = 0.45 / s.c.T_pos; /* below the position loop's Nyquist */
    if (!(fmin > 0) || !(fmax > fmin) || nn < 2 || nn > 100000 || nn != floor(nn))
      return luaL_error(L, "%s: need 0 < fmin < fmax and an integer n >= 2 (got %f, %f, %f)", fn, fmin, fmax, nn);
    nf = (int)nn;
    f = lua_newuserdatauv(L, (size_t)nf * sizeof(double), 0);
    for (int k = 0; k < nf; k++) f[k] = fmin * pow(fmax / fmin, (double)k / (nf - 1));
  }
  prs_log *lg;
  prs_error e;
  if (prs_freqresp_log(m, s.act, &s.c, pose, s.o.h, nf, f, &lg, &e)) return prs_lua_raise(L, fn, &e);
  stamp_date(lg);
  prs_lua_pushlog(L, lg);
  return 1;
}

/* the parameters prs.sim runs with unless told otherwise */
static void defaults(prs_actuator_params *a, prs_controller_params *c, prs_limits *l) {
  prs_actuator_params_default(a);
  prs_controller_params_default(c);
  prs_limits_default(l);
}

/* prs.sim.params() -> {actuator = {...}, controller = {...}, limits = {...}} */
static int l_params(lua_State *L) {
  prs_actuator_params a;
  prs_controller_params c;
  prs_limits l;
  defaults(&a, &c, &l);
  lua_createtable(L, 0, 3);
  prs_lua_pushparams(L, prs_actuator_param_table, &a);
  lua_setfield(L, -2, "actuator");
  prs_lua_pushparams(L, prs_controller_param_table, &c);
  lua_setfield(L, -2, "controller");
  prs_lua_pushparams(L, prs_limits_table, &l);
  lua_setfield(L, -2, "limits");
  return 1;
}

/* prs.sim.describe() -> text: every parameter with unit and doc */
static int l_describe(lua_State *L) {
  luaL_Buffer b;
  luaL_buffinit(L, &b);
  prs_actuator_params a;
  prs_controller_params c;
  prs_limits l;
  defaults(&a, &c, &l);
  const struct {
    const char *title;
    const prs_param_info *t;
    const void *base;
  } groups[] = {{"actuator (per axis)", prs_actuator_param_table, &a},
                {"controller", prs_controller_param_table, &c},
                {"limits", prs_limits_table, &l}};
  for (size_t g = 0; g < 3; g++) {
    lua_pushfstring(L, "%s:\n", groups[g].title);
    luaL_addvalue(&b);
    for (const prs_param_info *pi = groups[g].t; pi->name; pi++) {
      char line[300];
      snprintf(line, sizeof line, "  %-14s %-12.6g %-10s %s\n", pi->name,
               *(const double *)((const char *)groups[g].base + pi->offset), pi->unit, pi->doc);
      luaL_addstring(&b, line);
    }
  }
  luaL_pushresult(&b);
  return 1;
}

static const prs_lua_fn sim_fns[] = {
    {"run", l_run,
     "prs.sim.run(m, profile [, {coupling = \"coupled\"|\"decoupled\", h = 0.5*ms, t_end=, log_dt=, control = true, "
     "check = true, limits = {...}, seed = 1, current_noise = 0, encoder_counts = 0, cia402_timing = false, "
     "sync_period = T_pos, max_steps = 1e7, "
     "max_rows = 2e6, actuator = {...}, actuators = {{...} x3}, controller = {...}, plant = p, fast = false, "
     "manipulator_every = T_pos/h, metrics_only = false, into = L}]) -> log | metrics",
     "The mechatronic simulation of Fig. 4: profile -> IK -> cascaded control (Fig. 6) -> actuators (60) with the "
     "manipulator's forces -> DK. Returns a prs.log in the log schema (prs.log.schema()): t, s_cmd_i, "
     "motor_cmd_i, the true s_i, load_i, force_i, the encoder slider s_enc_i = motor_i/iR, motor_i, motor_vel_i, "
     "current_i, torque_i, pz_cmd.., the true pose pz, psi, theta, px, py, phi and the pose a rig would measure "
     "(FK of s_enc_i) pz_enc, ..., phi_enc; metadata schema, controller.*, actuator<i>.*, model.*, sim.*. The profile is checked first (p:check) and refused with the reasons. "
     "cia402_timing = true runs the loop as the rig does on CiA 402 drives in CSV: the velocity set-point the "
     "position loop computes from the feedback at SYNC k takes effect at SYNC k+1 (every sync_period, default "
     "T_pos, which it must divide), and torque_i and current_i are logged as a TPDO samples them at the SYNC "
     "(the value held over the step before t); use it to compare with rig:run (torque fit 98 % on the virtual "
     "rig, 79 % without). Deterministic: the same "
     "inputs give the same log. prs.sim(m, p, opts) is the same. plant: the simulated machine (a prs.plant with its effects, or a prs.model "
     "with the run's actuators; default m with no effect): m, the IK and the checks stay the controller's. Limits: a run of more than max_steps = 1e7 steps "
     "(t_end/h: 5000 s at h = 0.5 ms) or a log of more than max_rows = 2e6 rows (~0.74 GB: 1000 s logged every "
     "step; log_dt = 5*ms logs 10x less) is refused before it starts; raise them in opts. t_end < 0 is refused. "
     "Ctrl-C stops the check and the run within a position period. "
     "fast = true: the fast mode (>= 1000x real time on Fig. 8): the manipulator's kinematics and dynamics are "
     "evaluated every manipulator_every steps (default T_pos/h = 10) and held between (the LTI core and the "
     "belt stay exact), the pose and encoder pose come from the Jacobians; on Fig. 8 it differs from the exact "
     "mode by 8e-8 rad of motor angle and 3e-7 N m of torque at most (doc/guide.md, 'Fast mode, metrics "
     "only, one log for many runs'). "
     "metrics_only = true keeps no log and returns a flat table of numbers computed during the run at the "
     "instants a log would hold (every log_dt): t_end, samples, err_rms_pz/psi/theta and err_max_* (true pose "
     "minus commanded), motor_err_rms_i, motor_err_max_i (encoder minus commanded motor angle), torque_rms_i, "
     "torque_peak_i, current_rms_i, current_peak_i, force_peak_i, and torque_peak, current_peak over the axes; "
     "a prs.sweep point can return it. into = L refills the log L of an earlier run in place (its memory "
     "reused: a study does not fault in a new log per point) and returns L; L's columns must be the "
     "simulation's, its rows and metadata are replaced (and emptied when the run fails).\n"
     "  L = prs.sim(m, prs.profile.sine{amp = {pz = 2*mm}, freq = 0.5, duration = 4})\n"
     "  r = prs.sim(m, p, {fast = true, metrics_only = true}) --> r.err_rms_pz, r.current_peak"},
    {"bandwidth", l_bandwidth,
     "prs.sim.bandwidth(m [, {method = \"linear\"|\"sweep\", pose = {pz=, psi=, theta=}, amp = {...}, h=, "
     "actuator=, controller=, coupling=}]) -> {pz=, psi=, theta= (Hz), gain0 = {...}}",
     "-3 dB bandwidth of each DOF, commanded to reached, relative to the static gain gain0: from the linearised "
     "sampled-data loop (exact ZOH, lifted over the position period) or from simulated small sines (amp default "
     "1 um / 10 urad). The two agree within 0.1 % with Table 1's values. cia402_timing = true (see prs.sim.run) "
     "only with method = \"sweep\": the linearised loop has no SYNC delay."},
    {"freqresp", l_freqresp,
     "prs.sim.freqresp(m [, {f = {...} | fmin = 0.5, fmax = 0.45/T_pos, n = 200, pose=, actuator=, controller=}]) -> log",
     "Frequency response of the linearised closed loop as a log: f (Hz), mag_pz, mag_psi, mag_theta (dB), "
     "phase_pz, ... (deg): the fundamental of the sampled loop's response, as a sine fit to a simulation "
     "measures it (meaningless at the position loop's Nyquist 1/(2 T_pos), where aliases coincide). "
     "prs.plot.bode(log) draws it. Refuses cia402_timing (the linearised loop has no SYNC delay)."},
    {"params", l_params, "prs.sim.params() -> {actuator = {...}, controller = {...}, limits = {...}}",
     "The defaults (SI). Actuator kt is ASSUMED (not in Table 1): belt 2e5 N/m reflected to the motor."},
    {"describe", l_describe, "prs.sim.describe() -> text", "Every simulation parameter with its default, unit and meaning."},
    {NULL, NULL, NULL, NULL}};

void prs_lua_open_sim(lua_State *L, int t) {
  t = lua_absindex(L, t);
  prs_lua_open_profile(L, t);
  lua_newtable(L);
  prs_lua_register(L, -1, "prs.sim.", sim_fns);
  prs_lua_setcall(L, -1, l_sim_call);
  prs_lua_doc_value(L, -1, "prs.sim", "prs.sim(m, profile [, opts]) -> log",
                    "The mechatronic simulation (prs.sim.run), its bandwidth, frequency response and parameters.");
  lua_setfield(L, t, "sim");
  prs_lua_open_check(L);
}
