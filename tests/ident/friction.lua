-- friction.lua — prs.ident.friction from Lua, on a simulated machine whose
-- friction is hidden in its plant (prs.plant) and not given to the
-- identification: constant-velocity moves in both directions at three
-- speeds (joint space, all axes at once), with the encoder's quantisation
-- and the velocity loop of a prs.sim run, separated by holds.
--
-- The truth the fit must find: the plant's motor Coulomb fc and its viscous
-- coefficient plus the actuator's own c1 (the fitted c is the whole viscous
-- term at the motor). Before the fix that this test came with, the hold
-- between moves (mrad/s of creep inside the Coulomb band) and the encoder's
-- quantisation (one-sample second differences) entered the fit and gave
-- fc = 0.0018 / -0.0038 / 0.0025 for 0.004.
local kit = dofile(arg[0]:match("^(.-tests)/[^/]+/[^/]+$") .. "/testkit.lua")("friction.lua")
local mm = 1e-3

local m = prs.model()
local c1 = 0.003 -- prs.sim's actuator default (Table 1)
local _, s = m:home()

-- moves of `stroke` (per axis, m) at each speed (m/s), out and back, held
-- `hold` s between moves
local function moves(speeds, stroke, hold)
  local parts, cur = {}, { s[1], s[2], s[3] }
  for _, v in ipairs(speeds) do
    for _, dir in ipairs({ 1, -1 }) do
      local to = { cur[1] + dir * stroke[1], cur[2] + dir * stroke[2], cur[3] + dir * stroke[3] }
      parts[#parts + 1] = prs.profile.move({ space = "joint", from = cur, to = to, shape = "trapezoid", vmax = v, amax = 0.05 })
      parts[#parts + 1] = prs.profile.dwell({ space = "joint", at = to, duration = hold })
      cur = to
    end
  end
  return prs.profile.concat(parts)
end

-- Coulomb + viscous: fc and c within 4 sigma + 2 % of the truth, per axis
do
  local truth = { fc = { 0.004, 0.006, 0.003 }, c = { 2e-5, 5e-5, 0 } }
  local axes = {}
  for i = 1, 3 do axes[i] = { friction = { motor = { coulomb = truth.fc[i], viscous = truth.c[i] } } } end
  local pl = prs.plant({ model = m, axes = axes })
  local log = prs.sim(m, moves({ 1 * mm, 2 * mm, 3 * mm }, { 3 * mm, -1.5 * mm, 2.4 * mm }, 0.2), { plant = pl, check = false })
  local r = prs.ident.friction(m, log)
  for i = 1, 3 do
    local c = c1 + truth.c[i]
    print(("axis %d: fc %.5f +- %.5f (truth %.5f), c %.6f +- %.6f (truth %.6f), %d plateaus"):format(i, r[i].fc,
      r[i].sd_fc, truth.fc[i], r[i].c, r[i].sd_c, c, r[i].plateaus))
    kit.near(r[i].fc, truth.fc[i], 4 * r[i].sd_fc + 0.02 * truth.fc[i], "axis " .. i .. " Coulomb")
    kit.near(r[i].c, c, 4 * r[i].sd_c + 0.02 * c, "axis " .. i .. " viscous")
    kit.check(r[i].plateaus == 6, "axis " .. i .. ": 6 plateaus (3 speeds x 2 directions), got " .. r[i].plateaus)
  end
end

-- Stribeck: the excess fs = Fs - Fc comes back with stribeck = true, and
-- a fit without it sees a larger Coulomb term (the excess leaks into it)
do
  local fc, fs, vs = 0.004, 0.003, 1.0
  local pl = prs.plant({ model = m, friction = { motor = { coulomb = fc, stribeck = fc + fs, vs = vs } } })
  local log = prs.sim(m, moves({ 0.2 * mm, 0.4 * mm, 0.8 * mm, 1.2 * mm, 1.6 * mm, 3.2 * mm }, { 2 * mm, 2 * mm, 2 * mm }, 0.2),
    { plant = pl, check = false })
  local r = prs.ident.friction(m, log, { stribeck = true })
  local plain = prs.ident.friction(m, log)
  for i = 1, 3 do
    print(("axis %d: fc %.5f, fs %.5f at vs %.3f rad/s (truth %.5f, %.5f, %.3f); without stribeck fc %.5f"):format(i,
      r[i].fc, r[i].fs, r[i].vs, fc, fs, vs, plain[i].fc))
    kit.near(r[i].fc, fc, 0.03 * fc, "axis " .. i .. " Coulomb with Stribeck")
    kit.near(r[i].fs, fs, 0.05 * fs, "axis " .. i .. " Stribeck excess")
    kit.near(r[i].vs, vs, 0.05 * vs, "axis " .. i .. " Stribeck velocity")
    kit.near(r[i].c, c1, 0.05 * c1, "axis " .. i .. " viscous with Stribeck")
    kit.check(plain[i].fc > fc + 0.2 * fs, "axis " .. i .. ": without the Stribeck term the excess shows in fc")
  end
end

-- one direction only: refused, naming the axis and what is missing
do
  local to = { s[1] + 3 * mm, s[2] + 3 * mm, s[3] + 3 * mm }
  local p = prs.profile.move({ space = "joint", from = { s[1], s[2], s[3] }, to = to, shape = "trapezoid", vmax = 2 * mm,
    amax = 0.05 })
  local log = prs.sim(m, p .. prs.profile.dwell({ space = "joint", at = to, duration = 0.2 }), { check = false })
  kit.fails("axis 1", prs.ident.friction, m, log)
  kit.fails("both directions", prs.ident.friction, m, log)
end

-- too short for the +-20 ms plateau test, and a step so small that the
-- window's sample count does not fit an integer: refused, saying why
do
  local short = prs.sim(m, prs.profile.sine({ amp = { pz = 1 * mm }, freq = 1, duration = 0.05 }), { check = false })
  kit.fails("at least 168 are needed", prs.ident.friction, m, short)
  local L = prs.log.new({ columns = { "t", "motor_1", "motor_2", "motor_3", "torque_1", "torque_2", "torque_3" } })
  for k = 0, 99 do L:append({ k * 1e-300, 0, 0, 0, 0, 0, 0 }) end
  kit.fails("at dt = 1e-300 s", prs.ident.friction, m, L)
end

kit.done()
