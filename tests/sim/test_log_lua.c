/* test_log_lua.c — runs busted-style Lua specs (tests/lua/log*_spec.lua)
 * in a Lua state with the prs module, under ctest.
 *
 * Why our own runner: the specs must run in CI now, independent of when the
 * shell's busted runner lands, and under ASan/UBSan with the C code they
 * exercise. It provides the small part of busted the specs use (describe,
 * it, assert.*), so the same files run unchanged under busted. A spec file
 * that runs no `it` fails: a test that asserts nothing is no test. */
#include "prs_lua.h"

#include <lualib.h>
#include <stdio.h>
#include <string.h>

static const char shim[] =
    "local passed, failed, stack = 0, 0, {}\n"
    "function describe(name, fn) stack[#stack + 1] = name; fn(); stack[#stack] = nil end\n"
    "function it(name, fn)\n"
    "  local full = table.concat(stack, ' ') .. ' ' .. name\n"
    "  local ok, err = xpcall(fn, debug.traceback)\n"
    "  if ok then passed = passed + 1; io.stderr:write('ok    ', full, '\\n')\n"
    "  else failed = failed + 1; io.stderr:write('FAIL  ', full, '\\n', tostring(err), '\\n') end\n"
    "end\n"
    "function spec_counts() return passed, failed end\n"
    "local function fmt(v) if type(v) == 'string' then return string.format('%q', v) end return tostring(v) end\n"
    "local A = setmetatable({}, {__call = function(_, v, msg, ...)\n"
    "  if not v then error(msg or 'assertion failed!', 2) end return v, msg, ... end})\n"
    "function A.equal(e, a) if e ~= a then error('expected ' .. fmt(e) .. ', got ' .. fmt(a), 2) end end\n"
    "function A.is_true(v) if v ~= true then error('expected true, got ' .. fmt(v), 2) end end\n"
    "function A.is_false(v) if v ~= false then error('expected false, got ' .. fmt(v), 2) end end\n"
    "function A.truthy(v) if not v then error('expected a truthy value, got ' .. fmt(v), 2) end end\n"
    "function A.falsy(v) if v then error('expected a falsy value, got ' .. fmt(v), 2) end end\n"
    "function A.is_nil(v) if v ~= nil then error('expected nil, got ' .. fmt(v), 2) end end\n"
    "function A.is_not_nil(v) if v == nil then error('expected a value, got nil', 2) end end\n"
    "function A.near(e, a, tol)\n"
    "  if type(a) ~= 'number' or not (math.abs(e - a) <= tol) then\n"
    "    error(string.format('expected %.17g +- %g, got %s', e, tol, fmt(a)), 2) end end\n"
    "function A.matches(pat, s, init, plain)\n"
    "  if type(s) ~= 'string' or not s:find(pat, init, plain) then\n"
    "    error('expected a string matching ' .. fmt(pat) .. ', got ' .. fmt(s), 2) end end\n"
    "function A.has_error(fn, msg)\n"
    "  local ok, err = pcall(fn)\n"
    "  if ok then error('expected an error', 2) end\n"
    "  if msg ~= nil and err ~= msg then error('expected error ' .. fmt(msg) .. ', got ' .. fmt(err), 2) end end\n"
    "A.equals, A.same = A.equal, A.equal\n"
    "A.is_near, A.is_truthy, A.is_falsy = A.near, A.truthy, A.falsy\n"
    "A.are = {equal = A.equal, equals = A.equal, near = A.near}\n"
    "A.is = {['true'] = A.is_true, ['false'] = A.is_false, near = A.near, truthy = A.truthy, falsy = A.falsy}\n"
    "assert = A\n";

static int run(const char *path) {
  lua_State *L = luaL_newstate();
  if (!L) return 1;
  luaL_openlibs(L);
  luaL_requiref(L, "prs", luaopen_prs, 1);
  lua_pop(L, 1);
  lua_getglobal(L, "package");
  lua_pushstring(L, PRSH_LUA_DIR "/?.lua;" PRSH_LUA_DIR "/?/init.lua");
  lua_setfield(L, -2, "path");
  lua_pop(L, 1);
  int rc = 1;
  if (luaL_dostring(L, shim) != LUA_OK) {
    fprintf(stderr, "shim: %s\n", lua_tostring(L, -1));
  } else if (luaL_dofile(L, path) != LUA_OK) {
    fprintf(stderr, "%s: %s\n", path, lua_tostring(L, -1));
  } else {
    lua_getglobal(L, "spec_counts");
    lua_call(L, 0, 2);
    int passed = (int)lua_tointeger(L, -2), failed = (int)lua_tointeger(L, -1);
    fprintf(stderr, "%s: %d passed, %d failed\n", path, passed, failed);
    rc = failed || !passed;
  }
  lua_close(L);
  return rc;
}

int main(int argc, char **argv) {
  if (argc < 2) {
    fprintf(stderr, "usage: %s spec.lua...\n", argv[0]);
    return 2;
  }
  int rc = 0;
  for (int i = 1; i < argc; i++) rc |= run(argv[i]);
  return rc;
}
