-- faults-check.lua DIR — the host's reading of vm_faults' captures, on their
-- own terms (frames written here from CiA 301/402, not from prsh's code):
--   kill  the host's last heartbeat (0x77F), then from each drive EMCY 0x8130
--         within the consumer time (1000 ms) plus one host period (20 ms)
--         plus the emulator's slack, its heartbeat going pre-operational,
--         and, read afterwards, statusword "quick stop active" at standstill
--   nmt   000#0200: heartbeats "stopped"; after pre-op, nodes 1-2 (0x6007 =
--         3) in quick stop at standstill, node 3 (0x6007 = 0, the control)
--         still enabled and moving; no EMCY for a commanded NMT change
--   link  after the link is back: each drive in quick stop with 0x8130 in
--         0x1003:1, and the simulator's log says when it stopped
--   late  every answer of node 1 at least 400 ms after its request, the
--         write applied (read back 1234) whatever the master reported
-- and the rig's scenarios (faults-rig.lua, protection configured by
-- rig:enable): kill -9, SIGTERM, SIGHUP of a run (each drive's own EMCY
-- within its configured time; for the signals the host's quick stop on
-- the wire and the log in the run directory), a stray RPDO, a second SYNC
-- producer and a flood (foreign_master, the rig recovers), the link down
-- and up (the rig's stop kind, rig:status working after).
local dir = assert(arg[1], "usage: faults-check.lua DIR")
local kit = dofile(arg[0]:match("^(.-tests)/[^/]+/[^/]+$") .. "/testkit.lua")("vm_faults")
local check = kit.check
-- s: the emulated CPU's scheduling (measured 0.001 s on an idle host; the VM
-- is starved for whole seconds when the host's load is many times its cores)
local SLACK = 0.25
local CONSUMER, PERIOD = 1.000, 0.020 -- faults.lua's and faults-rig.lua's (consumer = RPDO deadline)
-- with --smp 2 one capture's timestamps step back by up to 25 ms across senders (doc/testing.md):
-- the early bound allows that much, so that a reaction is never judged early by the capture's skew
local SKEW = 0.030

local function frames(name)
  local fs = {}
  local f = io.open(dir .. "/cap-" .. name .. ".log")
  if not check(f, "no capture cap-" .. name .. ".log") then return fs end
  for line in f:lines() do
    local t, id, data = line:match("^%((%d+%.%d+)%) vcan0 (%x+)#(%x*)$")
    if t then
      local b = {}
      for k = 1, #data, 2 do b[#b + 1] = tonumber(data:sub(k, k + 1), 16) end
      fs[#fs + 1] = {t = tonumber(t), id = tonumber(id, 16), data = data:upper(), b = b}
    end
  end
  f:close()
  return fs
end
local function le(b, i, n) -- little-endian, n bytes from b[i]
  local v = 0
  for k = n, 1, -1 do v = v * 256 + (b[i + k - 1] or 0) end
  return v
end
local function signed(v, n) return v >= 2 ^ (8 * n - 1) and v - 2 ^ (8 * n) or v end
-- expedited upload answers of node for index:sub after t: {t=, v=}
local function answers(fs, node, index, sub, t)
  local r = {}
  for _, f in ipairs(fs) do
    if f.id == 0x580 + node and f.t > (t or 0) and #f.b == 8 and f.b[1] & 0xE3 == 0x43 and le(f.b, 2, 2) == index and f.b[4] == sub then
      local n = 4 - ((f.b[1] >> 2) & 3)
      r[#r + 1] = {t = f.t, v = signed(le(f.b, 5, n), n), n = n}
    end
  end
  return r
end
local function last_of(fs, pred)
  local x
  for _, f in ipairs(fs) do if pred(f) then x = f end end
  return x
end
local function first_of(fs, pred, t)
  for _, f in ipairs(fs) do if f.t > (t or 0) and pred(f) then return f end end
end
local function hb_state(fs, node, t) -- the first heartbeat of node after t
  local f = first_of(fs, function(f) return f.id == 0x700 + node and #f.b == 1 end, t)
  return f and f.b[1]
end
local function in_quick_stop(fs, node, t, what)
  local sw, vel = answers(fs, node, 0x6041, 0, t), answers(fs, node, 0x606C, 0, t)
  if not check(#sw > 0 and #vel > 0, ("%s: node %d did not answer the statusword/velocity upload"):format(what, node)) then return end
  check(sw[#sw].v & 0x6F == 0x07, ("%s: node %d statusword 0x%04X, want quick stop active (0x6F mask 0x07)"):format(what, node, sw[#sw].v))
  check(math.abs(vel[#vel].v) < 30, ("%s: node %d velocity %d counts/s, want standstill"):format(what, node, vel[#vel].v))
  return sw[#sw].v, vel[#vel].v
end
local function moving_before(fs, node, t, what)
  local vel = answers(fs, node, 0x606C, 0)
  local v = vel[1]
  check(v and v.t < t and v.v > 200, ("%s: node %d not moving before the fault (%s counts/s)"):format(what, node, v and v.v or "no answer"))
end

-- ---- kill -9 -------------------------------------------------------------
do
  local fs = frames("kill")
  local hb = last_of(fs, function(f) return f.id == 0x77F end)
  if check(hb, "kill: no host heartbeat 0x77F in the capture") then
    local tk = hb.t
    for n = 1, 3 do
      moving_before(fs, n, tk, "kill")
      local em = first_of(fs, function(f) return f.id == 0x80 + n and #f.b == 8 and le(f.b, 1, 2) == 0x8130 end, tk)
      if check(em, ("kill: no EMCY 0x8130 from node %d after the host's last heartbeat"):format(n)) then
        local dt = em.t - tk
        check(dt >= CONSUMER - SKEW and dt <= CONSUMER + PERIOD + SLACK,
              ("kill: node %d stopped %.3f s after the last host heartbeat (consumer %.3f s + period %.3f s + slack %.2f)"):format(n, dt, CONSUMER,
                                                                                                                              PERIOD, SLACK))
        print(("kill: node %d: EMCY 0x8130 %.3f s after the host's last heartbeat"):format(n, dt))
        check(hb_state(fs, n, em.t) == 0x7F, ("kill: node %d heartbeat after the loss is 0x%02X, want 0x7F (pre-operational, 0x1029:1 = 0)"):format(n,
              hb_state(fs, n, em.t) or -1))
      end
      in_quick_stop(fs, n, tk, "kill")
    end
  end
end

-- ---- NMT stop all --------------------------------------------------------
do
  local fs = frames("nmt")
  local stop = first_of(fs, function(f) return f.id == 0 and f.data == "0200" end)
  local preop = first_of(fs, function(f) return f.id == 0 and f.data == "8000" end)
  if check(stop and preop, "nmt: the NMT stop all / pre-operational frames are not in the capture") then
    for n = 1, 3 do
      moving_before(fs, n, stop.t, "nmt")
      check(hb_state(fs, n, stop.t) == 0x04, ("nmt: node %d heartbeat after stop all is 0x%02X, want 0x04"):format(n, hb_state(fs, n, stop.t) or -1))
      check(not first_of(fs, function(f) return f.id == 0x80 + n end, stop.t), ("nmt: node %d sent an EMCY for a commanded NMT change"):format(n))
    end
    in_quick_stop(fs, 1, preop.t, "nmt")
    in_quick_stop(fs, 2, preop.t, "nmt")
    local sw, vel = answers(fs, 3, 0x6041, 0, preop.t), answers(fs, 3, 0x606C, 0, preop.t)
    check(#sw > 0 and sw[#sw].v & 0x6F == 0x27 and #vel > 0 and vel[#vel].v > 200,
          ("nmt: node 3 (0x6007 = 0, the control) should run on: statusword %s, velocity %s"):format(sw[1] and ("0x%04X"):format(sw[#sw].v) or "?",
                                                                                                   vel[1] and vel[#vel].v or "?"))
  end
end

-- ---- link down and up ----------------------------------------------------
do
  local fs = frames("link")
  local lf = io.open(dir .. "/drivesim-link.log")
  local log = lf and lf:read("a") or ""
  if lf then lf:close() end
  -- the last answers are those to the guest's questions after the link came back
  for n = 1, 3 do
    check(log:find(("node %d: operation_enabled -> quick_stop_active"):format(n), 1, true),
          ("link: prsh-drivesim's log does not say node %d quick-stopped"):format(n))
    in_quick_stop(fs, n, 0, "link")
    local ef = answers(fs, n, 0x1003, 1, 0)
    check(#ef > 0 and ef[#ef].v & 0xFFFF == 0x8130, ("link: node %d newest error 0x1003:1 = %s, want 0x8130"):format(n,
          ef[1] and ("0x%08X"):format(ef[#ef].v) or "no answer"))
  end
  for line in log:gmatch("[^\n]+") do if line:find("quick_stop_active") then print("link: " .. line) end end
end

-- ---- late SDO answers ----------------------------------------------------
do
  local fs = frames("late")
  local lf = io.open(dir .. "/late.txt")
  local txt = lf and lf:read("a") or ""
  if lf then lf:close() end
  -- the guest's own upload of 0x6081 at the end, once the held answers drained, is the last answer
  -- (answers keep their order); what prsh read back is not evidence: an answer held back for an
  -- earlier read of the same object is indistinguishable from the answer to a new one
  local rb = answers(fs, 1, 0x6081, 0)
  check(#rb > 0 and rb[#rb].v == 1234, ("late: 0x6081 read back %s after the write of 1234 (the drive applies a write when it arrives)"):format(
        rb[1] and rb[#rb].v or "nothing"))
  -- the write request and the drive's answer to it
  local wreq = first_of(fs, function(f) return f.id == 0x601 and f.data:sub(1, 8) == "23816000" and f.data:sub(9, 16) == "D2040000" end)
  if check(wreq, "late: no download request 0x6081 = 1234 in the capture") then
    local wans = first_of(fs, function(f) return f.id == 0x581 and f.data == "6081600000000000" end, wreq.t)
    check(wans and wans.t - wreq.t >= 0.400 - SKEW, ("late: the download's answer came %s s after its request, want >= 0.400"):format(
          wans and ("%.3f"):format(wans.t - wreq.t) or "never"))
    if wans then print(("late: the download answered %.3f s after its request (sdo_late 400 ms)"):format(wans.t - wreq.t)) end
  end
  -- the master's side (issue 11 item 7): a late answer is not a protocol error, and a download
  -- that timed out is said to be unconfirmed, perhaps applied
  local werr = txt:match("write_err=([^\n]*)") or ""
  check(not werr:find("command specifier", 1, true) and not werr:find("protocol error", 1, true),
        "late: the master turned a late answer into a protocol error: " .. werr)
  -- its read-back after the timed-out download must not take the held answer of the earlier read
  -- of the same object (expedited SDO carries no transaction id) for what the device holds: the
  -- drive applied 1234 (above), so "holds <other value>" is wrong; "may have been applied" (the
  -- read-back fenced and found no answer in time) or a confirmed write are right
  local wok = txt:match("write_ok=(%a+)") == "true"
  check(wok or werr:find("may have been applied", 1, true),
        "late: the write of 1234 (applied by the drive) is neither confirmed nor said to be possibly applied: " .. werr)
  check(not werr:find("not the value written", 1, true),
        "late: the master's read-back took an earlier read's held answer for what the device holds: " .. werr)
  print("late: master reported: " .. werr)
end

-- ---- the rig: kill -9, SIGTERM, SIGHUP ---------------------------------
local function read(name)
  local f = io.open(dir .. "/" .. name)
  if not f then return nil end
  local t = f:read("a")
  f:close()
  return t
end
local function host_quick_stop(fs, n, t) -- the host's first quick stop command to node n after t (RPDO or SDO)
  return first_of(fs, function(f)
    if f.id == 0x200 + n and #f.b >= 2 then return le(f.b, 1, 2) & 0x86 == 0x02 end
    return f.id == 0x600 + n and #f.b == 8 and f.b[1] == 0x2B and le(f.b, 2, 2) == 0x6040 and le(f.b, 5, 2) & 0x86 == 0x02
  end, t)
end
local function stopped_state(fs, n, what)
  local sw = answers(fs, n, 0x6041, 0)
  if check(#sw > 0, ("%s: node %d did not answer the statusword upload"):format(what, n)) then
    local v = sw[#sw].v
    check(v & 0x6F == 0x07 or v & 0x4F == 0x40 or v & 0x4F == 0x08,
          ("%s: node %d statusword 0x%04X afterwards: want quick stop active, switch on disabled or fault"):format(what, n, v))
  end
end
do
  local fs = frames("rigkill")
  local hb = last_of(fs, function(f) return f.id == 0x77F end)
  if check(hb, "rig kill: no host heartbeat") then
    for n = 1, 3 do
      local rp = last_of(fs, function(f) return f.id == 0x200 + n end)
      local em = first_of(fs, function(f) return f.id == 0x80 + n and #f.b == 8 and (le(f.b, 1, 2) == 0x8130 or le(f.b, 1, 2) == 0x8250) end,
                          math.min(hb.t, rp and rp.t or hb.t))
      if check(em and rp, ("rig kill: node %d: no EMCY 0x8130/0x8250 after the host's last frames"):format(n)) then
        local code = le(em.b, 1, 2)
        local dt = em.t - (code == 0x8250 and rp.t or hb.t)
        check(dt >= CONSUMER - SKEW and dt <= CONSUMER + PERIOD + SLACK,
              ("rig kill: node %d: EMCY 0x%04X %.3f s after the host's last %s (configured %.3f s, period 0.020 s, slack %.2f)"):format(n, code, dt,
                code == 0x8250 and "RPDO" or "heartbeat", CONSUMER, SLACK))
        print(("rig kill: node %d stopped by itself: EMCY 0x%04X %.3f s after the host's last %s"):format(n, code, dt,
              code == 0x8250 and "RPDO" or "heartbeat"))
      end
      stopped_state(fs, n, "rig kill")
    end
  end
end
for _, sig in ipairs{"term", "hup", "quit"} do
  local what = "SIG" .. sig:upper()
  local fs = frames("rig" .. sig)
  local rc = tonumber(read(sig .. ".rc") or "")
  check(rc and rc ~= 124, ("%s: prsh did not exit by itself (status %s)"):format(what, tostring(rc)))
  check(not read(sig .. ".returned"), what .. ": the run returned to the script instead of ending the process")
  local first_rpdo = first_of(fs, function(f) return f.id == 0x201 end)
  for n = 1, 3 do
    local qs = first_rpdo and host_quick_stop(fs, n, first_rpdo.t)
    check(qs, ("%s: no quick stop from the host to node %d on the wire"):format(what, n))
    stopped_state(fs, n, what)
  end
  -- the log so far, in the run directory, named for the signal
  local p = io.popen("ls " .. dir .. "/runs-" .. sig .. "/ 2>/dev/null")
  local files = p:read("a")
  p:close()
  local name = files:match("[^\n]*" .. what .. "[^\n]*%.csv")
  if check(name, ("%s: no log named for the signal in runs-%s/ (%s)"):format(what, sig, files:gsub("\n", " "))) then
    local rows = 0
    for _ in io.lines(dir .. "/runs-" .. sig .. "/" .. name) do rows = rows + 1 end
    check(rows > 25, ("%s: the log %s has %d lines: a run of 1 s at 20 ms has 50 rows"):format(what, name, rows))
    print(("%s: quick stop on the wire, log %s with %d lines"):format(what, name, rows))
  end
end

-- ---- the rig: os.exit with the drives enabled, the shell closed mid-run --
local function run_log(sub, pat, min_rows, what)
  local p = io.popen("ls " .. dir .. "/" .. sub .. "/ 2>/dev/null")
  local files = p:read("a")
  p:close()
  local name = files:match("[^\n]*" .. pat .. "%.csv")
  if check(name, ("%s: no log *%s.csv in %s/ (%s)"):format(what, pat, sub, files:gsub("\n", " "))) then
    local rows = 0
    for _ in io.lines(dir .. "/" .. sub .. "/" .. name) do rows = rows + 1 end
    check(rows > min_rows, ("%s: the log %s has %d lines, want > %d"):format(what, name, rows, min_rows))
    return name, rows
  end
end
do
  local fs = frames("rigexit")
  local rc = tonumber(read("exit.rc") or "")
  check(rc == 3, ("os.exit: prsh's exit status %s, want 3 (os.exit(3))"):format(tostring(rc)))
  check(read("exit.ran"), "os.exit: the run before it did not return")
  for n = 1, 3 do stopped_state(fs, n, "os.exit") end
  -- enabled until the exit: after the host's last RPDO enabling operation (controlword 0x000F), its
  -- next controlword to each drive (RPDO or SDO 0x6040) takes it out of operation enabled
  local cw_of = function(f, n)
    if f.id == 0x200 + n and #f.b >= 2 then return le(f.b, 1, 2) end
    if f.id == 0x600 + n and #f.b == 8 and f.b[1] == 0x2B and le(f.b, 2, 2) == 0x6040 then return le(f.b, 5, 2) end
  end
  for n = 1, 3 do
    local last_on = last_of(fs, function(f) local cw = cw_of(f, n); return cw and cw & 0x0F == 0x0F end)
    local off = last_on and first_of(fs, function(f) local cw = cw_of(f, n); return cw and cw & 0x0F ~= 0x0F end, last_on.t)
    check(off, ("os.exit: no controlword from the host taking node %d out of operation enabled at the exit"):format(n))
  end
  local name, rows = run_log("runs-exit", "exit", 50, "os.exit") -- 2 s at 20 ms: 100 rows
  if name then print(("os.exit: status 3, drives stopped, log %s with %d lines"):format(name, rows)) end
end
do
  local fs = frames("rigclose")
  local rc = tonumber(read("close.rc") or "")
  check(rc == 0, ("shell closed: prsh's exit status %s, want 0 (end of input)"):format(tostring(rc)))
  check(read("close.ran"), "shell closed: the run did not go on to its end after the input closed: " .. tostring(read("prsh-rigclose.err")))
  for n = 1, 3 do stopped_state(fs, n, "shell closed") end
  local name, rows = run_log("runs-close", "close", 100, "shell closed") -- 3 s at 20 ms: 150 rows
  local err = read("prsh-rigclose.err") or ""
  check(err:find("drives disabled", 1, true) and err:find("close.csv", 1, true), "shell closed: prsh did not say it disabled the drives and where the log is: " .. err)
  if name then print(("shell closed mid-run: the run ended, drives disabled, log %s with %d lines"):format(name, rows)) end
end

-- ---- the rig: foreign traffic ------------------------------------------
do
  local fs = frames("rigforeign")
  local txt = read("foreign.txt") or ""
  print("foreign: " .. txt:gsub("\n", "\n foreign: "))
  -- a run that stopped for another reason before the foreign frame came did not test it: said so
  local function before(what, id, data)
    local f = first_of(fs, function(f) return f.id == id and (not data or f.data == data) end)
    local line = txt:match(what .. ": rows=%d+ kind=[^\n]*") or ""
    local t = tonumber(line:match("stopped at t = ([%d.]+) s") or "")
    return f and t and (" (it stopped at t = %.2f s into the run for another reason, below)"):format(t) or ""
  end
  check(txt:find("rpdo: rows=%d+ kind=foreign_master"), "foreign: a stray RPDO did not stop the run as a foreign master" .. before("rpdo", 0x201, "0F0034120000") .. ": " .. txt)
  check(txt:find("sync: rows=%d+ kind=foreign_master"), "foreign: a second SYNC producer did not stop the run as a foreign master: " .. txt)
  check(txt:find("flood: rows=%d+ kind="), "foreign: the run under a flood did not return: " .. txt)
  check(not txt:find("re-enable failed", 1, true), "foreign: the rig did not recover after the stop: " .. txt)
  local stray = first_of(fs, function(f) return f.id == 0x201 and f.data == "0F0034120000" end)
  if check(stray, "foreign: the stray RPDO is not in the capture") then
    for n = 1, 3 do
      local qs = host_quick_stop(fs, n, stray.t)
      check(qs and qs.t - stray.t < 1.0, ("foreign: node %d: no quick stop within 1 s of the stray RPDO"):format(n))
    end
  end
end

-- ---- the rig: link down and up -----------------------------------------
do
  local fs = frames("riglink")
  local txt = read("link-rig.txt") or ""
  print("rig link: " .. txt:gsub("\n", " "))
  check(txt:find("kind=link") or txt:find("kind=missed_tpdo") or txt:find("kind=heartbeat"), "rig link: the run's stop kind: " .. txt)
  check(txt:find("status_ok=true", 1, true), "rig link: rig:status failed after the link came back: " .. txt)
  check(not txt:find("operation_enabled", 1, true), "rig link: an axis still enabled after the link came back: " .. txt)
  for n = 1, 3 do stopped_state(fs, n, "rig link") end
  -- rig:status after the link came back tells the truth: the statusword it reports is one the drive
  -- sent in an SDO answer (before the cut they were all 0x0237, operation enabled), and its retry
  -- confirmed every axis
  for n = 1, 3 do
    local sw = tonumber(txt:match("sw" .. n .. "=(%-?%d+)") or "")
    if check(sw and sw >= 0, ("rig link: rig:status gave no statusword for axis %d: %s"):format(n, txt)) then
      local seen = false
      for _, a in ipairs(answers(fs, n, 0x6041, 0)) do seen = seen or a.v == sw end
      check(seen, ("rig link: rig:status said axis %d has statusword 0x%04X, which node %d never answered"):format(n, sw, n))
    end
  end
  check(txt:find("unconfirmed=0", 1, true), "rig link: the stop still unconfirmed after rig:status with the link back: " .. txt)
end

kit.done()
