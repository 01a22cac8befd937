/* lopt.c — prs.opt: NLopt's derivative-free optimisers and GSL's
 * quasi-random sequences for Lua (the C side is src/opt/, prs_opt.h).
 *
 * The objective is a Lua function called from inside nlopt_optimize, so no
 * Lua error may unwind through NLopt's frames (some of its algorithms are
 * C++): every call goes through lua_pcall of a light C function (pushing
 * one allocates nothing) that builds the x table and calls f. An error in f
 * or a constraint stops the run (nlopt_force_stop) and is raised after
 * NLopt has returned, with the point that raised it. Ctrl-C: the shell's
 * hook raises "interrupted" inside f, which stops the run the same way; a
 * cancel check also stops it between evaluations. */
#include <math.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "prs_lua.h"
#include "prs_opt.h"

typedef struct {
  lua_State *L;
  int fidx;      /* stack index of the function to call */
  int erridx;    /* stack slot for the first error message */
  int failed;    /* 1 after an error in a callback */
  const char *what; /* "f" or "constraints[k]" for messages */
  prs_lua_cancel *cancel;
} cb_ctx;

static void push_x(lua_State *L, const double *x, int n) {
  lua_createtable(L, n, 0);
  for (int i = 0; i < n; i++) {
    lua_pushnumber(L, x[i]);
    lua_rawseti(L, -2, i + 1);
  }
}

/* (f, x lightuserdata, n) -> f{x...} as a number */
static int trampoline(lua_State *L) {
  const double *x = lua_touserdata(L, 2);
  int n = (int)lua_tointeger(L, 3);
  lua_settop(L, 1);
  push_x(L, x, n);
  lua_call(L, 1, 1);
  if (!lua_isnumber(L, -1)) return luaL_error(L, "returned %s, not a number", luaL_typename(L, -1));
  lua_pushnumber(L, lua_tonumber(L, -1));
  return 1;
}

static void format_x(char *buf, size_t size, const double *x, int n) {
  size_t k = (size_t)snprintf(buf, size, "{");
  for (int i = 0; i < n && k < size; i++) k += (size_t)snprintf(buf + k, size - k, "%s%.17g", i ? ", " : "", x[i]);
  if (k < size) snprintf(buf + k, size - k, "}");
}

static double eval(const double *x, int n, void *ud, int *stop) {
  cb_ctx *c = ud;
  lua_State *L = c->L;
  if (prs_lua_cancelled(c->cancel)) {
    lua_pushliteral(L, "interrupted");
    lua_replace(L, c->erridx);
    c->failed = 1, *stop = 1;
    return HUGE_VAL;
  }
  lua_pushcfunction(L, trampoline);
  lua_pushvalue(L, c->fidx);
  lua_pushlightuserdata(L, (void *)x);
  lua_pushinteger(L, n);
  if (lua_pcall(L, 3, 1, 0) != LUA_OK) {
    char xs[512];
    format_x(xs, sizeof xs, x, n);
    const char *msg = lua_tostring(L, -1);
    lua_pushfstring(L, "%s raised at x = %s: %s", c->what, xs, msg ? msg : "(error object is not a string)");
    lua_replace(L, c->erridx);
    lua_pop(L, 1);
    c->failed = 1, *stop = 1;
    return HUGE_VAL;
  }
  double v = lua_tonumber(L, -1);
  lua_pop(L, 1);
  if (isnan(v)) {
    char xs[512];
    format_x(xs, sizeof xs, x, n);
    lua_pushfstring(L, "%s returned nan at x = %s (return math.huge for a point to avoid)", c->what, xs);
    lua_replace(L, c->erridx);
    c->failed = 1, *stop = 1;
  }
  return v;
}

/* a numeric array field (n values, or *n set from its length when *n == 0) */
static int opt_array(lua_State *L, int t, const char *k, double *out, int *n, const char *fn) {
  int ty = lua_getfield(L, t, k);
  if (ty == LUA_TNIL) return lua_pop(L, 1), 0;
  if (ty == LUA_TNUMBER && *n > 0) { /* one number for every variable */
    for (int i = 0; i < *n; i++) out[i] = lua_tonumber(L, -1);
    return lua_pop(L, 1), 1;
  }
  if (ty != LUA_TTABLE) return prs_lua_errorf(L, "%s: %s must be a table of numbers, got %s", fn, k, luaL_typename(L, -1));
  int len = (int)luaL_len(L, -1);
  if (*n == 0) {
    if (len < 1 || len > PRS_OPT_NMAX) return prs_lua_errorf(L, "%s: %s has %d values (1 to %d)", fn, k, len, PRS_OPT_NMAX);
    *n = len;
  } else if (len != *n) {
    return prs_lua_errorf(L, "%s: %s has %d values, x0 has %d", fn, k, len, *n);
  }
  for (int i = 0; i < *n; i++) {
    lua_rawgeti(L, -1, i + 1);
    if (!lua_isnumber(L, -1)) return prs_lua_errorf(L, "%s: %s[%d] is %s, not a number", fn, k, i + 1, luaL_typename(L, -1));
    out[i] = lua_tonumber(L, -1);
    lua_pop(L, 1);
  }
  lua_pop(L, 1);
  return 1;
}

static const char *const why_names[] = {"converged", "maxeval", "maxtime", "stopval", "stopped"};

static int l_minimize(lua_State *L) {
  const char *fn = "prs.opt.minimize";
  /* the scalars are prs_opt_problem's (prs_opt_problem_table); these are not */
  static const char *const extra[] = {"f", "x0", "lower", "upper", "algorithm", "constraints", "step",
                                      "local_algorithm", NULL};
  luaL_checktype(L, 1, LUA_TTABLE);
  prs_opt_problem p;
  prs_opt_problem_default(&p);
  prs_lua_optset set = {prs_opt_problem_table, &p};
  prs_lua_readopts(L, 1, fn, NULL, &set, 1, extra);
  lua_settop(L, 1);
  if (lua_getfield(L, 1, "f") != LUA_TFUNCTION) return prs_lua_errorf(L, "%s: f must be a function (f(x) -> number)", fn);
  int fidx = lua_gettop(L); /* 2 */
  lua_pushnil(L);
  int erridx = lua_gettop(L); /* 3 */
  double x[PRS_OPT_NMAX], lo[PRS_OPT_NMAX], hi[PRS_OPT_NMAX], step[PRS_OPT_NMAX];
  int n = 0;
  if (!opt_array(L, 1, "x0", x, &n, fn)) return prs_lua_errorf(L, "%s: x0 (the start, a table of numbers) is required", fn);
  int has_lo = opt_array(L, 1, "lower", lo, &n, fn), has_hi = opt_array(L, 1, "upper", hi, &n, fn);
  int has_step = opt_array(L, 1, "step", step, &n, fn);
  p.n = n;
  lua_getfield(L, 1, "algorithm"); /* both strings stay on the stack for the run */
  lua_getfield(L, 1, "local_algorithm");
  if (!lua_isnil(L, -2)) p.algorithm = lua_tostring(L, -2);
  if (!p.algorithm) return prs_lua_errorf(L, "%s: algorithm must be a string such as \"LN_BOBYQA\"", fn);
  p.local_algorithm = lua_tostring(L, -1);
  if (p.maxeval <= 0 && !(p.maxtime > 0)) p.maxeval = 1000 * n; /* never unbounded: the documented default */
  p.lower = has_lo ? lo : NULL;
  p.upper = has_hi ? hi : NULL;
  p.step = has_step ? step : NULL;
  prs_lua_cancel cancel;
  prs_lua_cancel_init(&cancel);
  cb_ctx fc = {L, fidx, erridx, 0, "f", &cancel};
  p.f = eval;
  p.f_ud = &fc;
  /* constraints: {c1, c2, ...}, each c(x) -> value, feasible when <= 0 */
  enum { CMAX = 32 };
  cb_ctx cc[CMAX];
  prs_opt_fn cfn[CMAX];
  void *cud[CMAX];
  char cwhat[CMAX][24];
  int ty = lua_getfield(L, 1, "constraints");
  if (ty == LUA_TFUNCTION) { /* one constraint */
    lua_createtable(L, 1, 0);
    lua_insert(L, -2);
    lua_rawseti(L, -2, 1);
  } else if (ty != LUA_TNIL && ty != LUA_TTABLE) {
    return prs_lua_errorf(L, "%s: constraints must be a list of functions c(x) (feasible when c(x) <= 0)", fn);
  }
  int ncons = ty == LUA_TNIL ? 0 : (int)luaL_len(L, -1);
  if (ncons > CMAX) return prs_lua_errorf(L, "%s: %d constraints (at most %d)", fn, ncons, CMAX);
  int ctab = lua_gettop(L);
  for (int k = 0; k < ncons; k++) {
    if (lua_rawgeti(L, ctab, k + 1) != LUA_TFUNCTION)
      return prs_lua_errorf(L, "%s: constraints[%d] is %s, not a function", fn, k + 1, luaL_typename(L, -1));
    snprintf(cwhat[k], sizeof cwhat[k], "constraints[%d]", k + 1);
    cc[k] = (cb_ctx){L, lua_gettop(L), erridx, 0, cwhat[k], &cancel};
    cfn[k] = eval;
    cud[k] = &cc[k];
  }
  p.ncons = ncons;
  p.cons = cfn;
  p.cons_ud = cud;
  luaL_checkstack(L, 8, fn);
  prs_opt_result res;
  prs_error e;
  int rc = prs_minimize(&p, x, &res, &e);
  if (rc) return prs_lua_raise(L, fn, &e);
  int failed = fc.failed;
  for (int k = 0; k < ncons; k++) failed |= cc[k].failed;
  if (failed) {
    const char *msg = lua_tostring(L, erridx);
    return luaL_error(L, "%s: %s (after %d evaluations)", fn, msg ? msg : "stopped", res.nevals);
  }
  lua_createtable(L, 0, 6);
  push_x(L, x, n);
  lua_setfield(L, -2, "x");
  prs_lua_setfields(L, -1, (const prs_lua_field[]){PRS_LUA_NUM("f", res.f), PRS_LUA_INT("nevals", res.nevals),
      PRS_LUA_STR("stop", why_names[res.why]), PRS_LUA_STR("reason", res.reason), PRS_LUA_STR("algorithm", p.algorithm),
      {0}});
  return 1;
}

/* prs.opt.qrng(kind, dim, n [, skip]) -> {{x1..xdim}, ...} in [0,1) */
static int l_qrng(lua_State *L) {
  const char *kind = luaL_checkstring(L, 1);
  lua_Integer dim = luaL_checkinteger(L, 2), n = luaL_checkinteger(L, 3), skip = luaL_optinteger(L, 4, 0);
  const char *fn = "prs.opt.qrng";
  int max = prs_qrng_max_dim(kind);
  if (!max) return prs_lua_errorf(L, "%s: kind '%s' (sobol, niederreiter or halton)", fn, kind);
  if (dim < 1 || dim > max)
    return prs_lua_errorf(L, "%s: dim = %lld (%s takes 1 to %d: GSL's limit)", fn, (long long)dim, kind, max);
  if (n < 0 || n > (1 << 24) || skip < 0 || skip > (1 << 24))
    return prs_lua_errorf(L, "%s: n = %lld, skip = %lld (each 0 to 2^24)", fn, (long long)n, (long long)skip);
  double *buf = lua_newuserdatauv(L, (size_t)(n ? n : 1) * (size_t)dim * sizeof(double), 0);
  prs_error e;
  if (prs_qrng_fill(kind, (int)dim, (size_t)n, (size_t)skip, buf, &e)) return prs_lua_raise(L, "prs.opt.qrng", &e);
  lua_createtable(L, (int)n, 0);
  for (lua_Integer i = 0; i < n; i++) {
    push_x(L, buf + i * dim, (int)dim);
    lua_rawseti(L, -2, i + 1);
  }
  return 1;
}

static int l_algorithm(lua_State *L) {
  const char *name = luaL_checkstring(L, 1);
  int global, constrained;
  if (!prs_opt_algorithm_info(name, &global, &constrained)) return 0;
  lua_createtable(L, 0, 2);
  lua_pushboolean(L, global);
  lua_setfield(L, -2, "global");
  lua_pushboolean(L, constrained);
  lua_setfield(L, -2, "constrained");
  return 1;
}

/* the study runner's progress line needs a wall clock and to know whether
 * stdout is a terminal; plain Lua has neither */
static int l_clock(lua_State *L) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  lua_pushnumber(L, (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec);
  return 1;
}

static int l_tty(lua_State *L) {
  lua_pushboolean(L, isatty((int)luaL_optinteger(L, 1, 1)));
  return 1;
}

static const prs_lua_fn opt_fns[] = {
    {"minimize", l_minimize,
     "prs.opt.minimize{f = function(x) return v end, x0 = {...}, lower = {...}, upper = {...}, algorithm = \"LN_BOBYQA\", "
     "constraints = {c1, ...}, maxeval = 1000*n, maxtime = s, xtol_rel = 1e-8, ftol_rel =, ftol_abs =, stopval =, "
     "step = {...}, population =, seed = 1, local_algorithm =, constraint_tol = 1e-8} -> {x = {...}, f =, nevals =, "
     "stop =, reason =, algorithm =}",
     "Minimises f(x) (x a table of numbers) with one of NLopt's derivative-free algorithms: local LN_BOBYQA (default), "
     "LN_COBYLA, LN_NELDERMEAD, LN_SBPLX; global (finite lower and upper required) GN_DIRECT_L, GN_CRS2_LM, GN_ISRES, "
     "GN_ESCH; constrained (inequalities c(x) <= 0, constraints = {c1, c2, ...}): LN_COBYLA, GN_ISRES, AUGLAG "
     "(with local_algorithm). Always bounded: without maxeval or maxtime the run stops after 1000*n evaluations. "
     "stop says why it ended (converged, maxeval, maxtime, stopval), reason is NLopt's text. An error in f or a "
     "constraint ends the run and is raised with the point that raised it; so does a NaN (return math.huge for a "
     "point to avoid). Ctrl-C stops the run. seed fixes the stochastic globals (CRS, ISRES, ESCH).\n"
     "  r = prs.opt.minimize{f = function(x) return (1-x[1])^2 + 100*(x[2]-x[1]^2)^2 end, x0 = {-1, 1}}"},
    {"qrng", l_qrng, "prs.opt.qrng(kind, dim, n [, skip]) -> {{x1, ..., xdim}, ...}",
     "n points of a quasi-random sequence in [0,1)^dim from GSL's gsl_qrng: \"sobol\" (dim 1..40), \"niederreiter\" "
     "(1..12), \"halton\" (1..1229), after skipping skip points (Sobol's first point is the origin). A Sobol design of "
     "n = 2^m points is balanced: each coordinate has one point in every interval [k/n, (k+1)/n).\n"
     "  pts = prs.opt.qrng(\"sobol\", 2, 16, 1)"},
    {"algorithm", l_algorithm, "prs.opt.algorithm(name) -> {global =, constrained =} | nil",
     "Whether name is a derivative-free NLopt algorithm prs.opt.minimize runs, whether it is global (needs finite "
     "bounds) and whether it takes inequality constraints.\n  print(prs.opt.algorithm(\"GN_ISRES\").constrained)"},
    {"clock", l_clock, "prs.opt.clock() -> s",
     "Monotonic wall-clock seconds (CLOCK_MONOTONIC): rates and time left of a study (os.clock is CPU time).\n"
     "  t0 = prs.opt.clock(); f(); print(prs.opt.clock() - t0)"},
    {"tty", l_tty, "prs.opt.tty([fd = 1]) -> boolean",
     "Whether file descriptor fd (1 = stdout) is a terminal: progress lines are drawn only then.\n"
     "  if prs.opt.tty() then io.write(\"\\rworking\") end"},
    {NULL, NULL, NULL, NULL}};

int luaopen_prs_opt(lua_State *L) {
  lua_newtable(L);
  prs_lua_register(L, lua_gettop(L), "prs.opt.", opt_fns);
  lua_pushstring(L, prs_opt_nlopt_version());
  lua_setfield(L, -2, "nlopt_version");
  return 1;
}
