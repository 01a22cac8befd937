-- vm-rig-check.lua CAPTURE FIG8_CSV EMCY_CSV EMCY_TXT — the host's reading of
-- the VM's candump -l capture and of the logs prsh saved, on their own terms:
-- SYNC period, PDO lengths and contents, the CiA 301 remap sequence, and the
-- quick stop after the EMCY. Frames are written here from CiA 301/402.
local cap, fig8, emcy_csv, emcy_txt, compare_txt = arg[1], arg[2], arg[3], arg[4], arg[5]
local kit = dofile(arg[0]:match("^(.-tests)/[^/]+/[^/]+$") .. "/testkit.lua")("vm_rig")
local check = kit.check

local frames = {}
for line in io.lines(cap) do
  local t, id, data = line:match("^%((%d+%.%d+)%) vcan0 (%x+)#(%x*)$")
  if t then frames[#frames + 1] = {t = tonumber(t), id = tonumber(id, 16), data = data:upper()} end
end
check(#frames > 1000, "capture has " .. #frames .. " frames")

-- SYNC: COB-ID 0x080, no data, every 20 ms (the VM test's period) while the loop runs
local syncs, dts = {}, {}
for _, f in ipairs(frames) do if f.id == 0x080 then check(f.data == "", "SYNC carries no data"); syncs[#syncs + 1] = f.t end end
for i = 2, #syncs do dts[#dts + 1] = syncs[i] - syncs[i - 1] end
table.sort(dts)
local med = dts[#dts // 2 + 1] or 0
check(#syncs > 175, #syncs .. " SYNCs")
check(math.abs(med - 0.020) < 0.002, ("median SYNC interval %.3f ms, expected 20 ms"):format(med * 1e3))
print(("SYNC: %d frames, interval median %.3f ms, p99 %.3f ms, max %.3f ms"):format(#syncs, med * 1e3,
  (dts[math.floor(#dts * 0.99)] or 0) * 1e3, (dts[#dts] or 0) * 1e3))

-- PDO lengths: RPDO1 0x201..3 = controlword + target velocity (6 bytes);
-- TPDO1 0x181..3 = statusword + position (6); TPDO2 0x281..3 = velocity + torque (6)
local n = {}
for _, f in ipairs(frames) do
  for node = 1, 3 do
    for _, cob in ipairs{0x200, 0x180, 0x280} do
      if f.id == cob + node then
        n[f.id] = (n[f.id] or 0) + 1
        check(#f.data == 12, ("0x%03X has %d bytes, expected 6"):format(f.id, #f.data // 2))
      end
    end
  end
end
for node = 1, 3 do
  for _, cob in ipairs{0x200, 0x180, 0x280} do
    check((n[cob + node] or 0) > 150, ("0x%03X seen %d times"):format(cob + node, n[cob + node] or 0))
  end
end

-- The remap of node 1's RPDO1 by SDO, in CiA 301's order (expedited
-- downloads 0x23 = 4 bytes, 0x2F = 1 byte; little-endian)
-- (byte 0 command, bytes 1-2 index, byte 3 sub-index, bytes 4-7 data)
local want = {
  "2300140101020080", -- 1400:01 COB-ID 0x80000201 (bit 31: invalid while remapping)
  "2F00140201000000", -- 1400:02 transmission type 1 (every SYNC)
  "2F00160000000000", -- 1600:00 = 0 entries
  "2300160110004060", -- 1600:01 = 0x60400010 controlword
  "230016022000FF60", -- 1600:02 = 0x60FF0020 target velocity
  "2F00160002000000", -- 1600:00 = 2 entries
  "2300140101020000", -- 1400:01 COB-ID 0x00000201 (valid)
}
local k = 1
for _, f in ipairs(frames) do
  if f.id == 0x601 and k <= #want and f.data == want[k] then k = k + 1 end
end
check(k == #want + 1, ("RPDO1 remap of node 1: found %d of %d requests in order (next wanted 601#%s)"):format(
  k - 1, #want, want[k] or ""))

-- During the run the RPDOs enable operation (controlword 0x000F)
local cw0f = 0
for _, f in ipairs(frames) do if f.id == 0x201 and f.data:sub(1, 4) == "0F00" then cw0f = cw0f + 1 end end
check(cw0f > 150, cw0f .. " RPDOs of node 1 with controlword 0x000F")

-- The EMCY (0x082, 0x2310) and the quick stop: within 3 SYNCs every node's
-- RPDO carries controlword 0x0002, and 6040 = 0x0002 goes out by SDO
local te
for _, f in ipairs(frames) do if f.id == 0x082 and f.data:sub(1, 4) == "1023" then te = f.t break end end
check(te ~= nil, "the EMCY frame is in the capture")
if te then
  local qs, nsync, sdo = {}, 0, {}
  for _, f in ipairs(frames) do
    if f.t >= te then
      if f.id == 0x080 then nsync = nsync + 1 end
      for node = 1, 3 do
        if f.id == 0x200 + node and f.data:sub(1, 4) == "0200" and nsync <= 3 then qs[node] = true end
        if f.id == 0x600 + node and f.data == "2B40600002000000" then sdo[node] = true end
      end
    end
  end
  for node = 1, 3 do
    check(qs[node], "quick-stop RPDO (controlword 0x0002) to node " .. node .. " within 3 SYNCs of the EMCY")
    check(sdo[node], "quick stop by SDO (6040 = 0x0002) to node " .. node)
  end
end

-- The logs prsh saved
local fl = prs.log.load(fig8)
check(#fl == 151, "fig8 log: 151 rows (3 s at 20 ms), got " .. #fl)
local el = prs.log.load(emcy_csv)
check(#el >= 5 and #el < 151, "the stopped run kept its log up to the stop: " .. #el .. " rows")
local tl = el:col("t")
check(math.abs(tl[#tl] - (#el - 1) * 0.02) < 1e-9, ("the kept samples are the run's first %d cycles (last t = %.3f s)"):format(#el, tl[#tl]))
local txt = io.open(emcy_txt):read("a")
check(txt:find("EMCY from node 2", 1, true) and txt:find("overcurrent", 1, true), "the stop names the EMCY: " .. txt)

-- and the simulation scores the measured motor angles (same control, same
-- profile): the fit after one common delay, which the emulated guest's
-- stalls at the start of the run may cause but which stays within two
-- position periods (40 ms); a larger delay, or a misfit after it, fails
local ct = io.open(compare_txt):read("a")
local delay = tonumber(ct:match("\ndelay (%S+)"))
check(delay and math.abs(delay) <= 0.040 and ct:match("\naligned true"),
      ("the measured motion is aligned with the simulation within two 20 ms periods: delay %s s"):format(tostring(delay)))
for i = 1, 3 do
  local fit, raw = tonumber(ct:match("\nfit_motor_" .. i .. " (%S+)")), tonumber(ct:match("raw_fit_motor_" .. i .. " (%S+)"))
  check(fit and fit > 90, ("prs.compare fit of motor_%d, simulation vs the VM's rig, after the delay: %s %% (raw %s %%)"):format(
    i, tostring(fit), tostring(raw)))
end

kit.done()
