/* prs_lua.h — what the binding files share: the documented-function
 * registry and the prs.mat conversions.
 *
 * Every function a binding exports is registered with its documentation
 * (signature, units, example) in one prs_lua_fn array next to its C code,
 * so that help() can show it and a test can refuse a binding without help.
 * The docs live in the registry table PRS_LUA_DOCS, keyed by the function
 * value, each entry {name = "prs.model", sig = ..., doc = ...}. */
#ifndef PRS_LUA_H
#define PRS_LUA_H

#include <lauxlib.h>
#include <lua.h>

#include "prs_model.h"

#define PRS_LUA_DOCS "prs.docs"
#define PRS_MAT_MT "prs.mat"
#define PRS_MODEL_MT "prs.model"
#define PRS_POSE_MT "prs.pose"

typedef struct {
  const char *name; /* field name in the target table */
  lua_CFunction fn;
  const char *sig;  /* "m:ik{pz=, psi=, theta=} -> s" */
  const char *doc;  /* what it does, units, an example */
} prs_lua_fn;

/* Set fns into the table at index t (fields), record their docs under
 * "<prefix><name>" (prefix like "prs." or "m:"). */
void prs_lua_register(lua_State *L, int t, const char *prefix, const prs_lua_fn *fns);
/* Document a value already on the stack at idx (e.g. a table). */
void prs_lua_doc_value(lua_State *L, int idx, const char *name, const char *sig, const char *doc);

/* prs.mat: rows x cols doubles, row-major. */
typedef struct {
  int rows, cols;
  double d[];
} prs_mat;

prs_mat *prs_mat_push(lua_State *L, int rows, int cols); /* zeroed */
prs_mat *prs_mat_check(lua_State *L, int idx);
prs_mat *prs_mat_test(lua_State *L, int idx);
/* A 3-vector from a prs.mat (3x1 or 1x3) or a table of 3 numbers; errors
 * name argument arg and what it should be. All entries must be finite. */
void prs_lua_checkvec3(lua_State *L, int idx, double out[3], const char *what);
/* Optional 3-vector field of the table at t. Returns 0 when absent. */
int prs_lua_optfield3(lua_State *L, int t, const char *field, double out[3], const char *what);
void prs_mat_push3(lua_State *L, const double v[3]);
void prs_mat_pushrm(lua_State *L, int rows, int cols, const double *rm);

/* ---- one accessor per Lua type ----------------------------------------
 * Each userdata type is read by exactly one check function, defined beside
 * the type (lmodel.c, lprofile.c, llog.c, ...); no binding reaches into
 * another's layout. A check raises "bad argument #idx (prs.X expected)". */
const prs_model *prs_lua_checkmodel(lua_State *L, int idx); /* prs.model */
const prs_model *prs_lua_testmodel(lua_State *L, int idx);  /* or NULL */
/* A pose table {pz=, psi=, theta=} (px, py, phi accepted and ignored: they
 * follow from the constraints); missing pz is the model's home height,
 * missing angles are 0; unknown keys and non-finite values are errors naming
 * fn. pushpose pushes the full pose with the metatable that prints it. */
void prs_lua_checkpose(lua_State *L, int idx, const prs_model *m, prs_pose *q, const char *fn);
void prs_lua_pushpose(lua_State *L, const prs_pose *q);
/* prs_lua_checkpose that also hands back the pose's slider positions s:
 * the pose is completed by the inverse kinematics that gives them
 * (prs_ik_pose), so a caller that needs both (m:ik) runs it once. Returns
 * its status with err set (then px, py, phi are NaN, as checkpose leaves an
 * unreachable pose); the table's errors raise as in checkpose. */
prs_status prs_lua_checkpose_ik(lua_State *L, int idx, const prs_model *m, prs_pose *q, double s[3], prs_error *err,
                                const char *fn);
/* prs.plant (lplant.c): the simulated machine. toplant reads a prs.plant,
 * or a prs.model as the plant without effects with the actuators act
 * (NULL: Table 1's); anything else is an error "fn: key must be a
 * prs.model or a prs.plant". Returns 1 for a prs.plant, 0 for a model. */
#include "prs_plant.h"
const prs_plant_desc *prs_lua_checkplant(lua_State *L, int idx);
const prs_plant_desc *prs_lua_testplant(lua_State *L, int idx); /* or NULL */
int prs_lua_toplant(lua_State *L, int idx, const prs_actuator_params act[3], prs_plant_desc *out, const char *fn,
                    const char *key);
void prs_lua_open_plant(lua_State *L, int prs_table);
/* actuators = {{...}, {...}, {...}} of the table at t (one actuator's
 * parameters per axis, prs.sim's names) into act; act is left as it is when
 * absent. For prs.plant{} and prs.sim's options alike. */
void prs_lua_readactuators(lua_State *L, int t, prs_actuator_params act[3], const char *fn);
struct prs_profile;
struct prs_profile *prs_lua_checkprofile(lua_State *L, int idx); /* prs.profile */
/* Pushes a prs.profile that takes ownership of owned (lprofile.c). */
void prs_lua_pushprofile(lua_State *L, struct prs_profile *owned);
struct prs_log;
struct prs_log *prs_lua_checklog(lua_State *L, int idx); /* prs.log */
struct prs_log *prs_lua_testlog(lua_State *L, int idx);  /* or NULL */
/* Pushes a prs.log that takes ownership of owned (freed by __gc, also when
 * this call raises). Returns owned. */
struct prs_log *prs_lua_pushlog(lua_State *L, struct prs_log *owned);

/* ---- options: one reader ---------------------------------------------
 * Options arrive as a table whose keys are the names of C name tables
 * (prs_param_info, declared beside the struct they fill: prs_params,
 * prs_402_homing, prs_dsim_config, prs_rig_cfg, ...). prs_lua_readopts reads
 * the table at idx into every set: a key of sets[k].table goes into
 * sets[k].base, checked by type and range (prs_param_set); a key listed in
 * extra is left for the caller (tables, strings); any other key is an error
 * "fn: unknown option 'x' (known: ...)". what (may be NULL) names a nested
 * table in messages ("actuator", "limits", "sim"). A nil/absent idx reads
 * nothing. */
typedef struct {
  const prs_param_info *table;
  void *base;
} prs_lua_optset;
void prs_lua_readopts(lua_State *L, int idx, const char *fn, const char *what, const prs_lua_optset *sets, int nsets,
                      const char *const *extra);
/* The fields of base as a Lua table {name = value}. */
void prs_lua_pushparams(lua_State *L, const prs_param_info *table, const void *base);
/* ---- result tables -----------------------------------------------------
 * The fields of a result table as one list instead of a run of
 * push/setfield pairs, so that a result reads as what it holds:
 *   prs_lua_setfields(L, -1, (const prs_lua_field[]){PRS_LUA_NUM("delay", d.delay),
 *                     PRS_LUA_INT("lag", d.lag), PRS_LUA_STR("reason", r.reason), {0}});
 * set in list order into the table at t (a NULL string is nil). */
typedef struct {
  const char *name; /* NULL ends the list */
  enum { PRS_LUA_FNUM, PRS_LUA_FINT, PRS_LUA_FBOOL, PRS_LUA_FSTR } type;
  double num;
  lua_Integer i;    /* FINT; FBOOL: 0 or 1 */
  const char *str;
} prs_lua_field;
#define PRS_LUA_NUM(k, v) {.name = (k), .type = PRS_LUA_FNUM, .num = (v)}
#define PRS_LUA_INT(k, v) {.name = (k), .type = PRS_LUA_FINT, .i = (lua_Integer)(v)}
#define PRS_LUA_BOOL(k, v) {.name = (k), .type = PRS_LUA_FBOOL, .i = (v) != 0}
#define PRS_LUA_STR(k, v) {.name = (k), .type = PRS_LUA_FSTR, .str = (v)}
void prs_lua_setfields(lua_State *L, int t, const prs_lua_field *f);
/* ---- classes -------------------------------------------------------------
 * The metatable tname of a userdata type, made (or completed) in one call:
 * the documented methods (NULL: none), registered under prefix ("rig:"),
 * as its __index table, and the metamethods mm (luaL_Reg, NULL-terminated;
 * NULL: none). Leaves nothing on the stack. */
void prs_lua_newclass(lua_State *L, const char *tname, const char *prefix, const prs_lua_fn *methods, const luaL_Reg *mm);
/* Makes the table at idx callable: its metatable's __call is fn (prs.sim(m,
 * p), prs.mat{...}: a module that is also its main function). */
void prs_lua_setcall(lua_State *L, int idx, lua_CFunction fn);
/* luaL_error with the full printf format (lua_pushfstring knows no %04X). */
int prs_lua_errorf(lua_State *L, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/* ---- errors ------------------------------------------------------------
 * A prs_error from the C layers as a Lua error "fn: message" (fn is the Lua
 * name, added once: C messages do not name their function). prs_lua_fail
 * returns nil, "fn: message", code (prs_status_name: "timeout", "abort",
 * ...) for operations that can fail for a reason; returns 3. */
int prs_lua_raise(lua_State *L, const char *fn, const prs_error *e);
int prs_lua_fail(lua_State *L, const char *fn, const prs_error *e);
/* ---- Ctrl-C (lintr.c) ------------------------------------------------
 * A C loop started by a binding stops on Ctrl-C by polling a cancel check:
 *   prs_lua_cancel c; prs_lua_cancel_init(&c);
 *   opts.cancel = prs_lua_cancelled; opts.cancel_ud = &c;
 * prs_lua_pcall_parked is lua_pcall(L, nargs, nresults, 0) with the shell's
 * pending stop hook parked for the call, so a result made before the stop
 * (a log) reaches Lua instead of being freed by the stop's error; the stop
 * fires when the binding returns. */
typedef struct {
  unsigned long seen;
} prs_lua_cancel;
void prs_lua_cancel_init(prs_lua_cancel *c);
int prs_lua_cancelled(void *ud); /* 1 once Ctrl-C was pressed after init */
int prs_lua_pcall_parked(lua_State *L, int nargs, int nresults);
/* Special cases of prs_lua_readopts: only the keys in allowed; one table. */
void prs_lua_checkkeys(lua_State *L, int idx, const char *fn, const char *const *allowed);
double prs_lua_optnumfield(lua_State *L, int t, const char *k, double def, const char *fn);
/* A whole number in lo..hi (checked before the cast to int). */
int prs_lua_optintfield(lua_State *L, int t, const char *k, int def, int lo, int hi, const char *fn);
void prs_lua_readparams(lua_State *L, int idx, const prs_param_info *table, void *base, const char *fn,
                        const char *what);
/* The one option name of table (a prs_param_info table) from the table at
 * t into base, when present, checked as prs_lua_readopts does: for a table
 * of options that goes on to another reader (prs.calib.rig_options). */
void prs_lua_optparam(lua_State *L, int t, const prs_param_info *table, const char *name, void *base, const char *fn);
/* Option k of the table at t, a number (all three) or {a1, a2, a3}; out
 * is left as it is when k is absent. */
void prs_lua_optnum3(lua_State *L, int t, const char *k, double out[3], const char *fn);

int luaopen_prs_mat(lua_State *L);   /* pushes the prs.mat constructor table */
int luaopen_prs_model(lua_State *L); /* pushes the prs.model function */
int luaopen_prs_log(lua_State *L);   /* pushes the prs.log table (src/lua/llog.c) */
/* prs.sim (lsim.c), prs.profile (lprofile.c), m:check and p:check (lcheck.c) */
void prs_lua_open_sim(lua_State *L, int prs_table);
void prs_lua_open_profile(lua_State *L, int prs_table);
void prs_lua_open_check(lua_State *L);
/* A per-axis option field k of the table at t: a number (all axes, when
 * number_all), {a, b, c}, a prs.mat, or named axes {pz = ...} ({s1 = ...}
 * when joint); missing axes get def[i] (lprofile.c). */
void prs_lua_optaxes(lua_State *L, int t, const char *k, int joint, const double def[3], double out[3],
                     const char *fn, int number_all);

int luaopen_prs_can(lua_State *L); int luaopen_prs_drivesim(lua_State *L); /* src/lua/lcan.c, ldrivesim.c */
int luaopen_prs_rig(lua_State *L); /* pushes the prs.rig table (src/lua/lrig.c) */
void prs_lua_open_calib(lua_State *L, int prs_table); /* prs.calib (src/lua/lcalib.c) */

/* ---- the progress line of long work (src/lua/lprogress.c) --------------
 * On stderr, redrawn in place at most 5 times a second, only on a
 * terminal and after 0.5 s of work; erased by prs_progress_end. A binding
 * begins it, updates it from the work's own callback (the simulation's
 * cancel poll, a loop's iteration) and ends it on every exit path. */
typedef struct {
  char what[64], unit[16];
  double t0, last, total;
  int on, drawn;
} prs_progress;
void prs_progress_begin(prs_progress *p, const char *what, double total, const char *unit);
void prs_progress_update(prs_progress *p, double done, const char *extra); /* extra may be NULL */
void prs_progress_end(prs_progress *p);
void prs_lua_open_progress(lua_State *L, int prs_table); /* prs.progress */
void prs_lua_open_ident(lua_State *L, int prs_table); /* prs.ident (src/lua/lident.c) */
int luaopen_prs_opt(lua_State *L); /* pushes the prs.opt table (src/lua/lopt.c) */
/* The whole prs module; also sets the unit globals. */
int luaopen_prs(lua_State *L);

#endif
