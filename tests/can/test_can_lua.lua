-- test_can_lua.lua — the Lua face of prs.can / prs.drivesim: every error
-- names the node, the object and the cause; candump record and read back;
-- callbacks for heartbeat loss and EMCY. Run by ctest through prsh.
local kit = dofile(arg[0]:match("^(.-tests)/[^/]+/[^/]+$") .. "/testkit.lua")("test_can_lua.lua")
local check, err_of, has = kit.check, kit.err_of, kit.has

local bus = prs.can.open("virtual")
local log = os.tmpname()
bus:record(log)
local sim = prs.drivesim.attach(bus, {nodes = {1, 2, 3}})
local found = bus:scan()
check(#found == 3 and found[2].node == 2 and found[2].device_type == 0x00020192 and found[2].name == "prsh drivesim axis 2", "scan")

-- SDO errors: node, object, cause
local e = err_of(bus.sdo_read, bus, 9, 0x1000, 0)
check(has(e, "node 9", "0x1000:00", "no answer"), "timeout message: " .. tostring(e))
e = err_of(bus.sdo_read, bus, 1, 0x2345, 0)
check(has(e, "node 1", "0x2345:00", "0x06020000", "does not exist"), "abort message: " .. tostring(e))
e = err_of(bus.sdo_write, bus, 1, 0x6041, 0, 0, "u16")
check(has(e, "node 1", "0x6041:00", "read-only"), "read-only: " .. tostring(e))
e = err_of(bus.sdo_write, bus, 1, 0x6060, 0, 300, "i8")
check(has(e, "300", "i8"), "range: " .. tostring(e))
e = err_of(bus.sdo_write, bus, 1, 0x6060, 0, 9)
check(has(e, "type is required"), "type required: " .. tostring(e))
e = err_of(bus.sdo_read, bus, 200, 0x1000, 0)
check(has(e, "node 200"), "bad node: " .. tostring(e))
e = err_of(bus.nmt, bus, 1, "go")
check(has(e, "unknown command 'go'"), "nmt: " .. tostring(e))
e = err_of(prs.can.open, "socketcan:prsnocan0")
check(has(e, "socketcan:prsnocan0"), "socketcan: " .. tostring(e))
e = err_of(prs.can.open, "bogus")
check(has(e, "bogus", "virtual"), "spec: " .. tostring(e))
e = err_of(prs.drivesim.attach, bus, {nodes = {1}, colour = "red"})
check(has(e, "unknown option 'colour'"), "attach option: " .. tostring(e))
e = err_of(prs.drivesim.attach, bus, {nodes = {1, 1}})
check(has(e, "given twice"), "duplicate node: " .. tostring(e))
e = err_of(prs.drivesim.attach, bus, {nodes = {0/0, 2, 3}})
check(has(e, "nodes[1] must be a node id"), "NaN node: " .. tostring(e))
e = err_of(prs.drivesim.attach, bus, {coulomb = -1})
check(has(e, "coulomb", "outside"), "range from the table: " .. tostring(e))

-- typed reads
check(bus:sdo_read(1, 0x1008, 0, "str") == "prsh drivesim axis 1", "string read")
check(bus:sdo_read(1, 0x6041, 0) & 0x4F == 0x40, "statusword")
bus:sdo_write(1, 0x607C, 0, -5, "i32")
check(bus:sdo_read(1, 0x607C, 0, "i32") == -5, "signed round trip")

-- the drive object
local d = bus:drive(1)
d:mode("csv")
check(select(2, d:mode()) == 9, "mode csv")
d:mode("csv") -- the current mode succeeds
d:to("operation_enabled")
check(d:state() == "operation_enabled", "enabled")
e = err_of(d.to, d, "fault")
check(has(e, "node 1", "cannot be commanded"), "to fault: " .. tostring(e))
e = err_of(d.mode, d, "xyz")
check(has(e, "unknown mode 'xyz'"), "mode name: " .. tostring(e))
e = err_of(d.home, d, {methd = 37})
check(has(e, "unknown option 'methd'"), "home option: " .. tostring(e))
d:home{method = 37}
check(bus:sdo_read(1, 0x6064, 0, "i32") == 0, "homed at 0")
-- homing options: rig:home's names, ranges and defaults; a value outside its
-- object's type is an error before anything is written (it used to wrap:
-- speed_switch = 1e12 wrote INT32_MIN, acceleration = -1 0xFFFFFFFF,
-- current_threshold = 65536 became 0)
local sw0 = bus:sdo_read(1, 0x6099, 1, "i32")
e = err_of(d.home, d, {speed_switch = 1e12})
check(has(e, "drive:home", "speed_switch") and bus:sdo_read(1, 0x6099, 1, "i32") == sw0, "home speed range: " .. tostring(e))
e = err_of(d.home, d, {acceleration = -1})
check(has(e, "drive:home", "acceleration"), "home acceleration range: " .. tostring(e))
e = err_of(d.home, d, {current_threshold = 65536})
check(has(e, "drive:home", "current_threshold"), "home current range: " .. tostring(e))
e = err_of(d.home, d, {methd = 37})
check(has(e, "known: method speed_switch"), "home lists the known keys: " .. tostring(e))
d:home() -- the defaults (method 37) home the simulated drive, as rig:home() does
check(bus:sdo_read(1, 0x6099, 1, "i32") == 2000 and bus:sdo_read(1, 0x6099, 2, "i32") == 500, "home defaults written")
-- every other option table lists its known keys on a typo
e = err_of(bus.drive, bus, 1, {count_per_rev = 4096})
check(has(e, "bus:drive", "unknown option 'count_per_rev'", "counts_per_rev"), "drive option: " .. tostring(e))
e = err_of(bus.drive, bus, 1, {sign = 0})
check(has(e, "sign"), "drive sign: " .. tostring(e))
e = err_of(bus.drive, bus, 1, {timeout = 0})
check(has(e, "bus:drive", "timeout"), "drive timeout range: " .. tostring(e))
e = err_of(bus.scan, bus, {timout = 0.1})
check(has(e, "bus:scan", "unknown option 'timout'", "timeout", "nodes"), "scan option: " .. tostring(e))
e = err_of(bus.pdo_map, bus, 1, "tpdo", 1, {}, {tran = 1})
check(has(e, "bus:pdo_map", "unknown option 'tran'", "trans", "event_ms"), "pdo_map option: " .. tostring(e))
e = err_of(bus.pdo_map, bus, 1, "tpdo", 1, {}, {trans = 250})
check(has(e, "transmission type 250"), "pdo_map trans gap: " .. tostring(e))
-- the Lua name once, the C context once
e = err_of(bus.sdo_read, bus, 1, 0x2345, 0)
check(has(e, "bus:sdo_read: node 1: SDO ") and select(2, e:gsub("sdo_read", "")) == 1 and select(2, e:gsub("node 1", "")) == 1,
      "no stutter: " .. tostring(e))
-- SI through the drive's units: 4096 counts per turn, rated torque 0.177 N m, reversed sign
local du = bus:drive(1, {sign = -1, counts_per_rev = 4096, rated_torque = 0.177})
du:mode("pp") -- profile position, to move a known distance
bus:sdo_write(1, 0x607A, 0, 2048, "i32")
bus:sdo_write(1, 0x6040, 0, 0x1F, "u16")
bus:sleep(2)
local rad, counts = du:position()
check(math.abs(counts - 2048) <= 20 and math.abs(rad - (-counts * 2 * math.pi / 4096)) < 1e-12, "position SI " .. rad .. " " .. counts)
local nm, pm = du:torque()
check(math.abs(nm - (-pm * 1e-3 * 0.177)) < 1e-12, "torque SI")
check(du:to_drive("position", -math.pi) == 2048, "to_drive position")
check(du:to_drive("torque", -0.0177) == 100, "to_drive torque")
e = err_of(du.to_drive, du, "torque", 100)
check(has(e, "node 1", "INT16"), "to_drive range: " .. tostring(e))
e = err_of(bus.drive, bus, 1, {sign = 2})
check(has(e, "sign"), "drive option: " .. tostring(e))
d:mode("csv")

-- EMCY: callback, history, fault reset
local events = {}
bus:on(function(ev) events[#events + 1] = ev end)
sim:inject(1, "emcy", 0x2310)
bus:process()
local h = bus:emcy(1)
check(#h >= 1 and h[1].code == 0x2310 and h[1].text == "overcurrent", "emcy history")
check(#bus:emcy(1) == #h, "reading the history must not clear it")
check(#bus:emcy(1, true) == #h and #bus:emcy(1) == 0, "clear")
local sawemcy = false
for _, ev in ipairs(events) do sawemcy = sawemcy or (ev.event == "emcy" and ev.code == 0x2310) end
check(sawemcy, "emcy callback")
check(d:state() == "fault", "fault state")
check(bus:error_field(1)[1].code == 0x2310, "0x1003")
d:fault_reset()
check(d:state() == "switch_on_disabled", "reset")
sim:inject(1, "stuck_fault", 0x4210)
e = err_of(d.fault_reset, d)
check(has(e, "drive:fault_reset", "node 1", "did not clear", "0x4210", "overtemperature"), "stuck: " .. tostring(e))
sim:inject(1, "clear")
d:fault_reset()

-- heartbeat loss through the callback
local lost
bus:sdo_write(2, 0x1017, 0, 20, "u16")
bus:heartbeat(2, 0.06, function(ev) lost = ev end)
bus:sleep(0.1)
check(lost == nil and bus:alive(2), "alive")
sim:inject(2, "no_heartbeat")
bus:sleep(0.1)
check(lost and lost.event == "heartbeat_lost" and lost.node == 2, "heartbeat lost callback")
sim:inject(2, "no_sdo")
e = err_of(bus.sdo_read, bus, 2, 0x6041, 0)
check(has(e, "node 2", "0x6041:00", "no answer"), "no_sdo: " .. tostring(e))
sim:inject(2, "clear")
-- the drive watches the host: 0x1016 consumes node 0x7F's heartbeat
bus:heartbeat_produce(0x7F, 0.02)
bus:sdo_write(3, 0x1016, 1, (0x7F << 16) | 60, "u32")
bus:sleep(0.2)
check(#bus:emcy(3) == 0, "drive 3 faulted while the host beats")
bus:heartbeat_produce(0x7F, 0)
bus:sleep(0.2)
check(#bus:emcy(3) == 1 and bus:emcy(3)[1].code == 0x8130, "drive 3 did not notice the host stopped")
bus:sdo_write(3, 0x1016, 1, 0, "u32")
bus:drive(3):fault_reset()
e = err_of(sim.inject, sim, 7, "silent")
check(has(e, "node id 7"), "inject unknown node: " .. tostring(e))
e = err_of(sim.inject, sim, 1, "explode")
check(has(e, "unknown fault 'explode'"), "inject unknown fault: " .. tostring(e))

-- PDO through Lua
bus:pdo_map(3, "rpdo", 1, {{0x6040, 0, "u16"}, {0x60FF, 0, "i32"}})
bus:pdo_map(3, "tpdo", 1, {{0x6041, 0, "u16"}, {0x6064, 0, "i32"}})
e = err_of(bus.pdo_map, bus, 3, "tpdo", 2, {{0x1000, 0, "u32"}})
check(has(e, "node 3", "TPDO2 remap", "0x06040041"), "unmappable: " .. tostring(e))
e = err_of(bus.pdo_write, bus, 3, 2, {1})
check(has(e, "not mapped"), "unmapped write: " .. tostring(e))
local d3 = bus:drive(3)
d3:mode("csv")
d3:to("operation_enabled")
bus:nmt(3, "start")
for _ = 1, 10 do
  bus:pdo_write(3, 1, {0x0F, 1000})
  bus:sync()
  bus:sleep(0.005)
end
local v, n = bus:pdo_read(3, 1)
check(n == 10 and prs.can.state(v[1]) == "operation_enabled", "tpdo stream")
e = err_of(bus.pdo_write, bus, 3, 1, {0x0F, "fast"})
check(has(e, "must be a number"), "pdo value type: " .. tostring(e))
e = err_of(bus.pdo_write, bus, 3, 1, {0x1FFFF, 0})
check(has(e, "0x6040:00", "does not fit"), "pdo range: " .. tostring(e))

-- candump: what was recorded reads back, and the frames are the protocol's
bus:record(nil)
local frames = prs.can.candump_read(log)
check(#frames > 100, "recorded " .. #frames)
local boot, sync, sdo = 0, 0, 0
for _, f in ipairs(frames) do
  if f.id >= 0x701 and f.id <= 0x703 and f.data == "\0" then boot = boot + 1 end
  if f.id == 0x080 and #f.data == 0 then sync = sync + 1 end
  if f.id == 0x601 and f.data:byte(1) == 0x40 and f.data:byte(2) == 0x00 and f.data:byte(3) == 0x10 then sdo = sdo + 1 end
end
check(boot == 3, "boot-ups in the log: " .. boot)
check(sync == 10, "SYNCs in the log: " .. sync)
check(sdo >= 1, "scan request of node 1 in the log")
-- write what was read (dropping the heartbeats), read it back: the same frames
local keep = {}
for _, f in ipairs(frames) do if f.id < 0x700 then keep[#keep + 1] = f end end
local copy = os.tmpname()
prs.can.candump_write(copy, keep)
local back = prs.can.candump_read(copy)
local same = #back == #keep
for i = 1, math.min(#back, #keep) do
  same = same and back[i].text == keep[i].text and math.abs(back[i].t - keep[i].t) < 1e-6 and back[i].ifname == keep[i].ifname
end
check(same, "candump write/read round trip of " .. #keep .. " frames")
prs.can.candump_write(copy, {"123#DEADBEEF", "12345678#R"}, "vcan0")
local fh = io.open(copy)
local txt = fh:read("a")
fh:close()
check(txt == "(0000000000.000000) vcan0 123#DEADBEEF\n(0000000000.000000) vcan0 12345678#R\n", "candump text: " .. txt)
e = err_of(prs.can.candump_write, copy, {{id = 0x800, data = ""}})
check(has(e, "frame 1", "0x7FF"), "candump_write bad id: " .. tostring(e))
os.remove(copy)
local bad = os.tmpname()
local f = io.open(bad, "w")
f:write("(1.000000) vcan0 601#40\n(2.0) vcan0 60G#00\n")
f:close()
e = err_of(prs.can.candump_read, bad)
check(has(e, bad .. ":2", "'G'"), "bad candump: " .. tostring(e))
os.remove(bad)
os.remove(log)
check(prs.can.frame("123#DEADBEEF").data == "\xDE\xAD\xBE\xEF", "frame text")
check(prs.can.abort_text(0x06020000) == "object does not exist in the object dictionary", "abort text")

sim:detach()
bus:close()
e = err_of(bus.sdo_read, bus, 1, 0x1000, 0)
check(has(e, "closed"), "closed bus: " .. tostring(e))
kit.done()
