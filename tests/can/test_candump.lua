-- test_candump.lua — prs.can.candump_read / candump_write on inputs that are
-- not candump logs (issue 10): each must be an error naming the file and the
-- cause, in bounded time, never "0 frames"; and what candump_write refuses
-- is exactly what the reader could not take back. Run by ctest through prsh.
local kit = dofile(arg[0]:match("^(.-tests)/[^/]+/[^/]+$") .. "/testkit.lua")("test_candump.lua")
local check, err_of, has = kit.check, kit.err_of, kit.has
local function file(text)
  local p = os.tmpname()
  local f = assert(io.open(p, "wb"))
  f:write(text)
  f:close()
  return p
end
local read, write = prs.can.candump_read, prs.can.candump_write

-- a good log, with a blank line and a comment
local p = file("# recorded by hand\n(1.000000) can0 601#4000100000000000\n\n(2.5) can0 080#\r\n")
local fr = read(p)
check(#fr == 2 and fr[1].text == "601#4000100000000000" and fr[2].id == 0x080 and fr[2].t == 2.5, "good log: " .. #fr)
check(fr[1].canopen:find("upload request 0x1000:00", 1, true), "canopen on demand: " .. tostring(fr[1].canopen))
os.remove(p)

-- not logs: errors, not 0 frames
local e = err_of(read, "/tmp")
check(has(e, "/tmp", "Is a directory"), "directory: " .. tostring(e))
e = err_of(read, "/proc/self/status")
check(has(e, "/proc/self/status", "line 1", "no timestamp"), "/proc/self/status: " .. tostring(e))
p = file("(1.0) can0 123#11\ncan0 123#22\n")
e = err_of(read, p)
check(has(e, p, "line 2", "no timestamp"), "line without timestamp: " .. tostring(e))
os.remove(p)
p = file("(1.0) can0 123#11\0\n")
e = err_of(read, p)
check(has(e, p, "line 1", "NUL byte", "column 18"), "NUL byte: " .. tostring(e))
os.remove(p)
local t0 = os.clock()
e = err_of(read, "/dev/zero")
check(has(e, "/dev/zero", "NUL byte") and os.clock() - t0 < 1, "/dev/zero: " .. tostring(e))
p = file("(1.0) can0 123#11 " .. string.rep("x", 600) .. "\n")
e = err_of(read, p)
check(has(e, p, "longer than 512 characters"), "long line: " .. tostring(e))
os.remove(p)
p = file("(1436509052.249713) can0 123##1DEADBEEF\n")
e = err_of(read, p)
check(has(e, p .. ":1", "CAN FD frames are not supported"), "FD: " .. tostring(e))
check(not has(e, "too long"), "FD said too long: " .. tostring(e))
os.remove(p)
p = file("(1436509052.249713) can0 123##1" .. string.rep("AB", 64) .. "\n")
e = err_of(read, p)
check(has(e, "CAN FD frames are not supported"), "long FD: " .. tostring(e))
os.remove(p)

-- write refuses what read could not take back, and writes nothing then
p = os.tmpname()
e = err_of(write, p, {"123#11"}, "my can")
check(has(e, "interface name 'my can'", "without blanks"), "blank ifname: " .. tostring(e))
e = err_of(write, p, {{id = 0x123, data = "\1", t = 0 / 0}})
check(has(e, "frame 1", "not a time"), "NaN t: " .. tostring(e))
e = err_of(write, p, {{id = 0x123, data = "\1", t = 1, ifname = "a b"}})
check(has(e, "frame 1", "'a b'"), "frame ifname: " .. tostring(e))
write(p, {{id = 0x123, data = "\1", t = 1.5, ifname = "vcan0"}, "124#02"})
fr = read(p)
check(#fr == 2 and fr[1].ifname == "vcan0" and fr[1].t == 1.5 and fr[2].text == "124#02", "round trip")
os.remove(p)

-- the iterator: the same frames, one at a time, the same errors
p = file("(1.0) can0 601#40\n# note\n(2.0) can0 581#43\n")
local ids = {}
for f in prs.can.candump_frames(p) do ids[#ids + 1] = string.format("%03X@%g", f.id, f.t) end
check(table.concat(ids, ",") == "601@1,581@2", "iterator: " .. table.concat(ids, ","))
os.remove(p)
e = err_of(function() for _ in prs.can.candump_frames("/dev/zero") do end end)
check(has(e, "candump_frames", "/dev/zero", "NUL byte"), "iterator error: " .. tostring(e))
e = err_of(prs.can.candump_frames, "/nonexistent/x")
check(has(e, "cannot open"), "iterator open: " .. tostring(e))

kit.done()
