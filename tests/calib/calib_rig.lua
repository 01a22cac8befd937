-- calib_rig.lua — the calibration routine end to end on the simulated rig
-- recovers a hidden as-built geometry (scripts/calibrate.lua rig): the
-- truth is the rig's plant, which the identification never sees; it only
-- gets the encoders (belt-corrected) and rig:measure()'s noisy poses.
local kit = dofile(arg[0]:match("^(.-tests)/[^/]+/[^/]+$") .. "/testkit.lua")("calib_rig")
local check = kit.check
local script = arg[1]
local function run(...)
  arg = {[0] = script, ...}
  return dofile(script)
end

-- 1. hidden geometry (random 0.1-0.5 mm, 0.1-0.5 deg on all 33 parameters)
local out = os.tmpname()
local r = run("rig", "virtual", out, "seed=1", "n=30", "held=10")
check(r and r.report, "the rig mode returned no result")
local rep = r.report
check(rep.rank == 33 and #rep.null == 0, "all 33 geometric parameters identifiable")
-- the estimates against the hidden truth, in their reported standard deviations
-- (33 normalised errors: RMS near 1, none beyond 4)
check(r.zrms < 1.5, ("RMS of (recovered - hidden)/std = %.2f, not honest"):format(r.zrms))
check(r.worst < 4, ("largest |recovered - hidden|/std = %.2f"):format(r.worst))
-- the held-out configurations: before far above the noise, after at it
for _, c in ipairs{"px", "py", "pz", "psi", "theta", "phi"} do
  check(r.before[c] > 50 * r.sg[c], ("%s before %.3g is not far above sigma %.3g"):format(c, r.before[c], r.sg[c]))
  check(r.after[c] < 3 * r.sg[c], ("%s after %.3g above 3 sigma %.3g"):format(c, r.after[c], r.sg[c]))
end
for _, c in ipairs{"px", "py", "pz"} do
  check(r.after[c] < 3 * 1e-6, ("%s after %.3g above 3x the instrument's 1 um"):format(c, r.after[c]))
end
-- the file is written and loads into the calibrated machine
local cal = prs.model{calibration = out}
check(math.abs(cal.geometry.L[1] - r.cal.geometry.L[1]) < 1e-9, "the saved file is the calibration")
os.remove(out)

-- 2. the machine's transmission too (scripts/calibrate.lua hidden=scale: the
-- plant's i_R of each axis is off by 0.5-1 %, a belt pitch or gear ratio the
-- drawing does not have; the rig and the identification keep the nominal
-- i_R). With all 36 free the scales are estimated honestly but poorly in
-- this workspace (their standard deviations are 8-20 %, measured): the
-- normalised errors of all 36, scales included, have an RMS near 1.
local function scales(rr)
  local t = {}
  for i = 1, 3 do
    local k = "scale" .. i
    t[i] = {est = rr.report.values[k] - rr.report.initial[k], std = rr.report.std[k], truth = rr.hidden_scale[i] - 1}
  end
  return t
end
local rj = run("rig", "virtual", out, "seed=1", "n=30", "held=10", "hidden=geometry,scale", "free=geometry,scale",
  "scale_error=0.01")
check(rj.report.rank == 36 and #rj.report.null == 0, "36 parameters identifiable")
check(rj.zrms < 1.5, ("geometry and scales: RMS of (recovered - hidden)/std = %.2f, not honest"):format(rj.zrms))
check(rj.worst < 4, ("geometry and scales: largest |recovered - hidden|/std = %.2f"):format(rj.worst))
for i, sc in ipairs(scales(rj)) do
  check(math.abs(sc.truth) >= 0.005 and math.abs(sc.truth) <= 0.01, "the hidden scale error is 0.5-1 %")
  check(math.abs(sc.est - sc.truth) < 4 * sc.std, ("scale%d: %.4f against the hidden %.4f, std %.4f"):format(i, sc.est, sc.truth, sc.std))
  check(sc.std > 0.02, ("scale%d: std %.4f: jointly with the geometry the scales are weak here (doc/calibration.md)"):format(i, sc.std))
end
for _, c in ipairs{"px", "py", "pz", "psi", "theta", "phi"} do
  check(rj.after[c] < 3 * rj.sg[c], ("geometry and scales: %s after %.3g above 3 sigma %.3g"):format(c, rj.after[c], rj.sg[c]))
end

-- 3. the scales with the geometry fixed (free=offset,scale; the plant's
-- geometry is Table 1's): the 0.5-1 % transmission errors are found to
-- about 5e-5 (the standard deviation: 47-50 ppm, from the encoders' 0.33 um
-- after the belt correction and the instrument's noise); each within 3
-- standard deviations and 150 ppm of the truth it was never given
local rs = run("rig", "virtual", out, "seed=1", "n=30", "held=10", "hidden=scale", "free=offset,scale", "scale_error=0.01")
check(rs.report.rank == 6, "offsets and scales identifiable with the geometry fixed")
for i, sc in ipairs(scales(rs)) do
  print(("scale%d: hidden %+.0f ppm, recovered %+.0f +- %.0f ppm"):format(i, sc.truth * 1e6, sc.est * 1e6, sc.std * 1e6))
  check(sc.std < 60e-6, ("scale%d: std %.3g, not ~5e-5"):format(i, sc.std))
  check(math.abs(sc.est - sc.truth) < 3 * sc.std and math.abs(sc.est - sc.truth) < 150e-6,
    ("scale%d: %.6f against the hidden %.6f (std %.2g)"):format(i, sc.est, sc.truth, sc.std))
end
-- no systematic left: over seeds 1-5 (15 scales) the mean of recovered -
-- hidden is within 50 ppm of 0 and the normalised errors have an RMS below
-- 1.5 (measured: +24 ppm, 0.84). The encoders read during the hold, before
-- the instrument (a second move_to averaged over its second half: the
-- sliders still moving), gave +84 ppm with the encoders' 1 um, +0.9 sigma
-- each (doc/calibration.md).
do
  local sum, z2, n, other = 0, 0, 0, os.tmpname() -- out keeps seed 1's calibration for 4.
  for seed = 1, 5 do
    local rr = seed == 1 and rs or run("rig", "virtual", other, "seed=" .. seed, "n=30", "held=10", "hidden=scale",
      "free=offset,scale", "scale_error=0.01")
    for _, sc in ipairs(scales(rr)) do sum, z2, n = sum + (sc.est - sc.truth), z2 + ((sc.est - sc.truth) / sc.std) ^ 2, n + 1 end
  end
  os.remove(other)
  print(("scales over seeds 1-5: recovered - hidden %+.1f ppm on average, normalised RMS %.2f"):format(sum / n * 1e6,
    math.sqrt(z2 / n)))
  check(math.abs(sum / n) < 50e-6, ("the scales are %+.1f ppm off on average over 5 seeds: a systematic"):format(sum / n * 1e6))
  check(math.sqrt(z2 / n) < 1.5, ("the scales' normalised errors have an RMS of %.2f"):format(math.sqrt(z2 / n)))
end
-- enc_sigma is what the encoders do: the script measures the belt-corrected
-- encoders against the plant's true sliders (which the fit never sees)
for name, rr in pairs{geometry = r, ["geometry and scales"] = rj, scales = rs} do
  check(rr.enc_rms > 0.7 * rr.enc_sigma and rr.enc_rms < 1.4 * rr.enc_sigma, ("%s: the encoders read the plant's sliders to "
    .. "%.2f um RMS, enc_sigma says %.2f um"):format(name, rr.enc_rms * 1e6, rr.enc_sigma * 1e6))
end
for _, c in ipairs{"px", "py", "pz", "psi", "theta", "phi"} do
  check(rs.before[c] > 3 * rs.sg[c] or c == "px" or c == "py" or c == "phi",
    ("scales: %s before %.3g is not above the noise %.3g"):format(c, rs.before[c], rs.sg[c]))
  check(rs.after[c] < 3 * rs.sg[c], ("scales: %s after %.3g above 3 sigma %.3g"):format(c, rs.after[c], rs.sg[c]))
end

-- 4. the identified scales applied where the rig turns counts into s
-- (prs.calib.rig_options), on the machine of 3: its transmission is off on
-- every axis, scale1 included. The simulated drives count their encoders
-- as the machine does (sim.counts_per_rev, src/rig/rig_virtual.c), the
-- rig's counts_per_rev_i / scale_i is only the host's conversion, so with
-- the scales applied the rig reads the plant's true sliders to within what
-- the calibration states, per axis: slider = offset_i + scale_i x the
-- belt-corrected encoder (doc/calibration.md), which in the applied rig's
-- own units is offset_i + s_enc_i - scale_i x the belt's stretch. Without
-- them it misreads by the 0.6-0.7 % of the hidden transmission.
local m = prs.model()
local rig_settle = dofile(script:match("^(.*/)") .. "lib/rig_settle.lua") -- the encoders read as calibrate.lua reads them
local act = prs.sim.params().actuator
local cbelt = 1 / (act.kt * act.iR) -- m of belt stretch per N m of motor torque, in the nominal transmission
local plant_act = {}
for i = 1, 3 do plant_act[i] = {iR = act.iR / rs.hidden_scale[i]} end
local plant = prs.plant{model = m, actuators = plant_act} -- the machine calibrate.lua's part 3 hid
local rv, sd, rho = rs.report.values, rs.report.std, {}
for _, c in ipairs(rs.report.correlations) do rho[c.a .. "/" .. c.b], rho[c.b .. "/" .. c.a] = c.rho, c.rho end
-- the calibration's uncertainty of a slider it reads at encoder value e:
-- the encoders' own scatter (enc_sigma) and offset_i + scale_i e's
local function sigma(i, e)
  local so, sk = sd["offset" .. i], sd["scale" .. i]
  local r = rho["offset" .. i .. "/scale" .. i] or 0
  return math.sqrt(rs.enc_sigma ^ 2 + so ^ 2 + (e * sk) ^ 2 + 2 * e * r * so * sk)
end
local poses = {{pz = m:home().pz + 2 * mm, psi = 1.5 * deg, theta = -1 * deg},
               {pz = m:home().pz - 2 * mm, psi = -1 * deg, theta = 1.5 * deg},
               {pz = m:home().pz + 1 * mm, psi = -1.5 * deg, theta = -1.5 * deg}}
-- the largest |read - true| / sigma over the poses and axes, and the largest error (m)
local function slider_error(o, applied)
  local rig = prs.rig.open(o)
  rig:enable()
  local worst_z, worst = 0, 0
  for _, pose in ipairs(poses) do
    rig:move_to(pose, {time = 0.5})
    local rd = rig_settle.read(rig, pose)
    local truth = m:ik(rig:measure()) -- the plant's geometry is the model's here
    for i = 1, 3 do
      local k = applied and rv["scale" .. i] or 1
      local e = rd.enc[i] - k * rd.tau[i] * cbelt
      local s = (applied and rv["offset" .. i] or 0) + e
      local z = math.abs(s - truth[i]) / sigma(i, e / k)
      if applied then
        print(("  axis %d at %+.3f mm: read %+.3f um from the plant's slider, %.2f sigma (%.2f um)"):format(i, truth[i] / mm,
          (s - truth[i]) * 1e6, z, sigma(i, e / k) * 1e6))
      end
      worst_z, worst = math.max(worst_z, z), math.max(worst, math.abs(s - truth[i]))
    end
  end
  rig:close()
  return worst_z, worst
end
local z0, e0 = slider_error({model = m, plant = plant}, false)
local z1, e1 = slider_error(prs.calib.rig_options(rs.report, {model = m, plant = plant}), true)
print(("slider error: %.2f um (%.1f sigma) before applying the scales, %.2f um (%.2f sigma) after"):format(e0 * 1e6, z0, e1 * 1e6, z1))
check(z0 > 10, "the hidden transmission shows before the scales are applied")
check(z1 < 3, ("with the scales applied the rig reads the plant's sliders to %.2f sigma"):format(z1))
-- the file says the same: rig_options from the saved calibration
local o = prs.calib.rig_options(out, {model = m, plant = plant})
local o2 = prs.calib.rig_options(rs.report, {model = m, plant = plant})
for i = 1, 3 do
  check(math.abs(o.counts_per_rev[i] / o2.counts_per_rev[i] - 1) < 1e-5, "the saved file applies the report's scales")
end
os.remove(out)
kit.done()
