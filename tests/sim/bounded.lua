-- bounded.lua — issue 10: accepted input gives bounded work and honest
-- errors (each naming the option that limits it), never NaN; workspace
-- queries in one call.
local kit = dofile(arg[0]:match("^(.-tests)/[^/]+/[^/]+$") .. "/testkit.lua")("bounded.lua")
local fails = kit.fails
local m = prs.model()
local p = prs.profile.sine { amp = { pz = 0.1 * mm }, freq = 1, duration = 0.2 }
-- 1. work limits, one limit for p:check and p:sample
fails("max_steps = 1e+07", prs.sim, m, p, { h = 1e-9 })
fails("max_steps = 1e+07", prs.sim, m, p, { t_end = 1e5 })
fails("max_steps = 1e+07", prs.sim, m, prs.profile.sine { amp = { pz = 0.1 * mm }, freq = 1, duration = 1e5 })
fails("max_rows = 2e+06", prs.sim, m, p, { t_end = 3000 })
fails("t_end = -1", prs.sim, m, p, { t_end = -1 })
local big = prs.profile.dwell { at = { pz = m:home().pz }, duration = 1e9 }
fails("max_samples = 1e+07", big.check, big, m)
fails("max_samples = 1e+07", p.check, p, m, nil, { dt = 1e-9 })
fails("max_samples = 1e+07", big.sample, big)
fails("201 samples, more than max_samples = 100", p.check, p, m, nil, { max_samples = 100 })
assert(p:check(m, nil, { max_samples = 201 }) and #p:sample(1e-3, { max_samples = 201 }) == 201, "the limit, raised")
local L = prs.sim(m, p, { log_dt = 1e-3 })
fails("max_samples = 1e+07", prs.compare, L, L, { dt = 1e-8 })
fails("max_work = 2e+10", prs.compare, L, L, { dt = 1e-7 })
fails("max_work", prs.compare, L, prs.sim(m, p, { log_dt = 1e-3, seed = 2 }), { dt = 1e-6, channels = { "motor_1" } })
fails("unknown option 'dtt'", prs.compare, L, L, { dtt = 1 })
-- 3. honest errors, no NaN
local f, t = { pz = 77.3 * mm }, { pz = 77.5 * mm }
fails("jmax = 5e-297", prs.profile.move, { from = f, to = t, vmax = 0.01, amax = 0.1, jmax = 1e-300 })
fails("vmax = 1e+308 on axis 1, too large", prs.profile.move, { from = f, to = t, vmax = 1e308, amax = 0.1, jmax = 10 })
fails("vmax is not given", prs.profile.move, { from = f, to = t, duration = 0 })
fails("current_noise = 1e+308", prs.sim, m, p, { current_noise = 1e308 })
local up = prs.profile.move { from = f, to = t, vmax = 0.01, amax = 0.1, jmax = 10 }
local down = prs.profile.move { from = t, to = f, vmax = 0.01, amax = 0.1, jmax = 10 }
local ud = up .. prs.profile.dwell(0.5) .. down
assert(math.abs(ud:eval(up:duration() + 0.25).pz - 77.5 * mm) < 1e-12, "the dwell holds the end of up")
fails("the part ending at axis 1 = 0.0775 (dwell", function() return up .. prs.profile.dwell(0.5) .. up end)
fails("a dwell without a position", prs.profile.dwell(0.5).eval, prs.profile.dwell(0.5), 0)
local d = prs.profile.dwell(1)
getmetatable(d).__gc(d)
fails("used after it was freed", d.duration, d)
local ok, _, det = m:check { pz = 1 }
assert(not ok and det[1].kind == "reach" and det[1].value == nil, "an unreachable pose has no NaN value")
-- 4. workspace in one call, on m:check's set
local lo, hi, why = prs.workspace.limits(m, "psi", { pz = m:home().pz })
assert(m:check { pz = m:home().pz, psi = hi } and not m:check { pz = m:home().pz, psi = hi + 2e-9 }, "psi max")
assert(math.abs(lo + hi) < 1e-8 and hi > 2 * deg and why.hi:find("torsion"), "symmetric, named limit")
local B = prs.workspace.boundary(m, "psi", "theta", {}, { n = 12 })
assert(#B == 13 and B:has("psi") and B:has("theta"), "closed boundary")
local G = prs.workspace.map(m, "psi", "theta", {}, { n = 5 })
assert(#G == 25 and G:has("ok"), "map")
fails("argument 2", prs.workspace.limits, m, "x", {})
kit.done()
