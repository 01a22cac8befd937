-- prs.pretty — how values look at the prsh prompt.
--
-- Tables print nested with sorted keys (the array part first, in order),
-- on one line when they fit and indented otherwise, cut at a depth and at a
-- number of items per table, and a table met again inside itself is marked
-- <cycle> instead of recursing. Anything with a __tostring (prs.mat, poses,
-- models, later logs and rigs) prints through it, limited to one screen, so
-- the object decides its own summary. Poses print in mm and degrees; their
-- fields are SI, and prs.pretty.raw(p) (or options.raw = true) shows them.
-- Documented functions print with their signature. Strings at the top level
-- print as they are (as in lua), inside tables quoted.

local M = {}

M.options = {
  depth = 4,      -- nesting shown before {...}
  items = 50,     -- entries shown per table
  width = nil,    -- line width; nil: $COLUMNS or 80
  lines = nil,    -- lines of a __tostring summary; nil: $LINES - 2 or 40
  raw = false,    -- true: tables with a __tostring print their fields
}

local function envnum(name, default)
  local v = tonumber(os.getenv(name) or "")
  return (v and v >= 10) and math.floor(v) or default
end

-- Errors point at the user's line, and name the option that is wrong.
local fail = require("prs.errors").reporter("prs.pretty", debug.getinfo(1, "S").source)

local kinds = { depth = "count", items = "count", width = "count", lines = "count", raw = "boolean" }

local function valid(k, v)
  if kinds[k] == "boolean" then return type(v) == "boolean" end
  return math.type(v) ~= nil and v >= 0 and v < 2 ^ 31 and v == math.floor(v)
end

local function describe_value(v)
  return type(v) == "string" and string.format("%q", v) or tostring(v)
end

local function opt(o, k)
  local v = o and o[k]
  local where = "opts"
  if v == nil then v, where = M.options[k], "prs.pretty.options" end
  if v == nil and k == "width" then v = envnum("COLUMNS", 80) end
  if v == nil and k == "lines" then v = envnum("LINES", 42) - 2 end
  if v == nil and k == "raw" then v = false end
  if not valid(k, v) then
    fail("%s.%s must be %s, got %s", where, k, kinds[k] == "boolean" and "true or false" or "a whole number >= 0",
      describe_value(v))
  end
  return v
end

-- the options a caller passes: a table of known keys
local function check_opts(fn, o)
  if o == nil then return end
  if type(o) ~= "table" then fail("%s: options: a table expected, got %s", fn, type(o)) end
  for k in pairs(o) do
    if not kinds[k] then
      fail("%s: unknown option %s (options: depth, items, lines, raw, width)", fn, describe_value(k))
    end
    opt(o, k) -- checks its value
  end
end

-- tostring that survives a failing __tostring (keys are sorted by it)
local function safe_tostring(v)
  local ok, s = pcall(tostring, v)
  return (ok and type(s) == "string") and s or "?"
end

local escapes = { ["\n"] = "\\n", ["\t"] = "\\t", ["\r"] = "\\r", ['"'] = '\\"', ["\\"] = "\\\\" }

local function quote(s)
  return '"' .. s:gsub('[%c"\\]', function(c)
    return escapes[c] or string.format("\\%03d", c:byte())
  end) .. '"'
end

local function is_ident(k)
  return type(k) == "string" and k:match("^[%a_][%w_]*$") ~= nil and not ({
    ["and"] = 1, ["break"] = 1, ["do"] = 1, ["else"] = 1, ["elseif"] = 1, ["end"] = 1, ["false"] = 1,
    ["for"] = 1, ["function"] = 1, ["goto"] = 1, ["if"] = 1, ["in"] = 1, ["local"] = 1, ["nil"] = 1,
    ["not"] = 1, ["or"] = 1, ["repeat"] = 1, ["return"] = 1, ["then"] = 1, ["true"] = 1,
    ["until"] = 1, ["while"] = 1,
  })[k]
end

local typeorder = { number = 1, string = 2, boolean = 3 }

local function keyless(a, b)
  local ta, tb = type(a), type(b)
  if ta ~= tb then return (typeorder[ta] or 9) < (typeorder[tb] or 9) or
    ((typeorder[ta] or 9) == (typeorder[tb] or 9) and ta < tb) end
  if ta == "number" or ta == "string" then return a < b end
  if ta == "boolean" then return (not a) and b end
  return safe_tostring(a) < safe_tostring(b)
end

-- __tostring through pcall, cut to `lines` lines
local function summary(v, o)
  local ok, s = pcall(tostring, v)
  if not ok then return "<error in __tostring: " .. tostring(s) .. ">" end
  if type(s) ~= "string" then return "<__tostring returned a " .. type(s) .. ">" end
  local max, n, cut = opt(o, "lines"), 0, nil
  for pos in s:gmatch("()\n") do
    n = n + 1
    if n == max then cut = pos end
  end
  if cut and n >= max then
    s = s:sub(1, cut - 1) .. string.format("\n... (%d more lines)", n - max + 1)
  end
  return s
end

local function fn_text(f)
  local ok, name, sig = pcall(function() return prs.doc(f) end)
  if ok and name then return "function " .. (sig or name) end
  return tostring(f)
end

local format

local function format_table(t, o, depth, path, indent)
  if path[t] then return "<cycle: " .. safe_tostring(t):gsub("^table: ", "table ") .. ">" end
  if depth >= opt(o, "depth") then
    local n = 0
    for _ in next, t do n = n + 1 end
    return n == 0 and "{}" or string.format("{...%d}", n)
  end
  path[t] = true
  local keys, n = {}, rawlen(t)
  local arrayn = 0
  for i = 1, n do
    if rawget(t, i) == nil then break end
    arrayn = i
  end
  for k in next, t do
    if not (math.type(k) == "integer" and k >= 1 and k <= arrayn) then keys[#keys + 1] = k end
  end
  table.sort(keys, keyless)
  local maxitems = opt(o, "items")
  local parts, total = {}, arrayn + #keys
  local sub = indent .. "  "
  local function add(s)
    if #parts < maxitems then parts[#parts + 1] = s end
  end
  for i = 1, arrayn do add(format(rawget(t, i), o, depth + 1, path, sub)) end
  for _, k in ipairs(keys) do
    if #parts >= maxitems then break end
    local ks = is_ident(k) and k or "[" .. format(k, o, depth + 1, path, sub) .. "]"
    add(ks .. " = " .. format(rawget(t, k), o, depth + 1, path, sub))
  end
  path[t] = nil
  if total > #parts then parts[#parts + 1] = string.format("... (%d more)", total - #parts) end
  if #parts == 0 then return "{}" end
  local one = "{" .. table.concat(parts, ", ") .. "}"
  if not one:find("\n", 1, true) and #indent + #one <= opt(o, "width") then return one end
  return "{\n" .. sub .. table.concat(parts, ",\n" .. sub) .. "\n" .. indent .. "}"
end

function format(v, o, depth, path, indent)
  local t = type(v)
  if t == "string" then
    return depth == 0 and v or quote(v)
  elseif t == "number" then
    if v ~= v then return "nan" end
    return tostring(v)
  elseif t == "function" then
    return fn_text(v)
  elseif t == "table" or t == "userdata" then
    local mt = getmetatable(v)
    local has_ts = type(mt) == "table" and rawget(mt, "__tostring") ~= nil
    if has_ts and not (t == "table" and (opt(o, "raw") or (o and o.raw_top and depth == 0))) then
      local s = summary(v, o)
      if depth > 0 then s = s:gsub("\n", "\n" .. indent) end
      return s
    end
    if t == "table" then return format_table(v, o, depth, path, indent) end
    return tostring(v)
  end
  return tostring(v)
end

--- prs.pretty.format(v [, opts]) -> string
function M.format(v, o)
  check_opts("format", o)
  return format(v, o, 0, {}, "")
end

--- prs.pretty.raw(v [, opts]) -> string: v's own fields, ignoring its __tostring
function M.raw(v, o)
  check_opts("raw", o)
  local oo = setmetatable({ raw_top = true }, { __index = o })
  return format(v, oo, 0, {}, "")
end

--- the prompt's printer: every result, tab-separated on one line when each
--- fits on a line, else one per line
function M.repl(...)
  local n = select("#", ...)
  local out, multi = {}, false
  for i = 1, n do
    out[i] = M.format((select(i, ...)))
    if out[i]:find("\n", 1, true) then multi = true end
  end
  return table.concat(out, multi and "\n" or "\t")
end

if prs and prs.setdoc then
  prs.setdoc(M, "prs.pretty", "prs.pretty.format(v), prs.pretty.raw(v), prs.pretty.options",
    "The prompt's printer. options: depth (4), items per table (50), width (columns, $COLUMNS), lines of a "
      .. "__tostring summary ($LINES - 2), raw (false: true prints poses and other tables with a __tostring "
      .. "as their SI fields).\n  prs.pretty.options.depth = 2; print(prs.pretty.raw(m:home()))")
  prs.setdoc(M.format, "prs.pretty.format", "prs.pretty.format(v [, opts]) -> string",
    "v as the prompt shows it: tables nested with sorted keys, depth and item limits, <cycle> marks; values "
      .. "with __tostring through it. opts override prs.pretty.options for this call.\n"
      .. "  print(prs.pretty.format({a = 1, {2, 3}}, {depth = 1}))")
  prs.setdoc(M.raw, "prs.pretty.raw", "prs.pretty.raw(v [, opts]) -> string",
    "Like format, but a table's own fields even when it has a __tostring: a pose in SI (m, rad).\n"
      .. "  print(prs.pretty.raw(m:fk(m:ik{pz = 78*mm})))")
  prs.setdoc(M.repl, "prs.pretty.repl", "prs.pretty.repl(...) -> string",
    "What the prompt prints for the results of a line: each formatted, tab-separated, or one per line when "
      .. "any spans lines.")
end

return M
