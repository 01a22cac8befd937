-- designs.lua — prs.sweep's designs have the properties they claim, and the
-- study's rules (columns, seeds, refusals) hold. Run: prsh designs.lua
local kit = dofile(arg[0]:match("^(.-tests)/[^/]+/[^/]+$") .. "/testkit.lua")("designs")
local check = kit.check
local run = function() return {} end

-- a grid: every combination exactly once, the first parameter slowest
local G = prs.sweep.study{design = "grid", run = run,
  params = {{"a", values = {1, 2, 3}}, {"b", 0, 1, n = 4}, {"c.d", values = {-1, 1}}}}
check(G.n == 24, "grid of 3 x 4 x 2: %d points", G.n)
local seen = {}
for i = 1, G.n do
  local v = G:point(i).values
  local key = string.format("%.17g,%.17g,%.17g", v[1], v[2], v[3])
  check(not seen[key], "grid: %s twice", key)
  seen[key] = true
end
local count = 0
for _, a in ipairs{1, 2, 3} do for _, b in ipairs{0, 1/3, 2/3, 1} do for _, c in ipairs{-1, 1} do
  count = count + 1
  check(seen[string.format("%.17g,%.17g,%.17g", a, b, c)], "grid: %g,%g,%g missing", a, b, c)
end end end
check(count == 24, "grid combinations")
check(G:point(1).values[1] == 1 and G:point(24).values[1] == 3 and G:point(2).values[3] == 1, "grid order: first slowest")
check(G:point(3).p.c.d == -1 and G:point(3).p["c.d"] == -1, "nested and flat access")

-- Latin hypercube: each of the n strata of every parameter holds exactly one point
for _, center in ipairs{false, true} do
  local n = 37
  local L = prs.sweep.study{design = "lhs", n = n, seed = 3, center = center, run = run,
    params = {{"x", -2, 5}, {"y", 10, 20}, {"z", 1e-3, 1, log = true}}}
  for j, q in ipairs{{-2, 5}, {10, 20}, {1e-3, 1, true}} do
    local hit = {}
    for i = 1, n do
      local v = L:point(i).values[j]
      local u = q[3] and math.log(v / q[1]) / math.log(q[2] / q[1]) or (v - q[1]) / (q[2] - q[1])
      local k = math.floor(u * n + 1e-9) -- stratum 0..n-1
      check(k >= 0 and k < n, "lhs: %g outside its range", v)
      check(not hit[k], "lhs (center %s): param %d stratum %d twice", tostring(center), j, k)
      hit[k] = true
    end
  end
end

-- Sobol: balanced at n = 2^m — one point in each 1/n of every parameter —
-- and GSL's limit of 40 dimensions is refused beyond it
local params = {}
for j = 1, 5 do params[j] = {"p" .. j, 0, 1} end
for _, m in ipairs{3, 6} do
  local n = 2^m // 1
  local Q = prs.sweep.study{design = "sobol", n = n, run = run, params = params}
  for j = 1, 5 do
    local hit = {}
    for i = 1, n do
      local k = math.floor(Q:point(i).values[j] * n)
      check(not hit[k], "sobol n = %d: param %d interval %d twice", n, j, k)
      hit[k] = true
    end
  end
  -- and in 2-D, each of the n squares of a 2^a x 2^(m-a) grid (the (0, m, 2)-net property of p1, p2)
  local a = m // 2
  local hit = {}
  for i = 1, n do
    local v = Q:point(i).values
    local key = math.floor(v[1] * 2^a) .. "," .. math.floor(v[2] * 2^(m - a))
    check(not hit[key], "sobol n = %d: square %s twice", n, key)
    hit[key] = true
  end
end
local many = {}
for j = 1, 41 do many[j] = {"p" .. j, 0, 1} end
local ok, err = pcall(prs.sweep.study, {design = "sobol", n = 8, run = run, params = many})
check(not ok and tostring(err):find("at most 40"), "41-D Sobol refused: %s", tostring(err))

-- random: reproducible, within bounds, the seed changes it
local R1 = prs.sweep.study{design = "random", n = 50, seed = 9, run = run, params = {{"x", 1, 2}}}
local R2 = prs.sweep.study{design = "random", n = 50, seed = 9, run = run, params = {{"x", 1, 2}}}
local R3 = prs.sweep.study{design = "random", n = 50, seed = 10, run = run, params = {{"x", 1, 2}}}
check(R1.fingerprint == R2.fingerprint and R1.fingerprint ~= R3.fingerprint, "random: same seed same points")
for i = 1, 50 do
  local v = R1:point(i).values[1]
  check(v >= 1 and v <= 2, "random in bounds")
end

-- per-point seeds: a function of the study seed and the index only
check(G:point(5).seed == prs.sweep.point_seed(1, 5), "point seed rule")
check(prs.sweep.point_seed(1, 5) ~= prs.sweep.point_seed(1, 6) and prs.sweep.point_seed(2, 5) ~= prs.sweep.point_seed(1, 5),
  "point seeds differ")
check(prs.sweep.point_seed(1, 1) == 1036196353, "point seed value changed: %d (results of old studies would not reproduce)",
  prs.sweep.point_seed(1, 1))

-- the column rule
check(prs.sweep.column("controller.kV") == "controller_kV", "column of controller.kV")
check(prs.sweep.column("actuator[2].kt") == "actuator_2__kt", "column of actuator[2].kt")
check(prs.sweep.column("3d") == "_3d", "column of 3d")
ok, err = pcall(prs.sweep.study, {run = run, params = {{"a.b", values = {1}}, {"a_b", values = {1}}}})
check(not ok and tostring(err):find("both become column a_b"), "colliding columns refused: %s", tostring(err))
ok, err = pcall(prs.sweep.study, {run = run, params = {{"seed", values = {1}}}})
check(not ok and tostring(err):find("reserved"), "reserved column refused")
ok, err = pcall(prs.sweep.study, {run = run, design = "sobl", params = {{"x", 0, 1}}})
check(not ok and tostring(err):find("grid, random, lhs, sobol, table"), "unknown design refused")

-- a table design, and a point that raises is recorded, not fatal
local T = prs.sweep.study{design = "table", points = {{x = 1, y = 2}, {x = 3, y = 4}},
  run = function(p) if p.x == 3 then error("no") end return {s = p.x + p.y, b = true} end}
local r1, r2 = T:eval(1), T:eval(2)
check(r1.ok and r1.metrics[1][1] == "b" and r1.metrics[1][2] == 1 and r1.metrics[2][2] == 3, "table point 1")
check(not r2.ok and r2.error:find("no$"), "table point 2 failed with its error")

-- the shard of a process: --shard, then Slurm, then GNU parallel
local env = function(t) return function(k) return t[k] end end
local s = prs.sweep.shard_of({"--shard", "2/5"}, env{SLURM_ARRAY_TASK_ID = "3", SLURM_ARRAY_TASK_MIN = "0", SLURM_ARRAY_TASK_COUNT = "4"})
check(s[1] == 2 and s[2] == 5 and s.from == "arg", "--shard wins")
s = prs.sweep.shard_of({}, env{SLURM_ARRAY_TASK_ID = "13", SLURM_ARRAY_TASK_MIN = "10", SLURM_ARRAY_TASK_COUNT = "4"})
check(s[1] == 4 and s[2] == 4 and s.from == "slurm", "slurm shard: ID - MIN + 1 of COUNT")
s = prs.sweep.shard_of({"--shards", "3"}, env{PARALLEL_SEQ = "2", PARALLEL_JOBSLOT = "1"})
check(s[1] == 2 and s[2] == 3 and s.from == "parallel", "parallel: PARALLEL_SEQ, not the job slot")
ok = pcall(prs.sweep.shard_of, {}, env{PARALLEL_SEQ = "2"})
check(not ok, "PARALLEL_SEQ without --shards refused")
s = prs.sweep.shard_of({}, env{})
check(s[1] == 1 and s[2] == 1 and s.from == "serial", "serial")

-- sizes: a grid's n and a design's n are whole numbers up to 10^7, refused
-- before anything is built (n = 1e9 per parameter used to build 10^9 values
-- first and hang), and the grid's total cannot wrap around
local function study_err(o)
  o.name, o.run = "sizes", function() return {} end
  return kit.err_of(prs.sweep.study, o)
end
check(kit.has(study_err{design = "grid", params = {{"a", 0, 1, n = 1e9}}}, "params[1] (a): n = 1000000000.0", "1..10000000"),
  "a grid's n above 10^7 is refused")
check(kit.has(study_err{design = "grid", params = {{"a", 0, 1, n = 1e6}, {"b", 0, 1, n = 1e6}}}, "a grid of 1e+12 points"),
  "a grid of 10^12 points is refused")
check(kit.has(study_err{design = "grid", params = {{"a", 0, 1, n = 4e6}, {"b", 0, 1, n = 4e6}, {"c", 0, 1, n = 4e6},
  {"d", 0, 1, n = 4e6}, {"e", 0, 1, n = 4e6}}}, "a grid of"), "a grid whose integer total would wrap is refused")
check(kit.has(study_err{design = "grid", params = {{"a", 0, 1, n = 2.5}}}, "n = 2.5 must be a whole number"),
  "a fractional n is refused")
check(kit.has(study_err{design = "sobol", n = 1e12, params = {{"a", 0, 1}}}, "whole number in 1..10000000"),
  "a sobol n above 10^7 is refused")
check(kit.has(study_err{design = "lhs", n = 0 / 0, params = {{"a", 0, 1}}}, "whole number in 1..10000000"),
  "a NaN n is refused")
check(prs.sweep.study{name = "sizes", design = "grid", params = {{"a", 0, 1, n = 3.0}}, run = function() return {} end}.n == 3,
  "n = 3.0 is a whole number")

kit.done()
