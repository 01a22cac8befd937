-- faults.lua SCENARIO — prsh's side of vm_faults, in the VM against
-- prsh-drivesim on vcan0: the drives are given their protection by SDO
-- (0x1017, 0x1016 on the host's heartbeat, 0x1029:1, 0x6007, 0x605A = 6 so
-- that a quick stop stays visible as "quick stop active"), enabled in CSV
-- at 300 counts/s, and then prsh waits while faults come from outside
-- (faults-guest.sh): kill -9 of this process, NMT stop all, the link going
-- down. The late scenario runs the SDO sequence of issue 11 against a drive
-- made to answer late. Files in $VM_OUT tell the guest script where it is.
--
-- Until the rig configures the protection at enable (h-fsrig), this is the
-- bus-level equivalent: the drive side is what is tested here.
local scen = assert(arg[1], "usage: faults.lua kill|nmt|link|late")
local out = os.getenv("VM_OUT") or "."
local bus = prs.can.open("socketcan:vcan0")
-- the emulated CPU on a loaded host: an SDO answer can take seconds under TCG
bus:sdo_timing(3.0, 2)
-- host node, its period (s, the rig's), the drives' consumer time (ms: 50 periods, so that a stall
-- of the emulated guest on a loaded host is not taken for a dead host; 500 ms tripped during enable)
local HOST, HB, CONSUMER = 0x7F, 0.02, 1000

local function note(name, text)
  local f = assert(io.open(out .. "/" .. name, "w"))
  f:write(text or "", "\n")
  f:close()
end
local function exists(name)
  local f = io.open(out .. "/" .. name)
  if f then f:close() end
  return f ~= nil
end
local function wait_file(name, tmax)
  local t0 = bus:time()
  while not exists(name) do
    bus:sleep(0.02)
    if bus:time() - t0 > tmax then error("faults.lua: waited " .. tmax .. " s for " .. name) end
  end
end

-- abort[n]: 0x6007 of node n (default 3, quick stop)
local function protect_and_run(abort)
  for n = 1, 3 do
    bus:sdo_write(n, 0x1017, 0, 100, "u16")
    bus:sdo_write(n, 0x1016, 1, HOST << 16 | CONSUMER, "u32")
    bus:sdo_write(n, 0x1029, 1, 0, "u8")
    bus:sdo_write(n, 0x6007, 0, abort and abort[n] or 3, "i16")
    bus:sdo_write(n, 0x605A, 0, 6, "i16")
    -- read back: what is configured is checked (on the wire too, by the host)
    assert(bus:sdo_read(n, 0x1016, 1, "u32") == HOST << 16 | CONSUMER, "0x1016:1 read back")
  end
  bus:heartbeat_produce(HOST, HB)
  for n = 1, 3 do
    local d = bus:drive(n)
    d:mode("csv")
    d:to("operation_enabled")
  end
  bus:nmt(0, "start")
  for n = 1, 3 do bus:sdo_write(n, 0x60FF, 0, 300, "i32") end
  bus:sleep(0.5)
  for n = 1, 3 do bus:sdo_read(n, 0x606C, 0, "i32") end -- moving: the answers are in the capture
end

-- wait for the outside fault, beating; an error of the bus (link down) is noted, not fatal
local function idle()
  local errs = 0
  while true do
    local ok, err = pcall(bus.sleep, bus, 0.2)
    if not ok and errs < 5 then
      errs = errs + 1
      note(scen .. ".bus-error-" .. errs, tostring(err))
    end
  end
end

if scen == "kill" or scen == "link" then
  protect_and_run()
  note(scen .. ".ready")
  idle()
elseif scen == "nmt" then
  protect_and_run{3, 3, 0} -- node 3 without a reaction: the control, it must run on
  note(scen .. ".ready")
  idle()
elseif scen == "late" then
  -- the master gives up after 2 x 0.1 s; the drive answers 0.4 s late
  bus:sdo_timing(0.1, 1)
  note("late.ready")
  wait_file("late.injected", 60)
  local r_ok, r_err = pcall(bus.sdo_read, bus, 1, 0x6081, 0, "u32")
  local w_ok, w_err = pcall(bus.sdo_write, bus, 1, 0x6081, 0, 1234, "u32")
  note("late.clear")
  wait_file("late.cleared", 60)
  note("late.txt", ("read_ok=%s\nread_err=%s\nwrite_ok=%s\nwrite_err=%s"):format(tostring(r_ok), tostring(r_err), tostring(w_ok), tostring(w_err)))
else
  error("faults.lua: unknown scenario " .. scen)
end
