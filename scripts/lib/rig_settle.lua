-- rig_settle.lua — the encoders of a rig at a configuration, read as the
-- calibration reads them (scripts/calibrate.lua rig, tests/calib/
-- calib_rig.lua): hold the set-point there, then average the encoders and
-- the motor torque over the hold's last window, the instrument reading at
-- its end.
--
-- Why a dwell and the last window: the loop closes the last few um after a
-- move with a time constant of ~0.1 s (the simulated rig: 5 um after a
-- 0.5 s move, 0.05 um 0.5 s later), so encoders read earlier lag what the
-- instrument sees, toward where each axis came from. A second
-- rig:move_to to the same pose is no hold: it is a quintic from where the
-- encoders stand (a few um short) to the pose again, so the sliders still
-- move while they are read. That lag (a hold of a 0.5 s move averaged over
-- its second half) made the encoder scales identified with the geometry
-- fixed come out +85 ppm high over 5 seeds (doc/calibration.md).
--   local settle = dofile(dir .. "lib/rig_settle.lua")
--   local r = settle.read(rig, pose, {settle = 1, window = 0.25})
--   -- r.enc[i] (m, s_enc_i), r.tau[i] (N m), r.n samples
local M = {}

function M.read(rig, pose, o)
  o = o or {}
  local settle, window = o.settle or 1, o.window or 0.25
  if not (window > 0 and window <= settle) then error("rig_settle: window must be in (0, settle]", 2) end
  local lg, err = rig:run(prs.profile.dwell{at = {pz = pose.pz, psi = pose.psi, theta = pose.theta}, duration = settle})
  if not lg or err then error("rig_settle: the hold failed: " .. tostring(err), 2) end
  local n = lg:rows()
  local first = n
  while first > 1 and lg:at(first - 1, "t") > lg:at(n, "t") - window + 1e-9 do first = first - 1 end
  local r = {enc = {}, tau = {}, n = n - first + 1}
  for i = 1, 3 do
    local a, t = 0, 0
    for k = first, n do a, t = a + lg:at(k, "s_enc_" .. i), t + lg:at(k, "torque_" .. i) end
    r.enc[i], r.tau[i] = a / r.n, t / r.n
  end
  return r
end

return M
