-- rig_sim_timing.lua — CiA 402 timing in the simulation (issue 13, item 2):
-- prs.sim{cia402_timing = true} against its own definition and against the
-- rig on the virtual bus (the simulated drives of src/drivesim, CSV).
--
-- The independent truths: (1) the definition, on the simulation's own step
-- grid: the velocity set-point acts one SYNC period late and the torque is
-- sampled one step before t, so the first torque change after a start from
-- rest comes exactly T_sync + h later, and the cross-correlation lag of the
-- torque is T_sync + h; (2) the rig, a different program (host loop in
-- rt_loop.c, PDOs and drive loops in src/drivesim) on the same profile: its
-- torque must agree with the option (fit >= 95 %, lag 0 within h) and lag
-- the simulation without the option by what the timing model predicts,
-- within h. The rig logs one row per SYNC, so the lags involving it are
-- measured on the rig's instants, the prediction too (the simulation with
-- the option resampled there): on that grid the staircase of the position
-- loop, sampled once per period at a different phase with and without the
-- option, turns the 5.5 ms into about 13.5 ms (see doc/guide.md).
local kit = dofile(arg[0]:match("^(.-tests)/[^/]+/[^/]+$") .. "/testkit.lua")("rig_sim_timing")
local check = kit.check

local m = prs.model()
local h, T = 0.5e-3, 5e-3 -- the simulation's step, the position (= SYNC) period
local p = prs.profile.sine{amp = {2 * mm, 0, 0}, offset = {78 * mm, 0.2 * deg, 0}, freq = {0.5, 0, 0}, duration = 4}
local chans = {"torque_1", "torque_2", "torque_3"}

-- (1a) onset: from rest in equilibrium the torque stays put until the first
-- position sample with a new command (t = T: the profile's command at 0 is
-- where the machine settled); with the timing it moves T_sync + h later
local function onset(log)
  local tq, t = log:col("torque_1"), log:col("t")
  for i = 2, #tq do
    if math.abs(tq[i] - tq[1]) > 1e-9 then return t[i] end
  end
end
for _, sync in ipairs{T, 1e-3} do
  local ideal = prs.sim.run(m, p, {t_end = 0.05})
  local cia = prs.sim.run(m, p, {t_end = 0.05, cia402_timing = true, sync_period = sync})
  local t0, t1 = onset(ideal), onset(cia)
  check(t0 and math.abs(t0 - T) < 1e-9, ("first torque change without the timing at t = %s s, expected T_pos = %g s"):format(t0, T))
  check(t1 and t0 and math.abs(t1 - t0 - (sync + h)) < 1e-9,
        ("sync_period %g s: first torque change at %s s, expected %s + T_sync + h"):format(sync, t1, t0))
  check(cia.meta["sim.cia402_timing"] == "1" and tonumber(cia.meta["sim.sync_period"]) == sync, "metadata of the timing")
end

-- (1b) the lag by cross-correlation, on the step grid: T_sync + h
local ideal = prs.sim.run(m, p)
for _, o in ipairs{{sync = T, h = h}, {sync = 1e-3, h = h}, {sync = T, h = 0.25e-3}} do
  local a = o.h == h and ideal or prs.sim.run(m, p, {h = o.h})
  local b = prs.sim.run(m, p, {h = o.h, cia402_timing = true, sync_period = o.sync})
  local c = prs.compare(a, b, {channels = chans})
  for _, ch in ipairs(chans) do
    local d = c[ch].delay
    check(math.abs(d - (o.sync + o.h)) < o.h,
          ("%s, sync %g s, h %g s: lag %.3f ms, the timing predicts T_sync + h = %.3f ms"):format(ch, o.sync, o.h, d * 1e3, (o.sync + o.h) * 1e3))
  end
end

-- (2) the rig on the virtual bus, the same profile
local rig = prs.rig.open{bus = "virtual", model = m}
check(tostring(rig):find("csv at 5.0 ms", 1, true), "the rig runs CSV at T_pos: " .. tostring(rig))
rig:enable()
local _, err = rig:move_to({pz = 78 * mm, psi = 0.2 * deg}, {time = 1})
check(not err, "move_to: " .. tostring(err))
local meas
meas, err = rig:run(p)
rig:disable()
rig:close()
check(meas and not err and meas:rows() == 801, "rig:run: " .. tostring(err))

local cia = prs.sim.run(m, p, {cia402_timing = true})
local without = prs.compare(ideal, meas, {channels = chans})
local with = prs.compare(cia, meas, {channels = chans})
-- the prediction on the rig's instants: the simulation with the timing,
-- sampled where the rig sampled, against the one without
local grid = meas:col("t")
local predicted = prs.compare(ideal, cia:resample(grid), {channels = chans})
for _, ch in ipairs(chans) do
  local w, o, pr = with[ch], without[ch], predicted[ch]
  print(("%s: fit %.2f %% without the timing, %.2f %% with; lag %+.3f ms without (predicted %+.3f ms), %+.3f ms with")
        :format(ch, o.fit, w.fit, o.delay * 1e3, pr.delay * 1e3, w.delay * 1e3))
  check(w.fit >= 95, ("%s: fit with cia402_timing %.2f %% < 95 %%"):format(ch, w.fit))
  check(o.fit < 90, ("%s: fit without the timing %.2f %%: the effect is gone?"):format(ch, o.fit))
  check(math.abs(w.delay) <= h, ("%s: lag with cia402_timing %.3f ms, not 0 within h"):format(ch, w.delay * 1e3))
  check(o.delay > T, ("%s: lag without the timing %.3f ms, expected more than one period"):format(ch, o.delay * 1e3))
  check(math.abs(o.delay - pr.delay) <= h,
        ("%s: lag without the timing %.3f ms, the timing model predicts %.3f ms"):format(ch, o.delay * 1e3, pr.delay * 1e3))
  check(w.verdict == "ok" and o.verdict == "ok", ("%s: delay verdicts %s, %s"):format(ch, w.verdict, o.verdict))
end
-- the motor angles agree either way (the timing is in the torque)
local mot = prs.compare(cia, meas, {channels = {"motor_1", "motor_2", "motor_3"}})
for i = 1, 3 do check(mot["motor_" .. i].fit > 99.5, "motor_" .. i .. " fit " .. mot["motor_" .. i].fit) end

kit.done()
