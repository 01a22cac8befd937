-- fig8.lua — the paper's Fig. 8 in simulation: pz sine of 2 mm at 0.5 Hz
-- about home, Table 1's control and actuators.
--   prsh scripts/fig8.lua [out_prefix] [coupled|decoupled]
-- Writes <prefix>.csv (the full simulation log) and <prefix>.png (motor
-- angles and motor torques of the three motors). The motor angles are
-- plotted relative to their start, as the paper plots them (the log keeps
-- the absolute angle i_R s).
local prefix = arg and arg[1] or "fig8"
local coupling = arg and arg[2] or "coupled"

local m = prs.model()
local p = prs.profile.sine{amp = {pz = 2*mm}, freq = 0.5, duration = 4}
local ok, why = p:check(m)
if not ok then error("Fig. 8 profile refused:\n" .. table.concat(why, "\n")) end

local L = prs.sim(m, p, {coupling = coupling})
L.meta.experiment = "paper Fig. 8: pz sine 2 mm, 0.5 Hz"
L:save(prefix .. ".csv")

-- motor angles relative to the start, and the torques
local rel = prs.log.new{columns = {"t", "motor_1", "motor_2", "motor_3", "torque_1", "torque_2", "torque_3"},
                        units = {"s", "rad", "rad", "rad", "N m", "N m", "N m"}, reserve = #L}
local t, m1, m2, m3 = L:col("t"), L:col("motor_1"), L:col("motor_2"), L:col("motor_3")
local q1, q2, q3 = L:col("torque_1"), L:col("torque_2"), L:col("torque_3")
for i = 1, #L do
  rel:append{t[i], m1[i] - m1[1], m2[i] - m2[1], m3[i] - m3[1], q1[i], q2[i], q3[i]}
end
rel:plot{channels = {"motor_1", "motor_2", "motor_3", "torque_1", "torque_2", "torque_3"},
         file = prefix .. ".png", title = "Fig. 8 (simulated, " .. coupling .. "): pz = 2 mm sin(2 pi 0.5 t)"}

-- ranges after the first 0.5 s: the sine starts with a velocity step, and
-- the torque spike that costs is not what the flexures need
local function range(c) local lo, hi = math.huge, -math.huge
  for i = 1, #rel do
    if rel:at(i, "t") >= 0.5 then local v = rel:at(i, c); lo = math.min(lo, v); hi = math.max(hi, v) end
  end
  return lo, hi end
for i = 1, 3 do
  local a0, a1 = range("motor_" .. i)
  local t0, t1 = range("torque_" .. i)
  print(string.format("t > 0.5 s, motor %d: angle %+.3f .. %+.3f rad, torque %+.4f .. %+.4f N m", i, a0, a1, t0, t1))
end
print("wrote " .. prefix .. ".csv and " .. prefix .. ".png")
