-- errors.lua — errors of Lua library modules that point at the user's line.
--
-- A library function that refuses its arguments should blame the caller's
-- line, not its own: the level passed to error() is found by walking up
-- past every frame of the module itself (and of C, such as log:plot calling
-- into prs.plot). prs.errors.reporter("prs.plot", source) returns that
-- fail(fmt, ...) for one module.
local M = {}

function M.reporter(prefix, source)
  return function(fmt, ...)
    local level = 2
    while true do
      local info = debug.getinfo(level, "S")
      if not info then level = 1 break end
      if info.source ~= source and info.what ~= "C" then break end
      level = level + 1
    end
    error(prefix .. ": " .. string.format(fmt, ...), level)
  end
end

if prs and prs.setdoc then
  prs.setdoc(M.reporter, "prs.errors.reporter", "prs.errors.reporter(prefix, source) -> fail(fmt, ...)",
    "For Lua library modules: a fail function that raises \"prefix: message\" at the first caller outside the "
      .. "module whose chunk source is given (and outside C).\n"
      .. "  local fail = prs.errors.reporter(\"prs.plot\", debug.getinfo(1, \"S\").source)")
end

return M
