-- fast_mode.lua — the fast mode, the metrics-only mode and the reuse of a
-- log (prs.sim's fast, manipulator_every, metrics_only, into) against the
-- exact mode on the paper's Fig. 8 run (pz sine 2 mm, 0.5 Hz, 4 s, h =
-- 0.5 ms). The bounds asserted are the ones doc/guide.md ("Fast mode")
-- states, about 4x the measured differences: a fast mode that dropped the
-- held remainder, held a stale pose or evaluated at the wrong period fails
-- them, and a "fast" run that is bit for bit the exact one fails too (the
-- mode would not be on).
local m = prs.model()
local fig8 = prs.profile.sine{amp = {pz = 2*mm}, freq = 0.5, duration = 4}
-- verbose: every check prints its measured difference, the numbers the
-- guide's bounds were set from
local kit = dofile(arg[0]:match("^(.-tests)/[^/]+/[^/]+$") .. "/testkit.lua")("fast_mode", {verbose = true})
local check = kit.check

local function maxdiff(A, B, names)
  local d = 0
  for _, nm in ipairs(names) do
    local a, b = A:col(nm), B:col(nm)
    assert(#a == #b, nm .. ": row counts differ")
    for k = 1, #a do d = math.max(d, math.abs(a[k] - b[k])) end
  end
  return d
end

-- the bounds of doc/guide.md, per quantity
local BOUND = {motor = 4e-7, torque = 1.5e-6, pz = 5e-8, pz_enc = 3e-7, force = 3e-3, fit = 99.99}
for _, cp in ipairs{"coupled", "decoupled"} do
  local E = prs.sim(m, fig8, {coupling = cp, check = false})
  local F = prs.sim(m, fig8, {coupling = cp, check = false, fast = true})
  check(#E == #F and #E == 8001, "%s: both runs log 8001 rows (%d, %d)", cp, #E, #F)
  check(F.meta["sim.manipulator_every"] == "10", "%s: the fast log says manipulator_every (%s)", cp,
        tostring(F.meta["sim.manipulator_every"]))
  local dm = maxdiff(E, F, {"motor_1", "motor_2", "motor_3"})
  local dt = maxdiff(E, F, {"torque_1", "torque_2", "torque_3"})
  local dp = maxdiff(E, F, {"pz"})
  local de = maxdiff(E, F, {"pz_enc"})
  local df = maxdiff(E, F, {"force_1", "force_2", "force_3"})
  check(dm > 0, "%s: the fast mode is on (motor angles differ from the exact run by %.3g rad)", cp, dm)
  check(dm < BOUND.motor, "%s: max |motor angle fast - exact| = %.3g rad < %g", cp, dm, BOUND.motor)
  check(dt < BOUND.torque, "%s: max |torque fast - exact| = %.3g N m < %g", cp, dt, BOUND.torque)
  check(dp < BOUND.pz, "%s: max |pz fast - exact| = %.3g m < %g", cp, dp, BOUND.pz)
  check(df < BOUND.force, "%s: max |slider force fast - exact| = %.3g N < %g", cp, df, BOUND.force)
  check(de < BOUND.pz_enc, "%s: max |pz_enc fast - exact| = %.3g m < %g", cp, de, BOUND.pz_enc)
  local r = prs.compare(F, E, {channels = {"motor_1", "torque_1", "torque_2", "pz", "current_1"}})
  for _, c in ipairs(r.channels) do
    check(c.fit > BOUND.fit, "%s: prs.compare fit of %s, fast against exact = %.4f %% > %g %%", cp, c.channel, c.fit,
          BOUND.fit)
  end
  -- a fast mode that evaluated the manipulator once per 20 steps is still
  -- bounded, but further off than every 10: the period is what is held
  local F20 = prs.sim(m, fig8, {coupling = cp, check = false, fast = true, manipulator_every = 20})
  local dm20 = maxdiff(E, F20, {"motor_1", "motor_2", "motor_3"})
  check(dm20 > dm, "%s: manipulator_every = 20 is further off (%.3g rad) than 10 (%.3g rad)", cp, dm20, dm)
end

-- metrics only: the numbers a study computes from the log, without the log
local function from_log(L)
  local r = {samples = #L, t_end = L:col("t")[#L]}
  for _, q in ipairs{"pz", "psi", "theta"} do
    local a, c = L:col(q), L:col(q .. "_cmd")
    local e2, emax = 0, 0
    for k = 1, #L do
      local e = a[k] - c[k]
      e2, emax = e2 + e * e, math.max(emax, math.abs(e))
    end
    r["err_rms_" .. q], r["err_max_" .. q] = math.sqrt(e2 / #L), emax
  end
  local tp, cpk = 0, 0
  for j = 1, 3 do
    local tq, cu, mo, mc = L:col("torque_" .. j), L:col("current_" .. j), L:col("motor_" .. j), L:col("motor_cmd_" .. j)
    local t2, tmax, c2, cmax, e2, emax = 0, 0, 0, 0, 0, 0
    for k = 1, #L do
      t2, tmax = t2 + tq[k] ^ 2, math.max(tmax, math.abs(tq[k]))
      c2, cmax = c2 + cu[k] ^ 2, math.max(cmax, math.abs(cu[k]))
      local e = mo[k] - mc[k]
      e2, emax = e2 + e * e, math.max(emax, math.abs(e))
    end
    r["torque_rms_" .. j], r["torque_peak_" .. j] = math.sqrt(t2 / #L), tmax
    r["current_rms_" .. j], r["current_peak_" .. j] = math.sqrt(c2 / #L), cmax
    r["motor_err_rms_" .. j], r["motor_err_max_" .. j] = math.sqrt(e2 / #L), emax
    tp, cpk = math.max(tp, tmax), math.max(cpk, cmax)
  end
  r.torque_peak, r.current_peak = tp, cpk
  return r
end

for _, o in ipairs{{}, {fast = true}, {log_dt = 5*ms, current_noise = 0.01, seed = 7}} do
  local opts = {check = false}
  for k, v in pairs(o) do opts[k] = v end
  local L = prs.sim(m, fig8, opts)
  opts.metrics_only = true
  local R = prs.sim(m, fig8, opts)
  check(type(R) == "table" and not prs.log.islog(R), "metrics_only returns a table of metrics")
  local want, worst, nkeys = from_log(L), 0, 0
  for k, v in pairs(want) do
    if type(R[k]) ~= "number" then check(false, "metric %s is missing", k) end
    worst = math.max(worst, math.abs(R[k] - v) / math.max(math.abs(v), 1e-300))
    nkeys = nkeys + 1
  end
  check(worst < 1e-12, "%d metrics (fast = %s, log_dt = %s) equal those from the log to %.2g relative", nkeys,
        tostring(o.fast or false), tostring(o.log_dt or 0), worst)
  for j = 1, 3 do check(R["force_peak_" .. j] > 0, "force_peak_%d = %.4g N", j, R["force_peak_" .. j]) end
end
-- metrics_only ignores max_rows (no log is kept); a log would be refused
local ok = pcall(prs.sim, m, fig8, {check = false, max_rows = 10})
check(not ok, "max_rows = 10 refuses the logged run")
local R = prs.sim(m, fig8, {check = false, max_rows = 10, metrics_only = true, fast = true})
check(R.samples == 8001, "a metrics-only run is not bounded by max_rows (%d samples)", R.samples)

-- into: one log's memory for many runs, the same rows as a new log's
local A = prs.sim(m, fig8, {check = false})
local B = prs.sim(m, prs.profile.sine{amp = {pz = 1*mm}, freq = 1, duration = 2}, {check = false})
local B2 = prs.sim(m, fig8, {check = false, into = B})
check(rawequal(B2, B), "into returns the same log")
check(#B == #A and maxdiff(A, B, {"t", "motor_1", "torque_2", "pz", "pz_enc", "current_3"}) == 0,
      "a refilled log holds the same rows as a new one, bit for bit (%d rows)", #B)
check(B.meta.profile == A.meta.profile and B.meta["sim.h"] == A.meta["sim.h"], "its metadata is the new run's")
local short = prs.sim(m, prs.profile.sine{amp = {pz = 1*mm}, freq = 1, duration = 1}, {check = false, into = B})
check(#short == 2001, "into a longer log: %d rows, the new run's", #short)
local other = prs.log.new{columns = {"t", "x"}}
local ok2, e2 = pcall(prs.sim, m, fig8, {check = false, into = other})
check(not ok2 and tostring(e2):find("into") ~= nil, "into a log of other columns is refused: %s", tostring(e2))
local ok3, e3 = pcall(prs.sim, m, fig8, {check = false, into = 5})
check(not ok3 and tostring(e3):find("into must be a prs.log") ~= nil, "into = 5 is refused: %s", tostring(e3))
local ok4, e4 = pcall(prs.sim, m, fig8, {check = false, into = B, metrics_only = true})
check(not ok4 and tostring(e4):find("metrics%-only") ~= nil, "into with metrics_only is refused: %s", tostring(e4))
local ok5, e5 = pcall(prs.sim, m, fig8, {check = false, manipulator_every = 5})
check(not ok5 and tostring(e5):find("fast = true") ~= nil, "manipulator_every without fast is refused: %s", tostring(e5))
local ok6, e6 = pcall(prs.sim, m, fig8, {check = false, fast = true, manipulator_every = 2.5})
check(not ok6 and tostring(e6):find("whole number") ~= nil, "manipulator_every = 2.5 is refused: %s", tostring(e6))
-- fast = false is the exact mode, bit for bit
local X = prs.sim(m, fig8, {check = false, fast = false, manipulator_every = 1})
check(maxdiff(A, X, {"motor_1", "torque_1", "pz", "pz_enc"}) == 0, "fast = false is the exact run, bit for bit")

kit.done()
