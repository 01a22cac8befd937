-- script_args.lua — the command line of the scripts that take key=value
-- settings after their mode (calibrate.lua, identify_dynamics.lua), read
-- one way: a known key (one of opts, or of extra for keys without a
-- default) takes its value, a number when it reads as one; a misspelt key
-- is an error naming the script, not a setting silently ignored; the other
-- arguments are the positional ones, in order.
--   local args = dofile((debug.getinfo(1, "S").source:match("^@(.*/)") or "./") .. "lib/script_args.lua")
--   local pos = args.keys("calibrate.lua", arg, 2, opts, {plot = 1})
local M = {}

function M.keys(script, argv, first, opts, extra)
  local pos = {}
  for i = first, #argv do
    local k, v = argv[i]:match("^([%w_]+)=(.*)$")
    if k then
      if opts[k] == nil and not extra[k] then error(script .. ": unknown key " .. k, 2) end
      opts[k] = tonumber(v) or v
    else
      pos[#pos + 1] = argv[i]
    end
  end
  return pos
end

return M
