-- errors.lua — errors of Lua library modules that point at the user's line.
--
-- A library function that refuses its arguments should blame the caller's
-- line, not its own: the level passed to error() is found by walking up
-- past every frame of the module itself (and of C, such as log:plot calling
-- into prs.plot). prs.errors.reporter("prs.plot", source) returns that
-- fail(fmt, ...) for one module.
local M = {}

-- the message even when fmt and its values do not match (a bug in the
-- caller must not turn into "bad argument #2 to 'format'")
local function message(fmt, ...)
  local ok, msg = pcall(string.format, fmt, ...)
  if ok then return msg end
  local vals = {}
  for i = 1, select("#", ...) do vals[i] = tostring((select(i, ...))) end
  return tostring(fmt) .. (#vals > 0 and (" (" .. table.concat(vals, ", ") .. ")") or "")
end

function M.reporter(prefix, source)
  if type(prefix) ~= "string" then
    error(string.format("prs.errors.reporter: prefix: a string expected, got %s", type(prefix)), 2)
  end
  if type(source) ~= "string" then
    error(string.format("prs.errors.reporter: source: a chunk source (debug.getinfo(1, \"S\").source) expected, got %s",
      type(source)), 2)
  end
  return function(fmt, ...)
    local level = 2
    while true do
      local info = debug.getinfo(level, "S")
      if not info then level = 1 break end
      if info.source ~= source and info.what ~= "C" then break end
      level = level + 1
    end
    error(prefix .. ": " .. message(fmt, ...), level)
  end
end

if prs and prs.setdoc then
  prs.setdoc(M.reporter, "prs.errors.reporter", "prs.errors.reporter(prefix, source) -> fail(fmt, ...)",
    "For Lua library modules: a fail function that raises \"prefix: message\" at the first caller outside the "
      .. "module whose chunk source is given (and outside C).\n"
      .. "  local fail = prs.errors.reporter(\"prs.plot\", debug.getinfo(1, \"S\").source)")
end

return M
