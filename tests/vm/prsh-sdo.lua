-- vm_prsh_sdo, the prsh side: prs.can's SDO client and NMT over a real
-- kernel's CAN_RAW on vcan0, against a scripted SDO server (prsh-sdo-guest.sh)
-- that knows one object. What is checked here is what prsh reports; what went
-- over the wire is checked by the host against the kernel's candump capture.
local out = assert(os.getenv("VM_OUT"), "VM_OUT not set: run me through run-in-vm")
local bus = prs.can.open("socketcan:vcan0")
bus:record(out .. "/prsh-record.log")
-- The server is a shell loop forking cansend under software emulation:
-- answers take tens of milliseconds, so allow 2 s and no retries.
bus:sdo_timing(2.0, 0)
bus:nmt(0, "preop")

local v = bus:sdo_read(5, 0x1000, 0)
assert(v == 0x00020192, string.format("0x1000 of node 5: got 0x%08X, want 0x00020192", v))
print(string.format("node 5 device type 0x%08X", v))

local ok, err = pcall(bus.sdo_read, bus, 5, 0x2000, 0)
assert(not ok, "reading 0x2000 of node 5 should fail with an abort")
assert(tostring(err):find("06020000", 1, true), "abort message lacks the code 06020000: " .. tostring(err))
print("abort: " .. tostring(err))

bus:sdo_timing(0.3, 0)
ok, err = pcall(bus.sdo_read, bus, 6, 0x1000, 0)
assert(not ok, "node 6 does not exist: the read should time out")
print("timeout: " .. tostring(err))

-- Foreign traffic on a real kernel: own frames come back only as echoes
-- (MSG_CONFIRM) and are never taken for a second master; the same COB-IDs
-- from another process (cansend) are. Node 127 is known to nobody.
local ev = {}
bus:on(function(e) ev[#ev + 1] = e end)
bus:sync()
bus:sleep(0.2)
assert(#ev == 0, "own SYNC reported: " .. tostring(ev[1] and ev[1].event))
local function cansend(f) assert(os.execute("cansend vcan0 " .. f), "cansend " .. f) end
cansend("080#")
cansend("000#0200")
cansend("77F#05")
bus:sleep(0.3)
local got = {}
for _, e in ipairs(ev) do got[#got + 1] = e.event .. " " .. string.format("0x%03X", e.cob or 0) end
local want = "foreign 0x080,foreign 0x000,unknown_node 0x77F"
assert(table.concat(got, ",") == want, "events: " .. table.concat(got, ",") .. ", want " .. want)
print("events: " .. table.concat(got, ","))
local st = bus:stats()
assert(st.foreign == 2 and st.unknown_node == 1, string.format("stats foreign %d unknown %d", st.foreign, st.unknown_node))
assert(st.tx_echo >= 6, "own frames echoed: " .. st.tx_echo)
print(string.format("tx %d, echoed %d, foreign %d", st.tx, st.tx_echo, st.foreign))
bus:record(nil)
bus:close()
