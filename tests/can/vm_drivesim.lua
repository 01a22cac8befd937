-- can_vm_drivesim, the prsh side: the CANopen master over a real kernel's
-- SocketCAN against prsh-drivesim running in real time in the same VM:
-- scan, heartbeats, PDO remap, enable three drives in CSV, stream at a
-- 10 ms SYNC, a fault scheduled by the simulator's command line before we
-- start (node 3), an EMCY injected through its stdin while we watch (node
-- 2), fault reset.
local out = assert(os.getenv("VM_OUT"), "VM_OUT not set: run me through run-in-vm")
local stdin = assert(os.getenv("DRIVESIM_STDIN"), "DRIVESIM_STDIN not set")
local function codes(h)
  local got = {}
  for _, x in ipairs(h) do got[#got + 1] = string.format("0x%04X %s", x.code, x.text) end
  return "{" .. table.concat(got, ", ") .. "}"
end
local bus = prs.can.open("socketcan:vcan0")
bus:record(out .. "/prsh-record.log")
bus:sdo_timing(1.0, 3) -- software emulation (and ASan builds): be patient, but not forever
-- the simulator opens its socket before it has started its drives (under
-- ASan in the VM its boot-ups came 1.7 s after the socket): scan again,
-- as a master waits for boot-ups, for up to 20 s
local found, t0 = {}, os.time()
repeat
  found = bus:scan({timeout = 0.5})
until #found == 3 or os.time() - t0 > 20
assert(#found == 3, "found " .. #found .. " drives in 20 s")
for _, n in ipairs(found) do print(string.format("node %d 0x%08X %s", n.node, n.device_type, n.name)) end
-- node 3 has been in fault since the simulator started (--inject 3:emcy:0x5530@0)
local f3 = bus:error_field(3)
assert(#f3 >= 1 and f3[1].code == 0x5530, "node 3's error field: " .. codes(f3))
local lost = {}
for i = 1, 3 do
  bus:heartbeat(i, 1.0, function(ev) lost[#lost + 1] = ev.node end)
  bus:pdo_map(i, "rpdo", 1, {{0x6040, 0, "u16"}, {0x60FF, 0, "i32"}})
  bus:pdo_map(i, "tpdo", 1, {{0x6041, 0, "u16"}, {0x6064, 0, "i32"}})
  local d = bus:drive(i, {timeout = 2})
  d:mode("csv")
  d:to("operation_enabled")
end
bus:nmt(0, "start")
local p0 = {}
local n0
for k = 1, 150 do
  for i = 1, 3 do bus:pdo_write(i, 1, {0x0F, 2000}) end
  bus:sync()
  bus:sleep(0.01)
  if k == 50 then
    for i = 1, 3 do p0[i] = bus:pdo_read(i, 1)[2] end
    n0 = bus:time()
  end
end
local dt = bus:time() - n0
for i = 1, 3 do
  local v, n = bus:pdo_read(i, 1)
  assert(n >= 100, "node " .. i .. ": only " .. n .. " TPDOs for 150 SYNCs")
  assert(prs.can.state(v[1]) == "operation_enabled", "node " .. i .. " " .. prs.can.state(v[1]))
  local rate = (v[2] - p0[i]) / dt
  print(string.format("node %d: %d TPDOs, position rate %.0f counts/s for 2000 commanded", i, n, rate))
  assert(rate > 1000 and rate < 3000, "node " .. i .. " rate " .. rate)
end
assert(#bus:emcy(2) == 0, "node 2 sent EMCY before it was told to: " .. codes(bus:emcy(2)))
-- now the simulator raises EMCY 0x2310 on node 2, told through its stdin
local w = assert(io.open(stdin, "w"))
w:write("2 emcy 0x2310\n")
w:close()
local t_end = bus:time() + 30
while #bus:emcy(2) == 0 and bus:time() < t_end do bus:sleep(0.05) end
local h = bus:emcy(2)
local st = bus:stats()
print(string.format("bus: %d sent, %d received, %d dropped on send, %d dropped by the kernel on receive", st.tx, st.rx, st.tx_dropped, st.rx_dropped))
assert(#h >= 1 and h[1].code == 0x2310 and h[1].text == "overcurrent", "no EMCY 0x2310 from node 2: " .. codes(h))
print("EMCY from node 2: " .. string.format("0x%04X %s", h[1].code, h[1].text))
local d2 = bus:drive(2, {timeout = 2})
assert(d2:state() == "fault", "node 2 not in fault: " .. d2:state())
d2:fault_reset()
assert(d2:state() == "switch_on_disabled", "node 2 after reset: " .. d2:state())
assert(#lost == 0, "heartbeat lost from node " .. tostring(lost[1]))
bus:record(nil)
print("vm_drivesim: ok")
