-- battery.lua — the Lua API under bad arguments.
--
-- Every function reachable from `prs` (module functions, and the methods of
-- one object of each type) is called with wrong types, NaN, infinities,
-- huge and tiny numbers, empty and malformed tables, in each of its first
-- three argument positions. A call must either succeed with finite results
-- or raise a string error that says what was wrong; it must never crash,
-- hang, leak an internal Lua error ("attempt to index a nil value"), or
-- return NaN/inf from finite input.
--
--   prsh battery.lua list            names of every target, one per line
--   prsh battery.lua run NAME...     run the battery on these targets
-- The driver (battery.sh) runs each target in its own process under a
-- timeout, so a crash or a hang is pinned on the function that caused it.
local mode = arg[1]

local objects = {} -- type name -> constructor
objects["model"] = function() return prs.model() end
objects["profile"] = function() return prs.profile.dwell(0.01) end
objects["log"] = function()
  local L = prs.log.new { columns = { "t", "x" } }
  L:append { 0, 1 }
  L:append { 0.001, 2 }
  return L
end
objects["mat"] = function() return prs.mat.eye(3) end
objects["bus"] = function() return prs.can.open("virtual") end
objects["rig"] = function() return prs.rig.open {} end

local targets, order = {}, {}
local function add(name, fn, self)
  if targets[name] then return end
  targets[name] = { fn = fn, self = self }
  order[#order + 1] = name
end

local skip = { ["prs.docs"] = true, ["prs.setdoc"] = true, ["prs.doc"] = true }

local function walk(t, prefix, depth, seen)
  if depth > 3 or seen[t] then return end
  seen[t] = true
  local keys = {}
  for k in pairs(t) do
    if type(k) == "string" then keys[#keys + 1] = k end
  end
  table.sort(keys)
  for _, k in ipairs(keys) do
    local v = rawget(t, k)
    local name = prefix .. k
    if type(v) == "function" and not skip[name] then
      add(name, v)
    elseif type(v) == "table" then
      walk(v, name .. ".", depth + 1, seen)
    end
  end
end

local function methods(tname, make)
  local ok, obj = pcall(make)
  if not ok then
    io.stderr:write("battery: cannot make a ", tname, ": ", tostring(obj), "\n")
    return
  end
  local mt = getmetatable(obj)
  if type(mt) ~= "table" then return end
  -- methods live in __index, or in a `methods` table behind an __index function
  local idx = rawget(mt, "methods")
  if type(idx) ~= "table" then idx = rawget(mt, "__index") end
  if type(idx) ~= "table" then return end
  local keys = {}
  for k, v in pairs(idx) do
    if type(k) == "string" and type(v) == "function" and not k:match("^__") then keys[#keys + 1] = k end
  end
  table.sort(keys)
  for _, k in ipairs(keys) do
    if not (tname == "rig" and k == "close") and not (tname == "bus" and k == "close") then
      add(tname .. ":" .. k, idx[k], make)
    end
  end
end

-- the Lua modules prs loads on first use (compare, plot, workspace, ...)
for _, mod in ipairs(prs.lua_modules()) do local _ = prs[mod] end
walk(prs, "prs.", 0, {})
local tnames = {}
for k in pairs(objects) do tnames[#tnames + 1] = k end
table.sort(tnames)
for _, k in ipairs(tnames) do methods(k, objects[k]) end

-- Good arguments (self excluded) for the functions whose interesting code
-- lies behind a first valid argument: each position, and each field of a
-- table argument, is then replaced by each bad value in turn.
local mm, deg = 1e-3, math.pi / 180
local S = { 0.3 * mm, 0.3 * mm, 0.3 * mm }
local V = { 0.01, -0.01, 0.02 }
local function M() return prs.model() end
local function P()
  return prs.profile.move { from = { pz = 77.3 * mm }, to = { pz = 77.5 * mm }, vmax = 0.01, amax = 0.1, jmax = 10 }
end
local good = {
  ["model:ik"] = function() return { { pz = 77.3 * mm, psi = 0.1 * deg, theta = 0 } } end,
  ["model:fk"] = function() return { S } end,
  ["model:check"] = function() return { { pz = 77.3 * mm }, {} } end,
  ["model:energy"] = function() return { S, V } end,
  ["model:inverse_dynamics"] = function() return { S, V, V, { fext = { 1, 2, 3 }, at = { 0, 0, 0 } } } end,
  ["model:forward_dynamics"] = function() return { S, V, { 1, 2, 3 }, { fext = { 1, 2, 3 }, at = { 0, 0, 0 } } } end,
  ["model:jacobians"] = function() return { S, V } end,
  ["model:mass"] = function() return { S } end,
  ["model:modes"] = function() return { S } end,
  ["model:stiffness"] = function() return { S } end,
  ["model:parasitic"] = function() return { 0.1 * deg, 0.1 * deg } end,
  ["model:passive"] = function() return { S } end,
  ["prs.model"] = function() return { { kr = 1, ksf = 1, kst = 1 } } end,
  ["prs.sim.run"] = function() return { M(), P(), { h = 0.5e-3, t_end = 0.2, log_dt = 1e-3 } } end,
  ["prs.sim.bandwidth"] = function() return { M(), { method = "linear" } } end,
  ["prs.sim.freqresp"] = function() return { M(), { fmin = 1, fmax = 50, n = 5 } } end,
  ["prs.profile.sine"] = function() return { { amp = { pz = 0.1 * mm }, freq = 1, duration = 0.5 } } end,
  ["prs.profile.chirp"] = function() return { { amp = { pz = 0.1 * mm }, f0 = 1, f1 = 5, duration = 0.5 } } end,
  ["prs.profile.move"] = function()
    return { { from = { pz = 77.3 * mm }, to = { pz = 77.5 * mm }, vmax = 0.01, amax = 0.1, jmax = 10 } }
  end,
  ["prs.profile.dwell"] = function() return { { at = { pz = 77.3 * mm }, duration = 0.1 } } end,
  ["prs.profile.multisine"] = function()
    return { { components = { { axis = "pz", amp = 0.1 * mm, freq = 1, phase = 0 } }, duration = 0.5 } }
  end,
  ["prs.profile.table"] = function() return { { t = { 0, 0.1 }, q = { { 77.3 * mm, 0, 0 }, { 77.4 * mm, 0, 0 } } } } end,
  ["prs.profile.fn"] = function() return { function() return 77.3 * mm, 0, 0 end, { duration = 0.1 } } end,
  ["profile:check"] = function() return { M(), {}, { dt = 1e-3 } } end,
  ["profile:sample"] = function() return { 1e-3 } end,
  ["profile:eval"] = function() return { 0.001 } end,
  ["prs.log.new"] = function() return { { columns = { "t", "x" }, units = { "s", "m" }, reserve = 10 } } end,
  ["log:append"] = function() return { { 0.002, 3 } } end,
  ["log:resample"] = function() return { 1e-4 } end,
  ["log:slice"] = function() return { 0, 0.001 } end,
  ["log:unit"] = function() return { "x", "m" } end,
  ["log:row"] = function() return { 1 } end,
  ["log:at"] = function() return { 1, "x" } end,
  ["log:with"] = function() return { "y", { 1, 2 }, "m" } end,
  ["prs.log.delay"] = function() return { { 1, 2, 3, 2, 1 }, { 1, 2, 3, 2, 1 }, 1e-3 } end,
  ["prs.log.score"] = function() return { { 1, 2, 3 }, { 1, 2, 3.1 } } end,
  ["bus:sleep"] = function() return { 0.01 } end,
  ["bus:sdo_write"] = function() return { 1, 0x2000, 0, 1, "u8" } end,
  ["bus:sdo_read"] = function() return { 1, 0x1000, 0, "u32" } end,
  ["bus:scan"] = function() return { { nodes = { 1 }, timeout = 0.01 } } end,
  ["bus:heartbeat_produce"] = function() return { 100, 0.1 } end,
  ["prs.drivesim.attach"] = function() return { prs.can.open("virtual"), { nodes = { 1, 2, 3 } } } end,
  ["rig:move_to"] = function() return { { pz = 77.3 * mm }, { time = 0.2 } } end,
  ["rig:run"] = function() return { P() } end,
  ["rig:home"] = function() return { { method = 37 } } end,
  ["rig:inject"] = function() return { 1, "emcy", { at = 0.01 } } end,
  ["prs.rig.open"] = function() return { { period = 5e-3 } } end,
}
local badnum = { { "NaN", 0 / 0 }, { "inf", 1 / 0 }, { "-1", -1 }, { "0", 0 }, { "1e308", 1e308 }, { "1e-9", 1e-9 },
  { "2^40", 2 ^ 40 }, { "'x'", "x" } }

if mode == "list" then
  for _, n in ipairs(order) do print(n) end
  return
end

local bad = {
  { "nil", nil }, { "true", true }, { "NaN", 0 / 0 }, { "inf", 1 / 0 }, { "-inf", -1 / 0 },
  { "-1", -1 }, { "0", 0 }, { "1e308", 1e308 }, { "-1e308", -1e308 }, { "1e-300", 1e-300 },
  { "2^63", 2 ^ 63 }, { "maxinteger", math.maxinteger }, { "mininteger", math.mininteger },
  { "''", "" }, { "'x'", "x" }, { "{}", {} }, { "{1,2,3}", { 1, 2, 3 } }, { "{x=1}", { x = 1 } },
  { "{0/0}", { 0 / 0, 0 / 0, 0 / 0 } }, { "{pz=1e308}", { pz = 1e308 } }, { "{pz=0/0}", { pz = 0 / 0 } },
  { "{duration=1e308}", { duration = 1e308 } }, { "function", function() end }, { "io.stdout", io.stdout },
}

local leaks = { "attempt to index", "attempt to call", "attempt to perform arithmetic", "attempt to compare",
  "attempt to concatenate", "bad argument #%-", "%(null%)", "stack overflow", "C stack overflow" }

local function has_nonfinite(v, depth, huge)
  depth = depth or 0
  if type(v) == "number" then return v ~= v or v == 1 / 0 or v == -1 / 0 or (huge and math.abs(v) > 1e300) end
  if prs.mat.ismat(v) then v = v:totable() end
  if type(v) == "table" and depth < 3 then
    for _, x in pairs(v) do
      if has_nonfinite(x, depth + 1, huge) then return true end
    end
  end
  return false
end

local function finite_results(...)
  for i = 1, select("#", ...) do
    if has_nonfinite((select(i, ...)), 0, false) then return false, "result " .. i .. " holds NaN or inf" end
  end
  return true
end

local failures = 0
local function fail(name, what)
  failures = failures + 1
  io.write("FAIL ", name, ": ", what, "\n")
end

local budget = 2.0 -- seconds of CPU per call
for i = 2, #arg do
  local name = arg[i]
  local t = targets[name]
  if not t then
    fail(name, "no such target")
  else
    local calls = 0
    -- the cases: {label, position, value} or {label, position, field, value}
    local cases = {}
    local g = good[name] and good[name]() or {}
    local npos = math.max(3, #g)
    for pos = 1, npos do
      for _, b in ipairs(bad) do cases[#cases + 1] = { b[1], pos, nil, b[2] } end
      if type(g[pos]) == "table" then
        local fields = {}
        for k in pairs(g[pos]) do fields[#fields + 1] = k end
        table.sort(fields, function(a, c) return tostring(a) < tostring(c) end)
        for _, f in ipairs(fields) do
          for _, b in ipairs(badnum) do cases[#cases + 1] = { tostring(f) .. " = " .. b[1], pos, f, b[2] } end
        end
      end
    end
    for _, case in ipairs(cases) do
      do
        local b = { case[1], case[4] }
        local pos = case[2]
        local args = {}
        if t.self then
          local ok, obj = pcall(t.self)
          if not ok then
            fail(name, "cannot make self: " .. tostring(obj))
            break
          end
          args[1] = obj
        end
        local base = #args
        local gv = good[name] and good[name]() or {}
        for k = 1, #gv do args[base + k] = gv[k] end
        if case[3] ~= nil then
          args[base + pos][case[3]] = case[4]
        else
          args[base + pos] = b[2]
        end
        local nargs = math.max(base + pos, base + #gv)
        local t0 = os.clock()
        local deadline = t0 + budget
        debug.sethook(function()
          if os.clock() > deadline then error("battery: Lua-side work over budget", 2) end
        end, "", 100000)
        local res = table.pack(pcall(t.fn, table.unpack(args, 1, nargs)))
        debug.sethook()
        calls = calls + 1
        local dt = os.clock() - t0
        local what = string.format("(%s at #%d)", b[1], pos)
        if dt > budget then fail(name, string.format("%s took %.1f s of CPU", what, dt)) end
        if not res[1] then
          local msg = res[2]
          if type(msg) ~= "string" then
            fail(name, what .. " raised a " .. type(msg) .. ", not a message")
          else
            for _, pat in ipairs(leaks) do
              if msg:find(pat) then fail(name, what .. " leaks an internal error: " .. msg:sub(1, 200)) end
            end
            if msg:find("over budget") then fail(name, what .. " did not return within " .. budget .. " s of CPU") end
          end
        else
          local input_finite = not has_nonfinite(b[2], 0, true)
          local ok, why = finite_results(table.unpack(res, 2, res.n))
          if input_finite and not ok then fail(name, what .. " " .. why) end
        end
      end
    end
    io.write("ok   ", name, " (", calls, " calls)\n")
  end
end
io.flush()
os.exit(failures == 0 and 0 or 1)
