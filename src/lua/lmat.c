/* lmat.c — prs.mat, the one vector/matrix type of the Lua API.
 *
 * A full userdata holding rows, cols and the row-major doubles inline (one
 * allocation, collected by Lua). A vector is an n x 1 matrix: v[i] reads and
 * writes its entries, #v is its length; for a matrix # is the number of rows
 * and entries are read with m:at(i, j). Arithmetic checks shapes and names
 * them in the error. inv and solve go through the Eigen unit (LU with full
 * pivoting), so a singular matrix is an error rather than Inf. */
#include "prs_linalg.h"
#include "prs_lua.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

prs_mat *prs_mat_push(lua_State *L, int rows, int cols) {
  prs_mat *m = lua_newuserdatauv(L, sizeof(prs_mat) + sizeof(double) * (size_t)rows * (size_t)cols, 0);
  m->rows = rows;
  m->cols = cols;
  memset(m->d, 0, sizeof(double) * (size_t)rows * (size_t)cols);
  luaL_setmetatable(L, PRS_MAT_MT);
  return m;
}

prs_mat *prs_mat_check(lua_State *L, int idx) { return luaL_checkudata(L, idx, PRS_MAT_MT); }
prs_mat *prs_mat_test(lua_State *L, int idx) { return luaL_testudata(L, idx, PRS_MAT_MT); }

void prs_mat_push3(lua_State *L, const double v[3]) {
  prs_mat *m = prs_mat_push(L, 3, 1);
  memcpy(m->d, v, 3 * sizeof(double));
}

void prs_mat_pushrm(lua_State *L, int rows, int cols, const double *rm) {
  prs_mat *m = prs_mat_push(L, rows, cols);
  memcpy(m->d, rm, sizeof(double) * (size_t)rows * (size_t)cols);
}

void prs_lua_checkvec3(lua_State *L, int idx, double out[3], const char *what) {
  idx = lua_absindex(L, idx);
  prs_mat *m = prs_mat_test(L, idx);
  if (m) {
    if (m->rows * m->cols != 3 || (m->rows != 1 && m->cols != 1))
      luaL_argerror(L, idx, lua_pushfstring(L, "%s: expected a 3-vector, got a %dx%d prs.mat", what, m->rows, m->cols));
    memcpy(out, m->d, 3 * sizeof(double));
  } else if (lua_type(L, idx) == LUA_TTABLE) {
    lua_Integer n = luaL_len(L, idx);
    if (n != 3)
      luaL_argerror(L, idx, lua_pushfstring(L, "%s: expected 3 numbers, got a table of %d", what, (int)n));
    for (int i = 0; i < 3; i++) {
      lua_geti(L, idx, i + 1);
      int ok;
      out[i] = lua_tonumberx(L, -1, &ok);
      if (!ok)
        luaL_argerror(L, idx, lua_pushfstring(L, "%s[%d]: expected a number, got %s", what, i + 1, luaL_typename(L, -1)));
      lua_pop(L, 1);
    }
  } else {
    luaL_argerror(L, idx, lua_pushfstring(L, "%s: expected a prs.mat or a table {x, y, z}, got %s", what,
                                          luaL_typename(L, idx)));
  }
  for (int i = 0; i < 3; i++)
    if (!isfinite(out[i]))
      luaL_argerror(L, idx, lua_pushfstring(L, "%s[%d] = %f is not a finite number", what, i + 1, out[i]));
}

int prs_lua_optfield3(lua_State *L, int t, const char *field, double out[3], const char *what) {
  t = lua_absindex(L, t);
  if (lua_getfield(L, t, field) == LUA_TNIL) {
    lua_pop(L, 1);
    return 0;
  }
  prs_lua_checkvec3(L, -1, out, what);
  lua_pop(L, 1);
  return 1;
}

/* ---- construction ---- */

/* prs.mat{{1,2},{3,4}} | prs.mat{1,2,3} (column) | prs.mat(rows, cols [, fill]) */
static int l_new(lua_State *L) {
  if (lua_type(L, 1) == LUA_TNUMBER) {
    lua_Integer r = luaL_checkinteger(L, 1), c = luaL_optinteger(L, 2, 1);
    double fill = luaL_optnumber(L, 3, 0);
    luaL_argcheck(L, r >= 1 && r <= 100000, 1, "rows must be in 1..100000");
    luaL_argcheck(L, c >= 1 && c <= 100000 && r * c <= 10000000, 2, "cols must be in 1..100000 (at most 1e7 entries)");
    prs_mat *m = prs_mat_push(L, (int)r, (int)c);
    for (int i = 0; i < m->rows * m->cols; i++) m->d[i] = fill;
    return 1;
  }
  luaL_checktype(L, 1, LUA_TTABLE);
  lua_Integer r = luaL_len(L, 1);
  luaL_argcheck(L, r >= 1 && r <= 100000, 1, "expected a non-empty table of numbers or of rows");
  lua_geti(L, 1, 1);
  int nested = lua_type(L, -1) == LUA_TTABLE;
  lua_Integer c = nested ? luaL_len(L, -1) : 1;
  lua_pop(L, 1);
  luaL_argcheck(L, c >= 1 && c <= 100000, 1, "rows must be non-empty tables of numbers");
  prs_mat *m = prs_mat_push(L, (int)r, (int)c);
  for (lua_Integer i = 1; i <= r; i++) {
    lua_geti(L, 1, i);
    if (nested) {
      if (lua_type(L, -1) != LUA_TTABLE || luaL_len(L, -1) != c)
        return luaL_error(L, "prs.mat: row %d is not a table of %d numbers", (int)i, (int)c);
      for (lua_Integer j = 1; j <= c; j++) {
        lua_geti(L, -1, j);
        int ok;
        m->d[(i - 1) * c + (j - 1)] = lua_tonumberx(L, -1, &ok);
        if (!ok) return luaL_error(L, "prs.mat: entry (%d, %d) is %s, not a number", (int)i, (int)j, luaL_typename(L, -1));
        lua_pop(L, 1);
      }
    } else {
      int ok;
      m->d[i - 1] = lua_tonumberx(L, -1, &ok);
      if (!ok) return luaL_error(L, "prs.mat: entry %d is %s, not a number", (int)i, luaL_typename(L, -1));
    }
    lua_pop(L, 1);
  }
  return 1;
}

static int l_eye(lua_State *L) {
  lua_Integer n = luaL_checkinteger(L, 1);
  luaL_argcheck(L, n >= 1 && n <= 10000, 1, "size must be in 1..10000");
  prs_mat *m = prs_mat_push(L, (int)n, (int)n);
  for (int i = 0; i < n; i++) m->d[i * n + i] = 1;
  return 1;
}

static int l_ismat(lua_State *L) {
  lua_pushboolean(L, prs_mat_test(L, 1) != NULL);
  return 1;
}

/* ---- metamethods ---- */

static prs_mat *operand(lua_State *L, int idx, double *scalar) {
  prs_mat *m = prs_mat_test(L, idx);
  if (m) return m;
  int ok;
  *scalar = lua_tonumberx(L, idx, &ok);
  if (!ok) luaL_error(L, "prs.mat arithmetic: operand %d is %s, expected a prs.mat or a number", idx, luaL_typename(L, idx));
  return NULL;
}

static int addsub(lua_State *L, double sign) {
  double sa = 0, sb = 0;
  prs_mat *a = operand(L, 1, &sa), *b = operand(L, 2, &sb);
  if (!a || !b) return luaL_error(L, "prs.mat %s: a matrix and a number cannot be %s; use a matrix of the same shape",
                                  sign > 0 ? "+" : "-", sign > 0 ? "added" : "subtracted");
  if (a->rows != b->rows || a->cols != b->cols)
    return luaL_error(L, "prs.mat %s: shapes %dx%d and %dx%d differ", sign > 0 ? "+" : "-", a->rows, a->cols, b->rows,
                      b->cols);
  prs_mat *o = prs_mat_push(L, a->rows, a->cols);
  for (int i = 0; i < a->rows * a->cols; i++) o->d[i] = a->d[i] + sign * b->d[i];
  return 1;
}
static int l_add(lua_State *L) { return addsub(L, 1); }
static int l_sub(lua_State *L) { return addsub(L, -1); }

static int l_mul(lua_State *L) {
  double sa = 0, sb = 0;
  prs_mat *a = operand(L, 1, &sa), *b = operand(L, 2, &sb);
  if (!a || !b) {
    prs_mat *m = a ? a : b;
    double k = a ? sb : sa;
    prs_mat *o = prs_mat_push(L, m->rows, m->cols);
    for (int i = 0; i < m->rows * m->cols; i++) o->d[i] = k * m->d[i];
    return 1;
  }
  if (a->cols != b->rows)
    return luaL_error(L, "prs.mat *: inner dimensions differ (%dx%d times %dx%d)", a->rows, a->cols, b->rows, b->cols);
  prs_mat *o = prs_mat_push(L, a->rows, b->cols);
  for (int i = 0; i < a->rows; i++)
    for (int k = 0; k < a->cols; k++) {
      double aik = a->d[i * a->cols + k];
      for (int j = 0; j < b->cols; j++) o->d[i * b->cols + j] += aik * b->d[k * b->cols + j];
    }
  return 1;
}

static int l_div(lua_State *L) {
  prs_mat *a = prs_mat_check(L, 1);
  double k = luaL_checknumber(L, 2);
  prs_mat *o = prs_mat_push(L, a->rows, a->cols);
  for (int i = 0; i < a->rows * a->cols; i++) o->d[i] = a->d[i] / k;
  return 1;
}

static int l_unm(lua_State *L) {
  prs_mat *a = prs_mat_check(L, 1);
  prs_mat *o = prs_mat_push(L, a->rows, a->cols);
  for (int i = 0; i < a->rows * a->cols; i++) o->d[i] = -a->d[i];
  return 1;
}

static int isvec(const prs_mat *m) { return m->cols == 1 || m->rows == 1; }

static int l_len(lua_State *L) {
  prs_mat *m = prs_mat_check(L, 1);
  lua_pushinteger(L, isvec(m) ? m->rows * m->cols : m->rows);
  return 1;
}

static int l_eq(lua_State *L) {
  prs_mat *a = prs_mat_check(L, 1), *b = prs_mat_check(L, 2);
  int eq = a->rows == b->rows && a->cols == b->cols;
  for (int i = 0; eq && i < a->rows * a->cols; i++) eq = a->d[i] == b->d[i];
  lua_pushboolean(L, eq);
  return 1;
}

static int l_index(lua_State *L) {
  prs_mat *m = prs_mat_check(L, 1);
  if (lua_type(L, 2) == LUA_TNUMBER) {
    int ok;
    lua_Integer i = lua_tointegerx(L, 2, &ok);
    if (!ok) return luaL_error(L, "prs.mat index must be an integer");
    if (!isvec(m)) return luaL_error(L, "prs.mat: m[i] is for vectors; use m:at(i, j) on this %dx%d matrix", m->rows, m->cols);
    if (i < 1 || i > m->rows * m->cols) { lua_pushnil(L); return 1; }
    lua_pushnumber(L, m->d[i - 1]);
    return 1;
  }
  luaL_getmetatable(L, PRS_MAT_MT);
  lua_pushvalue(L, 2);
  lua_rawget(L, -2);
  return 1;
}

static int l_newindex(lua_State *L) {
  prs_mat *m = prs_mat_check(L, 1);
  lua_Integer i = luaL_checkinteger(L, 2);
  double v = luaL_checknumber(L, 3);
  if (!isvec(m)) return luaL_error(L, "prs.mat: m[i] = v is for vectors; use m:set(i, j, v)");
  if (i < 1 || i > m->rows * m->cols) return luaL_error(L, "prs.mat: index %d out of range 1..%d", (int)i, m->rows * m->cols);
  m->d[i - 1] = v;
  return 0;
}

static void fmt_num(char *buf, size_t n, double v) {
  if (v == 0) snprintf(buf, n, "0");
  else snprintf(buf, n, "%.6g", v);
}

static int l_tostring(lua_State *L) {
  prs_mat *m = prs_mat_check(L, 1);
  luaL_Buffer b;
  luaL_buffinit(L, &b);
  char head[64];
  snprintf(head, sizeof head, "prs.mat %dx%d", m->rows, m->cols);
  luaL_addstring(&b, head);
  int maxr = m->rows > 20 ? 20 : m->rows, maxc = m->cols > 10 ? 10 : m->cols;
  int w = 1;
  char cell[40];
  for (int i = 0; i < maxr; i++)
    for (int j = 0; j < maxc; j++) {
      fmt_num(cell, sizeof cell, m->d[i * m->cols + j]);
      int l = (int)strlen(cell);
      if (l > w) w = l;
    }
  for (int i = 0; i < maxr; i++) {
    luaL_addstring(&b, "\n  ");
    for (int j = 0; j < maxc; j++) {
      fmt_num(cell, sizeof cell, m->d[i * m->cols + j]);
      char pad[64];
      snprintf(pad, sizeof pad, "%s%*s", j ? "  " : "", w, cell);
      luaL_addstring(&b, pad);
    }
    if (maxc < m->cols) luaL_addstring(&b, "  ...");
  }
  if (maxr < m->rows) luaL_addstring(&b, "\n  ...");
  luaL_pushresult(&b);
  return 1;
}

/* ---- methods ---- */

static int l_T(lua_State *L) {
  prs_mat *a = prs_mat_check(L, 1);
  prs_mat *o = prs_mat_push(L, a->cols, a->rows);
  for (int i = 0; i < a->rows; i++)
    for (int j = 0; j < a->cols; j++) o->d[j * a->rows + i] = a->d[i * a->cols + j];
  return 1;
}

static int l_inv(lua_State *L) {
  prs_mat *a = prs_mat_check(L, 1);
  if (a->rows != a->cols) return luaL_error(L, "prs.mat:inv: matrix is %dx%d, not square", a->rows, a->cols);
  prs_mat *I = prs_mat_push(L, a->rows, a->rows);
  for (int i = 0; i < a->rows; i++) I->d[i * a->rows + i] = 1;
  prs_mat *o = prs_mat_push(L, a->rows, a->rows);
  char msg[128];
  if (prs_la_solve(a->rows, a->rows, a->d, I->d, o->d, msg, sizeof msg)) return luaL_error(L, "prs.mat:inv: %s", msg);
  return 1;
}

static int l_solve(lua_State *L) {
  prs_mat *a = prs_mat_check(L, 1);
  if (a->rows != a->cols) return luaL_error(L, "prs.mat:solve: matrix is %dx%d, not square", a->rows, a->cols);
  prs_mat *b = prs_mat_test(L, 2);
  double v[3];
  if (!b) {
    prs_lua_checkvec3(L, 2, v, "b");
    prs_mat_push3(L, v);
    b = prs_mat_check(L, -1);
  }
  if (b->rows != a->rows) return luaL_error(L, "prs.mat:solve: b has %d rows, the matrix %d", b->rows, a->rows);
  prs_mat *o = prs_mat_push(L, a->rows, b->cols);
  char msg[128];
  if (prs_la_solve(a->rows, b->cols, a->d, b->d, o->d, msg, sizeof msg)) return luaL_error(L, "prs.mat:solve: %s", msg);
  return 1;
}

static int l_at(lua_State *L) {
  prs_mat *m = prs_mat_check(L, 1);
  lua_Integer i = luaL_checkinteger(L, 2), j = luaL_optinteger(L, 3, 1);
  luaL_argcheck(L, i >= 1 && i <= m->rows, 2, lua_pushfstring(L, "row %d out of range 1..%d", (int)i, m->rows));
  luaL_argcheck(L, j >= 1 && j <= m->cols, 3, lua_pushfstring(L, "column %d out of range 1..%d", (int)j, m->cols));
  lua_pushnumber(L, m->d[(i - 1) * m->cols + (j - 1)]);
  return 1;
}

static int l_set(lua_State *L) {
  prs_mat *m = prs_mat_check(L, 1);
  lua_Integer i = luaL_checkinteger(L, 2), j = luaL_checkinteger(L, 3);
  double v = luaL_checknumber(L, 4);
  luaL_argcheck(L, i >= 1 && i <= m->rows, 2, "row out of range");
  luaL_argcheck(L, j >= 1 && j <= m->cols, 3, "column out of range");
  m->d[(i - 1) * m->cols + (j - 1)] = v;
  lua_settop(L, 1);
  return 1;
}

static int l_totable(lua_State *L) {
  prs_mat *m = prs_mat_check(L, 1);
  lua_createtable(L, m->rows, 0);
  for (int i = 0; i < m->rows; i++) {
    lua_createtable(L, m->cols, 0);
    for (int j = 0; j < m->cols; j++) {
      lua_pushnumber(L, m->d[i * m->cols + j]);
      lua_rawseti(L, -2, j + 1);
    }
    lua_rawseti(L, -2, i + 1);
  }
  return 1;
}

static int l_rows(lua_State *L) { lua_pushinteger(L, prs_mat_check(L, 1)->rows); return 1; }
static int l_cols(lua_State *L) { lua_pushinteger(L, prs_mat_check(L, 1)->cols); return 1; }

static int l_norm(lua_State *L) {
  prs_mat *m = prs_mat_check(L, 1);
  double s = 0;
  for (int i = 0; i < m->rows * m->cols; i++) s += m->d[i] * m->d[i];
  lua_pushnumber(L, sqrt(s));
  return 1;
}

/* max |a_ij|, NaN when an entry is: a peak that hides a NaN would lie */
static int l_maxabs(lua_State *L) {
  prs_mat *m = prs_mat_check(L, 1);
  double v = 0;
  for (int i = 0; i < m->rows * m->cols; i++) {
    double a = fabs(m->d[i]);
    if (!(a <= v)) v = a; /* a NaN entry compares false: it becomes the result */
    if (v != v) break;
  }
  lua_pushnumber(L, v);
  return 1;
}

static int l_cond(lua_State *L) {
  prs_mat *m = prs_mat_check(L, 1);
  int k = m->rows < m->cols ? m->rows : m->cols;
  double sv[64];
  if (k > 64) return luaL_error(L, "prs.mat:cond: matrix too large (%dx%d)", m->rows, m->cols);
  char msg[128];
  if (prs_la_svd(m->rows, m->cols, m->d, sv, msg, sizeof msg)) return luaL_error(L, "prs.mat:cond: %s", msg);
  lua_pushnumber(L, sv[k - 1] > 0 ? sv[0] / sv[k - 1] : HUGE_VAL);
  return 1;
}

static const luaL_Reg meta[] = {{"__add", l_add},     {"__sub", l_sub},         {"__mul", l_mul},
                                {"__div", l_div},     {"__unm", l_unm},         {"__len", l_len},
                                {"__eq", l_eq},       {"__index", l_index},     {"__newindex", l_newindex},
                                {"__tostring", l_tostring}, {NULL, NULL}};

static const prs_lua_fn methods[] = {
    {"T", l_T, "A:T() -> A'", "Transpose."},
    {"inv", l_inv, "A:inv() -> A^-1", "Inverse of a square matrix (LU with full pivoting); error when singular."},
    {"solve", l_solve, "A:solve(b) -> x", "Solves A x = b; b a prs.mat or a table of 3 numbers. Error when singular."},
    {"at", l_at, "A:at(i [, j]) -> number", "Entry (i, j), 1-based; j defaults to 1 (vectors)."},
    {"set", l_set, "A:set(i, j, v) -> A", "Sets entry (i, j) in place."},
    {"totable", l_totable, "A:totable() -> {{...}, ...}", "Row-major nested tables (a vector gives {{x}, {y}, {z}})."},
    {"rows", l_rows, "A:rows() -> n", "Number of rows."},
    {"cols", l_cols, "A:cols() -> n", "Number of columns."},
    {"norm", l_norm, "A:norm() -> number", "Frobenius norm (Euclidean for vectors)."},
    {"maxabs", l_maxabs, "A:maxabs() -> number",
     "Largest absolute entry (a column's peak: log:col(\"torque_1\"):maxabs()); NaN when an entry is NaN."},
    {"cond", l_cond, "A:cond() -> number", "2-norm condition number from the singular values (inf when singular)."},
    {NULL, NULL, NULL, NULL}};

static const prs_lua_fn ctor[] = {
    {"eye", l_eye, "prs.mat.eye(n) -> I", "n x n identity."},
    {"ismat", l_ismat, "prs.mat.ismat(x) -> boolean", "Whether x is a prs.mat."},
    {NULL, NULL, NULL, NULL}};

static int l_call(lua_State *L) {
  lua_remove(L, 1); /* the prs.mat table itself */
  return l_new(L);
}

int luaopen_prs_mat(lua_State *L) {
  luaL_newmetatable(L, PRS_MAT_MT);
  luaL_setfuncs(L, meta, 0);
  prs_lua_register(L, -1, "A:", methods);
  lua_pushstring(L, PRS_MAT_MT);
  lua_setfield(L, -2, "__name");
  lua_pop(L, 1);

  lua_newtable(L);
  prs_lua_register(L, -1, "prs.mat.", ctor);
  prs_lua_setcall(L, -1, l_call);
  prs_lua_doc_value(L, -1, "prs.mat", "prs.mat{{1,2},{3,4}} | prs.mat{x, y, z} | prs.mat(rows, cols [, fill])",
                    "Vectors and matrices: + - * (and by scalars), unary -, :T(), :inv(), :solve(b), #v, v[i], "
                    ":at(i, j), :totable(), :rows(), :cols(). A table of numbers makes a column vector.\n"
                    "  J = m:jacobians(s).plat; v = J * prs.mat{1*um, 0, 0}");
  return 1;
}
