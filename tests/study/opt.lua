-- opt.lua — prs.opt.minimize finds known minima with each family of NLopt
-- algorithm (local derivative-free, global, constrained), stays bounded,
-- and reports errors with the point. Run: prsh opt.lua
local kit = dofile(arg[0]:match("^(.-tests)/[^/]+/[^/]+$") .. "/testkit.lua")("opt")
local check = kit.check
local rosen = function(x) return (1 - x[1])^2 + 100 * (x[2] - x[1]^2)^2 end

-- Rosenbrock, minimum 0 at (1, 1), from (-1.2, 1) inside [-2, 2]^2
local cases = {
  {"LN_BOBYQA", 1e-5}, {"LN_NELDERMEAD", 1e-5}, {"LN_SBPLX", 1e-5}, {"LN_COBYLA", 1e-3},
  {"GN_DIRECT_L", 1e-3}, {"GN_CRS2_LM", 1e-3}, {"GN_ISRES", 2e-2},
}
for _, c in ipairs(cases) do
  local r = prs.opt.minimize{f = rosen, x0 = {-1.2, 1}, lower = {-2, -2}, upper = {2, 2}, algorithm = c[1], maxeval = 30000}
  local err = math.max(math.abs(r.x[1] - 1), math.abs(r.x[2] - 1))
  check(err < c[2], "%s: x = (%.9g, %.9g), |x - x*| = %.3g (tolerance %g), %d evaluations, %s", c[1], r.x[1], r.x[2], err,
    c[2], r.nevals, r.reason)
  check(r.nevals <= 30000 and r.algorithm == c[1], "%s: bounded by maxeval", c[1])
end

-- NLopt's tutorial problem: min sqrt(x2) subject to x2 >= (a x1 + b)^3 for
-- (a, b) = (2, 0) and (-1, 1); optimum x = (1/3, 8/27), f = sqrt(8/27)
local function cubic(a, b) return function(x) return (a * x[1] + b)^3 - x[2] end end
for _, c in ipairs{{"LN_COBYLA", 1e-6}, {"GN_ISRES", 2e-2}} do
  local r = prs.opt.minimize{f = function(x) return math.sqrt(x[2]) end, x0 = {1.234, 5.678}, lower = {-10, 1e-6},
    upper = {10, 10}, algorithm = c[1], constraints = {cubic(2, 0), cubic(-1, 1)}, maxeval = 60000, xtol_rel = 1e-10}
  local err = math.max(math.abs(r.x[1] - 1/3), math.abs(r.x[2] - 8/27))
  check(err < c[2] and math.abs(r.f - math.sqrt(8/27)) < c[2], "%s constrained: x = (%.9g, %.9g), f = %.9g", c[1], r.x[1], r.x[2], r.f)
  check(cubic(2, 0)(r.x) <= 1e-6 and cubic(-1, 1)(r.x) <= 1e-6, "%s: constraints met", c[1])
end

-- refusals and errors, each naming what is wrong
local function refused(opts, pat, what)
  local ok, err = pcall(prs.opt.minimize, opts)
  check(not ok and tostring(err):find(pat, 1, true), "%s: %s", what, tostring(err))
end
refused({f = rosen, x0 = {0, 0}, algorithm = "GN_DIRECT_L"}, "needs finite lower and upper bounds", "global without bounds")
refused({f = rosen, x0 = {0, 0}, algorithm = "LD_LBFGS"}, "gradient-based", "gradient algorithm")
refused({f = rosen, x0 = {0, 0}, algorithm = "LN_BOBYQA", constraints = {rosen}}, "takes no inequality constraints", "constraints on BOBYQA")
refused({f = rosen, x0 = {3, 0}, lower = {-2, -2}, upper = {2, 2}}, "x0[1] = 3 is outside its bounds", "x0 outside")
refused({f = rosen, x0 = {0, 0}, maxevals = 3}, "unknown option 'maxevals'", "typo")
refused({f = function(x) if x[1] > 0.5 then error("model diverged") end return (x[1] - 2)^2 end, x0 = {0}, step = {1}},
  "f raised at x = {1}: ", "error in f")
refused({f = function() return 0 / 0 end, x0 = {0}}, "f returned nan at x = {0}", "NaN")
refused({f = rosen, x0 = {0, 0}, algorithm = "LN_COBYLA", constraints = {function() error("bad c") end}},
  "constraints[1] raised at x = {0, 0}", "error in a constraint")
-- never unbounded: without maxeval or maxtime, 1000 n evaluations at most
local r = prs.opt.minimize{f = function(x) return -math.abs(math.sin(x[1] * 1e3)) end, x0 = {0.3}, xtol_rel = 0,
  algorithm = "LN_NELDERMEAD"}
check(r.nevals <= 1000, "default bound: %d evaluations", r.nevals)

kit.done()
