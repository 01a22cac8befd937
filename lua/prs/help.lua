-- prs.help — help() at the prompt.
--
-- Everything comes from the documentation registry (prs.doc / prs.docs),
-- which every binding fills next to its code (prs_lua_fn in C, prs.setdoc
-- in Lua), so help can never describe a function that is not there.
--   help()            the API, grouped, one signature a line
--   help(f)           f's signature and doc (units, example)
--   help(m)           a userdata: its type's doc and its methods
--   help(prs.model)   a constructor: its doc and the methods of what it makes
--   help "ik"         by name (last component is enough), else a search
-- text(x) returns what show(x) prints, for tests and for scripts.
--
-- The Lua modules (lua/prs/<name>.lua) register their docs when they load,
-- and prs loads them on first use; so a lookup by name that misses, a
-- search and the overview first load the modules prs.lua_modules() lists
-- (help "bode" before prs.plot was ever touched). A module that fails to
-- load is skipped here; using it raises its error.

local M = {}

local function docs()
  return prs.docs()
end

-- loads lua/prs/<name>.lua for the names given (default: every module on
-- disk) so that their docs are in the registry
local function load_modules(names)
  for _, n in ipairs(names or prs.lua_modules()) do
    if not package.loaded["prs." .. n] then pcall(function() return prs[n] end) end
  end
end

-- the Lua modules that loaded, documented
local function modules()
  local list = {}
  for _, k in ipairs(prs.lua_modules()) do
    local v = rawget(prs, k)
    if v ~= nil and prs.doc(v) and package.loaded["prs." .. k] then list[#list + 1] = k end
  end
  return list
end

-- prs.doc by name, loading the module the name points at first ("plot",
-- "prs.plot", "prs.plot.bode"; a module's own name means the module, not
-- log:compare), then, if still unknown, all of them
local function doc_by_name(x)
  local mod = x:match("^prs%.([%w_]+)") or x:match("^([%w_]+)$")
  local is_mod = false
  for _, n in ipairs(prs.lua_modules()) do
    if n == mod then is_mod = true end
  end
  if is_mod then
    load_modules({ mod })
    if x == mod then
      local name, sig, doc = prs.doc("prs." .. mod)
      if name then return name, sig, doc end
    end
  end
  local name, sig, doc = prs.doc(x)
  if name then return name, sig, doc end
  load_modules()
  return prs.doc(x)
end

local function wrap(text, width, indent)
  local out = {}
  for line in (text .. "\n"):gmatch("(.-)\n") do
    if line:match("^%s") or #line + #indent <= width then
      out[#out + 1] = indent .. line
    else
      local cur = indent
      for word in line:gmatch("%S+") do
        if #cur + #word + 1 > width and #cur > #indent then
          out[#out + 1] = cur
          cur = indent .. word
        else
          cur = (#cur > #indent) and (cur .. " " .. word) or (cur .. word)
        end
      end
      out[#out + 1] = cur
    end
  end
  return table.concat(out, "\n")
end

local function width()
  local w = tonumber(os.getenv("COLUMNS") or "")
  return (w and w >= 40) and math.min(w, 100) or 80
end

local function entry_text(name, sig, doc)
  local s = sig or name
  if doc and doc ~= "" then s = s .. "\n" .. wrap(doc, width(), "  ") end
  return s
end

local function prefix_of(name)
  return name:match("^(.*[.:])[^.:]+$") or ""
end

-- entries whose name starts with prefix ("m:"), as "  sig" lines
local function listing(prefix, title)
  local lines = {}
  for _, d in ipairs(docs()) do
    if d.name:sub(1, #prefix) == prefix and not d.name:sub(#prefix + 1):find("[.:]") then
      lines[#lines + 1] = "  " .. d.sig
    end
  end
  if #lines == 0 then return nil end
  return (title or prefix) .. "\n" .. table.concat(lines, "\n")
end

local function overview()
  load_modules()
  local groups, order = {}, {}
  for _, d in ipairs(docs()) do
    local p = prefix_of(d.name)
    if not groups[p] then
      groups[p] = {}
      order[#order + 1] = p
    end
    table.insert(groups[p], "  " .. d.sig)
  end
  table.sort(order)
  local out = { "prsh: the 3PRS manipulator from Lua. SI units in and out (m, rad, s, N); "
    .. "mm, um, deg, ms, Hz are scale factors: m:ik{pz = 78*mm}." }
  for _, p in ipairs(order) do
    local title = p == "" and "globals" or p:gsub("[.:]$", {["."] = "", [":"] = ":"})
    out[#out + 1] = ""
    out[#out + 1] = title
    for _, l in ipairs(groups[p]) do out[#out + 1] = l end
  end
  local mods = modules()
  out[#out + 1] = ""
  out[#out + 1] = "More: help(f), help \"name\" (e.g. help \"ik\"), help \"word\" to search; Tab completes names."
  out[#out + 1] = "Lua modules (loaded on first use): "
    .. (#mods > 0 and "prs." .. table.concat(mods, ", prs.") or "none") .. "."
  return table.concat(out, "\n")
end

-- methods of a userdata's metatable, documented ones as signatures
local function methods_of(v)
  local mt = getmetatable(v)
  if type(mt) ~= "table" then return nil end
  local src = type(rawget(mt, "methods")) == "table" and mt.methods
    or (type(rawget(mt, "__index")) == "table" and mt.__index) or mt
  local lines = {}
  for k, f in pairs(src) do
    if type(k) == "string" and not k:match("^__") and type(f) == "function" then
      local _, sig = prs.doc(f)
      lines[#lines + 1] = "  " .. (sig or k .. "  (undocumented)")
    end
  end
  table.sort(lines)
  return #lines > 0 and table.concat(lines, "\n") or nil
end

local function search(word)
  local w, hits = word:lower(), {}
  for _, d in ipairs(docs()) do
    if (d.name .. " " .. d.sig .. " " .. d.doc):lower():find(w, 1, true) then hits[#hits + 1] = d end
  end
  return hits
end

function M.text(...)
  if select("#", ...) == 0 then return overview() end
  local x = ...
  if type(x) == "string" then
    local name, sig, doc = doc_by_name(x)
    if name then
      local s = entry_text(name, sig, doc)
      local ctor = sig and sig:match("%->%s*([%a_][%w_]*)%s*$")
      local meth = ctor and listing(ctor .. ":", "methods of " .. ctor .. ":")
      return meth and (s .. "\n\n" .. meth) or s
    end
    local hits = search(x)
    if #hits == 1 then return entry_text(hits[1].name, hits[1].sig, hits[1].doc) end
    if #hits == 0 then return "no help for '" .. x .. "'; help() lists everything" end
    local lines = { #hits .. " entries mention '" .. x .. "':" }
    for _, d in ipairs(hits) do lines[#lines + 1] = "  " .. d.sig end
    return table.concat(lines, "\n")
  end
  local name, sig, doc = prs.doc(x)
  local parts = {}
  if name then parts[1] = entry_text(name, sig, doc) end
  if type(x) == "userdata" then
    local mt = getmetatable(x)
    local tname = type(mt) == "table" and rawget(mt, "__name")
    if not name and tname then
      local n2, s2, d2 = prs.doc(tname)
      if n2 then parts[#parts + 1] = entry_text(n2, s2, d2) end
    end
    local ms = methods_of(x)
    if ms then parts[#parts + 1] = "methods:\n" .. ms end
  elseif type(x) == "table" then
    local lines = {}
    for k, v in pairs(x) do
      if type(k) == "string" and (type(v) == "function" or type(v) == "table") then
        local _, s2 = prs.doc(v)
        if s2 then lines[#lines + 1] = "  " .. s2 end
      end
    end
    table.sort(lines)
    if #lines > 0 then parts[#parts + 1] = "contents:\n" .. table.concat(lines, "\n") end
  end
  if name and sig then
    local ctor = sig:match("%->%s*([%a_][%w_]*)%s*$")
    local meth = ctor and listing(ctor .. ":", "methods of " .. ctor .. ":")
    if meth then parts[#parts + 1] = meth end
  end
  if #parts == 0 then
    return "no documentation for this " .. type(x) .. " value; help() lists the API"
  end
  return table.concat(parts, "\n\n")
end

function M.show(...)
  io.stdout:write(M.text(...), "\n")
end

setmetatable(M, { __call = function(_, ...) return M.show(...) end })

prs.setdoc(M, "prs.help", "prs.help(...) (also the global help)",
  "The help system: help() lists the API; help(f | value | \"name\") shows one entry.")
prs.setdoc(M.text, "prs.help.text", "prs.help.text([x]) -> string",
  "What help(x) prints, as a string.\n  s = prs.help.text \"ik\"")
prs.setdoc(M.show, "prs.help.show", "prs.help.show([x])", "Prints help(x) to stdout.")

return M
