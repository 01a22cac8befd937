/* lmodel.c — prs.model: the 3PRS model from Lua.
 *
 * A model userdata holds the constant prs_model and one prs_state
 * workspace. Every method that takes s updates that workspace, warm-starting
 * the direct kinematics from the previous pose, so that stepping through a
 * trajectory costs one or two Newton steps per call. Tables in, prs.mat out;
 * poses are plain tables {px, py, pz, psi, theta, phi} with a metatable that
 * prints them in mm and degrees. Unknown option or pose keys are errors,
 * because a misspelt "tehta" silently read as 0 would move a machine.
 *
 * geometry = {...} gives the as-built machine (prs_geometry, issue 12), per
 * leg in groups (A = {{x,y,z} x3}, s0, m0, PB likewise, L = {L1, L2, L3},
 * s_rest = {...}) or by the C name table's names ("A1.x" = ..., as a
 * calibration file writes them); m.geometry reads it back in groups. */
#include "prs_calfile.h" /* prs.model{calibration = file} */
#include "prs_lua.h"
#include "prs_model.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

typedef struct {
  prs_model m;
  prs_state st;
} lmodel;

static lmodel *checkmodel(lua_State *L) { return luaL_checkudata(L, 1, PRS_MODEL_MT); }

const prs_model *prs_lua_checkmodel(lua_State *L, int idx) {
  lmodel *u = luaL_checkudata(L, idx, PRS_MODEL_MT);
  return &u->m;
}

const prs_model *prs_lua_testmodel(lua_State *L, int idx) {
  lmodel *u = luaL_testudata(L, idx, PRS_MODEL_MT);
  return u ? &u->m : NULL;
}


static double *param_field(prs_params *p, const prs_param_info *pi) { return (double *)((char *)p + pi->offset); }

/* a 3-vector for geometry.<what>: a prs.mat or a table of 3 finite numbers */
static void geom_vec3(lua_State *L, int idx, double out[3], const char *what) {
  idx = lua_absindex(L, idx);
  prs_mat *mt = prs_mat_test(L, idx);
  if (mt && mt->rows * mt->cols == 3 && (mt->rows == 1 || mt->cols == 1)) {
    memcpy(out, mt->d, sizeof(double) * 3);
  } else {
    if (lua_type(L, idx) != LUA_TTABLE || luaL_len(L, idx) != 3)
      luaL_error(L, "prs.model: geometry.%s must be 3 numbers {a, b, c}, got %s", what, luaL_typename(L, idx));
    for (int k = 0; k < 3; k++) {
      if (lua_geti(L, idx, k + 1) != LUA_TNUMBER)
        luaL_error(L, "prs.model: geometry.%s[%d] must be a number, got %s", what, k + 1, luaL_typename(L, -1));
      out[k] = lua_tonumber(L, -1);
      lua_pop(L, 1);
    }
  }
  for (int k = 0; k < 3; k++)
    if (!isfinite(out[k])) luaL_error(L, "prs.model: geometry.%s[%d] = %f is not a finite number", what, k + 1, out[k]);
}

/* three legs' 3-vectors: {{...}, {...}, {...}} */
static void geom_legs(lua_State *L, int idx, double out[3][3], const char *what) {
  idx = lua_absindex(L, idx);
  if (lua_type(L, idx) != LUA_TTABLE || luaL_len(L, idx) != 3)
    luaL_error(L, "prs.model: geometry.%s must be one 3-vector per leg {{...}, {...}, {...}}, got %s", what,
               luaL_typename(L, idx));
  for (int i = 0; i < 3; i++) {
    char w[32];
    snprintf(w, sizeof w, "%s[%d]", what, i + 1);
    lua_geti(L, idx, i + 1);
    geom_vec3(L, -1, out[i], w);
    lua_pop(L, 1);
  }
}

static const char *const geom_groups = "A, s0, m0, PB (one {x, y, z} per leg), L, s_rest (3 numbers), force_general";

static void read_geometry(lua_State *L, int idx, const prs_params *p, prs_geometry *g) {
  prs_geometry_nominal(p, g);
  idx = lua_absindex(L, idx);
  if (lua_type(L, idx) != LUA_TTABLE)
    luaL_error(L, "prs.model: geometry must be a table {%s}, got %s", geom_groups, luaL_typename(L, idx));
  lua_pushnil(L);
  while (lua_next(L, idx)) {
    if (lua_type(L, -2) != LUA_TSTRING)
      luaL_error(L, "prs.model: geometry keys must be strings, got a %s key", luaL_typename(L, -2));
    const char *k = lua_tostring(L, -2);
    if (!strcmp(k, "A")) geom_legs(L, -1, g->A, k);
    else if (!strcmp(k, "s0")) geom_legs(L, -1, g->s0, k);
    else if (!strcmp(k, "m0")) geom_legs(L, -1, g->m0, k);
    else if (!strcmp(k, "PB")) geom_legs(L, -1, g->PB, k);
    else if (!strcmp(k, "L")) geom_vec3(L, -1, g->L, k);
    else if (!strcmp(k, "s_rest")) geom_vec3(L, -1, g->s_rest, k);
    else if (!strcmp(k, "force_general")) {
      if (!lua_isboolean(L, -1)) luaL_error(L, "prs.model: geometry.force_general must be a boolean");
      g->force_general = lua_toboolean(L, -1);
    } else {
      const prs_param_info *pi = prs_param_find(prs_geometry_table, k);
      if (!pi || pi->type != PRS_PT_DOUBLE)
        luaL_error(L, "prs.model: unknown geometry key '%s' (known: %s; or one number by name: A1.x, s0_2.y, "
                      "m0_3.z, L1, PB2.u, s_rest3, ...)", k, geom_groups);
      if (lua_type(L, -1) != LUA_TNUMBER)
        luaL_error(L, "prs.model: geometry %s must be a number (%s), got %s", k, pi->unit, luaL_typename(L, -1));
      prs_error e;
      if (prs_param_set(pi, g, lua_tonumber(L, -1), "geometry", &e)) prs_lua_raise(L, "prs.model", &e);
    }
    lua_pop(L, 1);
  }
}

static void push_legs(lua_State *L, const double v[3][3]) {
  lua_createtable(L, 3, 0);
  for (int i = 0; i < 3; i++) {
    prs_mat_push3(L, v[i]);
    lua_rawseti(L, -2, i + 1);
  }
}

static void push_geometry(lua_State *L, const prs_model *m) {
  const prs_geometry *g = &m->g;
  const struct { const char *k; const double (*v)[3]; } legs[] = {{"A", g->A}, {"s0", g->s0}, {"m0", g->m0}, {"PB", g->PB}};
  const struct { const char *k; const double *v; } vec3[] = {{"L", g->L}, {"s_rest", g->s_rest}, {"alpha_rest", m->alpha_rest}};
  const struct { const char *k; int v; } flags[] = {{"force_general", g->force_general}, {"symmetric", m->symmetric}};
  lua_createtable(L, 0, 9);
  for (size_t k = 0; k < sizeof legs / sizeof legs[0]; k++) push_legs(L, legs[k].v), lua_setfield(L, -2, legs[k].k);
  for (size_t k = 0; k < sizeof vec3 / sizeof vec3[0]; k++) prs_mat_push3(L, vec3[k].v), lua_setfield(L, -2, vec3[k].k);
  for (size_t k = 0; k < sizeof flags / sizeof flags[0]; k++) lua_pushboolean(L, flags[k].v), lua_setfield(L, -2, flags[k].k);
}

/* prs.model([overrides]) */
static int l_model(lua_State *L) {
  prs_params p;
  prs_params_default(&p);
  /* the machine file's [dynamic] model.* (an identification, a saved plant)
   * first, so that parameters given by name below override it */
  if (lua_istable(L, 1)) {
    prs_error e;
    if (lua_getfield(L, 1, "calibration") == LUA_TSTRING && prs_calfile_apply_params(lua_tostring(L, -1), &p, &e))
      return prs_lua_raise(L, "prs.model", &e);
    lua_pop(L, 1);
  }
  if (!lua_isnoneornil(L, 1)) {
    luaL_checktype(L, 1, LUA_TTABLE);
    lua_pushnil(L);
    while (lua_next(L, 1)) {
      if (lua_type(L, -2) != LUA_TSTRING)
        return luaL_error(L, "prs.model: parameter names must be strings, got a %s key", luaL_typename(L, -2));
      const char *k = lua_tostring(L, -2);
      if (!strcmp(k, "geometry") || !strcmp(k, "calibration")) {
        /* read after the parameters: its defaults are Table 1's geometry of a, b, L, alpha0 */
      } else if (!strcmp(k, "elastic")) {
        prs_error e;
        if (lua_type(L, -1) != LUA_TSTRING)
          return luaL_error(L, "prs.model: elastic must be \"energy\" or \"paper\", got %s", luaL_typename(L, -1));
        if (prs_elastic_parse(lua_tostring(L, -1), &p.elastic, &e)) return prs_lua_raise(L, "prs.model", &e);
      } else {
        const prs_param_info *pi = prs_param_table;
        while (pi->name && strcmp(pi->name, k)) pi++;
        if (!pi->name) {
          luaL_Buffer b;
          luaL_buffinit(L, &b);
          for (const prs_param_info *q = prs_param_table; q->name; q++) {
            luaL_addstring(&b, q->name);
            luaL_addchar(&b, ' ');
          }
          luaL_addstring(&b, "elastic geometry calibration");
          luaL_pushresult(&b);
          return luaL_error(L, "prs.model: unknown parameter '%s' (known: %s)", k, lua_tostring(L, -1));
        }
        int ok;
        double v = lua_tonumberx(L, -1, &ok);
        if (!ok || lua_type(L, -1) != LUA_TNUMBER)
          return luaL_error(L, "prs.model: parameter %s must be a number (%s), got %s", k, pi->unit, luaL_typename(L, -1));
        *param_field(&p, pi) = v;
      }
      lua_pop(L, 1);
    }
  }
  prs_geometry g;
  int has_g = 0;
  prs_error e;
  /* a calibration file (src/calib/calfile.c: a strict key = value parser,
   * no code runs) gives the as-built geometry of one machine */
  if (!lua_isnoneornil(L, 1) && lua_getfield(L, 1, "calibration") != LUA_TNIL) {
    if (lua_type(L, -1) != LUA_TSTRING)
      return luaL_error(L, "prs.model: calibration must be a file name, got %s", luaL_typename(L, -1));
    if (prs_calfile_apply(lua_tostring(L, -1), &p, &g, &e)) return prs_lua_raise(L, "prs.model", &e);
    has_g = 1;
  }
  if (!lua_isnoneornil(L, 1) && lua_getfield(L, 1, "geometry") != LUA_TNIL) {
    if (has_g) return luaL_error(L, "prs.model: give calibration = file or geometry = {...}, not both");
    read_geometry(L, -1, &p, &g);
    has_g = 1;
  }
  lmodel *u = lua_newuserdatauv(L, sizeof *u, 0);
  memset(u, 0, sizeof *u);
  if (prs_model_init_geometry(&u->m, &p, has_g ? &g : NULL, &e)) return prs_lua_raise(L, "prs.model", &e);
  luaL_setmetatable(L, PRS_MODEL_MT);
  return 1;
}

static void push_params(lua_State *L, const prs_params *p) {
  lua_newtable(L);
  for (const prs_param_info *pi = prs_param_table; pi->name; pi++) {
    lua_pushnumber(L, *(const double *)((const char *)p + pi->offset));
    lua_setfield(L, -2, pi->name);
  }
  lua_pushstring(L, prs_elastic_name(p->elastic));
  lua_setfield(L, -2, "elastic");
}

void prs_lua_pushpose(lua_State *L, const prs_pose *q) {
  lua_createtable(L, 0, 6);
  lua_pushnumber(L, q->px); lua_setfield(L, -2, "px");
  lua_pushnumber(L, q->py); lua_setfield(L, -2, "py");
  lua_pushnumber(L, q->pz); lua_setfield(L, -2, "pz");
  lua_pushnumber(L, q->psi); lua_setfield(L, -2, "psi");
  lua_pushnumber(L, q->theta); lua_setfield(L, -2, "theta");
  lua_pushnumber(L, q->phi); lua_setfield(L, -2, "phi");
  luaL_setmetatable(L, PRS_POSE_MT);
}

/* A pose table: pz, psi, theta (px, py, phi accepted and ignored: they follow
 * from the planarity conditions, (A6) when symmetric). Missing pz means home
 * height; missing angles mean 0. */
/* pz, psi, theta of the pose table at idx (px, py, phi not yet set) */
static void read_pose(lua_State *L, int idx, const prs_model *m, prs_pose *q, const char *fn) {
  idx = lua_absindex(L, idx);
  if (lua_type(L, idx) != LUA_TTABLE)
    luaL_argerror(L, idx, lua_pushfstring(L, "%s: expected a pose table {pz=, psi=, theta=}, got %s", fn,
                                          luaL_typename(L, idx)));
  q->pz = m->pz_home;
  q->psi = q->theta = 0;
  q->px = q->py = q->phi = 0; /* set by the completion */
  lua_pushnil(L);
  while (lua_next(L, idx)) {
    const char *k = lua_type(L, -2) == LUA_TSTRING ? lua_tostring(L, -2) : NULL;
    double *dst = NULL;
    if (k && !strcmp(k, "pz")) dst = &q->pz;
    else if (k && !strcmp(k, "psi")) dst = &q->psi;
    else if (k && !strcmp(k, "theta")) dst = &q->theta;
    else if (!(k && (!strcmp(k, "px") || !strcmp(k, "py") || !strcmp(k, "phi"))))
      luaL_error(L, "%s: unknown pose field %s%s%s (expected pz, psi, theta)", fn, k ? "'" : "",
                 k ? k : luaL_typename(L, -2), k ? "'" : " key");
    if (dst) {
      if (lua_type(L, -1) != LUA_TNUMBER)
        luaL_error(L, "%s: pose field %s must be a number, got %s", fn, k, luaL_typename(L, -1));
      *dst = lua_tonumber(L, -1);
      if (!isfinite(*dst)) luaL_error(L, "%s: pose field %s = %f is not a finite number", fn, k, *dst);
    }
    lua_pop(L, 1);
  }
}

void prs_lua_checkpose(lua_State *L, int idx, const prs_model *m, prs_pose *q, const char *fn) {
  read_pose(L, idx, m, q, fn);
  prs_pose_complete(m, q);
}

prs_status prs_lua_checkpose_ik(lua_State *L, int idx, const prs_model *m, prs_pose *q, double s[3], prs_error *err,
                                const char *fn) {
  read_pose(L, idx, m, q, fn);
  prs_status rc = prs_ik_pose(m, q, s, err); /* the IK that completes the pose gives s */
  if (rc) q->px = q->py = q->phi = NAN;      /* as prs_pose_complete leaves an unreachable pose */
  return rc;
}

static void state_at(lua_State *L, lmodel *u, int sidx, int sdidx, const char *fn) {
  double s[3], sd[3];
  prs_lua_checkvec3(L, sidx, s, "s");
  if (sdidx) prs_lua_checkvec3(L, sdidx, sd, "sd");
  prs_error e;
  if (prs_state_update(&u->m, &u->st, s, sdidx ? sd : NULL, NULL, &e)) prs_lua_raise(L, fn, &e);
}

/* opts {fext = {Fu,Fv,Fw}, at = {du,dv,dw}, terms = bool}; returns has-wrench */
static int check_wrench(lua_State *L, int idx, prs_wrench *w, int *terms, const char *fn) {
  memset(w, 0, sizeof *w);
  if (terms) *terms = 0;
  if (lua_isnoneornil(L, idx)) return 0;
  luaL_checktype(L, idx, LUA_TTABLE);
  static const char *const allowed[] = {"fext", "at", "terms", NULL};
  prs_lua_checkkeys(L, idx, fn, allowed); /* typos list the known keys */
  int has = prs_lua_optfield3(L, idx, "fext", w->f, "fext");
  int hasat = prs_lua_optfield3(L, idx, "at", w->at, "at");
  if (hasat && !has) luaL_error(L, "%s: option 'at' given without 'fext'", fn);
  if (terms) {
    lua_getfield(L, idx, "terms");
    *terms = lua_toboolean(L, -1);
    lua_pop(L, 1);
  }
  return has;
}

static int l_ik(lua_State *L) {
  lmodel *u = checkmodel(L);
  prs_pose q;
  double s[3];
  prs_error e;
  if (prs_lua_checkpose_ik(L, 2, &u->m, &q, s, &e, "m:ik")) return prs_lua_raise(L, "m:ik", &e);
  prs_mat_push3(L, s);
  return 1;
}

static int l_fk(lua_State *L) {
  lmodel *u = checkmodel(L);
  double s[3];
  prs_lua_checkvec3(L, 2, s, "s");
  prs_pose g, q;
  if (!lua_isnoneornil(L, 3)) prs_lua_checkpose(L, 3, &u->m, &g, "m:fk (guess)");
  int it;
  prs_error e;
  if (prs_fk(&u->m, s, lua_isnoneornil(L, 3) ? NULL : &g, &q, &it, &e)) return prs_lua_raise(L, "m:fk", &e);
  prs_lua_pushpose(L, &q);
  lua_pushinteger(L, it);
  return 2;
}

static int l_parasitic(lua_State *L) {
  lmodel *u = checkmodel(L);
  double psi = luaL_checknumber(L, 2), theta = luaL_checknumber(L, 3), pz = luaL_optnumber(L, 4, u->m.pz_home);
  luaL_argcheck(L, isfinite(psi), 2, "psi is not finite");
  luaL_argcheck(L, isfinite(theta), 3, "theta is not finite");
  luaL_argcheck(L, isfinite(pz), 4, "pz is not finite");
  double phi, px, py;
  if (u->m.symmetric) prs_parasitic(&u->m, psi, theta, &phi, &px, &py); /* (A6): independent of pz */
  else {
    prs_pose q = {0, 0, pz, psi, theta, 0};
    double s[3];
    prs_error e;
    if (prs_ik_pose(&u->m, &q, s, &e)) return prs_lua_raise(L, "m:parasitic", &e);
    phi = q.phi;
    px = q.px;
    py = q.py;
  }
  lua_pushnumber(L, phi);
  lua_pushnumber(L, px);
  lua_pushnumber(L, py);
  return 3;
}

static void push_numbers(lua_State *L, const double *v, int n) {
  lua_createtable(L, n, 0);
  for (int i = 0; i < n; i++) {
    lua_pushnumber(L, v[i]);
    lua_rawseti(L, -2, i + 1);
  }
}

static int l_passive(lua_State *L) {
  lmodel *u = checkmodel(L);
  state_at(L, u, 2, 0, "m:passive");
  lua_createtable(L, 0, 2);
  push_numbers(L, u->st.alpha, 3);
  lua_setfield(L, -2, "alpha");
  lua_createtable(L, 3, 0);
  for (int i = 0; i < 3; i++) {
    push_numbers(L, u->st.beta[i], 3);
    lua_rawseti(L, -2, i + 1);
  }
  lua_setfield(L, -2, "beta");
  return 1;
}

static void push_jacs(lua_State *L, const prs_state *st, int deriv) {
  const char *p = deriv ? "d" : "";
  char key[16];
  lua_pushvalue(L, -1);
  snprintf(key, sizeof key, "%splat", p);
  prs_mat_pushrm(L, 6, 3, deriv ? &st->dJplat[0][0] : &st->Jplat[0][0]);
  lua_setfield(L, -2, key);
  snprintf(key, sizeof key, "%salpha", p);
  prs_mat_pushrm(L, 3, 3, deriv ? &st->dJalpha[0][0] : &st->Jalpha[0][0]);
  lua_setfield(L, -2, key);
  snprintf(key, sizeof key, "%sq", p);
  prs_mat_pushrm(L, 3, 3, deriv ? &st->dJq[0][0] : &st->Jq[0][0]);
  lua_setfield(L, -2, key);
  lua_createtable(L, 3, 0);
  for (int i = 0; i < 3; i++) {
    prs_mat_pushrm(L, 3, 3, deriv ? &st->dJbeta[i][0][0] : &st->Jbeta[i][0][0]);
    lua_rawseti(L, -2, i + 1);
  }
  snprintf(key, sizeof key, "%sbeta", p);
  lua_setfield(L, -2, key);
  lua_createtable(L, 3, 0);
  for (int i = 0; i < 3; i++) {
    prs_mat_pushrm(L, 4, 3, deriv ? &st->dJbar[i][0][0] : &st->Jbar[i][0][0]);
    lua_rawseti(L, -2, i + 1);
  }
  snprintf(key, sizeof key, "%sbar", p);
  lua_setfield(L, -2, key);
  lua_pop(L, 1);
}

static int l_jacobians(lua_State *L) {
  lmodel *u = checkmodel(L);
  int has_sd = !lua_isnoneornil(L, 3);
  state_at(L, u, 2, has_sd ? 3 : 0, "m:jacobians");
  lua_newtable(L);
  push_jacs(L, &u->st, 0);
  if (has_sd) push_jacs(L, &u->st, 1);
  return 1;
}

static int l_inverse_dynamics(lua_State *L) {
  lmodel *u = checkmodel(L);
  double sdd[3];
  prs_lua_checkvec3(L, 4, sdd, "sdd");
  prs_wrench w;
  int terms;
  int has = check_wrench(L, 5, &w, &terms, "m:inverse_dynamics");
  state_at(L, u, 2, 3, "m:inverse_dynamics");
  double F[3];
  prs_id_terms t;
  prs_inverse_dynamics(&u->m, &u->st, sdd, has ? &w : NULL, F, &t);
  prs_error e;
  if (prs_id_check(&u->st, sdd, has ? &w : NULL, F, &e)) return prs_lua_raise(L, "m:inverse_dynamics", &e);
  prs_mat_push3(L, F);
  if (!terms) return 1;
  lua_createtable(L, 0, PRS_ID_NTERMS);
  const double *parts[PRS_ID_NTERMS] = {t.sliders, t.bars, t.plat_trans, t.plat_rot,
                                        t.revolute, t.spherical, t.gravity, t.external};
  for (int k = 0; k < PRS_ID_NTERMS; k++) {
    prs_mat_push3(L, parts[k]);
    lua_setfield(L, -2, prs_id_term_names[k]);
  }
  return 2;
}

static int l_mass(lua_State *L) {
  lmodel *u = checkmodel(L);
  state_at(L, u, 2, 0, "m:mass");
  double M[3][3];
  prs_mass(&u->m, &u->st, M);
  prs_mat_pushrm(L, 3, 3, &M[0][0]);
  return 1;
}

static int l_energy(lua_State *L) {
  lmodel *u = checkmodel(L);
  state_at(L, u, 2, 3, "m:energy");
  double T, V;
  prs_energy(&u->m, &u->st, &T, &V);
  if (!isfinite(T) || !isfinite(V))
    return prs_lua_errorf(L,
                          "m:energy: the energy is not finite (T = %g J, V = %g J): sd = (%g, %g, %g) m/s is too large",
                          T, V, u->st.sd[0], u->st.sd[1], u->st.sd[2]);
  lua_pushnumber(L, T);
  lua_pushnumber(L, V);
  return 2;
}

static int l_forward_dynamics(lua_State *L) {
  lmodel *u = checkmodel(L);
  double F[3];
  prs_lua_checkvec3(L, 4, F, "F");
  prs_wrench w;
  int has = check_wrench(L, 5, &w, NULL, "m:forward_dynamics");
  state_at(L, u, 2, 3, "m:forward_dynamics");
  double sdd[3];
  prs_error e;
  if (prs_forward_dynamics(&u->m, &u->st, F, has ? &w : NULL, sdd, &e)) return prs_lua_raise(L, "m:forward_dynamics", &e);
  prs_mat_push3(L, sdd);
  return 1;
}

static void opt_s(lua_State *L, lmodel *u, int idx, double s[3]) {
  if (lua_isnoneornil(L, idx)) s[0] = s[1] = s[2] = u->m.s_home;
  else prs_lua_checkvec3(L, idx, s, "s");
}

static int l_stiffness(lua_State *L) {
  lmodel *u = checkmodel(L);
  double s[3], K[3][3];
  opt_s(L, u, 2, s);
  prs_error e;
  if (prs_stiffness(&u->m, s, K, &e)) return prs_lua_raise(L, "m:stiffness", &e);
  prs_mat_pushrm(L, 3, 3, &K[0][0]);
  return 1;
}

static int l_modes(lua_State *L) {
  lmodel *u = checkmodel(L);
  double s[3], f[3], V[3][3];
  opt_s(L, u, 2, s);
  prs_error e;
  if (prs_modes(&u->m, s, f, V, &e)) return prs_lua_raise(L, "m:modes", &e);
  prs_mat_push3(L, f);
  prs_mat_pushrm(L, 3, 3, &V[0][0]);
  return 2;
}

static int l_home(lua_State *L) {
  lmodel *u = checkmodel(L);
  prs_lua_pushpose(L, &u->m.home);
  prs_mat_push3(L, u->m.g.s_rest);
  return 2;
}

static const prs_lua_fn methods[] = {
    {"ik", l_ik, "m:ik{pz=, psi=, theta=} -> s",
     "Inverse kinematics (A13), minus branch. pz in m (default: home height), psi about X and theta about Y in rad "
     "(default 0). Returns the slider positions s (prs.mat, m). Error naming the actuator when unreachable, and for "
     "a pose of the other assembly mode (the mirror below the base, pz < 0). With an as-built geometry px, py, phi "
     "follow from the planarity conditions by Newton.\n"
     "  s = m:ik{pz = 78*mm, psi = 0.5*deg}; print(s[1]/mm)"},
    {"fk", l_fk, "m:fk(s [, guess]) -> pose, iterations",
     "Direct kinematics (A17) by Newton from guess (a pose table; default home). s in m. pose = {px, py, pz (m), "
     "psi, theta, phi (rad)}. With an as-built geometry: Newton on all six constraints.\n  p = m:fk{0.3*mm, 0.3*mm, 0.3*mm}; print(p.pz/mm)"},
    {"parasitic", l_parasitic, "m:parasitic(psi, theta [, pz]) -> phi, px, py",
     "Parasitic motions (A6): rotation about Z (rad) and translations of P (m). With an as-built geometry they "
     "depend on pz too (default home height) and come from the planarity conditions.\n"
     "  phi, px, py = m:parasitic(1*deg, 0)"},
    {"passive", l_passive, "m:passive(s) -> {alpha = {a1,a2,a3}, beta = {{bm,bn,bl}, x3}}",
     "Passive coordinates: revolute angles alpha_i (A18) and spherical-joint rotations beta (A26), rad. The "
     "flexures rest at the assembly configuration (m:home()): alpha = m.geometry.alpha_rest, beta = 0 there.\n"
     "  p = m:passive(m:ik{pz = 78*mm}); print(p.alpha[1]/deg)"},
    {"jacobians", l_jacobians, "m:jacobians(s [, sd]) -> {plat, alpha, beta = {x3}, bar = {x3}, q}",
     "Jacobians along s: plat 6x3 (sd -> v_P, w world) (10); alpha 3x3 (15); bar[i] 4x3 (v_Gi, alpha_dot_i) (20); "
     "beta[j] 3x3 (28); q 3x3 (psi, theta, phi rates) (41). With sd (m/s), also their time derivatives dplat, "
     "dalpha, dbar, dbeta, dq.\n  J = m:jacobians(m:ik{}).plat"},
    {"inverse_dynamics", l_inverse_dynamics,
     "m:inverse_dynamics(s, sd, sdd [, {fext = {Fu,Fv,Fw}, at = {du,dv,dw}, terms = true}]) -> F [, terms]",
     "Slider forces F (N) of (59) at s (m), sd (m/s), sdd (m/s^2). fext (N) in platform axes applied at 'at' (m, "
     "platform axes from P). terms = true also returns the contributions: sliders, bars, plat_trans, plat_rot, "
     "revolute, spherical, gravity, external (they sum to F).\n"
     "  F, t = m:inverse_dynamics(s, {0,0,0}, {0,0,0}, {terms = true}); print(t.revolute)"},
    {"mass", l_mass, "m:mass(s) -> M", "Mass matrix M(s), 3x3 (kg), reflected to the sliders."},
    {"energy", l_energy, "m:energy(s, sd) -> T, V",
     "Kinetic and potential energy (J); V = gravity (from z = 0) + flexures (twice with elastic = \"paper\")."},
    {"forward_dynamics", l_forward_dynamics, "m:forward_dynamics(s, sd, F [, {fext=, at=}]) -> sdd",
     "Slider accelerations (m/s^2) under forces F (N): M^-1 (F - h(s, sd))."},
    {"stiffness", l_stiffness, "m:stiffness([s]) -> K",
     "Stiffness (N/m) of the flexures and gravity at s (default home): K = d F_static / ds, exact."},
    {"modes", l_modes, "m:modes([s]) -> freq, shapes",
     "Natural frequencies (Hz, ascending) and mode shapes (columns, slider motion) of the mechanism linearised "
     "about s (default home) with free sliders: K v = w^2 M v. An unstable configuration (negative stiffness "
     "eigenvalue, e.g. kr = ksf = kst = 0 against gravity) is an error, never a negative frequency.\n"
     "  f = m:modes(); print(f[1])"},
    {"home", l_home, "m:home() -> pose, s",
     "The home pose and its slider positions: the assembly configuration, where the flexures are at rest "
     "(Table 1: alpha_i = alpha0, no tilt; as-built: the FK at geometry.s_rest)."},
    {NULL, NULL, NULL, NULL}};

static int l_index(lua_State *L) {
  lmodel *u = checkmodel(L);
  const char *k = luaL_checkstring(L, 2);
  if (!strcmp(k, "params")) {
    push_params(L, &u->m.p);
    return 1;
  }
  if (!strcmp(k, "geometry")) {
    push_geometry(L, &u->m);
    return 1;
  }
  luaL_getmetatable(L, PRS_MODEL_MT);
  lua_getfield(L, -1, "methods");
  lua_getfield(L, -1, k);
  return 1;
}

static int l_tostring(lua_State *L) {
  lmodel *u = checkmodel(L);
  const prs_params *p = &u->m.p;
  lua_pushfstring(L, "prs.model (a = %f mm, b = %f mm, L = %f mm, alpha0 = %f deg, elastic = %s; home pz = %f mm, s = %f mm%s)",
                  p->a * 1e3, p->b * 1e3, p->L * 1e3, p->alpha0 * 180 / M_PI, prs_elastic_name(p->elastic),
                  u->m.pz_home * 1e3, u->m.s_home * 1e3, u->m.symmetric ? "" : "; as-built geometry");
  return 1;
}

static int l_pose_tostring(lua_State *L) {
  luaL_checktype(L, 1, LUA_TTABLE);
  double v[6];
  static const char *const k[6] = {"pz", "psi", "theta", "px", "py", "phi"};
  for (int i = 0; i < 6; i++) {
    lua_getfield(L, 1, k[i]);
    v[i] = lua_tonumber(L, -1) + 0.0; /* no "-0.0000" */
    lua_pop(L, 1);
  }
  char buf[200];
  snprintf(buf, sizeof buf, "pose{pz = %.6f mm, psi = %.6f deg, theta = %.6f deg | px = %.4f um, py = %.4f um, phi = %.6f deg}",
           v[0] * 1e3, v[1] * 180 / M_PI, v[2] * 180 / M_PI, v[3] * 1e6, v[4] * 1e6, v[5] * 180 / M_PI);
  lua_pushstring(L, buf);
  return 1;
}

int luaopen_prs_model(lua_State *L) {
  luaL_newmetatable(L, PRS_MODEL_MT);
  lua_pushcfunction(L, l_index);
  lua_setfield(L, -2, "__index");
  lua_pushcfunction(L, l_tostring);
  lua_setfield(L, -2, "__tostring");
  lua_newtable(L);
  prs_lua_register(L, -1, "m:", methods);
  lua_setfield(L, -2, "methods");
  lua_pop(L, 1);

  luaL_newmetatable(L, PRS_POSE_MT);
  lua_pushcfunction(L, l_pose_tostring);
  lua_setfield(L, -2, "__tostring");
  lua_pushstring(L, PRS_POSE_MT);
  lua_setfield(L, -2, "__name");
  lua_pop(L, 1);

  lua_pushcfunction(L, l_model);
  prs_lua_doc_value(L, -1, "prs.model", "prs.model([{name = value, ...}]) -> m",
                    "The 3PRS model with Table 1's parameters, overridden by name (SI units): a b L Mb IbG Mplat "
                    "alpha0 Iu Iv Iw Mi kr ksf kst g, and elastic = \"energy\" (default) | \"paper\". m.params reads "
                    "them back. geometry = {...} is the as-built machine, per leg (m, base frame XYZ; PB in platform "
                    "axes UVW): A = {{x,y,z} x3} (C_i at s_i = 0), s0 (slider directions), m0 (revolute axes), PB "
                    "(spherical joints from P), L = {L1,L2,L3}, s_rest (sliders where the flexures are at rest, "
                    "default Table 1's home), or single numbers by name (\"A1.x\", \"L2\", \"PB3.w\", ...); "
                    "missing entries are Table 1's. m.geometry reads it back (plus alpha_rest and symmetric: "
                    "whether the closed forms apply). calibration = \"file\" reads a machine parameter file instead "
                    "(runs no code): the geometry of its [kinematic] section and the parameters of its [dynamic] "
                    "model.* keys (a dynamic identification, a saved plant); parameters given by name override the "
                    "file's.\n  m = prs.model{L = 0.11, elastic = \"paper\"}\n"
                    "  mg = prs.model{geometry = {L = {0.1093, 0.1092, 0.1091}}}");
  return 1;
}
