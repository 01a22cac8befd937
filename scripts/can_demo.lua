-- scripts/can_demo.lua — the CANopen path end to end, on the virtual bus:
-- scan, enable three simulated drives, stream cyclic-synchronous-velocity
-- setpoints at a 5 ms SYNC for 10 simulated seconds with the position loop
-- (k_V) on the host, as the paper's NI PXIe did, and read positions and
-- torques back from the TPDOs. The profile is the paper's Fig. 8 motion
-- (pz sine, 2 mm, 0.5 Hz). Runs in lockstep, faster than real time.
--   prsh scripts/can_demo.lua [out.csv]
local out = arg and arg[1]
local m = prs.model()
local bus = prs.can.open("virtual")
local sim = prs.drivesim.attach(bus, {nodes = {1, 2, 3}, model = m, heartbeat_ms = 50})

local found = bus:scan()
assert(#found == 3, "expected 3 drives, found " .. #found)
for _, n in ipairs(found) do
  print(string.format("node %d  device type 0x%08X  %s", n.node, n.device_type, n.name))
end

local iR = 2 * math.pi * 14 / 0.07          -- motor rad per slider m
local cpr = 4096                            -- encoder counts per motor turn
local rated = 0.177                         -- N m, 0x6076 = 177 mN m
local kV = 65                               -- 1/s, Table 1
local period = 5 * ms
local counts = cpr / (2 * math.pi)          -- counts per motor rad

local lost = {}
for i = 1, 3 do
  bus:sdo_write(i, 0x1017, 0, 50, "u16")    -- heartbeat every 50 ms
  bus:heartbeat(i, 0.15, function(ev) lost[#lost + 1] = ev end)
  bus:pdo_map(i, "rpdo", 1, {{0x6040, 0, "u16"}, {0x60FF, 0, "i32"}})
  bus:pdo_map(i, "tpdo", 1, {{0x6041, 0, "u16"}, {0x6064, 0, "i32"}})
  bus:pdo_map(i, "tpdo", 2, {{0x606C, 0, "i32"}, {0x6077, 0, "i16"}})
  local d = bus:drive(i)
  d:mode("csv")
  d:to("operation_enabled")
  assert(d:state() == "operation_enabled")
end
bus:nmt(0, "start")

-- the drives count from s = 0 (not homed): motor angle = iR * s
local home = m:ik{}
local pz0 = m:fk(home).pz

local N = math.floor(10 / period + 0.5)
local log = {t = {}, pos = {{}, {}, {}}, cmd = {{}, {}, {}}, tq = {{}, {}, {}}}
local wall0 = os.clock()
local t0 = bus:time()
local max_err = {0, 0, 0}
for k = 0, N - 1 do
  bus:sync()
  local t = bus:time() - t0
  local s_cmd = m:ik{pz = pz0 + 2 * mm * math.sin(2 * math.pi * 0.5 * t)}
  log.t[#log.t + 1] = t
  for i = 1, 3 do
    local a, na = bus:pdo_read(i, 1)
    local b = bus:pdo_read(i, 2)
    assert(na == k + 1, "node " .. i .. ": TPDO1 missing at cycle " .. k)
    local status, pos = a[1], a[2]
    assert(prs.can.state(status) == "operation_enabled", "node " .. i .. " left operation enabled: " .. prs.can.state(status))
    local pos_cmd = s_cmd[i] * iR * counts
    local v = kV * (pos_cmd - pos)          -- host position loop, counts/s
    bus:pdo_write(i, 1, {0x0F, math.floor(v + 0.5)})
    log.pos[i][#log.pos[i] + 1] = pos / counts / iR       -- slider m (from the encoder)
    log.cmd[i][#log.cmd[i] + 1] = s_cmd[i]
    log.tq[i][#log.tq[i] + 1] = b[2] * 1e-3 * rated         -- motor torque N m
    if t > 1 then max_err[i] = math.max(max_err[i], math.abs(pos / counts / iR - s_cmd[i])) end
  end
  bus:sleep(period)
end
local wall = os.clock() - wall0
local simt = bus:time() - t0

local tmax = {0, 0, 0}
for i = 1, 3 do
  for _, x in ipairs(log.tq[i]) do tmax[i] = math.max(tmax[i], math.abs(x)) end
end
print(string.format("%d cycles of %.0f ms: %.2f s simulated in %.2f s CPU (%.0fx real time)", N, period / ms, simt, wall, simt / wall))
for i = 1, 3 do
  print(string.format("axis %d: tracking error after 1 s max %.1f um (v/kV = %.1f um), |torque| max %.2f mN m, slider %.4f mm (encoder says %.4f mm)",
    i, max_err[i] / um, 2 * math.pi * 0.5 * 2 * mm / kV / um, tmax[i] * 1e3, sim:axis(i).s / mm, log.pos[i][#log.pos[i]] / mm))
end
local st = bus:stats()
print(string.format("bus: %d frames sent, %d received, %d dropped, heartbeats lost: %d", st.tx, st.rx, st.tx_dropped + st.rx_dropped, #lost))

-- what "done" means, checked
assert(math.abs(simt - 10) < 0.01, "simulated time " .. simt)
assert(wall < simt, "slower than real time")
assert(#lost == 0, "a heartbeat was lost")
for i = 1, 3 do
  -- a P position loop lags a ramp by v / k_V: the sine's peak slider speed (ds/dpz = tan 45 deg = 1) over k_V
  local lag = 2 * math.pi * 0.5 * 2 * mm / kV
  assert(math.abs(max_err[i] - lag) < 0.15 * lag, string.format("axis %d tracking error %.1f um, theory v/kV = %.1f um", i, max_err[i] / um, lag / um))
  assert(tmax[i] > 1e-4 and tmax[i] < rated, "axis " .. i .. " torque " .. tmax[i])
  -- the encoder (motor side) agrees with the simulated motor angle within an increment; the
  -- slider differs from it by the belt's stretch under load
  local enc = bus:sdo_read(i, 0x6064, 0, "i32")
  assert(math.abs(enc / counts - sim:axis(i).motor) < 1.5 / counts, "axis " .. i .. " encoder vs truth")
end

if out then
  local f = assert(io.open(out, "w"))
  f:write("t,s_cmd_1,s_1,torque_1,s_cmd_2,s_2,torque_2,s_cmd_3,s_3,torque_3\n")
  for k = 1, #log.t do
    f:write(string.format("%.4f", log.t[k]))
    for i = 1, 3 do f:write(string.format(",%.9g,%.9g,%.6g", log.cmd[i][k], log.pos[i][k], log.tq[i][k])) end
    f:write("\n")
  end
  f:close()
  print("wrote " .. out)
end
