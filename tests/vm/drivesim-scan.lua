-- vm_drivesim, the prsh side: prsh's master finds and enables the standalone
-- drive simulator (prsh-drivesim, real time) over the real kernel's vcan0.
local bus = prs.can.open("socketcan:vcan0")
bus:sdo_timing(1.0, 1)     -- the simulator shares one emulated CPU with us
local found = bus:scan{nodes = {1, 2, 3, 4}, timeout = 1.0}
for _, n in ipairs(found) do
  print(string.format("node %d device type 0x%08X name %s", n.node, n.device_type, tostring(n.name)))
end
assert(#found == 3, "scan found " .. #found .. " nodes, want 3 (1, 2, 3)")
-- bus:scan sets its own (short) SDO timing; under emulation the simulator
-- can take over 100 ms to answer, and a timed-out request's late answer then
-- confuses the next transfer (reported to the CAN layer). Long timeouts here
-- keep this test about the wire protocol, not about emulator speed.
bus:sdo_timing(2.0, 0)
-- 10 s per CiA 402 step: on a machine loaded with builds the real-time
-- simulator has been seen to take over 3 s to act on a controlword.
local d = bus:drive(1, {timeout = 10})
d:to("operation_enabled")
print("node 1: " .. d:state())
d:to("switch_on_disabled")
print("node 1: " .. d:state())
bus:close()
