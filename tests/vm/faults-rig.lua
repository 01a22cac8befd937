-- faults-rig.lua SCENARIO — the rig's side of vm_faults (prs.rig on
-- socketcan:vcan0 against prsh-drivesim, the protection configured by
-- rig:enable): a run of a few seconds during which the guest script
-- (faults-guest.sh) brings the fault, told when by files in $VM_OUT:
--   kill          the guest kills this process with SIGKILL mid-run
--   term, hup, quit  the guest sends SIGTERM / SIGHUP / SIGQUIT mid-run:
--                 quick stop, disable, the log so far in $PRSH_RUN_DIR
--   exit          os.exit(3) with the drives enabled, holding, right after a
--                 run (no Lua runs during a run, so this is as close to
--                 mid-run as os.exit gets): quick stop, disable, the run's log
--   close         an interactive prsh (`prsh -i`) fed by a pipe that the
--                 guest closes mid-run, as an ssh session or a here-document
--                 ends: the run goes on to its end (input is read between
--                 commands), then end of input closes the shell and the
--                 rig's __gc disables the drives and writes the log
--   foreign       three runs, each met by foreign traffic: a stray RPDO for
--                 node 1, a second SYNC producer, a flood of frames; what
--                 each run returned goes to foreign.txt
--   link          the link goes down for 1 s mid-run; the rig's report and
--                 its retry after the link is back go to link-rig.txt
-- Timing as vm-rig.lua (20 ms period, wide windows for the emulated CPU);
-- the drives' consumer time and RPDO deadline at 1000 ms (50 periods): a
-- stall of the emulated guest on a loaded host must not pass for a dead
-- host (500 ms tripped during enable on a host loaded 7 times over).
local scen = assert(arg[1], "usage: faults-rig.lua kill|term|hup|quit|exit|close|foreign|link")
local out = os.getenv("VM_OUT") or "."
local function note(name, text)
  local f = assert(io.open(out .. "/" .. name, "w"))
  f:write(text or "", "\n")
  f:close()
end

local m = prs.model()
local home = m:home()
-- max_missed 25: half a second of missing feedback at most (50, as vm-rig.lua, let a starved run hold
-- a velocity command for 1 s, until the drives' 0x607D limits stopped it: EMCY 0x8612)
rig = prs.rig.open{bus = "socketcan:vcan0", model = m, period = 20 * ms, kV = 15, fe_window = 6, max_missed = 25,
                         tpdo_window = 0.8, sdo_timeout = 2, hb_timeout = 1.5, host_hb_ms = 20, drive_hb_timeout_ms = 1000,
                         rpdo_timeout_ms = 1000, stop_timeout = 2}
rig:enable()
rig:home{method = 37}
local function profile(duration)
  return prs.profile.sine{amp = {1 * mm, 0, 0}, offset = {home.pz, 0, 0}, freq = {0.5, 0, 0}, duration = duration}
end
-- one run, announced by NAME.go (the guest then waits for its first RPDO)
local function run(name, duration, from_stop)
  if from_stop then
    -- from where the last stop left the axes to the profile's start (a run refuses a jump)
    local _, err = rig:move_to({pz = home.pz}, {time = 0.5})
    if err then error(name .. ": move_to the start: " .. tostring(err)) end
  end
  note(name .. ".go")
  local lg, err, kind = rig:run(profile(duration))
  return lg, err, kind
end

if scen == "kill" or scen == "term" or scen == "hup" or scen == "quit" then
  local lg, err, kind = run(scen, 8)
  -- reached only if the signal did not end the process (it must: the guest checks)
  note(scen .. ".returned", ("rows=%d\nerr=%s\nkind=%s"):format(lg and #lg or -1, tostring(err), tostring(kind)))
elseif scen == "exit" then
  local lg, err, kind = run("exit", 2)
  note("exit.ran", ("rows=%d\nerr=%s\nkind=%s"):format(lg and #lg or -1, tostring(err), tostring(kind)))
  -- a run that a starved guest stopped by itself left the drives disabled: enabled again, so that
  -- os.exit meets what it must handle (the log kept is still that run's)
  if err then rig:enable() end
  os.exit(3)
elseif scen == "close" then
  local lg, err, kind = run("close", 3)
  note("close.ran", ("rows=%d\nerr=%s\nkind=%s"):format(lg and #lg or -1, tostring(err), tostring(kind)))
  if err then rig:enable() end -- as for exit: the end of input must meet an enabled rig
  return -- the rig stays open and enabled: the end of input closes the shell
elseif scen == "foreign" then
  local res = {}
  for k, what in ipairs{"rpdo", "sync", "flood"} do
    local ok, lg, err, kind = pcall(run, "foreign-" .. what, 6, k > 1)
    if ok then
      res[#res + 1] = ("%s: rows=%d kind=%s err=%s"):format(what, lg and #lg or -1, tostring(kind), (tostring(err):gsub("\n", " ")))
    else
      res[#res + 1] = ("%s: failed: %s"):format(what, (tostring(lg):gsub("\n", " ")))
    end
    note("foreign.txt", table.concat(res, "\n")) -- as it goes: a later failure keeps the earlier results
    note("foreign-" .. what .. ".done")
    if k < 3 then
      -- the guest's burst is over before the rig goes on: frames of it still coming would stop the
      -- next move (ordered by what the guest did, not by a sleep)
      local t0 = os.time()
      local function sent() local f = io.open(out .. "/foreign-" .. what .. ".sent"); if f then f:close() end; return f ~= nil end
      while not sent() and os.time() - t0 < 120 do os.execute("sleep 0.05") end
      local eok, e = pcall(rig.enable, rig) -- the rig recovers after a stop
      res[#res + 1] = ("%s: re-enable %s %s"):format(what, eok and "ok" or "failed", eok and "" or tostring(e))
    end
  end
  note("foreign.txt", table.concat(res, "\n"))
elseif scen == "link" then
  local lg, err, kind = run("link", 8)
  local lines = {("rows=%d\nkind=%s\nerr=%s"):format(lg and #lg or -1, tostring(kind), tostring(err))}
  note("link.stopped")
  -- after the link is back: the next rig call retries the unconfirmed stop and reports
  local t0 = os.time()
  local function up() local f = io.open(out .. "/link.up"); if f then f:close() end; return f ~= nil end
  while not up() and os.time() - t0 < 60 do os.execute("sleep 0.05") end
  os.execute("sleep 0.5")
  local ok, st = pcall(rig.status, rig)
  lines[#lines + 1] = ("status_ok=%s"):format(tostring(ok))
  if ok then
    for i = 1, 3 do lines[#lines + 1] = ("axis%d=%s sw%d=%d"):format(i, tostring(st[i].state), i, st[i].statusword or -1) end
    lines[#lines + 1] = ("unconfirmed=%s"):format(st.unconfirmed and #st.unconfirmed or 0)
  else
    lines[#lines + 1] = "status_err=" .. tostring(st)
  end
  note("link-rig.txt", table.concat(lines, "\n"))
end
rig:close()
