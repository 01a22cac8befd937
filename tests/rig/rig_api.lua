-- rig_api.lua — prs.rig from Lua on the virtual bus: the lab session of the
-- README as a test (open, enable, move, run, compare), the refusals, a
-- safety stop that keeps the log, and the option checks. Each check
-- compares against an independent figure (the IK, the period, the fault
-- injected), never against the rig's own output alone.
local kit = dofile(arg[0]:match("^(.-tests)/[^/]+/[^/]+$") .. "/testkit.lua")("rig_api.lua")
local check, fails = kit.check, kit.fails

local m = prs.model()
local home = m:home()

fails("unknown option 'perod'", prs.rig.open, {perod = 5 * ms})
fails("mode must be", prs.rig.open, {mode = "pp"})
fails("bus load", prs.rig.open, {period = 1 * ms})
fails("unknown transport", prs.rig.open, {bus = "can0"})
-- one option reader: typos in nested tables list the known keys, ranges are checked
fails("unknown sim parameter 'colomb'", prs.rig.open, {sim = {colomb = 0.01}})
fails("hb_ms", prs.rig.open, {hb_ms = 1e6})

local rig = prs.rig.open{model = m, period = 5 * ms}
check(tostring(rig):find("virtual", 1, true), "virtual by default: " .. tostring(rig))
rig:enable()
local st = rig:status()
for i = 1, 3 do check(st[i].state == "operation_enabled", "axis " .. i .. " enabled: " .. tostring(st[i].state)) end

local lg, err = rig:move_to({pz = home.pz}, {time = 0.5})
check(err == nil, "move_to: " .. tostring(err))
check(#lg == 101, "0.5 s at 5 ms = 101 samples, got " .. #lg)

-- Fig. 8: pz sine 2 mm, 0.5 Hz
local p = prs.profile.sine{amp = {2 * mm, 0, 0}, offset = {home.pz, 0, 0}, freq = {0.5, 0, 0}, duration = 2}
local log
log, err = rig:run(p, {record = {"motor_cmd_1", "motor_1", "torque_1", "pz_enc"}})
check(err == nil, "run: " .. tostring(err))
check(#log == 401, "401 samples, got " .. #log)
local names = log:names()
check(#names == 5 and names[1] == "t", "record keeps t and the 4 columns: " .. table.concat(names, " "))
local mc = log:col("motor_cmd_1")
local lo, hi = math.huge, -math.huge
for i = 1, #mc do lo = math.min(lo, mc[i]); hi = math.max(hi, mc[i]) end
local sp, sm = m:ik{pz = home.pz + 2 * mm}, m:ik{pz = home.pz - 2 * mm}
local iR = 2 * math.pi * 14 / 0.07
check(math.abs((hi - lo) - iR * (sp[1] - sm[1])) < 1e-3, ("motor command swing %.4f vs IK %.4f"):format(hi - lo, iR * (sp[1] - sm[1])))
check(log.meta.mode == "csv" and log.meta.period and log.meta.stats, "metadata")

-- refused before anything moves
local before = rig:status()[1].motor
local big = prs.profile.sine{amp = {20 * mm, 0, 0}, offset = {home.pz, 0, 0}, freq = {0.5, 0, 0}, duration = 2}
fails("refused", rig.run, rig, big)
check(rig:status()[1].motor == before, "a refused profile does not move the machine")

-- a safety stop keeps the log and says why
rig:inject(3, "emcy", {at = 0.5, code = 0x4210})
log, err = rig:run(p)
check(err and err:find("EMCY from node 3", 1, true) and err:find("overtemperature", 1, true), "stop reason: " .. tostring(err))
check(log and #log >= 100 and #log < 401, "the log up to the stop: " .. (log and #log or 0))
check(rig:fault():find("0x4210", 1, true), "rig:fault(): " .. tostring(rig:fault()))
fails("not enabled", rig.run, rig, p)
-- the options of the calls are the name tables of src/rig (prs_rig.h):
-- typos list the keys, types and ranges are refused with the option's name
local e = fails("rig:move_to: unknown option 'tme' (known: time)", rig.move_to, rig, {pz = home.pz}, {tme = 1})
fails("rig:move_to: time must be a number (s), got string", rig.move_to, rig, {pz = home.pz}, {time = "1"})
fails("rig:move_to: options must be a table, got number", rig.move_to, rig, {pz = home.pz}, 2)
fails("rig:inject: unknown option 'cod' (known: at code)", rig.inject, rig, 2, "emcy", {cod = 1})
fails("rig:inject: code = 65536 is outside 0..65535", rig.inject, rig, 2, "emcy", {code = 0x10000})
fails("rig:inject: at = -1 is outside 0..", rig.inject, rig, 2, "emcy", {at = -1})
fails("rig:recover: unknown option 'sped' (known: speed margin torque)", rig.recover, rig, {sped = 1e-3})
fails("rig:recover: torque = 2 is outside 0..1", rig.recover, rig, {torque = 2})
fails("rig:measure: unknown sigma parameter 'z' (known: pz psi theta px py phi)", rig.measure, rig, {sigma = {z = 1e-6}})
fails("rig:measure: sigma.pz = -0.5 is outside 0..1 m", rig.measure, rig, {sigma = {pz = -0.5}})
fails("rig:run: unknown option 'recrd' (known: record)", rig.run, rig, p, {recrd = "x.csv"})
rig:enable()
check(rig:fault() == nil, "enable clears the fault")
rig:close()

-- home is the model's home: rig:home() with no argument (method 37, as
-- drive:home) on the simulated drives, then the rig's pose is m:home()
-- within an encoder count and a profile built at m:home() runs
rig = prs.rig.open{model = m}
fails("unknown option 'methd'", rig.home, rig, {methd = 37})
rig:home()
local count = 2 * math.pi / 4096 / iR -- m of slider per increment
local pose = rig:pose()
check(math.abs(pose.pz - home.pz) < 2 * count and math.abs(pose.psi) < 1e-4 and math.abs(pose.theta) < 1e-4,
      ("pose after rig:home(): pz %.6f mm, home %.6f mm"):format(pose.pz / mm, home.pz / mm))
for i = 1, 3 do
  local s = rig:status()[i].s
  check(math.abs(s - m:ik(home)[i]) <= count, ("axis %d at %.6f mm after homing"):format(i, s / mm))
end
rig:enable()
log, err = rig:run(prs.profile.sine{amp = {1 * mm, 0, 0}, offset = {home.pz, 0, 0}, freq = {0.5, 0, 0}, duration = 1})
check(err == nil and #log == 201, "a profile at m:home() runs after homing: " .. tostring(err))
-- two injections are two faults
rig:inject(2, "emcy", {at = 0.6, code = 0x2310})
rig:inject(3, "emcy", {at = 0.3, code = 0x4210})
log, err = rig:run(p)
check(err and err:find("EMCY from node 3", 1, true), "the earlier fault stops the run: " .. tostring(err))
check(log and log:col("t")[#log] < 0.4, "at its time: " .. (log and log:col("t")[#log] or -1))
rig:close()

-- the simulated drives are the machine: they count with their own encoder
-- resolution (sim.counts_per_rev), whatever the rig converts with
-- (counts_per_rev, the host's units, which a calibration changes per
-- axis). A rig converting axis i with k_i times the drives' counts per turn
-- reads the motor's travel 1/k_i of what it is, so between two poses its
-- slider truly travels k_i times what the rig reads (less the change of the
-- belt's stretch, corrected with the torque).
-- A conversion far from what the drives count is a mistake, not a scale:
-- refused before anything opens, naming the axis and the fix.
do
  local ok, e = pcall(prs.rig.open, {model = m, counts_per_rev = {4096, 8192, 4096}})
  check(not ok and tostring(e):find("axis 2", 1, true) and tostring(e):find("sim = {counts_per_rev = 8192}", 1, true),
        "a 2x conversion on the virtual bus refused: " .. tostring(e))
end
do
  local sim_cpr, k = 8192, {0.99, 1, 1.01}
  local r2 = prs.rig.open{model = m, sim = {counts_per_rev = sim_cpr}, counts_per_rev = {sim_cpr * k[1], sim_cpr * k[2], sim_cpr * k[3]}}
  r2:enable()
  local act = prs.sim.params().actuator
  local cbelt = 1 / (act.kt * act.iR)
  local function at(pose) -- the true sliders, and the rig's belt-corrected reading at the end of a hold
    r2:move_to(pose, {time = 0.5})
    local lg2 = r2:move_to(pose, {time = 0.5})
    local n, read = #lg2, {}
    for i = 1, 3 do
      local a, t, w = 0, 0, 0
      for q = n - 19, n do a, t, w = a + lg2:at(q, "s_enc_" .. i), t + lg2:at(q, "torque_" .. i), w + 1 end
      read[i] = {enc = a / w, tau = t / w}
    end
    return m:ik(r2:measure()), read, lg2
  end
  local t1, r1 = at{pz = home.pz - 2 * mm}
  local t2, rr, lg2 = at{pz = home.pz + 2 * mm}
  for i = 1, 3 do
    local want = k[i] * (rr[i].enc - r1[i].enc) - (rr[i].tau - r1[i].tau) * cbelt
    check(math.abs(t2[i] - t1[i] - want) < 2e-6, ("axis %d converted with %g of the drives' %d counts/turn: its slider "
      .. "travelled %.2f um, expected %.2f um"):format(i, k[i], sim_cpr, (t2[i] - t1[i]) * 1e6, want * 1e6))
  end
  -- the log says which is which: the rig's conversion per axis, the drives' own
  check(lg2.meta["drive.counts_per_rev"] == nil and tonumber(lg2.meta["drive1.counts_per_rev"]) == sim_cpr * k[1]
        and tonumber(lg2.meta["drive3.counts_per_rev"]) == sim_cpr * k[3], "the rig's conversion per axis in the log")
  check(tonumber(lg2.meta["drivesim.counts_per_rev"]) == sim_cpr, "the simulated drives' resolution in the log")
  r2:close()
  check(tonumber(log.meta["drive.counts_per_rev"]) == 4096 and tonumber(log.meta["drivesim.counts_per_rev"]) == 4096
        and log.meta["drive1.counts_per_rev"] == nil, "one conversion for the three axes: one key")
end

-- a CAN error keeps its code and is told once
rig = prs.rig.open{sdo_timeout = 0.05}
rig:inject(1, "no_sdo")
local ok, msg = pcall(rig.enable, rig)
check(not ok and msg:find("rig:enable: axis 1 (node 1) does not answer: SDO read 0x1008:00", 1, true)
      and not msg:find("node 1: ", 1, true) and select(2, msg:gsub("rig", "")) == 1, "one prefix: " .. tostring(msg))
rig:close()
fails("closed", rig.status, rig)

kit.done()
