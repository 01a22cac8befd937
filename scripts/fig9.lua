-- fig9.lua — the paper's Fig. 9 in simulation: each actuator moves as in
-- Fig. 8 (the slider amplitude that 2 mm of pz needs) with 120 deg of phase
-- between them, which tilts the platform.
--   prsh scripts/fig9.lua [out_prefix] [coupled|decoupled]
-- Writes <prefix>.csv and <prefix>.png (motor angles relative to the start
-- and motor torques of the three motors).
local prefix = arg and arg[1] or "fig9"
local coupling = arg and arg[2] or "coupled"

local m = prs.model()
local home = m.pz_home or m:home().pz
local hi, lo = m:ik{pz = home + 2*mm}, m:ik{pz = home - 2*mm}
local amp = (hi[1] - lo[1]) / 2           -- slider amplitude of Fig. 8
local _, s_home = m:home()
local p = prs.profile.sine{space = "joint", amp = {amp, amp, amp}, offset = {s_home[1], s_home[2], s_home[3]},
                           phase = {0, 120*deg, 240*deg}, freq = 0.5, duration = 4}
local ok, why = p:check(m)
if not ok then error("Fig. 9 profile refused:\n" .. table.concat(why, "\n")) end

local L = prs.sim(m, p, {coupling = coupling})
L.meta.experiment = "paper Fig. 9: slider sines of Fig. 8 with 120 deg phase shifts"
L:save(prefix .. ".csv")

local rel = prs.log.new{columns = {"t", "motor_1", "motor_2", "motor_3", "torque_1", "torque_2", "torque_3"},
                        units = {"s", "rad", "rad", "rad", "N m", "N m", "N m"}, reserve = #L}
local t, m1, m2, m3 = L:col("t"), L:col("motor_1"), L:col("motor_2"), L:col("motor_3")
local q1, q2, q3 = L:col("torque_1"), L:col("torque_2"), L:col("torque_3")
for i = 1, #L do
  rel:append{t[i], m1[i] - m1[1], m2[i] - m2[1], m3[i] - m3[1], q1[i], q2[i], q3[i]}
end
rel:plot{channels = {"motor_1", "motor_2", "motor_3", "torque_1", "torque_2", "torque_3"},
         file = prefix .. ".png", title = "Fig. 9 (simulated, " .. coupling .. "): sliders 120 deg apart"}

-- ranges after the first 0.5 s (the start is a velocity step)
local function range(lg, c) local lo2, hi2 = math.huge, -math.huge
  for i = 1, #lg do
    if lg:at(i, "t") >= 0.5 then local v = lg:at(i, c); lo2 = math.min(lo2, v); hi2 = math.max(hi2, v) end
  end
  return lo2, hi2 end
for i = 1, 3 do
  local a0, a1 = range(rel, "motor_" .. i)
  local t0, t1 = range(rel, "torque_" .. i)
  print(string.format("t > 0.5 s, motor %d: angle %+.3f .. %+.3f rad, torque %+.4f .. %+.4f N m", i, a0, a1, t0, t1))
end
local p0, p1 = range(L, "psi")
local th0, th1 = range(L, "theta")
print(string.format("tilt: psi %+.3f .. %+.3f deg, theta %+.3f .. %+.3f deg", p0/deg, p1/deg, th0/deg, th1/deg))
print("wrote " .. prefix .. ".csv and " .. prefix .. ".png")
