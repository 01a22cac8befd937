-- identify_kt.lua — identify the belt stiffness k_t (not in Table 1) from a
-- measured log of a swept sine or multisine, with prs.ident.kt: the
-- frequency response motor torque -> motor angle of each axis and a fit of
-- the two-inertia model (60) with the manipulator's load to it (see
-- doc/identification.md, "Belt stiffness").
--   prsh scripts/identify_kt.lua measured.csv [period]
-- period (s): the excitation's period when it is periodic (the multisine of
-- prs.ident.kt_excitation has 1 s): whole periods are averaged, no window.
-- Without it, Welch averaging at 1 Hz. The log needs t, motor_1..3 and
-- torque_1..3 (or current_1..3; k_T from the log's controller.kT or Table 1).
-- It must be logged fast enough to show the resonance (about 127 Hz for
-- Table 1's assumed k_t): one row per 5 ms SYNC is not; the drives'
-- recorder or the simulation's every-step log is.
-- Without a file it demonstrates itself on a synthetic measurement (the
-- multisine of prs.ident.kt_excitation, simulated with a hidden k_t of
-- 0.25 N m/rad and 0.01 A of current noise, identified from the noisy
-- currents) and says whether the value was recovered.
local file, period = arg and arg[1], arg and tonumber(arg[2])
local m = prs.model()
local truth
local meas
if file then
  meas = prs.log.load(file)
else
  truth = 0.25
  period = 1
  local p = prs.ident.kt_excitation(m, {period = period, periods = 10, amp = 100e-6})
  meas = prs.sim(m, p, {actuator = {kt = truth}, current_noise = 0.01, seed = 42, check = false})
  -- what a drive reports: motor angles and (noisy) currents, no torque
  meas = meas:select{"t", "motor_1", "motor_2", "motor_3", "current_1", "current_2", "current_3"}
  print(string.format("synthetic measurement: %g s of prs.ident.kt_excitation (%s), kt = %g N m/rad, 0.01 A current noise",
                      p:duration(), "1..95 Hz, 0.1 mm rms on every slider", truth))
end
local kT = tonumber(meas.meta and meas.meta["controller.kT"]) or prs.sim.params().controller.kT
local r = prs.ident.kt(m, meas, {period = period, skip = period or 0.5, kT = kT})
print(r)
if truth then
  local worst = 0
  for i = 1, 3 do worst = math.max(worst, math.abs(r.kt[i] - truth) / truth) end
  print(string.format("true kt = %g: recovered within %.2f %% (sigma %.2g N m/rad)", truth, 100 * worst, r.sigma[1]))
  if worst > 0.05 then error("identify_kt: did not recover the synthetic kt") end
end
