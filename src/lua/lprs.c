/* lprs.c — the prs module: assembles the per-module bindings into one
 * table, defines the unit constants and the documentation registry.
 *
 * A new binding module adds one luaopen_prs_<name> call below and keeps its
 * own docs next to its functions (see prs_lua.h). */
#include "prs_lua.h"
#include "prs_model.h"

#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

static void docs_table(lua_State *L) {
  if (lua_getfield(L, LUA_REGISTRYINDEX, PRS_LUA_DOCS) != LUA_TTABLE) {
    lua_pop(L, 1);
    lua_newtable(L);
    lua_pushvalue(L, -1);
    lua_setfield(L, LUA_REGISTRYINDEX, PRS_LUA_DOCS);
  }
}

void prs_lua_doc_value(lua_State *L, int idx, const char *name, const char *sig, const char *doc) {
  idx = lua_absindex(L, idx);
  docs_table(L);
  lua_pushvalue(L, idx);
  lua_createtable(L, 0, 3);
  lua_pushstring(L, name);
  lua_setfield(L, -2, "name");
  lua_pushstring(L, sig ? sig : name);
  lua_setfield(L, -2, "sig");
  lua_pushstring(L, doc ? doc : "");
  lua_setfield(L, -2, "doc");
  lua_settable(L, -3);
  lua_pop(L, 1);
}

void prs_lua_register(lua_State *L, int t, const char *prefix, const prs_lua_fn *fns) {
  t = lua_absindex(L, t);
  for (; fns->name; fns++) {
    lua_pushcfunction(L, fns->fn);
    luaL_Buffer b;
    luaL_buffinit(L, &b);
    luaL_addstring(&b, prefix);
    luaL_addstring(&b, fns->name);
    luaL_pushresult(&b);
    prs_lua_doc_value(L, -2, lua_tostring(L, -1), fns->sig, fns->doc);
    lua_pop(L, 1);
    lua_setfield(L, t, fns->name);
  }
}

/* prs.doc(f | "name") -> name, sig, doc  (nil when undocumented) */
static int l_doc(lua_State *L) {
  luaL_checkany(L, 1);
  docs_table(L);
  if (lua_type(L, 1) == LUA_TSTRING) {
    /* search by full name or by the last component ("ik" finds "m:ik") */
    const char *want = lua_tostring(L, 1);
    lua_pushnil(L);
    while (lua_next(L, -2)) {
      lua_getfield(L, -1, "name");
      const char *n = lua_tostring(L, -1);
      const char *tail = n;
      if (n) {
        const char *dot = strrchr(n, '.'), *col = strrchr(n, ':');
        const char *last = dot > col ? dot : col;
        if (last) tail = last + 1;
      }
      if (n && (!strcmp(n, want) || !strcmp(tail, want))) {
        lua_pop(L, 1);
        lua_getfield(L, -1, "name");
        lua_getfield(L, -2, "sig");
        lua_getfield(L, -3, "doc");
        return 3;
      }
      lua_pop(L, 2);
    }
    return 0;
  }
  lua_pushvalue(L, 1);
  if (lua_gettable(L, -2) != LUA_TTABLE) return 0;
  lua_getfield(L, -1, "name");
  lua_getfield(L, -2, "sig");
  lua_getfield(L, -3, "doc");
  return 3;
}

/* prs.docs() -> array of {name, sig, doc} sorted by name */
static int l_docs(lua_State *L) {
  docs_table(L);
  int t = lua_gettop(L);
  lua_newtable(L);
  int n = 0;
  lua_pushnil(L);
  while (lua_next(L, t)) {
    lua_rawseti(L, -3, ++n);
    /* key stays for lua_next */
  }
  lua_getglobal(L, "table");
  lua_getfield(L, -1, "sort");
  lua_pushvalue(L, -3);
  luaL_dostring(L, "return function(a, b) return a.name < b.name end");
  lua_call(L, 2, 0);
  lua_pop(L, 1);
  return 1;
}

static const struct {
  const char *name;
  double v;
  const char *doc;
} units[] = {
    {"m", 1.0, "metre"},          {"mm", 1e-3, "millimetre: 78*mm == 0.078"},
    {"um", 1e-6, "micrometre"},   {"rad", 1.0, "radian"},
    {"deg", M_PI / 180.0, "degree: 2*deg == 0.0349 rad"},
    {"s", 1.0, "second"},         {"ms", 1e-3, "millisecond"},
    {"Hz", 1.0, "hertz"},         {"N", 1.0, "newton"},
    {"Nm", 1.0, "newton metre"},  {"kg", 1.0, "kilogram"},
};

/* prs.setdoc(v, name, sig, doc) -> v: how lua/prs/<name>.lua modules document
 * their exports, so help() and the docs test see them like C bindings. */
static int l_setdoc(lua_State *L) {
  luaL_argexpected(L, !lua_isnoneornil(L, 1), 1, "a value to document");
  const char *name = luaL_checkstring(L, 2), *sig = luaL_checkstring(L, 3), *doc = luaL_checkstring(L, 4);
  prs_lua_doc_value(L, 1, name, sig, doc);
  lua_settop(L, 1);
  return 1;
}


/* Lua module names: a prs.<name> that lua/prs/<name>.lua could provide. */
static int is_module_name(const char *k, size_t n) {
  if (!n) return 0;
  for (size_t i = 0; i < n; i++)
    if (!((k[i] >= 'a' && k[i] <= 'z') || (k[i] >= '0' && k[i] <= '9') || k[i] == '_')) return 0;
  return 1;
}

/* prs.lua_modules() -> {"compare", "help", ...}: the lua/prs/<name>.lua files on
 * package.path (templates <dir>/?.lua), i.e. what the lazy loader below can
 * load, sorted, each once. help() uses it to find the docs of modules not
 * loaded yet; plain Lua cannot list a directory. */
static int l_lua_modules(lua_State *L) {
  lua_newtable(L);
  int set = lua_gettop(L);
  lua_getglobal(L, "package");
  const char *path = lua_istable(L, -1) && lua_getfield(L, -1, "path") == LUA_TSTRING ? lua_tostring(L, -1) : NULL;
  while (path && *path) {
    const char *end = strchr(path, ';');
    size_t n = end ? (size_t)(end - path) : strlen(path);
    const char *q = memchr(path, '?', n);
    if (q && n - (size_t)(q - path) == 5 && !strncmp(q, "?.lua", 5)) {
      char dir[4096];
      snprintf(dir, sizeof dir, "%.*sprs", (int)(q - path), path);
      DIR *d = opendir(dir);
      struct dirent *e;
      while (d && (e = readdir(d))) {
        size_t el = strlen(e->d_name);
        if (el > 4 && !strcmp(e->d_name + el - 4, ".lua") && is_module_name(e->d_name, el - 4)) {
          lua_pushlstring(L, e->d_name, el - 4);
          lua_pushboolean(L, 1);
          lua_rawset(L, set);
        }
      }
      if (d) closedir(d);
    }
    path = end ? end + 1 : NULL;
  }
  lua_settop(L, set);
  lua_newtable(L);
  int n = 0;
  lua_pushnil(L);
  while (lua_next(L, set)) {
    lua_pop(L, 1);
    lua_pushvalue(L, -1);
    lua_rawseti(L, -3, ++n);
  }
  lua_getglobal(L, "table");
  lua_getfield(L, -1, "sort");
  lua_pushvalue(L, -3);
  lua_call(L, 1, 0);
  lua_pop(L, 1);
  return 1;
}

/* prs.<name> for a name the C side does not define loads lua/prs/<name>.lua
 * on first use (then caches it in prs), so the Lua half of the library costs
 * nothing at start-up and a new Lua module needs no registration. It is the
 * __index of prs's metatable, so Lua code can call it with anything: the
 * table is checked (lua_rawset on a number crashes), other keys are nil. */
static int l_lazy(lua_State *L) {
  if (!lua_istable(L, 1)) /* called by hand: name the function, luaL_checktype would say '?' */
    return luaL_error(L, "bad argument #1 to prs's lazy loader __index(t, name) (table expected, got %s)",
                      luaL_typename(L, 1));
  if (lua_type(L, 2) != LUA_TSTRING) return 0;
  size_t n;
  const char *k = lua_tolstring(L, 2, &n);
  if (!is_module_name(k, n)) return 0;
  lua_settop(L, 2);
  if (lua_getglobal(L, "package") != LUA_TTABLE) return 0;
  if (lua_getfield(L, 3, "searchpath") != LUA_TFUNCTION) return 0;
  lua_pushfstring(L, "prs.%s", k);
  lua_getfield(L, 3, "path");
  lua_call(L, 2, 1);
  if (lua_isnil(L, -1)) return 0;
  lua_getglobal(L, "require");
  lua_pushfstring(L, "prs.%s", k);
  lua_call(L, 1, 1);
  lua_pushvalue(L, 2);
  lua_pushvalue(L, -2);
  lua_rawset(L, 1);
  return 1;
}

static const prs_lua_fn prs_fns[] = {
    {"setdoc", l_setdoc, "prs.setdoc(v, name, sig, doc) -> v",
     "Documents a value (a Lua module's function or table) for help() and prs.doc.\n"
     "  M.f = prs.setdoc(function(x) return x end, \"prs.mymod.f\", \"prs.mymod.f(x) -> x\", \"Identity.\")"},
    {"doc", l_doc, "prs.doc(f | name) -> name, sig, doc",
     "The documentation of a prsh function, by value or by name (\"ik\" finds m:ik). nil when undocumented."},
    {"docs", l_docs, "prs.docs() -> {{name=, sig=, doc=}, ...}", "Every documented function, sorted by name."},
    {"lua_modules", l_lua_modules, "prs.lua_modules() -> {\"compare\", \"help\", ...}",
     "The Lua modules prs loads on first use (lua/prs/<name>.lua on package.path), sorted; prs.<name> loads one.\n"
     "  for _, n in ipairs(prs.lua_modules()) do print(n, package.loaded[\"prs.\" .. n] ~= nil) end"},
    {NULL, NULL, NULL, NULL}};

int luaopen_prs(lua_State *L) {
  lua_newtable(L);
  int t = lua_gettop(L);
  prs_lua_register(L, t, "prs.", prs_fns);
  lua_pushstring(L, prs_version());
  lua_setfield(L, t, "version");

  lua_newtable(L);
  for (size_t i = 0; i < sizeof units / sizeof units[0]; i++) {
    lua_pushnumber(L, units[i].v);
    lua_setfield(L, -2, units[i].name);
  }
  prs_lua_doc_value(L, -1, "prs.units", "prs.units.mm, .um, .deg, .ms, .Hz, ...",
                    "SI scale factors: multiply to enter, divide to read. mm, um, deg, ms and Hz are also globals: "
                    "m:ik{pz = 78*mm, psi = 0.5*deg}; s[1]/mm");
  lua_setfield(L, t, "units");
  static const char *const globals[] = {"mm", "um", "deg", "ms", "Hz", NULL};
  for (const char *const *g = globals; *g; g++)
    for (size_t i = 0; i < sizeof units / sizeof units[0]; i++)
      if (!strcmp(units[i].name, *g)) {
        lua_pushnumber(L, units[i].v);
        lua_setglobal(L, *g);
      }

  luaopen_prs_mat(L);
  lua_setfield(L, t, "mat");
  luaopen_prs_model(L);
  lua_setfield(L, t, "model");
  luaopen_prs_log(L), lua_setfield(L, t, "log"); /* src/lua/llog.c */
  prs_lua_open_sim(L, t); /* prs.sim, prs.profile, m:check: src/lua/lsim.c */
  prs_lua_open_plant(L, t); /* prs.plant: src/lua/lplant.c */
  luaopen_prs_can(L), lua_setfield(L, t, "can"); luaopen_prs_drivesim(L), lua_setfield(L, t, "drivesim"); /* src/lua/lcan.c, ldrivesim.c */
  luaopen_prs_rig(L), lua_setfield(L, t, "rig"); /* src/lua/lrig.c */
  prs_lua_open_calib(L, t); /* prs.calib: src/lua/lcalib.c */
  prs_lua_open_ident(L, t); /* prs.ident: src/lua/lident.c */
  luaopen_prs_opt(L), lua_setfield(L, t, "opt"); /* src/lua/lopt.c */
  prs_lua_open_progress(L, t); /* prs.progress: src/lua/lprogress.c */

  lua_newtable(L);
  lua_pushcfunction(L, l_lazy);
  lua_setfield(L, -2, "__index");
  lua_setmetatable(L, t);

  lua_pushvalue(L, t);
  lua_setglobal(L, "prs");
  return 1;
}
