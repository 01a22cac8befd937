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
bus:record(nil)
bus:close()
