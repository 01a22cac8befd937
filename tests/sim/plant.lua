-- plant.lua — prs.plant (issue 13): the simulated machine separate from the
-- model, each effect against an independent truth, the same plant code in
-- prs.sim and the drive simulator, and the plant file. Run by ctest
-- through prsh.
local kit = dofile(arg[0]:match("^(.-tests)/[^/]+/[^/]+$") .. "/testkit.lua")("plant.lua")
local check, err_of = kit.check, kit.err_of
local function same_log(a, b)
  if a:rows() ~= b:rows() then return false, "rows" end
  for _, n in ipairs(a:names()) do
    local ca, cb = a:col(n), b:col(n)
    for r = 1, a:rows() do
      local x, y = ca:at(r, 1), cb:at(r, 1)
      if x ~= y and not (x ~= x and y ~= y) then return false, n .. " row " .. r end
    end
  end
  return true
end

local m = prs.model()
local home = m:home()
local p8 = prs.profile.sine{amp = {2 * mm, 0, 0}, offset = {home.pz, 0, 0}, freq = {0.5, 0, 0}, duration = 1}

-- 1. the default plant is the model: the same log bit for bit
local l0 = prs.sim(m, p8)
check(same_log(l0, prs.sim(m, p8, {plant = m})), "plant = m gives the default log bit for bit")
check(same_log(l0, prs.sim(m, p8, {plant = prs.plant{model = m}})), "plant = prs.plant{model = m} too")
for _, d in ipairs{"decoupled"} do
  check(same_log(prs.sim(m, p8, {coupling = d}), prs.sim(m, p8, {coupling = d, plant = prs.plant{model = m}})), d .. " too")
end
check(not same_log(l0, prs.sim(m, p8, {plant = prs.plant{model = m, backlash = 0.01}})), "an effect changes the log")

-- 2. friction at a known velocity: a constant-velocity drive needs, on top
-- of the frictionless torque, exactly the law's value at that velocity
local sr = m:ik(home)
local v = 2 * mm -- m/s
local ramp = prs.profile.table{space = "joint", t = {0, 0.3, 1.3}, q = {{sr[1], sr[2], sr[3]}, {sr[1], sr[2], sr[3]}, {sr[1] + v, sr[2], sr[3]}}}
local function law(Fc, Fs, vs, Fv, eps, x)
  return (Fc + (Fs - Fc) * math.exp(-(x / vs) ^ 2)) * math.tanh(x / eps) + Fv * x
end
local base = prs.sim(m, ramp, {log_dt = 5 * ms})
local mf = {coulomb = 0.004, stribeck = 0.006, vs = 0.5, viscous = 2e-4, eps = 0.05}
local sf = {coulomb = 2, stribeck = 2.5, vs = 1e-3, viscous = 100, eps = 0.005}
-- at the same slider position the manipulator needs the same force (the
-- friction run lags by its belt's extra stretch), so the difference of the
-- torques there is the friction alone (motor side, or slider side / iR)
local function at_s(lg, s)
  for r = 2, lg:rows() do
    local a, c = lg:at(r - 1, "s_1"), lg:at(r, "s_1")
    if a <= s and c > s then
      local u = (s - a) / (c - a)
      return lg:at(r - 1, "torque_1") * (1 - u) + lg:at(r, "torque_1") * u
    end
  end
end
for _, case in ipairs{{"motor", mf}, {"slider", sf}} do
  local where, f = case[1], case[2]
  local lg = prs.sim(m, ramp, {log_dt = 5 * ms, plant = prs.plant{model = m, friction = {[where] = f}}})
  local r = math.floor(1.0 / (5 * ms)) + 1 -- t = 1 s, 0.7 s into the ramp: steady
  local dtau = lg:at(r, "torque_1") - at_s(base, lg:at(r, "s_1"))
  local iR = tonumber(lg.meta["actuator1.iR"])
  local truth
  if where == "motor" then
    truth = law(f.coulomb, f.stribeck, f.vs, f.viscous, f.eps, lg:at(r, "motor_vel_1"))
  else
    local sd = (lg:at(r + 1, "s_1") - lg:at(r - 1, "s_1")) / (10 * ms)
    truth = law(f.coulomb, f.stribeck, f.vs, f.viscous, f.eps, sd) / iR
  end
  check(math.abs(dtau - truth) < 0.02 * truth, ("%s friction at constant velocity: extra torque %.6g N m, law %.6g N m"):format(where, dtau, truth))
end

-- 3. backlash seen in a slow crossing: without gravity the flexures' force
-- on slider 1 changes sign near its rest, so the belt goes from one flank
-- of the dead band to the other. On each flank the transmission follows
-- the motor (load = a + k motor); in between the motor travels with the
-- transmission still. The horizontal distance between the two flank lines
-- at one load level is that travel: the band (only axis 1 has backlash,
-- else the other sliders' own bands move axis 1's zero-force point)
local m0 = prs.model{g = 0}
local s0 = m0:ik(m0:home())
local b = 0.02
local cross = prs.profile.table{space = "joint", t = {0, 0.2, 2.2}, q = {{s0[1] - 0.2 * mm, s0[2], s0[3]}, {s0[1] - 0.2 * mm, s0[2], s0[3]}, {s0[1] + 0.2 * mm, s0[2], s0[3]}}}
local lb = prs.sim(m0, cross, {plant = prs.plant{model = m0, axes = {{backlash = b}, {}, {}}, friction = {slider = {viscous = 20}}}})
local function flank(lo, hi)
  local n, sx, sy, sxx, sxy = 0, 0, 0, 0, 0
  for r = 1, lb:rows() do
    local F = lb:at(r, "force_1")
    if lb:at(r, "t") > 0.25 and F > lo and F < hi then
      local x, y = lb:at(r, "motor_1"), lb:at(r, "load_1")
      n, sx, sy, sxx, sxy = n + 1, sx + x, sy + y, sxx + x * x, sxy + x * y
    end
  end
  local k = (n * sxy - sx * sy) / (n * sxx - sx * sx)
  return (sy - k * sx) / n, k, sy / n
end
local a1, k1, y1 = flank(-2, -0.5)
local a2, k2, y2 = flank(0.5, 2)
local level = (y1 + y2) / 2
local band = (level - a2) / k2 - (level - a1) / k1
check(math.abs(band - b) < 0.01 * b, ("backlash: the motor travels %.6g rad with the transmission still (band %.6g rad)"):format(band, b))
local lb0 = prs.sim(m0, cross, {plant = prs.plant{model = m0, friction = {slider = {viscous = 20}}}})
lb = lb0
a1, k1, y1 = flank(-2, -0.5)
a2, k2, y2 = flank(0.5, 2)
level = (y1 + y2) / 2
check(math.abs((level - a2) / k2 - (level - a1) / k1) < 0.01 * b, "and none without backlash")

-- 4. prs.sim and the drive simulator step the same plant: with no torque
-- commanded (drives not enabled, prs.sim control = false) the machine sags
-- under its weight through every effect, identically
local pe = prs.plant{model = m, friction = {motor = {coulomb = 0.002, viscous = 1e-4}, slider = {coulomb = 0.5, viscous = 20}},
                     backlash = 0.01, kt_k2 = 2, kt_neg = 0.7, current_bw = 300, stroke = 5 * mm}
local dwell = prs.profile.table{t = {0, 0.6}, q = {{home.pz, 0, 0}, {home.pz, 0, 0}}}
local ls = prs.sim(m, dwell, {h = 0.25 * ms, control = false, plant = pe, check = false})
local function max_diff(plant)
  local bus = prs.can.open("virtual")
  local sim = prs.drivesim.attach(bus, {nodes = {1, 2, 3}, model = m, plant = plant, h = 0.25 * ms})
  local t0, worst = sim:time(), 0
  for _ = 1, 50 do
    bus:sleep(0.01)
    local r = math.floor((sim:time() - t0) / (0.25 * ms) + 0.5) + 1
    for i = 1, 3 do worst = math.max(worst, math.abs(sim:axis(i).s - ls:at(r, "s_" .. i))) end
  end
  sim:detach()
  bus:close()
  return worst
end
local sag = math.abs(ls:at(ls:rows(), "s_1") - ls:at(1, "s_1"))
local same = max_diff(pe)
check(sag > 1e-6 and same < 1e-9 * (1 + sag), ("sim and drive simulator agree: |ds| <= %.3g m over a sag of %.3g m"):format(same, sag))
check(max_diff(m) > 1e-3 * sag, "and a plant without the effects does not (the comparison can fail)")

-- the rig's virtual bus takes the same plant: its instrument sees the plant's geometry
local pb2 = prs.plant{model = prs.model{L = 0.1092 * 1.002}, friction = {motor = {coulomb = 0.002}}, current_bw = 500}
local rig = prs.rig.open{model = m, plant = pb2}
rig:enable()
local truth = rig:measure()
rig:disable()
rig:close()
check(math.abs(truth.pz - prs.model{L = 0.1092 * 1.002}:home().pz) < 5e-6, ("the rig runs the plant's geometry: pz %.6f mm"):format(truth.pz / mm))

-- 5. the plant file: save, load, the same plant
local tmp = os.tmpname()
local pa = prs.plant{model = prs.model{L = 0.1092 * 1.001}, axes = {{backlash = 0.01}, {tau_max = 0.2, kt = 0.11}, {current_bw = 400}},
                     friction = {motor = {coulomb = 0.003}}, encoder_counts = 4096, torque_noise = 1e-3, seed = 42}
pa:save(tmp)
local pb = prs.plant.load(tmp)
local function deep_eq(a, b, path)
  if type(a) ~= type(b) then return false, path end
  if type(a) ~= "table" then return a == b, path end
  for k, x in pairs(a) do
    local ok, where = deep_eq(x, b[k], path .. "." .. tostring(k))
    if not ok then return false, where end
  end
  for k in pairs(b) do if a[k] == nil then return false, path .. "." .. tostring(k) end end
  return true
end
local ok, where = deep_eq(pa:params(), pb:params(), "params")
check(ok, "save/load round trip: the same parameters (" .. tostring(where) .. ")")
check(same_log(prs.sim(m, p8, {plant = pa}), prs.sim(m, p8, {plant = pb})), "and the same simulation")
check(tostring(pb):find("backlash", 1, true) and tostring(pb):find("encoder_counts", 1, true), "tostring lists the effects: " .. tostring(pb))
-- an as-built geometry round-trips through [kinematic]
local g = prs.model().geometry
local built = prs.plant{model = prs.model{calibration = nil, geometry = {s_rest = {g.s_rest[1] + 1e-4, g.s_rest[2], g.s_rest[3]}, L = {0.1093, 0.1092, 0.1091}}}}
built:save(tmp)
local bl, gp = prs.plant.load(tmp):params().geometry, built:params().geometry
local worst = 0
for k, x in pairs(gp) do if type(x) == "number" then worst = math.max(worst, math.abs(x - bl[k])) end end
check(worst < 1e-12, ("as-built geometry round trip within %.3g"):format(worst))
local f = io.open(tmp, "w")
f:write("[dynamic]\naxis2.backlsh = 0.1\n")
f:close()
local e = err_of(prs.plant.load, tmp)
check(e and e:find(":2:", 1, true) and e:find("axis2.backlsh", 1, true), "a misspelt key names file:line: " .. tostring(e))
os.remove(tmp)

-- 6. options: errors name the key
e = err_of(prs.plant, {backlash = -1})
check(e and e:find("backlash", 1, true) and e:find("outside", 1, true), "range: " .. tostring(e))
e = err_of(prs.plant, {backlsh = 0.1})
check(e and e:find("backlsh", 1, true) and e:find("known", 1, true), "typo: " .. tostring(e))
e = err_of(prs.plant, {friction = {motor = {colomb = 1}}})
check(e and e:find("colomb", 1, true), "friction typo: " .. tostring(e))
e = err_of(prs.sim, m, p8, {plant = 3})
check(e and e:find("plant must be a prs.model or a prs.plant", 1, true), "plant = 3: " .. tostring(e))
e = err_of(prs.plant, {friction = {motor = {coulomb = 5, eps = 1e-4}}})
check(e == nil, "a steep law is a description, refused only for a step: " .. tostring(e))
e = err_of(prs.sim, m, p8, {plant = prs.plant{friction = {motor = {coulomb = 5, eps = 1e-4}}}})
check(e and e:find("motor_eps", 1, true), "refused at the run, naming what to change: " .. tostring(e))

kit.done()
