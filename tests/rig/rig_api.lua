-- rig_api.lua — prs.rig from Lua on the virtual bus: the lab session of the
-- README as a test (open, enable, move, run, compare), the refusals, a
-- safety stop that keeps the log, and the option checks. Each check
-- compares against an independent figure (the IK, the period, the fault
-- injected), never against the rig's own output alone.
local failures = 0
local function check(cond, msg)
  if not cond then failures = failures + 1; io.stderr:write("FAIL: ", msg, "\n", debug.traceback(), "\n") end
end
local function fails(pattern, f, ...)
  local ok, err = pcall(f, ...)
  check(not ok and tostring(err):find(pattern, 1, true), ("expected error '%s', got %s"):format(pattern, tostring(err)))
end

local m = prs.model()
local home = m:home()

fails("unknown option 'perod'", prs.rig.open, {perod = 5 * ms})
fails("mode must be", prs.rig.open, {mode = "pp"})
fails("bus load", prs.rig.open, {period = 1 * ms})
fails("unknown transport", prs.rig.open, {bus = "can0"})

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
log, err = rig:run(p, {record = {"motor_cmd_1", "motor_1", "torque_1", "pz"}})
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
rig:enable()
check(rig:fault() == nil, "enable clears the fault")
rig:close()
fails("closed", rig.status, rig)

if failures > 0 then error(failures .. " rig API checks failed") end
print("rig_api.lua: all checks passed")
