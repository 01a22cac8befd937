-- tune_gains.lua — the cascade's gains (kV of the position loop, kP and kI
-- of the velocity loop) that maximise the bandwidth, under limits, with
-- NLopt (prs.opt.minimize), reported against Table 1's gains.
--   prsh scripts/tune_gains.lua [--check] [--algorithm LN_COBYLA] [--maxeval 150]
--
-- The objective is the smallest -3 dB bandwidth of pz, psi and theta from
-- the linearised sampled-data loop (prs.sim.bandwidth, exact ZOH, the
-- position loop sampled at T_pos = 5 ms). The constraints, each c(x) <= 0:
--   overshoot   of a 20 um pz step (ramped over one 5 ms period: in the
--               linear range, no current limit) <= 5 %
--   peak current over the three motors during Fig. 8's motion (2 mm, 0.5 Hz;
--               its start is a velocity step) <= 5 A, half of i_max = 10 A
--   stability   of the position loop at T_pos = 5 ms, with a margin: the
--               closed loop's resonance peak over the static gain <= 1 dB
--               in every DOF (Table 1's: 0 dB; the loop is unstable for
--               kV near 400 1/s), and the step settles (within 1 % of the
--               step of its final value after 0.2 s: the final value is
--               below the command, the belt stretching under the flexures)
-- Afterwards the tuned gains are verified in fresh simulations: the step,
-- the whole 4 s Fig. 8, and the bandwidth measured by simulated sines
-- (method = "sweep"), not the linearised loop the optimiser used.
-- --check exits with an error unless the tuned bandwidth beats Table 1's
-- and every limit holds in the verification (ctest study_tune_gains).
local check_mode, algorithm, maxeval = false, "LN_COBYLA", 150
local i = 1
while arg and arg[i] do
  if arg[i] == "--check" then check_mode = true
  elseif arg[i] == "--algorithm" then i = i + 1 algorithm = arg[i]
  elseif arg[i] == "--maxeval" then i = i + 1 maxeval = math.tointeger(tonumber(arg[i]))
  else error("tune_gains.lua: unknown argument " .. arg[i] .. " (--check, --algorithm NAME, --maxeval N)") end
  i = i + 1
end

local LIMITS = {overshoot = 0.05, i_peak = 5.0, peak_db = 1.0, settle = 0.01}
local m = prs.model()
local home = m:home()
local table1 = prs.sim.params().controller
local STEP = 20*um
local step = prs.profile.table{t = {0, table1.T_pos, 0.3},
  q = {{home.pz, 0, 0}, {home.pz + STEP, 0, 0}, {home.pz + STEP, 0, 0}}}

local function controller(x) return {kV = x[1], kP = x[2], kI = x[3], T_pos = 5*ms} end -- T_pos pinned: the limit is at 5 ms

-- every metric of one set of gains; fig8_duration 1 s while tuning, 4 s to verify
local function evaluate(c, fig8_duration, bw_method)
  local r = {}
  local okb, bw = pcall(prs.sim.bandwidth, m, {controller = c, method = bw_method or "linear"})
  r.bw = okb and math.min(bw.pz, bw.psi, bw.theta) or 0
  r.bw_dof = okb and bw or nil
  local fr = prs.sim.freqresp(m, {controller = c, fmin = 0.5, fmax = 90, n = 100})
  r.peak_db = -math.huge
  for _, d in ipairs{"pz", "psi", "theta"} do
    local g0 = fr:at(1, "mag_" .. d)
    for k = 1, #fr do r.peak_db = math.max(r.peak_db, fr:at(k, "mag_" .. d) - g0) end
  end
  local L = prs.sim.run(m, step, {controller = c, check = false})
  local pz, t = L:col("pz"), L:col("t")
  local final, top, late = pz[#L], -math.huge, 0
  for k = 1, #L do
    top = math.max(top, pz[k])
    if t[k] >= 0.2 then late = math.max(late, math.abs(pz[k] - final)) end
  end
  r.overshoot = (top - final) / (final - home.pz)
  r.settle = late / STEP
  local F = prs.sim.run(m, prs.profile.sine{amp = {pz = 2*mm}, freq = 0.5, duration = fig8_duration}, {controller = c})
  r.i_peak = 0
  for j = 1, 3 do r.i_peak = math.max(r.i_peak, F:col("current_" .. j):maxabs()) end
  local pzF, pzc, e2 = F:col("pz"), F:col("pz_cmd"), 0
  for k = 1, #F do e2 = e2 + (pzF[k] - pzc[k])^2 end
  r.err_rms = math.sqrt(e2 / #F)
  return r
end

-- one evaluation per x, shared by the objective and the constraints (NLopt
-- calls them at the same x in turn)
local cache_x, cache_r
local function at(x)
  if not (cache_x and cache_x[1] == x[1] and cache_x[2] == x[2] and cache_x[3] == x[3]) then
    cache_x, cache_r = {x[1], x[2], x[3]}, evaluate(controller(x), 1)
  end
  return cache_r
end

local t0 = prs.opt.clock()
local res = prs.opt.minimize{
  f = function(x) return -at(x).bw end,
  x0 = {table1.kV, table1.kP, table1.kI},
  lower = {20, 0.1, 0}, upper = {300, 5, 100},
  step = {10, 0.2, 2},
  algorithm = algorithm, maxeval = maxeval, xtol_rel = 1e-4,
  constraints = {
    function(x) return at(x).overshoot - LIMITS.overshoot end,
    function(x) return at(x).i_peak - LIMITS.i_peak end,
    function(x) return at(x).peak_db - LIMITS.peak_db end,
    function(x) return at(x).settle - LIMITS.settle end,
  },
}
local elapsed = prs.opt.clock() - t0

-- verification: fresh simulations of the tuned and of Table 1's gains
local tuned = controller(res.x)
local v1 = evaluate({kV = table1.kV, kP = table1.kP, kI = table1.kI, T_pos = 5*ms}, 4, "sweep")
local v2 = evaluate(tuned, 4, "sweep")
print(string.format("tune_gains: %s, %d evaluations in %.1f s (%s)", res.algorithm, res.nevals, elapsed, res.reason))
print(string.format("%-34s %12s %12s %10s", "", "Table 1", "tuned", "limit"))
local function row(name, a, b, fmt, lim)
  print(string.format("%-34s %12s %12s %10s", name, string.format(fmt, a), string.format(fmt, b), lim or ""))
end
row("kV [1/s]", table1.kV, tuned.kV, "%.2f")
row("kP [A s/rad]", table1.kP, tuned.kP, "%.3f")
row("kI [A/rad]", table1.kI, tuned.kI, "%.2f")
row("bandwidth pz [Hz] (swept)", v1.bw_dof.pz, v2.bw_dof.pz, "%.2f")
row("bandwidth psi [Hz] (swept)", v1.bw_dof.psi, v2.bw_dof.psi, "%.2f")
row("bandwidth theta [Hz] (swept)", v1.bw_dof.theta, v2.bw_dof.theta, "%.2f")
row("overshoot, 20 um step [%]", 100 * v1.overshoot, 100 * v2.overshoot, "%.2f", string.format("<= %g", 100 * LIMITS.overshoot))
row("peak current, Fig. 8 4 s [A]", v1.i_peak, v2.i_peak, "%.3f", string.format("<= %g", LIMITS.i_peak))
row("resonance peak [dB]", v1.peak_db, v2.peak_db, "%.3f", string.format("<= %g", LIMITS.peak_db))
row("step error after 0.2 s [% step]", 100 * v1.settle, 100 * v2.settle, "%.3f", string.format("<= %g", 100 * LIMITS.settle))
row("Fig. 8 rms tracking error [um]", v1.err_rms / um, v2.err_rms / um, "%.3f")

if check_mode then
  local tol = 1e-3 -- COBYLA's constraint tolerance at the optimum, relative
  local bad = {}
  if not (v2.bw > v1.bw * 1.05) then bad[#bad + 1] = string.format("bandwidth %.3f Hz not 5 %% above Table 1's %.3f Hz", v2.bw, v1.bw) end
  if v2.overshoot > LIMITS.overshoot * (1 + tol) then bad[#bad + 1] = "overshoot " .. v2.overshoot end
  if v2.i_peak > LIMITS.i_peak * (1 + tol) then bad[#bad + 1] = "peak current " .. v2.i_peak end
  if v2.peak_db > LIMITS.peak_db + tol then bad[#bad + 1] = "resonance peak " .. v2.peak_db end
  if v2.settle > LIMITS.settle * (1 + tol) then bad[#bad + 1] = "settling " .. v2.settle end
  if #bad > 0 then error("tune_gains --check: " .. table.concat(bad, "; ")) end
  print("tune_gains --check: the tuned gains beat Table 1's bandwidth and meet every limit in the verification")
end
