-- luacheck configuration of prsh (run by the ctest test lua_luacheck over
-- lua/ and scripts/). prsh is Lua 5.4 with these globals, defined by the
-- shell (help) and the prs module (prs and the unit scale factors).
std = "lua54"
read_globals = {
  prs = { other_fields = true, read_only = false },
  "mm", "um", "deg", "ms", "Hz", "help",
}
-- Numerical code writes `not (x > y)` on purpose: it is true for NaN.
ignore = { "581" }
max_line_length = false
files["tests/lua"] = { std = "+busted" }
