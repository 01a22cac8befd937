-- sweep.lua — prs.sweep: design and gain studies, sharded on GNU parallel
-- and Slurm, resumable, merged into one CSV.
--
-- A study is a list of points over named parameters (a design: grid,
-- random, Latin hypercube, Sobol or an explicit table) and a Lua function
-- run once per point that returns a table of metrics. Everything that makes
-- a point is derived from the study alone — its values from the design, its
-- seed from the study seed and its index (splitmix64, in Lua's 64-bit
-- integers, so no platform's math.random enters) — so a point is a pure
-- function of (point, seed), and any split of the points over processes and
-- machines gives the same rows bit for bit.
--
-- Scheduling is not done here: one process runs one shard (every n-th
-- point), and GNU parallel or a Slurm job array starts the processes; the
-- shard comes from --shard i/n, else SLURM_ARRAY_TASK_ID/MIN/COUNT, else
-- PARALLEL_SEQ with --shards n. Each shard appends one line per finished
-- point to its journal (flushed: a killed shard loses at most the point it
-- was running) and writes its CSV when complete; a line is a result only if
-- it is whole (ends in the end marker and a newline), so a truncated journal
-- is never read as results. merge checks that every point is present
-- exactly once. Errors of points are text in the journal (and the merged
-- <out>.errors), never in the numeric CSV, whose ok column says 0.
--
-- This file is over 800 lines because a study's pieces (designs, journal,
-- shards, merge, commands, progress, plots) share the study object and its
-- column rule; split it when one of them grows.

local M = {}
local fail = require("prs.errors").reporter("prs.sweep", debug.getinfo(1, "S").source)

-- A study's points are made before it runs (its fingerprint is over all of
-- them): 10^7 points are ~2 GB of Lua tables, the most that is still a
-- mistake to refuse rather than a mistake to try.
local MAX_POINTS = 10000000

-- ---- column names --------------------------------------------------------

-- The documented mapping from a parameter or metric name to a CSV column
-- (an identifier, doc/COLLAB.md): every character outside [A-Za-z0-9_]
-- becomes "_", and a name starting with a digit gets a leading "_".
--   controller.kV -> controller_kV, actuator[2].kt -> actuator_2__kt
function M.column(name)
  if type(name) ~= "string" or name == "" then fail("a parameter or metric name (a string) expected, got %s", tostring(name)) end
  local c = name:gsub("[^%w_]", "_")
  if c:match("^%d") then c = "_" .. c end
  return c
end

local RESERVED = { point = true, seed = true, ok = true }

-- ---- deterministic random numbers (splitmix64) ------------------------------

local function mix(z)
  z = (z ~ (z >> 30)) * -4658895280553007687 -- 0xBF58476D1CE4E5B9
  z = (z ~ (z >> 27)) * -7723592293110705685 -- 0x94D049BB133111EB
  return z ~ (z >> 31)
end
local GOLDEN = -7046029254386353131 -- 0x9E3779B97F4A7C15

-- a generator: r() -> [0, 1) with 53 random bits
local function rng(seed)
  local s = mix(seed + GOLDEN)
  return function()
    s = s + GOLDEN
    return (mix(s) >> 11) * 0x1p-53
  end
end

-- The seed of point i of a study with seed s: 1 .. 2^31 - 1 (fits every
-- seed option of prsh, e.g. prs.sim.run's).
function M.point_seed(s, i)
  s, i = math.tointeger(s) or s, math.tointeger(i) or i
  if math.type(s) ~= "integer" then fail("point_seed: seed must be an integer, got %s", tostring(s)) end
  if math.type(i) ~= "integer" then fail("point_seed: point index must be an integer, got %s", tostring(i)) end
  return (mix(mix(s * 0x100000001 + GOLDEN) + i * GOLDEN) >> 33) % 0x7fffffff + 1
end

-- ---- designs ---------------------------------------------------------------

local function num(v) return string.format("%.17g", v) end

-- params: an ordered list {{name, lo, hi [, log = true] | values = {...} [, n = k] [, unit =]}, ...}
local function check_params(params, design)
  if type(params) ~= "table" or #params == 0 then
    fail("params: an ordered list {{\"controller.kV\", 40, 100}, ...} expected")
  end
  local out, cols = {}, {}
  for i, p in ipairs(params) do
    if type(p) ~= "table" then fail("params[%d]: {name, lo, hi} or {name, values = {...}} expected, got %s", i, type(p)) end
    local name = p[1] or p.name
    local col = M.column(name)
    if RESERVED[col] then fail("params[%d]: %q is reserved for a column of its own (point, seed, ok)", i, name) end
    if cols[col] then fail("params[%d]: %q and %q both become column %s", i, cols[col], name, col) end
    cols[col] = name
    local q = { name = name, col = col, lo = p[2] or p.lo, hi = p[3] or p.hi, log = p.log, values = p.values,
      n = p.n, unit = p.unit or "" }
    if q.values then
      if type(q.values) ~= "table" or #q.values == 0 then fail("params[%d] (%s): values must be a non-empty list", i, name) end
      for k, v in ipairs(q.values) do
        if type(v) ~= "number" then fail("params[%d] (%s): values[%d] is %s, not a number", i, name, k, type(v)) end
      end
    elseif design ~= "table" then
      if type(q.lo) ~= "number" or type(q.hi) ~= "number" or not (q.lo <= q.hi) then
        fail("params[%d] (%s): lo <= hi numbers expected ({name, lo, hi}), got %s, %s", i, name, tostring(q.lo), tostring(q.hi))
      end
      if q.log and not (q.lo > 0) then fail("params[%d] (%s): log = true needs lo > 0", i, name) end
      if design == "grid" then
        if q.n == nil then fail("params[%d] (%s): a grid needs values = {...} or n = k (points from lo to hi)", i, name) end
        local n = math.tointeger(q.n)
        if not n or n < 1 or n > MAX_POINTS then
          fail("params[%d] (%s): n = %s must be a whole number in 1..%d", i, name, tostring(q.n), MAX_POINTS)
        end
        q.n = n
        local v = {}
        for k = 0, q.n - 1 do
          local u = q.n == 1 and 0 or k / (q.n - 1)
          v[k + 1] = q.log and q.lo * (q.hi / q.lo) ^ u or q.lo + (q.hi - q.lo) * u
        end
        v[q.n] = q.n > 1 and q.hi or v[q.n]
        q.values = v
      end
    end
    out[i] = q
  end
  return out
end

-- u in [0, 1) to the parameter's range (or one of its values)
local function scale(q, u)
  if q.values then return q.values[math.min(#q.values, math.floor(u * #q.values) + 1)] end
  if q.log then return q.lo * (q.hi / q.lo) ^ u end
  return q.lo + (q.hi - q.lo) * u
end

-- the unit-cube coordinates of every point: u[i][j]
local function unit_design(design, d, n, seed, center)
  local u = {}
  if design == "random" then
    local r = rng(seed)
    for i = 1, n do
      u[i] = {}
      for j = 1, d do u[i][j] = r() end
    end
  elseif design == "lhs" then
    -- one point in each of the n strata of every parameter: per parameter a
    -- random permutation of the strata, and a random offset in each
    local r = rng(seed)
    for i = 1, n do u[i] = {} end
    for j = 1, d do
      local perm = {}
      for i = 1, n do perm[i] = i - 1 end
      for i = n, 2, -1 do
        local k = math.floor(r() * i) + 1
        perm[i], perm[k] = perm[k], perm[i]
      end
      for i = 1, n do u[i][j] = (perm[i] + (center and 0.5 or r())) / n end
    end
  elseif design == "sobol" then
    if d > 40 then fail("sobol: %d parameters; GSL's Sobol sequence takes at most 40", d) end
    u = prs.opt.qrng("sobol", d, n, 0)
  end
  return u
end

local Study = {}
Study.__index = Study


local DESIGNS = { grid = true, random = true, lhs = true, sobol = true, table = true }

local study_keys = { name = "string", params = "table", design = "string", n = "number", points = "table", seed = "number",
  run = "function", metrics = "table", units = "table", out = "string", center = "boolean", progress = "boolean" }

-- FNV-1a over a string, 64 bits, as 16 hex digits
local function fnv(s)
  local h = -3750763034362895579 -- 0xcbf29ce484222325
  for i = 1, #s do h = (h ~ s:byte(i)) * 0x100000001b3 end
  return string.format("%016x", h)
end

function M.study(o)
  if type(o) ~= "table" then fail("prs.sweep.study{params = {...}, design =, run = function(p, seed) ... end} expected") end
  for k, v in pairs(o) do
    if not study_keys[k] then
      local known = {}
      for kk in pairs(study_keys) do known[#known + 1] = kk end
      table.sort(known)
      fail("unknown option %s (options: %s)", tostring(k), table.concat(known, ", "))
    end
    if type(v) ~= study_keys[k] then fail("%s: %s expected, got %s", k, study_keys[k], type(v)) end
  end
  local design = o.design or (o.points and "table" or "grid")
  if not DESIGNS[design] then fail("design %q (grid, random, lhs, sobol, table)", design) end
  if type(o.run) ~= "function" then fail("run: the point function run(p, seed, index) -> {metric = value, ...} is required") end
  local S = setmetatable({ name = o.name or "study", design = design, seed = math.tointeger(o.seed or 1), run_fn = o.run,
    units = o.units or {}, progress = o.progress ~= false }, Study)
  if not S.seed then fail("seed: an integer expected, got %s", tostring(o.seed)) end
  S.out = o.out or S.name
  local pts = {}
  if design == "table" then
    if type(o.points) ~= "table" or #o.points == 0 then fail("design = \"table\" needs points = {{name = value, ...}, ...}") end
    local params = o.params
    if not params then
      params = {}
      for k in pairs(o.points[1]) do params[#params + 1] = { k } end
      table.sort(params, function(a, b) return a[1] < b[1] end)
    end
    for i, p in ipairs(params) do
      if type(p) == "string" then params[i] = { p } end
    end
    S.params = check_params(params, design)
    for i, p in ipairs(o.points) do
      local v = {}
      for j, q in ipairs(S.params) do
        v[j] = p[q.name]
        if type(v[j]) ~= "number" then fail("points[%d]: %s is %s, not a number", i, q.name, type(v[j])) end
      end
      for k in pairs(p) do
        local known = false
        for _, q in ipairs(S.params) do known = known or q.name == k end
        if not known then fail("points[%d]: %s is not a parameter of the study", i, tostring(k)) end
      end
      pts[i] = v
    end
  else
    if o.points then fail("points = {...} is for design = \"table\"") end
    S.params = check_params(o.params, design)
    if design == "grid" then
      -- every combination once, the first parameter slowest (nested loops in listed order)
      local total = 1.0 -- a float: 10^9 x 10^9 must not wrap around
      for _, q in ipairs(S.params) do total = total * #q.values end
      if total > MAX_POINTS then
        fail("a grid of %.6g points (more than %d); use a random, lhs or sobol design", total, MAX_POINTS)
      end
      total = math.tointeger(total)
      for i = 0, total - 1 do
        local v, rest = {}, i
        for j = #S.params, 1, -1 do
          local q = S.params[j]
          v[j] = q.values[rest % #q.values + 1]
          rest = rest // #q.values
        end
        pts[i + 1] = v
      end
    else
      local n = math.tointeger(o.n)
      if not n or n < 1 or n > MAX_POINTS then
        fail("design = %q needs n = the number of points (a whole number in 1..%d), got %s", design, MAX_POINTS,
          tostring(o.n))
      end
      for _, u in ipairs(unit_design(design, #S.params, n, S.seed, o.center)) do
        local v = {}
        for j, q in ipairs(S.params) do v[j] = scale(q, u[j]) end
        pts[#pts + 1] = v
      end
    end
  end
  S.values = pts
  S.n = #pts
  if o.metrics then
    S.metrics = {}
    for i, m in ipairs(o.metrics) do
      local c = M.column(m)
      if RESERVED[c] then fail("metrics[%d]: %q is reserved (point, seed, ok)", i, m) end
      S.metrics[i] = { name = m, col = c }
    end
  end
  -- the fingerprint: what the points are; a journal or shard of another study is refused
  local parts = { S.design, tostring(S.seed) }
  for _, q in ipairs(S.params) do parts[#parts + 1] = q.name end
  for _, v in ipairs(pts) do
    local row = {}
    for j = 1, #v do row[j] = num(v[j]) end
    parts[#parts + 1] = table.concat(row, ",")
  end
  S.fingerprint = fnv(table.concat(parts, ";"))
  return S
end

-- point i: {index, seed, values = {v1, ...}, p = {["controller.kV"] = v, controller = {kV = v}}}
function Study:point(i)
  local v = self.values[i]
  if not v then fail("point %s: the study has points 1 .. %d", tostring(i), self.n) end
  local p = {}
  for j, q in ipairs(self.params) do
    p[q.name] = v[j]
    local group, key = q.name:match("^([%w_]+)%.([%w_]+)$")
    if group then
      if type(p[group]) ~= "table" then
        if p[group] ~= nil then fail("parameter %s and a parameter named %s cannot both exist", q.name, group) end
        p[group] = {}
      end
      p[group][key] = v[j]
    end
  end
  return { index = i, seed = M.point_seed(self.seed, i), values = v, p = p }
end

-- ---- the journal -------------------------------------------------------------

local JOURNAL_MAGIC = "#prsh-study-journal 1 "

local function esc(s) return (tostring(s):gsub("\\", "\\\\"):gsub("\t", "\\t"):gsub("\n", "\\n"):gsub("\r", "\\r")) end
local function unesc(s)
  return (s:gsub("\\(.)", { ["\\"] = "\\", t = "\t", n = "\n", r = "\r" }))
end
local function fmtnum(v)
  if v ~= v then return "nan" elseif v == math.huge then return "inf" elseif v == -math.huge then return "-inf" end
  return num(v)
end
local function parsenum(s)
  if s == "nan" then return 0 / 0 elseif s == "inf" then return math.huge elseif s == "-inf" then return -math.huge end
  return tonumber(s)
end

-- one line: index, seed, ok|error, metrics "col=v;col=v", escaped error, end marker
local function journal_line(r)
  local ms = {}
  for _, kv in ipairs(r.metrics) do ms[#ms + 1] = kv[1] .. "=" .. fmtnum(kv[2]) end
  return string.format("%d\t%d\t%s\t%s\t%s\t.\n", r.index, r.seed, r.ok and "ok" or "error", table.concat(ms, ";"),
    r.ok and "" or esc(r.error))
end

-- the whole, valid lines of a journal; a last line without its newline or
-- end marker (the shard was killed while writing it) is dropped
local function journal_read(path, fingerprint)
  local f = io.open(path, "rb")
  if not f then return nil end
  local text = f:read("a")
  f:close()
  local done, order = {}, {}
  local first = true
  for line in text:gmatch("([^\n]*)\n") do
    if first then
      first = false
      if line ~= JOURNAL_MAGIC .. fingerprint then
        fail("%s is the journal of another study (or another version of this one: its points changed); "
          .. "remove it to start again", path)
      end
    else
      local idx, seed, st, ms, err = line:match("^(%d+)\t(%d+)\t(%a+)\t([^\t]*)\t([^\t]*)\t%.$")
      if idx and (st == "ok" or st == "error") then
        local r = { index = tonumber(idx), seed = tonumber(seed), ok = st == "ok", metrics = {}, error = unesc(err) }
        local good = true
        for kv in ms:gmatch("[^;]+") do
          local k, v = kv:match("^([%w_]+)=(.+)$")
          v = v and parsenum(v)
          if not v then good = false break end
          r.metrics[#r.metrics + 1] = { k, v }
        end
        if good then
          if not done[r.index] then order[#order + 1] = r.index end
          done[r.index] = r
        end
      end
    end
  end
  return done, order
end

local function journal_open(path, fingerprint, done, order)
  -- rewritten with its valid lines only, so that an append never follows a torn line
  local tmp = path .. ".tmp"
  local f, err = io.open(tmp, "wb")
  if not f then fail("cannot write the journal: %s", err) end
  f:write(JOURNAL_MAGIC, fingerprint, "\n")
  for _, i in ipairs(order or {}) do f:write(journal_line(done[i])) end
  f:close()
  local ok, rerr = os.rename(tmp, path)
  if not ok then fail("cannot write the journal %s: %s", path, rerr) end
  f = io.open(path, "ab")
  f:setvbuf("no")
  return f
end

-- ---- running one point ----------------------------------------------------------

local function is_stop(msg)
  msg = tostring(msg)
  return msg:match("interrupted$") or msg:match("terminated by %S+$")
end

function Study:eval(i)
  local pt = self:point(i)
  math.randomseed(pt.seed) -- a point that uses math.random is reproducible too
  local ok, res = pcall(self.run_fn, pt.p, pt.seed, i)
  local r = { index = i, seed = pt.seed, ok = ok, metrics = {} }
  if ok and type(res) ~= "table" then ok, res = false, "the point function returned " .. type(res) .. ", not a table of metrics" end
  if not ok then
    if is_stop(res) then error(res, 0) end -- Ctrl-C, SIGTERM: stop the study (the journal keeps what is done)
    r.ok, r.error = false, tostring(res)
    return r
  end
  local keys = {}
  for k, v in pairs(res) do
    if type(k) ~= "string" then r.ok, r.error = false, "metric keys must be names, got " .. tostring(k) return r end
    if type(v) == "boolean" then v = v and 1 or 0 end
    if type(v) ~= "number" then
      r.ok, r.error = false, string.format("metric %s is %s, not a number", k, type(v))
      return r
    end
    keys[#keys + 1] = { M.column(k), v + 0.0, k }
  end
  if self.metrics then
    local allowed = {}
    for _, m in ipairs(self.metrics) do allowed[m.col] = true end
    for _, kv in ipairs(keys) do
      if not allowed[kv[1]] then
        r.ok, r.error = false, string.format("metric %s is not in the study's metrics", kv[3])
        return r
      end
    end
  end
  table.sort(keys, function(a, b) return a[1] < b[1] end)
  for _, kv in ipairs(keys) do r.metrics[#r.metrics + 1] = { kv[1], kv[2] } end
  return r
end

-- ---- progress ---------------------------------------------------------------------

local function progress_new(S, total, enabled)
  local pr = { t0 = prs.opt.clock(), last = -1, done = 0, failed = 0, total = total, resumed = 0,
    on = enabled and prs.opt.tty(1) }
  function pr.step(ok, final)
    if ok ~= nil then
      pr.done = pr.done + 1
      if not ok then pr.failed = pr.failed + 1 end
    end
    if not pr.on then return end
    local now = prs.opt.clock()
    if not final and now - pr.last < 0.2 then return end -- a few redraws per second, whatever the point rate
    pr.last = now
    local el = now - pr.t0
    local rate = el > 0 and (pr.done - pr.resumed) / el or 0 -- points from the journal took no time
    local left = rate > 0 and (pr.total - pr.done) / rate or 0
    io.stdout:write(string.format("\r%s: %d/%d done, %d failed, %.1f points/s, %s left\27[K", S.name, pr.done, pr.total,
      pr.failed, rate, left >= 60 and string.format("%dm%02ds", left // 60, math.floor(left % 60)) or string.format("%.0fs", left)))
    if final then io.stdout:write("\n") end
    io.stdout:flush()
  end
  return pr
end

-- ---- shards and their files ----------------------------------------------------------

function Study:files(i, n, out)
  out = out or self.out
  if n == 1 then return out .. ".csv", out .. ".journal" end
  local stem = string.format("%s.shard-%d-of-%d", out, i, n)
  return stem .. ".csv", stem .. ".journal"
end

-- the indices of shard i of n: every n-th point from i (interleaved, so that
-- a grid whose cost grows along a parameter loads every shard alike)
function Study:shard_points(i, n)
  local l = {}
  for k = i, self.n, n do l[#l + 1] = k end
  return l
end

-- the columns and the log of a set of results (rows in index order)
function Study:results_log(results, metric_cols, meta)
  local cols, units = { "point", "seed" }, { "", "" }
  for _, q in ipairs(self.params) do
    cols[#cols + 1], units[#units + 1] = q.col, q.unit ~= "" and q.unit or (self.units[q.name] or "")
  end
  cols[#cols + 1], units[#units + 1] = "ok", ""
  for _, c in ipairs(metric_cols) do
    cols[#cols + 1], units[#units + 1] = c.col, self.units[c.name] or self.units[c.col] or ""
  end
  local L = prs.log.new { columns = cols, units = units, reserve = #results }
  local order = {}
  for _, r in pairs(results) do order[#order + 1] = r end
  table.sort(order, function(a, b) return a.index < b.index end)
  for _, r in ipairs(order) do
    local row = { r.index + 0.0, r.seed + 0.0 }
    for _, v in ipairs(self.values[r.index]) do row[#row + 1] = v end
    row[#row + 1] = r.ok and 1.0 or 0.0
    local by = {}
    for _, kv in ipairs(r.metrics) do by[kv[1]] = kv[2] end
    for _, c in ipairs(metric_cols) do
      local v = by[c.col]
      row[#row + 1] = v == nil and 0 / 0 or v
    end
    L:append(row)
  end
  local names, map = {}, {}
  for _, q in ipairs(self.params) do
    names[#names + 1] = q.name
    map[#map + 1] = q.name .. "=" .. q.col
  end
  local base = { ["study.name"] = self.name, ["study.design"] = self.design, ["study.points"] = tostring(self.n),
    ["study.seed"] = tostring(self.seed), ["study.fingerprint"] = self.fingerprint,
    ["study.params"] = table.concat(names, ","), ["study.columns"] = table.concat(map, ","),
    ["prsh.version"] = prs.version, ["nlopt.version"] = prs.opt.nlopt_version,
    ["study.seed_rule"] = "point seed = prs.sweep.point_seed(study seed, point)" }
  for k, v in pairs(meta or {}) do base[k] = v end
  local keys = {}
  for k in pairs(base) do keys[#keys + 1] = k end
  table.sort(keys) -- the same file for the same study, byte for byte
  for _, k in ipairs(keys) do L:set_meta(k, base[k]) end
  return L
end

-- metric columns: the declared ones, else the sorted union of what the points returned
function Study:metric_columns(results)
  if self.metrics then return self.metrics end
  local set, l = {}, {}
  for _, r in pairs(results) do
    for _, kv in ipairs(r.metrics) do
      if not set[kv[1]] then set[kv[1]] = true l[#l + 1] = { name = kv[1], col = kv[1] } end
    end
  end
  table.sort(l, function(a, b) return a.col < b.col end)
  return l
end

local function errors_write(path, results)
  local order = {}
  for _, r in pairs(results) do if not r.ok then order[#order + 1] = r end end
  table.sort(order, function(a, b) return a.index < b.index end)
  if #order == 0 then os.remove(path) return 0 end
  local f = io.open(path, "wb")
  if f then
    f:write("# point\tseed\terror (\\n, \\t, \\\\ escaped)\n")
    for _, r in ipairs(order) do f:write(string.format("%d\t%d\t%s\n", r.index, r.seed, esc(r.error))) end
    f:close()
  end
  return #order
end

local function created()
  return os.date("!%Y-%m-%dT%H:%M:%SZ")
end

-- Runs shard i of n (default 1 of 1), resuming from its journal.
function Study:run(o)
  o = o or {}
  local i, n = o.shard and o.shard[1] or 1, o.shard and o.shard[2] or 1
  if math.type(i) ~= "integer" or math.type(n) ~= "integer" or n < 1 or i < 1 or i > n then
    fail("shard %s/%s: expected 1 <= i <= n", tostring(i), tostring(n))
  end
  local csv, jpath = self:files(i, n, o.out)
  local done, order = journal_read(jpath, self.fingerprint)
  if done and not o.resume and o.resume ~= nil then done, order = nil, nil end
  done, order = done or {}, order or {}
  local mine = self:shard_points(i, n)
  local todo = {}
  for _, k in ipairs(mine) do if not done[k] then todo[#todo + 1] = k end end
  local skipped = #mine - #todo
  local pr = progress_new(self, #mine, self.progress and o.progress ~= false)
  for _, k in ipairs(mine) do if done[k] then pr.step(done[k].ok) end end
  pr.resumed = pr.done
  local j = journal_open(jpath, self.fingerprint, done, order)
  local ok, err = pcall(function()
    for _, k in ipairs(todo) do
      local r = self:eval(k)
      j:write(journal_line(r))
      done[k] = r
      if not r.ok and not o.quiet then
        if pr.on then io.stdout:write("\r\27[K") end
        io.stderr:write(string.format("%s: point %d (seed %d) failed: %s\n", self.name, k, r.seed, r.error))
      end
      pr.step(r.ok)
    end
  end)
  j:close()
  if not ok then
    if pr.on then io.stdout:write("\n") end
    error(err, 0)
  end
  pr.step(nil, true)
  local results = {}
  for _, k in ipairs(mine) do results[#results + 1] = done[k] end
  local L = self:results_log(results, self:metric_columns(results), {
    ["study.shard"] = string.format("%d/%d", i, n), created = created(),
    ["study.script"] = arg and arg[0] or "" })
  L:save(csv)
  local failed = errors_write((csv:gsub("%.csv$", "")) .. ".errors", results)
  return { file = csv, journal = jpath, points = #mine, ran = #todo, skipped = skipped, failed = failed, log = L }
end

-- Merges the n shard files of a study into <out>.csv; every point present exactly once.
function Study:merge(n, o)
  o = o or {}
  n = math.tointeger(n)
  if not n or n < 1 then fail("merge: the number of shards n (an integer >= 1) expected") end
  local seen, results, missing_files = {}, {}, {}
  for i = 1, n do
    local csv, jpath = self:files(i, n, o.out)
    local okl, L = pcall(prs.log.load, csv)
    if not okl then
      missing_files[#missing_files + 1] = string.format("shard %d/%d: %s", i, n, tostring(L))
    else
      if L.meta["study.fingerprint"] ~= self.fingerprint then
        fail("%s belongs to another study (fingerprint %s, this study %s)", csv, tostring(L.meta["study.fingerprint"]), self.fingerprint)
      end
      local errs = journal_read(jpath, self.fingerprint) or {}
      local names = L:names()
      for r = 1, L:rows() do
        local row = L:row(r)
        local k = math.tointeger(row.point)
        if not k or k < 1 or k > self.n then fail("%s row %d: point %s is not a point of the study (1 .. %d)", csv, r, tostring(row.point), self.n) end
        if seen[k] then fail("point %d is in %s and in %s", k, seen[k], csv) end
        seen[k] = csv
        local res = { index = k, seed = math.tointeger(row.seed), ok = row.ok == 1, metrics = {} }
        for c = 1, #names do
          local nm = names[c]
          if nm ~= "point" and nm ~= "seed" and nm ~= "ok" then
            local isparam = false
            for _, q in ipairs(self.params) do isparam = isparam or q.col == nm end
            if not isparam and row[nm] == row[nm] then res.metrics[#res.metrics + 1] = { nm, row[nm] } end
          end
        end
        if not res.ok then res.error = errs[k] and errs[k].error or "(error text not found in the journal)" end
        results[k] = res
      end
    end
  end
  local missing = {}
  for k = 1, self.n do if not seen[k] then missing[#missing + 1] = k end end
  if #missing_files > 0 or #missing > 0 then
    local list = {}
    for x = 1, math.min(#missing, 20) do list[x] = tostring(missing[x]) end
    fail("merge of %d shards: %d of %d points missing (%s%s)%s%s", n, #missing, self.n, table.concat(list, ", "),
      #missing > 20 and ", ..." or "", #missing_files > 0 and "\n" or "", table.concat(missing_files, "\n"))
  end
  local out = (o.out or self.out)
  local L = self:results_log(results, self:metric_columns(results), { ["study.shards"] = tostring(n), created = created() })
  L:save(out .. ".csv")
  local failed = errors_write(out .. ".errors", results)
  return L, failed
end

-- ---- the command line and the engines ----------------------------------------------------

local function shq(s)
  s = tostring(s)
  if s:match("^[%w@%%+=:,./_-]+$") then return s end
  return "'" .. s:gsub("'", "'\\''") .. "'"
end

local function abspath(p)
  if p:sub(1, 1) == "/" then return p end
  local pwd = os.getenv("PWD")
  return pwd and (pwd .. "/" .. p:gsub("^%./", "")) or p
end

-- which shard this process runs: {i, n, from = "arg"|"slurm"|"parallel"|"serial"}
function M.shard_of(args, env)
  env = env or os.getenv
  args = args or {}
  if type(args) ~= "table" then fail("shard_of: args must be a table (the script's arg), got %s", type(args)) end
  if type(env) ~= "function" then fail("shard_of: env must be a function like os.getenv, got %s", type(env)) end
  local shards
  for k = 1, #args do
    local a = args[k]
    local i, n = tostring(a):match("^%-%-shard=?(%d+)/(%d+)$")
    if not i and a == "--shard" then i, n = tostring(args[k + 1] or ""):match("^(%d+)/(%d+)$") end
    if i then
      i, n = math.tointeger(tonumber(i)), math.tointeger(tonumber(n))
      if i < 1 or i > n then fail("--shard %d/%d: expected 1 <= i <= n", i, n) end
      return { i, n, from = "arg" }
    end
    if a == "--shards" then shards = math.tointeger(tonumber(args[k + 1] or "")) end
  end
  local id, min, count = env("SLURM_ARRAY_TASK_ID"), env("SLURM_ARRAY_TASK_MIN"), env("SLURM_ARRAY_TASK_COUNT")
  if id and min and count then
    local i, n = math.tointeger(tonumber(id) - tonumber(min)) + 1, math.tointeger(tonumber(count))
    if not i or not n or i < 1 or i > n then
      fail("SLURM_ARRAY_TASK_ID %s, _MIN %s, _COUNT %s: a contiguous array (sbatch --array=0-%d) expected", id, min, count,
        (n or 1) - 1)
    end
    return { i, n, from = "slurm" }
  end
  local seq = env("PARALLEL_SEQ")
  if seq then
    if not shards then fail("under GNU parallel (PARALLEL_SEQ = %s) give the number of shards: --shards n", seq) end
    local i = math.tointeger(tonumber(seq))
    if not i or i < 1 or i > shards then fail("PARALLEL_SEQ = %s is outside 1..%d (--shards %d)", seq, shards, shards) end
    return { i, shards, from = "parallel" }
  end
  if shards then fail("--shards %d without PARALLEL_SEQ: use --shard i/%d, or run under GNU parallel", shards, shards) end
  return { 1, 1, from = "serial" }
end

-- the command that runs the study on an engine
function Study:command(engine, n, o)
  o = o or {}
  n = math.tointeger(n)
  if not n or n < 1 then fail("command: the number of shards n expected") end
  local prsh = o.prsh or (arg and arg[-1]) or "prsh"
  if prsh:find("/") then prsh = abspath(prsh) end
  local script = abspath(o.script or (arg and arg[0]) or fail("command: script = the study file expected"))
  local extra = ""
  if o.out then extra = " --out " .. shq(abspath(o.out)) end
  if engine == "parallel" then
    return string.format("parallel --jobs %d --halt never -N0 %s %s --shards %d%s ::: $(seq %d) && %s %s --merge %d%s",
      o.jobs or n, shq(prsh), shq(script), n, extra, n, shq(prsh), shq(script), n, extra)
  elseif engine == "slurm" then
    local job = o.job_name or self.name
    local log = abspath(o.out or self.out) .. ".slurm-%A_%a.out"
    local run = shq(prsh) .. " " .. shq(script) .. extra
    local sb = string.format("sbatch --parsable --array=0-%d --job-name=%s --output=%s%s --wrap=%s", n - 1, shq(job),
      shq(log), o.sbatch and (" " .. o.sbatch) or "", shq(run))
    local merge = string.format("sbatch --dependency=afterok:$jobid --job-name=%s --output=%s --wrap=%s", shq(job .. "-merge"),
      shq(abspath(o.out or self.out) .. ".merge.out"), shq(run .. " --merge " .. n))
    return "jobid=$(" .. sb .. ") && " .. merge
  end
  fail("command: engine %q (parallel or slurm)", tostring(engine))
end

-- prsh study.lua [--shard i/n | --shards n] [--merge n] [--out prefix] [--command parallel|slurm n] [--submit slurm n]
function Study:main(args)
  args = args or arg or {}
  local o, k = {}, 1
  local function val()
    k = k + 1
    if args[k] == nil then fail("%s needs a value", args[k - 1]) end
    return args[k]
  end
  local merge, cmd, submit, n
  while k <= #args do
    local a = args[k]
    if a == "--out" then o.out = val()
    elseif a == "--merge" then merge = math.tointeger(tonumber(val()))
    elseif a == "--command" or a == "--submit" then
      if a == "--submit" then submit = true end
      cmd = val()
      n = math.tointeger(tonumber(val()))
    elseif a == "--no-progress" then o.progress = false
    elseif a == "--shard" or a == "--shards" then k = k + 1
    elseif not tostring(a):match("^%-%-shard=?%d+/%d+$") then
      fail("unknown argument %s (--shard i/n, --shards n, --merge n, --out prefix, --command parallel|slurm n, "
        .. "--submit parallel|slurm n, --no-progress)", tostring(a))
    end
    k = k + 1
  end
  if cmd then
    local c = self:command(cmd, n, o)
    if not submit then print(c) return c end
    local okx = os.execute(cmd == "slurm" and ("set -e; " .. c .. "; echo \"submitted array job $jobid\"") or c)
    if not okx then fail("the %s command failed: %s", cmd, c) end
    return c
  end
  if merge then
    local L, failed = self:merge(merge, o)
    print(string.format("%s: merged %d points from %d shards into %s.csv (%d failed)", self.name, L:rows(), merge,
      o.out or self.out, failed))
    return L
  end
  local sh = M.shard_of(args)
  o.shard = { sh[1], sh[2] }
  local r = self:run(o)
  print(string.format("%s: shard %d/%d (%s): %d points, %d run, %d from the journal, %d failed -> %s", self.name, sh[1], sh[2],
    sh.from, r.points, r.ran, r.skipped, r.failed, r.file))
  return r
end

-- ---- plots -----------------------------------------------------------------------------------

-- the rows of a study log (ok ones only, unless all) as a new log with columns cols
local function ok_rows(L, cols, all)
  local units = {}
  for i, c in ipairs(cols) do
    if not L:has(c) then fail("%s is not a column of the study (columns: %s)", c, table.concat(L:names(), ", ")) end
    units[i] = L:unit(c)
  end
  local out = prs.log.new { columns = cols, units = units, reserve = L:rows() }
  for r = 1, L:rows() do
    if all or not L:has("ok") or L:at(r, "ok") == 1 then
      local row = {}
      for i, c in ipairs(cols) do row[i] = L:at(r, c) end
      out:append(row)
    end
  end
  return out
end

-- Non-dominated rows of two metrics; sense = {"min"|"max", "min"|"max"}.
function M.front(L, x, y, sense)
  if not prs.log.islog(L) then fail("front: a prs.log of study results expected, got %s", type(L)) end
  for _, c in ipairs { { "x", x }, { "y", y } } do
    if type(c[2]) ~= "string" or not L:has(c[2]) then
      fail("front: %s = %s is not a column of the results (columns: %s)", c[1], tostring(c[2]), table.concat(L:names(), " "))
    end
  end
  sense = sense or { "min", "min" }
  if type(sense) ~= "table" then fail("front: sense must be {\"min\"|\"max\", \"min\"|\"max\"}, got %s", type(sense)) end
  local sx, sy = sense[1] == "max" and -1 or 1, sense[2] == "max" and -1 or 1
  local pts = {}
  for r = 1, L:rows() do
    local a, b = L:at(r, x), L:at(r, y)
    if a == a and b == b and (not L:has("ok") or L:at(r, "ok") == 1) then pts[#pts + 1] = { r, sx * a, sy * b } end
  end
  table.sort(pts, function(p, q) return p[2] < q[2] or (p[2] == q[2] and p[3] < q[3]) end)
  local front, best = {}, math.huge
  for _, p in ipairs(pts) do
    if p[3] < best then front[#front + 1], best = p[1], p[3] end
  end
  return front
end

-- gnuplot is run by prs.plot's runner (one terminal choice, one way to
-- run it); the default size of a study plot is a little squarer than a
-- time plot's
local function gnuplot(lines, o)
  local size = o.size
  if o.file and size == nil then size = { 900, 650 } end
  return prs.plot.run_script(lines,
    { file = o.file, size = size, script = o.script, keep = o.keep, quiet = o.quiet, gnuplot = o.gnuplot })
end

local function with_temps(o, f)
  local temps = {}
  local ok, res = pcall(f, temps)
  if not o.keep then for _, p in ipairs(temps) do os.remove(p) end end
  if not ok then error(res, 0) end
  return res
end

local function label(L, c)
  local u = L:unit(c)
  return prs.plot.quote(u ~= "" and (c .. " [" .. u .. "]") or c)
end

-- A 2-D study as a heat map (kind = "heatmap") or contour lines (kind =
-- "contour") of metric z over x, y. A grid is drawn cell by cell (a failed
-- point is a blank cell); a scattered design (random, lhs, sobol) as points
-- coloured by z, its contours over gnuplot's dgrid3d interpolation.
function M.map(L, o)
  if not prs.log.islog(L) or type(o) ~= "table" then fail("prs.sweep.map(log, {x =, y =, z =, file =}) expected") end
  local x, y, z = o.x, o.y, o.z
  local d = ok_rows(L, { x, y, z }, true)
  local kind = o.kind or "heatmap"
  if kind ~= "heatmap" and kind ~= "contour" then fail("kind %q (heatmap or contour)", tostring(kind)) end
  return with_temps(o, function(temps)
    local data = o.script and (o.script .. ".csv") or os.tmpname()
    if not o.script then temps[#temps + 1] = data end
    -- rows sorted by x then y, a blank line between x values (gnuplot's grid data)
    local rows, xs, ys, nx, ny = {}, {}, {}, 0, 0
    for r = 1, d:rows() do
      local okr = not L:has("ok") or L:at(r, "ok") == 1
      rows[r] = { d:at(r, x), d:at(r, y), okr and d:at(r, z) or 0 / 0 }
      if not xs[rows[r][1]] then xs[rows[r][1]], nx = true, nx + 1 end
      if not ys[rows[r][2]] then ys[rows[r][2]], ny = true, ny + 1 end
    end
    local grid = nx * ny == #rows and nx > 1 and ny > 1
    table.sort(rows, function(a, b) return a[1] < b[1] or (a[1] == b[1] and a[2] < b[2]) end)
    local f = io.open(data, "w")
    local prev
    for _, r in ipairs(rows) do
      if grid and kind == "contour" and prev ~= nil and r[1] ~= prev then f:write("\n") end
      f:write(num(r[1]), ",", num(r[2]), ",", r[3] == r[3] and num(r[3]) or "NaN", "\n")
      prev = r[1]
    end
    f:close()
    local q = prs.plot.quote(data)
    local lines = { "set xlabel " .. label(L, x), "set ylabel " .. label(L, y), "set cblabel " .. label(L, z),
      "set title " .. prs.plot.quote(o.title or (z .. " over " .. x .. ", " .. y)) }
    if kind == "contour" then
      lines[#lines + 1] = "set datafile missing 'NaN'"
      if not grid then lines[#lines + 1] = "set dgrid3d 40,40 qnorm 2" end
      for _, l in ipairs { "set view map", "set contour base", "unset surface", "set key outside right",
        string.format("set cntrparam levels %d", o.levels or 10) } do lines[#lines + 1] = l end
      lines[#lines + 1] = "splot " .. q .. " using 1:2:3 with lines title " .. prs.plot.quote(z)
    elseif grid then
      lines[#lines + 1] = "plot " .. q .. " using 1:2:3 with image notitle"
    else
      lines[#lines + 1] = "plot " .. q .. " using 1:2:3 with points pt 7 ps 1.5 palette notitle"
    end
    return gnuplot(lines, o)
  end)
end

-- A 1-D study as lines, one curve per metric (through prs.plot).
function M.lines(L, o)
  if not prs.log.islog(L) or type(o) ~= "table" then fail("prs.sweep.lines(log, {x =, metrics = {...}, file =}) expected") end
  local cols = { o.x }
  for _, m in ipairs(o.metrics or fail("metrics: the columns to draw, e.g. {\"bw_pz\"}")) do cols[#cols + 1] = m end
  local d = ok_rows(L, cols)
  -- rows in x order: a study's points need not be
  local order = {}
  for r = 1, d:rows() do order[r] = r end
  table.sort(order, function(a, b) return d:at(a, o.x) < d:at(b, o.x) end)
  local units = {}
  for i, c in ipairs(cols) do units[i] = d:unit(c) end
  local s = prs.log.new { columns = cols, units = units, reserve = #order }
  for _, r in ipairs(order) do
    local row = {}
    for i, c in ipairs(cols) do row[i] = d:at(r, c) end
    s:append(row)
  end
  local po = { s, x = o.x, channels = o.metrics, file = o.file, title = o.title or (table.concat(o.metrics, ", ") .. " over " .. o.x),
    size = o.size, quiet = o.quiet, script = o.script, keep = o.keep, gnuplot = o.gnuplot }
  return prs.plot(po)
end

-- A Pareto front of two metrics: every ok point, the non-dominated ones joined.
function M.pareto(L, o)
  if not prs.log.islog(L) or type(o) ~= "table" then fail("prs.sweep.pareto(log, {x =, y =, sense = {\"max\", \"min\"}, file =}) expected") end
  local x, y = o.x, o.y
  local d = ok_rows(L, { x, y })
  local front = M.front(L, x, y, o.sense)
  return with_temps(o, function(temps)
    local all = o.script and (o.script .. ".all.csv") or os.tmpname()
    local fr = o.script and (o.script .. ".front.csv") or os.tmpname()
    if not o.script then temps[#temps + 1], temps[#temps + 2] = all, fr end
    local f = io.open(all, "w")
    for r = 1, d:rows() do f:write(num(d:at(r, x)), ",", num(d:at(r, y)), "\n") end
    f:close()
    f = io.open(fr, "w")
    for _, r in ipairs(front) do f:write(num(L:at(r, x)), ",", num(L:at(r, y)), "\n") end
    f:close()
    local lines = { "set grid", "set key below", "set xlabel " .. label(L, x), "set ylabel " .. label(L, y),
      "set title " .. prs.plot.quote(o.title or ("Pareto front: " .. x .. ", " .. y)),
      string.format("plot %s using 1:2 with points pt 7 ps 0.6 lc rgb '%s' title 'points', "
        .. "%s using 1:2 with linespoints pt 7 lw 2 lc rgb '%s' title 'Pareto front (%d)'",
        prs.plot.quote(all), "#808080", prs.plot.quote(fr), prs.plot.palette[2], #front) }
    return gnuplot(lines, o)
  end)
end

if prs and prs.setdoc then
  local d = prs.setdoc
  d(M, "prs.sweep", "prs.sweep.study{...}, S:main(arg), S:run{shard = {i, n}}, S:merge(n), prs.sweep.map/lines/pareto",
    "Design and gain studies: a set of points over named parameters and a function run once per point, sharded "
      .. "on GNU parallel or a Slurm job array, resumable, merged into one CSV (doc/studies.md).")
  d(M.study, "prs.sweep.study",
    "prs.sweep.study{name =, params = {{\"controller.kV\", lo, hi [, n = k (grid)] [, log = true] [, unit =]} | "
      .. "{name, values = {...}}, ...}, design = \"grid\"|\"random\"|\"lhs\"|\"sobol\"|\"table\", n =, points = {...}, "
      .. "seed = 1, run = function(p, seed, index) return {metric = v} end, metrics = {...}, units = {...}, out = name, "
      .. "center = false, progress = true} -> study",
    "A study. grid: every combination once (values, or n points from lo to hi; the first parameter varies slowest); "
      .. "random: uniform; lhs: Latin hypercube (one point in each of the n strata of every parameter; center = true "
      .. "puts it mid-stratum); sobol: GSL's Sobol sequence from its first point (the lower corner), at most 40 "
      .. "parameters, balanced when n = 2^m (one point in each 1/n of every parameter); table: points = {{name = v}}. "
      .. "run(p, seed, index) gets p[\"controller.kV\"] and p.controller.kV, the point's seed (also set by "
      .. "math.randomseed) and returns numbers (booleans are 1/0). A point that raises is recorded with its error "
      .. "and the study goes on. Columns: point, seed, the parameters, ok, the metrics (prs.sweep.column's names).\n"
      .. "  S = prs.sweep.study{params = {{\"controller.kV\", 40, 100, n = 4}}, run = function(p) return "
      .. "prs.sim.bandwidth(m, {controller = p.controller}) end}")
  d(M.column, "prs.sweep.column", "prs.sweep.column(name) -> identifier",
    "The CSV column of a parameter or metric: every character outside [A-Za-z0-9_] becomes _, a leading digit gets "
      .. "a _ before it.\n  prs.sweep.column(\"controller.kV\")  --> controller_kV")
  d(M.point_seed, "prs.sweep.point_seed", "prs.sweep.point_seed(study_seed, index) -> seed",
    "The seed of a point (1 .. 2^31-1), from the study's seed and the point's index by splitmix64: the same on "
      .. "every machine and in every shard.")
  d(M.shard_of, "prs.sweep.shard_of", "prs.sweep.shard_of(args [, getenv]) -> {i, n, from =}",
    "The shard this process runs: --shard i/n in args, else a Slurm array task (SLURM_ARRAY_TASK_ID - "
      .. "SLURM_ARRAY_TASK_MIN + 1 of SLURM_ARRAY_TASK_COUNT), else GNU parallel's PARALLEL_SEQ of --shards n, "
      .. "else 1 of 1 (from = arg, slurm, parallel, serial).")
  d(M.front, "prs.sweep.front", "prs.sweep.front(log, x, y [, sense = {\"min\", \"min\"}]) -> {rows}",
    "The rows of the Pareto front of metrics x and y (ok rows only), sorted by x; sense says which way is better.")
  d(M.map, "prs.sweep.map",
    "prs.sweep.map(log, {x =, y =, z =, kind = \"heatmap\"|\"contour\", levels = 10, file =, title =, size =, "
      .. "script =, keep =}) -> file | text",
    "A 2-D study's metric z as a heat map (gnuplot pm3d) or contour lines over parameters x, y (columns); failed "
      .. "points left out. Without a file: a text plot.\n"
      .. "  prs.sweep.map(prs.log.load(\"kv.csv\"), {x = \"controller_kV\", y = \"controller_kP\", z = \"bw_pz\", file = \"kv.png\"})")
  d(M.lines, "prs.sweep.lines", "prs.sweep.lines(log, {x =, metrics = {...}, file =, title =}) -> file | text",
    "A 1-D study as lines, one curve per metric against parameter x (through prs.plot, so metrics of different "
      .. "units get their own panels); failed points left out.")
  d(M.pareto, "prs.sweep.pareto",
    "prs.sweep.pareto(log, {x =, y =, sense = {\"min\"|\"max\", \"min\"|\"max\"}, file =, title =}) -> file | text",
    "Every point of two metrics and their Pareto front (prs.sweep.front) joined.")
  local ds = "Study methods: S:point(i) -> {index, seed, values, p}; S:eval(i) -> {ok, metrics, error}; "
    .. "S:run{shard = {i, n}, out =, resume = true, progress =, quiet =} runs one shard, resuming from its journal "
    .. "(<out>.shard-i-of-n.journal; a torn last line is ignored), writes <out>.shard-i-of-n.csv (<out>.csv for 1 of 1) and "
    .. "<out>...errors; S:merge(n) checks every point is in exactly one shard and writes <out>.csv and <out>.errors; "
    .. "S:command(\"parallel\"|\"slurm\", n) -> the shell command; S:main(arg) does what the command line says: "
    .. "--shard i/n, --shards n (under GNU parallel), --merge n, --out prefix, --command parallel|slurm n (print), "
    .. "--submit parallel|slurm n (run it), --no-progress."
  d(Study.run, "prs.sweep.study:run", "S:run{shard = {i, n}, out =, resume = true} -> {file, points, ran, skipped, failed, log}", ds)
  d(Study.merge, "prs.sweep.study:merge", "S:merge(n [, {out =}]) -> log, failed", ds)
  d(Study.main, "prs.sweep.study:main", "S:main(arg) -> result", ds)
  d(Study.command, "prs.sweep.study:command", "S:command(\"parallel\"|\"slurm\", n [, {out =, jobs =, sbatch =}]) -> text", ds)
  d(Study.point, "prs.sweep.study:point", "S:point(i) -> {index, seed, values, p}", ds)
  d(Study.eval, "prs.sweep.study:eval", "S:eval(i) -> {index, seed, ok, metrics, error}", ds)
end

return M
