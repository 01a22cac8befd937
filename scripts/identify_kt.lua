-- identify_kt.lua — identify the belt stiffness k_t (not in Table 1) from a
-- measured log: replay the log's commands in simulation for trial values of
-- k_t and keep the one whose motor torques match the measured ones best
-- (motor currents, or torques; RMS over the three motors, golden-section search on log k_t).
--   prsh scripts/identify_kt.lua measured.csv [coupled|decoupled]
-- Without a file it demonstrates itself on a synthetic measurement (a 2 mm,
-- 1 Hz pz sine with k_t = 0.25 N m/rad and 0.02 A of current noise) and says whether
-- the value was recovered.
-- Why torques: with the position loop on the motor encoder, the flexures'
-- force seen by the motors is K s with s = theta1/i_R - F/(k_t i_R^2), so
-- the torque per motor angle depends on k_t; the motor angles alone barely do.
local file, coupling = arg and arg[1], arg and arg[2] or "coupled"
local m = prs.model()
local truth
local meas
if file then
  meas = prs.log.load(file)
else
  truth = 0.25
  local p = prs.profile.sine{amp = {pz = 2*mm}, freq = 1, duration = 1.5}
  meas = prs.sim(m, p, {actuator = {kt = truth}, current_noise = 0.02, seed = 42})
  print(string.format("synthetic measurement: 1.5 s of a 2 mm, 1 Hz pz sine with kt = %g N m/rad, 0.02 A current noise", truth))
end
-- score on the measured currents (what the drives report), or torques
local ch = meas:has("current_1") and "current_" or "torque_"
for _, c in ipairs{"t", ch .. "1", ch .. "2", ch .. "3"} do
  if not meas:has(c) then error("identify_kt: the measured log has no column " .. c) end
end
-- the commands to replay: write the log and read it back as a profile
local tmp = os.tmpname()
meas:save(tmp)
local ok, prof = pcall(prs.profile.csv, tmp)
os.remove(tmp)
if not ok then error("identify_kt: cannot replay the log's commands: " .. tostring(prof)) end
local tm = meas:col("t")
local n = #meas
local measured = {meas:col(ch .. "1"), meas:col(ch .. "2"), meas:col(ch .. "3")}
-- skip the first 0.5 s (start transient) when scoring
local t0 = tm[1] + 0.5

local evals = 0
local function cost(logkt)
  evals = evals + 1
  local L = prs.sim(m, prof, {coupling = coupling, actuator = {kt = 10 ^ logkt}, check = false,
                              t_end = tm[n] - tm[1]})
  local st = L:col("t")
  local sim = {L:col(ch .. "1"), L:col(ch .. "2"), L:col(ch .. "3")}
  -- both logs on the same grid when the measurement is a simulation; else
  -- nearest earlier sample of the simulation (0.5 ms grid)
  local dt = st[2] - st[1]
  local ss, cnt = 0, 0
  for k = 1, n do
    if tm[k] >= t0 then
      local j = math.floor((tm[k] - tm[1]) / dt + 0.5) + 1
      if j >= 1 and j <= #L then
        for a = 1, 3 do local d = sim[a][j] - measured[a][k]; ss = ss + d * d end
        cnt = cnt + 3
      end
    end
  end
  return math.sqrt(ss / cnt)
end

-- golden section on log10 kt over [1e-2, 1e1] N m/rad
local a, b = -2, 1
local g = (math.sqrt(5) - 1) / 2
local x1, x2 = b - g * (b - a), a + g * (b - a)
local f1, f2 = cost(x1), cost(x2)
while b - a > 1e-3 do
  if f1 < f2 then b, x2, f2 = x2, x1, f1; x1 = b - g * (b - a); f1 = cost(x1)
  else a, x1, f1 = x1, x2, f2; x2 = a + g * (b - a); f2 = cost(x2) end
end
local kt = 10 ^ ((a + b) / 2)
local rms = cost((a + b) / 2)
local iR = prs.sim.params().actuator.iR
local unit = ch == "current_" and "A" or "N m"
print(string.format("identified kt = %.4g N m/rad (belt %.3g N/m at the slider), %s RMS error %.3g %s, %d simulations",
                    kt, kt * iR * iR, ch:sub(1, -2), rms, unit, evals))
print(string.format("default (assumed) kt = %.4g N m/rad: RMS error %.3g " .. unit,
                    prs.sim.params().actuator.kt, cost(math.log(prs.sim.params().actuator.kt, 10))))
if truth then
  local err = math.abs(kt - truth) / truth
  print(string.format("true kt = %g: recovered within %.1f %%", truth, 100 * err))
  if err > 0.05 then error("identify_kt: did not recover the synthetic kt") end
end
