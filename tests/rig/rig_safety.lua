-- rig_safety.lua — issue 11's rig items on the virtual bus: the drives'
-- protection read back, stops that are confirmed and name exactly the axes
-- that failed, recovery after an unanswered quick stop, stale feedback
-- held, one evaluation of a profile, bounded runs, and what prints at the
-- prompt. Each check compares with an independent figure (the fault
-- injected, the period, the number of samples) and fails on the code
-- before the issue.
local kit = dofile(arg[0]:match("^(.-tests)/[^/]+/[^/]+$") .. "/testkit.lua")("rig_safety.lua")
local check = kit.check

local m = prs.model()
local home = m:home()
local T = 5 * ms
local sine = prs.profile.sine{amp = {2 * mm, 0, 0}, offset = {home.pz, 0, 0}, freq = {0.5, 0, 0}, duration = 2}

-- 1. protection: enable configures the drives' own watchdogs and reads them back
local rig = prs.rig.open{model = m}
local ok, res = pcall(rig.enable, rig)
check(ok, "enable: " .. tostring(res))
check(res == nil, "a fully protected enable returns nothing (no summary echoed at the prompt): " .. tostring(res))
local cd = rig:check_drives()
check(cd.ok and cd.source == "read back at enable", "check_drives while enabled: " .. tostring(cd))
for i = 1, 3 do
  check(cd[i].heartbeat_consumer == "node 127, 100 ms", "axis " .. i .. " consumer: " .. tostring(cd[i].heartbeat_consumer))
  check(cd[i].comm_error == "0 (pre-operational)", "axis " .. i .. " 0x1029: " .. tostring(cd[i].comm_error))
  check(cd[i].abort_option == "3 (quick stop)", "axis " .. i .. " 0x6007: " .. tostring(cd[i].abort_option))
  check(cd[i].rpdo_deadline_ms == "100", "axis " .. i .. " 0x1400:05: " .. tostring(cd[i].rpdo_deadline_ms))
end
check(tostring(cd):find("axis 2 (node 2): 0x1016 node 127, 100 ms", 1, true), "check_drives prints: " .. tostring(cd))

-- 7. statuswords in hex, stats without NaN before a run
check(tostring(rig:status()):find("statusword 0x%x%x%x%x"), "status prints hex: " .. tostring(rig:status()))
local st = rig:stats()
for _, k in ipairs{"jitter", "compute"} do
  check(st[k].n == 0 and st[k].p50 == nil and st[k].max == nil, k .. " before a run: n = 0, no NaN")
end
for k, v in pairs(st) do check(type(v) ~= "number" or v == v, "stats." .. k .. " is NaN") end
check(select("#", rig:disable()) == 0, "disable returns nothing")
rig:enable()

-- 7. bounded work: refused at once with the limit and how to raise it
local t0 = os.clock()
local ok2, err2 = pcall(rig.move_to, rig, {pz = home.pz}, {time = 1e15})
check(not ok2 and tostring(err2):find("max_duration = 600", 1, true) and tostring(err2):find("raises it", 1, true),
      "move_to 1e15 s: " .. tostring(err2))
local long = prs.profile.dwell{at = {home.pz, 0, 0}, duration = 3600}
ok2, err2 = pcall(rig.run, rig, long)
check(not ok2 and tostring(err2):find("max_duration", 1, true), "a 3600 s run: " .. tostring(err2))
check(os.clock() - t0 < 2, "refused without the work: " .. (os.clock() - t0) .. " s")

-- 5. one evaluation of a profile: a stateful function is called once per
-- streamed sample, and what streams is what was checked (a second
-- evaluation at the same t would leave the stroke)
local calls, seen = 0, {}
local fn = prs.profile.fn(function(t)
  calls = calls + 1
  local key = ("%.9f"):format(t)
  local again = seen[key]
  seen[key] = true
  if again then return home.pz + 30 * mm, 0, 0 end -- out of reach: only a second look sees it
  return home.pz + 0.5 * mm * math.sin(2 * math.pi * t), 0, 0
end, {duration = 1})
local log, err, kind = rig:run(fn)
check(err == nil, "stateful profile: " .. tostring(err))
check(log and #log == 201 and calls == 201, ("one call per sample: %d calls, %d samples"):format(calls, log and #log or -1))

-- 4. stale feedback is never integrated: while node 1's TPDOs are missing
-- the velocity command is held (the sine goes on moving the setpoint)
rig:close()
rig = prs.rig.open{model = m, max_missed = 6}
rig:enable()
rig:inject(1, "silent", {at = 0.5})
rig:inject(1, "clear", {at = 0.5 + 3.5 * T})
log, err = rig:run(sine)
check(err == nil, "a short TPDO gap within max_missed: " .. tostring(err))
local tc, tg, mc, rx = log:col("t"), log:col("target_1"), log:col("motor_cmd_1"), log:col("t_rx")
local held, missed = 0, 0
for i = 2, #log do
  if rx[i] ~= rx[i] then -- no TPDO from axis 1 this cycle
    missed = missed + 1
    if tg[i] == tg[i - 1] and mc[i] ~= mc[i - 1] then held = held + 1 end
    check(tc[i] >= 0.5 - 1e-9 and tc[i] < 0.5 + 5 * T, "the TPDO gap is where the fault was injected: t = " .. tc[i])
  end
end
check(missed >= 3 and held == missed, ("velocity command held during the %d missed cycles: %d held"):format(missed, held))
check(rig:stats().missed_tpdo >= 2, "missed TPDOs counted: " .. rig:stats().missed_tpdo)

-- 4. the blame: only node 2 silent -> the message names node 2 only, in
-- full, with a kind; the quick stop is confirmed on axes 1 and 3
rig:inject(2, "silent", {at = 0.5})
log, err, kind = rig:run(sine)
check(kind == "missed_tpdo", "kind: " .. tostring(kind))
check(err and err:find("no TPDOs from node 2 (axis 2)", 1, true) and not err:find("node 1", 1, true)
      and not err:find("node 3", 1, true), "blames node 2 only: " .. tostring(err))
check(err and err:find("quick stop confirmed on axis 1, 3", 1, true) and err:find("NOT confirmed on axis 2 (node 2)", 1, true),
      "confirmation per axis: " .. tostring(err))
check(err and #err > 256 and err:find("up to the stop$"), "never truncated (" .. (err and #err or 0) .. " bytes): " .. tostring(err))
local oks, es = pcall(rig.status, rig) -- node 2 still silent: named, and only it
check(not oks and tostring(es):find("axis 2 (node 2)", 1, true), "status names the silent node: " .. tostring(es))
rig:inject(2, "clear")
local s2 = rig:status() -- retries the quick stop: node 2 answers again
check(s2.unconfirmed == nil, "confirmed once node 2 answers")
check(pcall(rig.enable, rig), "enable after the drive answers again")
rig:close()

-- 4. a quick stop whose SDO goes unanswered leaves nothing pending:
-- status, disable, enable work as soon as the drive answers
rig = prs.rig.open{model = m, sdo_timeout = 0.05}
rig:enable()
rig:inject(2, "no_sdo", {at = 0.3})
rig:inject(1, "emcy", {at = 0.3, code = 0x2310})
log, err, kind = rig:run(sine)
check(kind == "emcy" and err:find("EMCY from node 1", 1, true), "stopped by the EMCY: " .. tostring(kind) .. " " .. tostring(err))
check(err and err:find("quick stop confirmed on all axes", 1, true), "the TPDOs confirm node 2's stop: " .. tostring(err))
rig:inject(2, "clear")
local okst, st3 = pcall(rig.status, rig)
check(okst, "status after the unanswered SDO: " .. tostring(st3))
check(pcall(rig.disable, rig), "disable after the unanswered SDO")
local oke, ee = pcall(rig.enable, rig)
check(oke, "enable after the unanswered SDO: " .. tostring(ee))
rig:close()

-- 3. enable refused outside the stroke; rig:recover brings it back slowly
local iR = 2 * math.pi * 14 / 0.07
rig = prs.rig.open{model = m, offset = {iR * 5.5 * mm, 0, 0}}
local oko, eo = pcall(rig.enable, rig)
check(not oko and tostring(eo):find("outside its stroke", 1, true) and tostring(eo):find("rig:recover", 1, true),
      "enable outside the stroke: " .. tostring(eo))
log, err = rig:recover()
check(err == nil and log and #log > 10, "recover: " .. tostring(err))
local s1 = rig:status()[1].s
check(s1 < 5 * mm and s1 > 4.5 * mm, ("axis 1 back inside the stroke: %.4f mm"):format(s1 / mm))
local smax = -math.huge
for _, v in ipairs(log:col("s_cmd_1")) do smax = math.max(smax, v) end
check(smax <= 5.8 * mm + 1e-6, "recover moves only toward the stroke")
check(pcall(rig.enable, rig), "enable after recover")
rig:close()

-- 8. the virtual instrument: the plant's true pose, not the encoders
-- through the model; seeded noise of the given sigma
local plant = prs.model{L = 0.1092 * 1.002} -- bars 0.2 % longer than the model believes
rig = prs.rig.open{model = m, plant = plant}
local truth = rig:measure()
local believed = rig:pose()
local ptrue = plant:home() -- the simulated machine powers on at its own home (encoders zeroed there)
check(math.abs(truth.pz - ptrue.pz) < 1e-6, ("measure sees the plant: %.6f vs %.6f mm"):format(truth.pz / mm, ptrue.pz / mm))
check(math.abs(believed.pz - truth.pz) > 50 * um, ("the model's pose differs from the plant's: %.6f vs %.6f mm"):format(believed.pz / mm, truth.pz / mm))
local a = rig:measure{sigma = {pz = 2 * um}, seed = 7}
local b = rig:measure{sigma = {pz = 2 * um}, seed = 7}
check(a.pz == b.pz and a.pz ~= truth.pz and a.psi == truth.psi, "seeded noise on pz only")
local n, s1, s2 = 400, 0, 0
for _ = 1, n do
  local d = rig:measure{sigma = {pz = 2 * um}}.pz - truth.pz
  s1, s2 = s1 + d, s2 + d * d
end
local sd = math.sqrt(s2 / n - (s1 / n) ^ 2)
check(sd > 1.7 * um and sd < 2.3 * um, ("noise sigma %.3f um, asked 2"):format(sd / um))
local okm, em = pcall(rig.measure, rig, {sigma = {pzz = 1}})
check(not okm and tostring(em):find("pzz", 1, true), "sigma keys checked: " .. tostring(em))
rig:close()

kit.done()
