-- run.lua — runs the busted specs of prsh's Lua library inside prsh.
--
-- Debian's busted is installed for Lua 5.1 and 5.4 (its modules sit in
-- /usr/share/lua/5.4 too), but /usr/bin/busted starts the system `lua`.
-- Running busted's own runner here instead puts the specs on Lua 5.4 with
-- the real prs module, help and the unit globals, exactly as scripts see
-- them. usage: prsh tests/lua/run.lua [busted options] [dir or specs]
-- (default: the *_spec.lua files next to this file)
local here = arg and arg[0] and arg[0]:match("^(.*)/[^/]*$") or "."
local has_path = false
for i = 1, #arg do
  if not arg[i]:match("^%-") then has_path = true end
end
if not has_path then table.insert(arg, here) end
local ok, runner = pcall(require, "busted.runner")
if not ok then
  io.stderr:write("run.lua: busted is not installed for Lua 5.4 (Debian package lua-busted): ", runner, "\n")
  os.exit(1)
end
runner({ standalone = false })
