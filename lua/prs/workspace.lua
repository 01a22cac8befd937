-- workspace.lua — prs.workspace: what poses the machine accepts, asked in
-- one call: the limits of one coordinate with the others fixed, the
-- boundary of the accepted set in a plane, a sampled map of it, and a plot.
--
-- The accepted ("checked") set is m:check's, the C check that also refuses a
-- profile before it runs: reachability, actuator stroke, revolute and
-- spherical flexure deflection, closeness to a singularity, against
-- prs.sim.params().limits overridden by opts.limits. So the numbers here are
-- exactly where prs.sim and rig:run start refusing, not a separate model.
--
-- Method: from the start point (which must be accepted) march outward in
-- steps of `step` until a point is refused or `span` is reached, then bisect
-- between the last accepted and the first refused point down to `tol`. The
-- set is assumed connected along the march: a refused gap narrower than
-- `step` can be stepped over (make step smaller to look closer). Every query
-- is bounded: at most MAX_CHECKS calls of m:check (raise with opts.max_checks),
-- and Ctrl-C stops it (it is Lua).

local M = {}

local fail = require("prs.errors").reporter("prs.workspace", debug.getinfo(1, "S").source)

local deg = math.pi / 180
M.MAX_CHECKS = 1e6 -- m:check calls of one query (about 5 s)
-- per coordinate: march step, search span either side, bisection tolerance,
-- and the scale that makes one unit of each comparable in a plane
M.AXES = {
  pz = { step = 0.05e-3, span = 20e-3, tol = 1e-9, unit = "m", scale = 1e-3 },
  psi = { step = 0.02 * deg, span = 30 * deg, tol = 1e-9, unit = "rad", scale = deg },
  theta = { step = 0.02 * deg, span = 30 * deg, tol = 1e-9, unit = "rad", scale = deg },
}

local function check_axis(a, what)
  if type(a) ~= "string" or not M.AXES[a] then
    fail("%s: \"pz\", \"psi\" or \"theta\", got %s", what, type(a) == "string" and ("'" .. a .. "'") or type(a))
  end
  return a
end

local function num_opt(o, k, def, pos)
  local v = o[k]
  if v == nil then return def end
  if type(v) ~= "number" or v ~= v or v == math.huge or v == -math.huge or (pos and not (v > 0)) then
    fail("%s: a finite number%s, got %s", k, pos and " > 0" or "", tostring(v))
  end
  return v
end

local function check_keys(o, known, what)
  if o == nil then return {} end
  if type(o) ~= "table" then fail("%s: a table expected, got %s", what, type(o)) end
  for k in pairs(o) do
    if type(k) ~= "string" or not known[k] then
      local names = {}
      for n in pairs(known) do names[#names + 1] = n end
      table.sort(names)
      fail("%s: unknown key %s (known: %s)", what, tostring(k), table.concat(names, ", "))
    end
  end
  return o
end

local function model_of(m)
  if not (type(m) == "userdata" and pcall(function() return m.check end) and m.check and m.home) then
    fail("argument 1: a prs.model expected, got %s", type(m))
  end
  return m
end

-- the start point: `at` over the model's home (pz at home height, no tilt)
local function start_point(m, at)
  check_keys(at, { pz = 1, psi = 1, theta = 1 }, "at")
  local h = m:home()
  local p = { pz = h.pz, psi = 0, theta = 0 }
  for k in pairs(M.AXES) do
    if at and at[k] ~= nil then p[k] = num_opt(at, k, nil) end
  end
  return p
end

local query_opts = { limits = 1, tol = 1, step = 1, span = 1, max_checks = 1, n = 1, range = 1, file = 1, title = 1 }

-- a counter of m:check calls against the budget
local function checker(m, o)
  local limits = o.limits
  if limits ~= nil and type(limits) ~= "table" then fail("limits: a table expected, got %s", type(limits)) end
  local budget = num_opt(o, "max_checks", M.MAX_CHECKS, true)
  local n = 0
  return function(p)
    n = n + 1
    if n > budget then
      fail("more than max_checks = %.4g calls of m:check (raise the option max_checks, or make step larger)", budget)
    end
    local ok, why = m:check(p, limits)
    return ok, why and why[1]
  end, function() return n end
end

-- march from p along unit direction d (a table of per-axis increments per
-- unit of s, s in [0, span]) and bisect: the largest accepted s, and why the
-- next point is refused (nil when span was reached)
local function reach(ok_at, p, d, step, span, tol)
  local function at(s)
    local q = { pz = p.pz, psi = p.psi, theta = p.theta }
    for k, v in pairs(d) do q[k] = q[k] + s * v end
    return q
  end
  local good, bad, why = 0, nil, nil
  local k = 1
  while not bad do
    local s = math.min(k * step, span)
    local ok, w = ok_at(at(s))
    if not ok then
      bad, why = s, w
      break
    end
    good = s
    if s >= span then return span, nil end
    k = k + 1
  end
  while bad - good > tol do
    local mid = 0.5 * (good + bad)
    local ok, w = ok_at(at(mid))
    if ok then good = mid else bad, why = mid, w end
  end
  return good, why
end

function M.limits(m, axis, at, opts)
  model_of(m)
  check_axis(axis, "argument 2 (the coordinate)")
  local o = check_keys(opts, query_opts, "options")
  local ax = M.AXES[axis]
  local tol = num_opt(o, "tol", ax.tol, true)
  local step = num_opt(o, "step", ax.step, true)
  local span = num_opt(o, "span", ax.span, true)
  local p = start_point(m, at)
  local ok_at, count = checker(m, o)
  local ok, why = ok_at(p)
  if not ok then
    fail("the start point (pz = %.6g mm, psi = %.6g deg, theta = %.6g deg) is refused: %s", p.pz * 1e3, p.psi / deg,
      p.theta / deg, tostring(why))
  end
  local up, why_hi = reach(ok_at, p, { [axis] = 1 }, step, span, tol)
  local down, why_lo = reach(ok_at, p, { [axis] = -1 }, step, span, tol)
  return p[axis] - down, p[axis] + up, {
    lo = why_lo or string.format("no limit within span = %g %s", span, ax.unit),
    hi = why_hi or string.format("no limit within span = %g %s", span, ax.unit),
    tol = tol, checks = count(), at = p,
  }
end

-- the arguments of the queries in the plane of coordinates x, y (boundary
-- and map) checked the same way: the model, two different coordinates, the
-- options, n an integer in lo..hi (what: what n counts and that range, as
-- the message says it), the start point
local function plane_args(m, x, y, at, opts, n_default, lo, hi, what)
  model_of(m)
  check_axis(x, "argument 2 (x)")
  check_axis(y, "argument 3 (y)")
  if x == y then fail("x and y are both %s: two different coordinates expected", x) end
  local o = check_keys(opts, query_opts, "options")
  local n = num_opt(o, "n", n_default, true)
  if n ~= math.floor(n) or n < lo or n > hi then fail("n: an integer number of %s, got %s", what, n) end
  return o, n, start_point(m, at)
end

-- the plane of coordinates x, y through the start point: n directions,
-- each reached by march and bisection (in units of each axis' scale)
function M.boundary(m, x, y, at, opts)
  local o, n, p = plane_args(m, x, y, at, opts, 72, 4, 1e5, "directions in 4..1e5")
  local ok_at = checker(m, o)
  local ok, why = ok_at(p)
  if not ok then fail("the start point is refused: %s", tostring(why)) end
  local ax, ay = M.AXES[x], M.AXES[y]
  -- s in "scaled units" (1 = 1 mm or 1 deg)
  local step = num_opt(o, "step", 0.02, true)
  local span = num_opt(o, "span", 30, true)
  local tol = num_opt(o, "tol", 1e-6, true)
  local L = prs.log.new { columns = { "k", x, y, "s" }, units = { "", ax.unit, ay.unit, "" } }
  local first
  for k = 0, n - 1 do
    local a = 2 * math.pi * k / n
    local d = { [x] = math.cos(a) * ax.scale, [y] = math.sin(a) * ay.scale }
    local s = reach(ok_at, p, d, step, span, tol)
    local row = { k, p[x] + s * d[x], p[y] + s * d[y], s }
    first = first or row
    L:append(row)
  end
  L:append { n, first[2], first[3], first[4] } -- closed
  L.meta.source = "workspace boundary"
  L.meta.at = string.format("pz = %.9g m, psi = %.9g rad, theta = %.9g rad", p.pz, p.psi, p.theta)
  return L
end

-- a grid of x, y values: ok = 1 (accepted) or 0; kind = the first reason's kind
function M.map(m, x, y, at, opts)
  local o, n, p = plane_args(m, x, y, at, opts, 41, 2, 3000, "points per axis in 2..3000")
  local range = o.range
  local r = {}
  if range ~= nil then
    check_keys(range, { [x] = 1, [y] = 1 }, "range")
    for _, a in ipairs { x, y } do
      local v = range[a]
      if v ~= nil and (type(v) ~= "table" or type(v[1]) ~= "number" or type(v[2]) ~= "number" or not (v[2] > v[1])) then
        fail("range.%s: {lo, hi} with lo < hi expected", a)
      end
      r[a] = v
    end
  end
  for _, a in ipairs { x, y } do
    if not r[a] then -- the limits through the start point, widened by 20 %
      local lo, hi = M.limits(m, a, p, { limits = o.limits, max_checks = o.max_checks })
      local w = 0.2 * (hi - lo)
      r[a] = { lo - w, hi + w }
    end
  end
  local ok_at = checker(m, o)
  local kinds = { "reach", "stroke", "revolute", "spherical_bending", "spherical_torsion", "singularity" }
  local code = {}
  for i, k in ipairs(kinds) do code[k] = i end
  local L = prs.log.new { columns = { "i", x, y, "ok", "kind" },
    units = { "", M.AXES[x].unit, M.AXES[y].unit, "", "" }, reserve = n * n }
  local limits = o.limits
  for i = 0, n - 1 do
    for j = 0, n - 1 do
      local q = { pz = p.pz, psi = p.psi, theta = p.theta }
      q[x] = r[x][1] + (r[x][2] - r[x][1]) * i / (n - 1)
      q[y] = r[y][1] + (r[y][2] - r[y][1]) * j / (n - 1)
      ok_at(q) -- counts against the budget
      local ok, _, det = m:check(q, limits)
      L:append { i * n + j, q[x], q[y], ok and 1 or 0, ok and 0 or (code[det[1].kind] or 0) }
    end
  end
  L.meta.source = "workspace map"
  L.meta.kind = "0 accepted; 1 " .. table.concat(kinds, ", ", 1, 1) .. (function()
    local t = {}
    for i = 2, #kinds do t[#t + 1] = i .. " " .. kinds[i] end
    return ", " .. table.concat(t, ", ")
  end)()
  return L
end

-- the boundary drawn through prs.plot (y against x, units as prs.plot draws
-- them: mm and deg)
function M.plot(m, x, y, at, opts)
  local o = check_keys(opts, query_opts, "options")
  local q = {}
  for k, v in pairs(o) do if k ~= "file" and k ~= "title" then q[k] = v end end
  local L = M.boundary(m, x, y, at, q)
  local p = start_point(m, at)
  return prs.plot { L, x = x, channels = { y }, file = o.file, labels = { "accepted by m:check" },
    title = o.title or string.format("workspace: %s against %s at pz = %.3f mm, psi = %.3f deg, theta = %.3f deg", y, x,
      p.pz * 1e3, p.psi / deg, p.theta / deg) }
end

if prs and prs.setdoc then
  prs.setdoc(M, "prs.workspace", "prs.workspace.limits | boundary | map | plot",
    "Workspace queries on the set m:check accepts (reach, stroke, flexures, singularity against the limits): "
      .. "the range of one coordinate with the others fixed, the boundary in a plane, a sampled map, a plot.")
  prs.setdoc(M.limits, "prs.workspace.limits",
    "prs.workspace.limits(m, axis, at [, {limits =, tol =, step =, span =, max_checks = 1e6}]) -> lo, hi, info",
    "The accepted range of axis (\"pz\", \"psi\" or \"theta\") through the point at (missing coordinates: the "
      .. "model's home, no tilt; at must be accepted): marches out in steps of step (pz 0.05 mm, angles 0.02 deg) up "
      .. "to span (20 mm, 30 deg) each way, then bisects to tol (1e-9 m or rad). info.lo/info.hi say what stops each "
      .. "end (the first m:check reason), info.checks how many checks it took. A refused gap narrower than step can "
      .. "be missed. At most max_checks = 1e6 m:check calls (raise it in opts).\n"
      .. "  lo, hi, why = prs.workspace.limits(m, \"psi\", {pz = m:home().pz}); print(hi/deg, why.hi)")
  prs.setdoc(M.boundary, "prs.workspace.boundary",
    "prs.workspace.boundary(m, x, y, at [, {n = 72, limits =, step = 0.02, span = 30, tol = 1e-6}]) -> log",
    "The boundary of the accepted set in the plane of coordinates x and y through at: n directions from at, each "
      .. "marched and bisected (step, span, tol in units of 1 mm for pz and 1 deg for the angles). A log with "
      .. "columns k, x, y, s (the distance reached), closed (the first point repeated).")
  prs.setdoc(M.map, "prs.workspace.map",
    "prs.workspace.map(m, x, y, at [, {n = 41, range = {x = {lo, hi}, y = {lo, hi}}, limits =}]) -> log",
    "An n x n grid over range (default: the limits of each axis through at, widened by 20 %) with ok = 1 "
      .. "(accepted) or 0 and kind = the first reason (1 reach, 2 stroke, 3 revolute, 4 spherical_bending, 5 "
      .. "spherical_torsion, 6 singularity; log.meta.kind). At most 3000 x 3000 points.")
  prs.setdoc(M.plot, "prs.workspace.plot",
    "prs.workspace.plot(m, x, y, at [, {file =, title =, n =, limits =, ...}]) -> file | text",
    "The boundary (prs.workspace.boundary) drawn by prs.plot: y against x in mm and deg.\n"
      .. "  prs.workspace.plot(m, \"psi\", \"theta\", {pz = m:home().pz}, {file = \"ws.png\"})")
end

return M
