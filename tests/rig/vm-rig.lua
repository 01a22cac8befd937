-- vm-rig.lua — the lab session on a real kernel bus (inside the VM, against
-- prsh-drivesim on vcan0): enable, home, move, run Fig. 8, record; then a
-- second run during which an EMCY arrives from outside (cansend) and must
-- quick-stop the rig with the log kept. Logs go to $VM_OUT for the host.
local out = os.getenv("VM_OUT") or "."
local m = prs.model()
local home = m:home()
local iR = 2 * math.pi * 14 / 0.07
-- homing (method 37, the current position) makes where prsh-drivesim
-- stands the drive's zero, and the rig's convention is that this zero is
-- the model's home (prs_rig.h): no encoder offset to give
-- qemu emulates the CPU in software (no KVM): a 20 ms period, a wide TPDO
-- window and SDO timeout leave room for a guest that runs several times
-- slower than the lab PC, and stalls for whole tenths of a second when the
-- host is busy (at 5 ms it runs, but skips 10-30 cycles per 3 s and the fit
-- to the simulation drops to 84-97%); the host position loop k_V is lowered to keep k_V T = 0.3 as
-- at 5 ms with Table 1 (a sampled P loop at 20 ms with k_V = 65 is unstable)
local rig = prs.rig.open{bus = "socketcan:vcan0", model = m, period = 20 * ms, kV = 15, fe_window = 6,
                         max_missed = 50, tpdo_window = 0.8, sdo_timeout = 2, hb_timeout = 1.5,
                         -- the drives' own watchdogs, with room for the emulated CPU's stalls
                         host_hb_ms = 100, drive_hb_timeout_ms = 1500, rpdo_timeout_ms = 1000, stop_timeout = 2}
print(rig)
rig:enable()
rig:home{method = 37}
local lg, err = rig:move_to({pz = home.pz}, {time = 0.5})
if err then error(err) end
local p = prs.profile.sine{amp = {2 * mm, 0, 0}, offset = {home.pz, 0, 0}, freq = {0.5, 0, 0}, duration = 3}
local log
log, err = rig:run(p)
log:save(out .. "/fig8.csv")
if err then error("fig8 run: " .. err) end
-- simulated versus measured: the simulation with the same control (k_V,
-- a 20 ms position loop), scored by prs.compare
local sim = prs.sim.run(m, p, {controller = {kV = 15, T_pos = 20 * ms}})
-- aligned: the emulated guest can stall a cycle or two at the run's start,
-- which delays the whole measured motion (a CI run: 29 ms, raw fit 87 %);
-- the host checks the fit after that one common delay and bounds the delay
local c = prs.compare(sim, log, {channels = {"motor_1", "motor_2", "motor_3"}, align = true})
local cf = assert(io.open(out .. "/compare.txt", "w"))
cf:write(tostring(c), "\n")
for i = 1, 3 do cf:write(("fit_motor_%d %.3f\nraw_fit_motor_%d %.3f\n"):format(i, c.channels[i].fit, i, c.channels[i].fit_raw)) end
cf:write(("delay %.6f\naligned %s\n"):format(c.delay, tostring(c.aligned)))
cf:close()
print(c)
local st = rig:stats()
print(("fig8: %d samples; jitter p50 %.0f us p99 %.0f us max %.0f us; missed cycles %d, missed TPDOs %d"):format(
  #log, st.jitter.p50 * 1e6, st.jitter.p99 * 1e6, st.jitter.max * 1e6, st.missed_cycles, st.missed_tpdo))
-- the EMCY: node 2, 0x2310 overcurrent, sent by cansend after 50 SYNCs (1 s)
assert(os.execute("(candump -n 50 vcan0,080:C00007FF >/dev/null && cansend vcan0 082#1023020000000000) &"))
os.execute("sleep 0.3") -- candump registers its filter
log, err = rig:run(p)
log:save(out .. "/emcy.csv")
print("second run: " .. tostring(err))
local f = assert(io.open(out .. "/emcy.txt", "w"))
f:write(tostring(err), "\n", #log, "\n")
f:close()
local s = rig:status()
for i = 1, 3 do print(("axis %d: %s"):format(i, s[i].state)) end
rig:close()
