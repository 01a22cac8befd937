-- sim_api.lua — prs.sim, prs.profile and m:check from Lua: results against
-- independent truths (IK amplitudes, a replayed log, a Lua function equal
-- to a C sine) and every error path naming what is wrong. Run by ctest
-- through prsh; any failed check makes the script exit non-zero.
local kit = dofile(arg[0]:match("^(.-tests)/[^/]+/[^/]+$") .. "/testkit.lua")("sim_api")
local check, near, fails = kit.check, kit.near, kit.fails

local m = prs.model()
local home = 77.2267 * mm

-- m:check
check(m:check{pz = m:home().pz} == true, "home passes")
local ok, why, det = m:check({pz = m:home().pz + 2*mm}, {s_max = 1*mm})
check(ok == false and #why == 3 and why[1]:find("stroke") and det[1].kind == "stroke" and det[1].axis == 1,
      "stroke refused with the reason: " .. tostring(why and why[1]))
near(det[1].limit, 1*mm, 0, "the limit is named")
ok, why, det = m:check{pz = 0.2}
check(not ok and det[1].kind == "reach" and why[1]:find("not reachable"), "unreachable: " .. tostring(why and why[1]))
ok, why, det = m:check({pz = m:home().pz, psi = 1*deg}, {alpha_max = 0.1*deg})
check(not ok and det[1].kind == "revolute", "revolute refused")
ok, why, det = m:check({pz = m:home().pz, psi = 1*deg, theta = 1*deg}, {beta_tors_max = 0.01*deg})
check(not ok and det[1].kind == "spherical_torsion", "torsion refused")
ok, why, det = m:check({pz = m:home().pz}, {cond_max = 1.2})
check(not ok and det[1].kind == "singularity" and det[1].value > 1.2, "singularity refused")
check(m:check(m:ik{pz = m:home().pz}) == true, "joint-space form")
fails("unknown limits parameter 'smax'", m.check, m, {pz = 0.078}, {smax = 1})
fails("unknown pose field 'tehta'", m.check, m, {pz = 0.078, tehta = 0})
fails("s (slider positions, m)", m.check, m, "home")

-- profiles: construction errors name the argument
fails("duration (s) is required", prs.profile.sine, {amp = {pz = 1*mm}, freq = 1})
fails("unknown option 'ampl'", prs.profile.sine, {ampl = 1, duration = 1})
fails("unknown axis key", prs.profile.sine, {amp = {z = 1}, duration = 1})
fails("amp.pz is not finite", prs.profile.sine, {amp = {pz = 0/0}, duration = 1})
fails("space = 'cartesian'", prs.profile.sine, {space = "cartesian", duration = 1})
fails("shape = 'cubic'", prs.profile.move, {to = {pz = 0.078}, shape = "cubic"})
fails("a jump is an infinite velocity", function()
  return prs.profile.dwell{at = {pz = 0.077}, duration = 1} .. prs.profile.dwell{at = {pz = 0.078}, duration = 1}
end)
fails("cannot open", prs.profile.csv, "/nonexistent.csv")
local a1 = prs.profile.dwell{at = {pz = 0.077}, duration = 1}
local cc = prs.profile.concat({a1, prs.profile.move{from = {pz = 0.077}, to = {pz = 0.078}, shape = "quintic", duration = 1}}, "ignored")
near(cc:duration(), 2, 1e-15, "concat of a table")
near(cc:eval(2).pz, 0.078, 1e-15, "concat ends at the move's end")
fails("element 2 is not a profile", prs.profile.concat, {a1, 3})

-- a profile's check names the time
local big = prs.profile.sine{amp = {pz = 8*mm}, freq = 0.5, duration = 2}
ok, why, det = big:check(m)
check(not ok, "8 mm refused")
local found
for i, d in ipairs(det) do if d.kind == "stroke" then found = d end end
check(found and found.t > 0 and found.t < 0.5 and why[1]:find("^t = "), "stroke reason with its time")
fails("profile refused", prs.sim, m, big)

-- Fig. 8 through the binding, and determinism
local p = prs.profile.sine{amp = {pz = 2*mm}, freq = 0.5, duration = 2}
local L1, L2 = prs.sim(m, p), prs.sim.run(m, p)
check(#L1 == 4001, "rows at 0.5 ms")
local lo, hi = m:ik{pz = m:home().pz - 2*mm}, m:ik{pz = m:home().pz + 2*mm}
local expect = (hi[1] - lo[1]) / 2 * prs.sim.params().actuator.iR
local mn, mx = math.huge, -math.huge
for i = 1, #L1 do local v = L1:at(i, "motor_1"); mn = math.min(mn, v); mx = math.max(mx, v) end
near((mx - mn) / 2, expect, 0.02 * expect, "motor amplitude ~2.5 rad")
local same = true
for _, c in ipairs(L1:names()) do
  local a, b = L1:col(c), L2:col(c)
  for i = 1, #L1 do if a[i] ~= b[i] then same = false end end
end
check(same, "same inputs, same log")
check(L1.meta.coupling == "coupled" and L1.meta["controller.kV"] == "65", "metadata")

-- the model's own parameters reach the simulation (stiffer flexures, more force)
local m2 = prs.model{kr = 2 * m.params.kr, elastic = "paper"}
local L3 = prs.sim(m2, p)
check(L3.meta["model.kr"] == tostring(2 * m.params.kr) or tonumber(L3.meta["model.kr"]) == 2 * m.params.kr, "model.kr in meta")
check(L3.meta["model.elastic"] == "paper", "elastic convention passed")
local f1, f3 = 0, 0
for i = 1, #L1 do f1 = math.max(f1, math.abs(L1:at(i, "force_1"))); f3 = math.max(f3, math.abs(L3:at(i, "force_1"))) end
check(f3 > 1.5 * f1, ("stiffer model needs more force (%g vs %g N)"):format(f3, f1))
fails("prs.model expected", prs.sim, {}, p)

-- a Lua function profile equals the C sine it computes
local f = prs.profile.fn(function(t) return m:home().pz + 2*mm * math.sin(2 * math.pi * 0.5 * t), 0, 0 end,
                         {duration = 2})
local Lf = prs.sim(m, f)
local worst = 0
for i = 1, #L1, 7 do worst = math.max(worst, math.abs(Lf:at(i, "motor_2") - L1:at(i, "motor_2"))) end
check(worst < 1e-9, "function profile = sine profile (" .. worst .. " rad)")
local bad = prs.profile.fn(function(t) if t > 0.3 then error("no more data") end return m:home().pz, 0, 0 end,
                           {duration = 1})
fails("no more data", prs.sim, m, bad, {check = false})
fails("t = 0.3", prs.sim, m, bad, {check = false})

-- a log replays as a profile: identical commands at the sampling instants
local tmp = os.tmpname()
L1:save(tmp)
local rp = prs.profile.csv(tmp)
os.remove(tmp)
-- (the held command is a staircase between log rows, which the check
-- rightly calls jerky; the loop samples it only at the steps' instants)
check(not rp:check(m), "a staircase is refused by the acceleration check")
local Lr = prs.sim(m, rp, {check = false})
worst = 0
for i = 1, #L1, 3 do worst = math.max(worst, math.abs(Lr:at(i, "motor_3") - L1:at(i, "motor_3"))) end
check(worst < 1e-9, "replayed log gives the same motion (" .. worst .. " rad)")

-- a profile sampled as a log
local S = p:sample(1*ms)
check(#S == 2001 and S:has("pz_cmd") and S.meta.profile:find("sine"), "p:sample rows and columns")
near(S:at(501, "pz_cmd"), p:eval(0.5).pz, 0, "p:sample values")
local J = prs.profile.dwell{space = "joint", at = {1*mm, 1*mm, 1*mm}, duration = 0.01}:sample(1*ms)
check(J:has("s_cmd_3") and #J == 11, "joint profile sample")
fails("dt (s) must be > 0", p.sample, p, -1)
-- the options of p:sample, p:check, multisine components and prs.log.delay
-- are name tables (prs_check_opts_table, prs_sine_comp_table, ...): typos
-- list the known keys, types and ranges are refused with the option's name
fails("p:sample: unknown option 'max_sample' (known: max_samples)", p.sample, p, 1*ms, {max_sample = 10})
fails("p:sample: max_samples = -1 is outside 0..", p.sample, p, 1*ms, {max_samples = -1})
fails("p:check: unknown option 'step' (known: dt max_samples)", p.check, p, m, nil, {step = 1*ms})
fails("p:check: dt = -0.001 is outside 0..", p.check, p, m, nil, {dt = -1*ms})
fails("p:check: dt must be a number (s), got string", p.check, p, m, nil, {dt = "1 ms"})
fails("p:check: options must be a table, got number", p.check, p, m, nil, 5)
check(p:check(m, nil, {dt = 0, max_samples = 0}) == p:check(m), "p:check: dt = 0, max_samples = 0 are the defaults")
fails("prs.profile.multisine: unknown component parameter 'frq' (known: amp freq phase axis)", prs.profile.multisine,
      {components = {{axis = "pz", amp = 1*mm, frq = 1}}, duration = 1})
fails("prs.profile.multisine: component.amp must be a number (profile units), got string", prs.profile.multisine,
      {components = {{axis = "pz", amp = "1 mm", freq = 1}}, duration = 1})
fails("prs.log.delay: unknown option 'maxwork' (known: max_work)", prs.log.delay, {1, 2, 3}, {1, 2, 3}, 1e-3, nil, {maxwork = 1})
fails("prs.log.delay: max_work must be a number, got boolean", prs.log.delay, {1, 2, 3}, {1, 2, 3}, 1e-3, nil, {max_work = true})

-- options are checked
fails("unknown option 'controler'", prs.sim, m, p, {controler = {}})
fails("unknown controller parameter 'kv'", prs.sim, m, p, {controller = {kv = 1}})
fails("coupling = 'loose'", prs.sim, m, p, {coupling = "loose"})
fails("not an integer multiple", prs.sim, m, p, {h = 0.3*ms})
fails("actuator parameter kt", prs.sim, m, p, {actuator = {kt = -1}})
local Ld = prs.sim(m, p, {coupling = "decoupled", actuators = {{kt = 0.2}, {}, {}}})
check(Ld.meta["actuator1.kt"] == "0.20000000000000001" and Ld.meta.coupling == "decoupled", "per-axis actuators")

-- bandwidth and frequency response
local bw = prs.sim.bandwidth(m)
check(bw.pz > 5 and bw.pz < 50 and bw.gain0.pz < 1, "bandwidth " .. bw.pz)
local fr = prs.sim.freqresp(m, {f = {1, 10, 50}})
check(#fr == 3 and fr:has("mag_pz") and fr:has("phase_theta"), "frequency-response log")
check(fr:at(3, "mag_pz") < fr:at(1, "mag_pz") - 3, "rolls off")
fails("method must be", prs.sim.bandwidth, m, {method = "guess"})

-- documented
for _, n in ipairs{"prs.sim.run", "prs.sim.bandwidth", "prs.sim.freqresp", "prs.profile.sine", "m:check", "p:check"} do
  local name, sig, doc = prs.doc(n)
  check(name == n and sig and doc and #doc > 20, "documented: " .. n)
end
check(prs.sim.describe():find("ASSUMED"), "kt marked assumed in help")

-- the decoupled scheme with a stiff belt (kt = 10 N m/rad) diverges: an
-- error that says so and what steps it, not the direct kinematics' alone;
-- the coupled plant and the smaller step it names agree on the torque
do
  local p8 = prs.profile.sine{amp = {pz = 2*mm}, freq = 0.5, duration = 4}
  local act = prs.sim.params().actuator
  act.kt = 10
  -- refused at init (no "t = " of a step: before the first), with the fix;
  -- without the check this run diverged at t = 1.16 s
  local ok, e = pcall(prs.sim, m, p8, {actuator = act, check = false, metrics_only = true, coupling = "decoupled"})
  e = tostring(e)
  check(not ok and e:find("decoupled plant's step h = 0.0005 s is not stable", 1, true) and not e:find(": t = %d")
        and e:find('coupling = "coupled"', 1, true), "decoupled, stiff belt: " .. e)
  local hint = tonumber(e:match("h <= ([%d.e%-]+) s"))
  check(hint and hint < 1e-4, "a step is advised: " .. e)
  local c = prs.sim(m, p8, {actuator = act, check = false, metrics_only = true})
  local d = prs.sim(m, p8, {actuator = act, check = false, metrics_only = true, coupling = "decoupled", h = hint})
  near(d.torque_rms_1, c.torque_rms_1, 1e-4 * c.torque_rms_1, "decoupled at the advised h agrees with coupled")
  -- the silently wrong case: kt = 1.5 ran to the end 734 % off in torque RMS
  act.kt = 1.5
  ok, e = pcall(prs.sim, m, p8, {actuator = act, check = false, metrics_only = true, coupling = "decoupled"})
  check(not ok and tostring(e):find("not stable", 1, true), "decoupled, kt = 1.5: " .. tostring(e))
  -- not every stiff belt: kt = 100 holds at 0.5 ms and agrees with coupled
  act.kt = 100
  c = prs.sim(m, p8, {actuator = act, check = false, metrics_only = true})
  d = prs.sim(m, p8, {actuator = act, check = false, metrics_only = true, coupling = "decoupled"})
  near(d.torque_rms_1, c.torque_rms_1, 1e-4 * c.torque_rms_1, "decoupled, kt = 100 at 0.5 ms, agrees with coupled")
end

kit.done()
