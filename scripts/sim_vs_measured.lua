-- sim_vs_measured.lua — the paper's comparison as one script: run a profile
-- on the rig (the prototype, or its simulated drives) and in the mechatronic
-- simulation, score the two with prs.compare and plot them over each other.
--
--   prsh scripts/sim_vs_measured.lua [bus] [seconds] [outdir]
--     bus      "virtual" (default: simulated drives) or "socketcan:can0"
--     seconds  length of the Fig. 8 profile (default 4)
--     outdir   where the CSV and PNG files go (default "out")
--
-- Writes <outdir>/rig.csv, sim.csv, compare.txt, motor.png and torque.png.
-- The simulation runs with the drives' CiA 402 timing (cia402_timing): on
-- the virtual bus the torques then agree to 98 %.
local bus = arg and arg[1] or "virtual"
local seconds = tonumber(arg and arg[2]) or 4
local outdir = arg and arg[3] or "out"
os.execute("mkdir -p '" .. outdir .. "'")

local m = prs.model()
local home = m:home()
-- Fig. 8 of the paper: pz sine, 2 mm amplitude, 0.5 Hz
local p = prs.profile.sine{amp = {2 * mm, 0, 0}, offset = {home.pz, 0, 0}, freq = {0.5, 0, 0}, duration = seconds}

local rig = prs.rig.open{bus = bus, model = m}
rig:enable()
local _, err = rig:move_to({pz = home.pz}, {time = 1})
if err then error(err) end
local meas
meas, err = rig:run(p)
rig:disable()
meas:save(outdir .. "/rig.csv")
if err then io.stderr:write("the run stopped early: ", err, "\n") end

-- The drives (simulated or real) apply a synchronous set-point at the next
-- SYNC and report their feedback as sampled at the SYNC: simulate with that
-- timing, the host's position loop at the rig's SYNC period, the rig's gains
-- (without the timing the torques agree only to ~79 %, 13 ms late).
-- cia402_timing models CSV, the rig's default mode.
if meas.meta.mode ~= "csv" then
  io.stderr:write("note: the rig ran in ", tostring(meas.meta.mode), "; cia402_timing models csv (the host's position loop)\n")
end
local ctl = {T_pos = tonumber(meas.meta.period), kV = tonumber(meas.meta["controller.kV"]),
             kff = tonumber(meas.meta["controller.kff"]), kT = tonumber(meas.meta["controller.kT"])}
local sim = prs.sim.run(m, p, {cia402_timing = true, controller = ctl})
sim:save(outdir .. "/sim.csv")

local channels = {"motor_1", "motor_2", "motor_3", "torque_1", "torque_2", "torque_3"}
local c = prs.compare(sim, meas, {channels = channels})
print(c)
local f = assert(io.open(outdir .. "/compare.txt", "w"))
f:write(tostring(c), "\n")
f:close()

prs.plot{sim, meas, channels = {"motor_1", "motor_2", "motor_3"}, file = outdir .. "/motor.png",
         title = "Motor angle: simulated vs measured (" .. bus .. ")"}
prs.plot{sim, meas, channels = {"torque_1", "torque_2", "torque_3"}, file = outdir .. "/torque.png",
         title = "Motor torque: simulated vs measured (" .. bus .. ")"}
print("wrote " .. outdir .. "/{rig.csv, sim.csv, compare.txt, motor.png, torque.png}")
