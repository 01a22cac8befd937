-- test_can_events.lua — the master's events on the virtual bus, by their
-- documented names: a second sender (bus:peer) producing this master's
-- COB-IDs (SYNC, NMT, an RPDO) is "foreign"; a node nobody knows is
-- "unknown_node"; a SYNC flood is a second SYNC producer, not a heartbeat
-- loss; bus:stats counts it all. Run by ctest through prsh.
local kit = dofile(arg[0]:match("^(.-tests)/[^/]+/[^/]+$") .. "/testkit.lua")("test_can_events.lua")
local check = kit.check

local bus = prs.can.open("virtual")
local sim = prs.drivesim.attach(bus, {nodes = {1}, heartbeat_ms = 50})
check(#bus:scan() == 1, "scan")
local ev = {}
bus:on(function(e) ev[#ev + 1] = e end)
local function names()
  local t = {}
  for _, e in ipairs(ev) do t[#t + 1] = e.event .. (e.cob and string.format(":0x%03X", e.cob) or "") end
  return table.concat(t, ",")
end
local function only(kind)
  local t = {}
  for _, e in ipairs(ev) do if e.event == kind then t[#t + 1] = e end end
  return t
end
bus:heartbeat(1, 0.2)
bus:nmt(1, "start")
bus:sync()
bus:send("201#0F000000")
bus:sleep(0.1)
check(#only("foreign") == 0, "own frames taken for foreign: " .. names())

local peer = bus:peer()
peer:sync()
bus:process()
local f = only("foreign")
check(#f == 1 and f[1].cob == 0x080 and f[1].count == 1 and f[1].text:find("second master", 1, true), "foreign SYNC: " .. names())
peer:send("201#0F000000")
bus:process()
f = only("foreign")
check(#f == 2 and f[2].cob == 0x201 and f[2].node == 1, "stray RPDO: " .. names())
peer:nmt(0, "stop")
bus:process()
f = only("foreign")
check(#f == 3 and f[3].cob == 0x000, "foreign NMT: " .. names())
-- the peer's own master sees the main bus's SYNC as foreign too (it produced one)
local pev = {}
peer:on(function(e) pev[#pev + 1] = e end)
bus:sync()
peer:process()
check(#pev == 1 and pev[1].event == "foreign" and pev[1].cob == 0x080, "the peer sees the main master")

-- unknown node: heartbeat of node 100
peer:send("764#05")
bus:process()
local u = only("unknown_node")
check(#u == 1 and u[1].node == 100 and u[1].cob == 0x764 and u[1].text:find("node 100", 1, true), "unknown node: " .. names())
peer:send("764#05")
bus:process()
check(#only("unknown_node") == 1, "reported once: " .. names())

-- a flood of SYNC: one more foreign event a second, no heartbeat loss
bus:nmt(1, "start")
ev = {}
for k = 1, 40 do
  for i = 1, 200 do peer:sync() end
  bus:sleep(0.05)
end
check(#only("foreign") >= 1 and #only("foreign") <= 2, "flood: foreign events " .. #only("foreign"))
check(#only("heartbeat_lost") == 0, "the flood was taken for a heartbeat loss: " .. names())
local st = bus:stats()
-- unknown_node counts frames: node 100's two, and node 1's boot-up before the scan found it
check(st.foreign == 8003 and st.unknown_node == 3, string.format("stats: foreign %d unknown %d", st.foreign, st.unknown_node))
check(st.sdo_late == 0 and st.sdo_timeouts == 126 and st.events_lost == 0, string.format("no SDO trouble: late %d timeouts %d lost %d", st.sdo_late, st.sdo_timeouts, st.events_lost))
-- the record is causal on the virtual bus too: sent frames carry the bus time
local rec = os.tmpname()
bus:record(rec)
bus:sdo_timing(0.1, 2)
for i = 1, 5 do bus:sdo_read(1, 0x6041, 0); bus:sleep(0.01) end
bus:record(nil)
local req, causal, answers = nil, true, 0
for f in prs.can.candump_frames(rec) do
  if f.id == 0x601 then req = f.t end
  if f.id == 0x581 then answers = answers + 1; causal = causal and req ~= nil and f.t >= req end
end
check(answers == 5 and causal, "virtual record causal, " .. answers .. " answers")
os.remove(rec)
local ok, err = pcall(prs.can.open("virtual").peer, nil)
check(not ok, "peer of nothing")
peer:close()
sim:detach()
bus:close()
kit.done()
