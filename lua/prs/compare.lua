-- compare.lua — prs.compare(sim, meas, opts): how well a simulated log
-- matches a measured one, channel by channel, with the time offset between
-- them found and (optionally) removed automatically.
--
-- Why Lua here and C underneath: choosing channels, building a common time
-- base and printing a table are easy to read and change in Lua; the parts
-- that scale with the log's length (resampling, cross-correlation, scores)
-- are C (log:resample, prs.log.delay, prs.log.score in src/lua/llog.c).
--
-- The paper (Section 6) names time alignment of simulation and measurement
-- as its main difficulty. Here the delay is estimated per channel by
-- normalised cross-correlation; `align = true` shifts the simulation by the
-- delay of the most confident channel (a clock offset is common to all
-- channels), but only when that estimate is trustworthy, so that noise or an
-- unrelated signal is never "aligned" by a meaningless lag.

local M = {}

-- Thresholds of the verdict (documented in README.md, "Comparison").
M.CORR_MIN = 0.3      -- below: "none", the signals are not related
M.DISTINCT_MIN = 0.2  -- below: "ambiguous", several lags fit about as well
M.CONF_OK = 0.5       -- at or above (and not ambiguous, not on the edge): "ok"
M.CONF_ALIGN = 0.5    -- align = true only shifts by a delay this confident
-- Work limits (raise per call with the options of the same name):
M.MAX_SAMPLES = 1e7   -- samples of the common time base (dt over the common span)
M.MAX_WORK = 2e10     -- multiply-adds of one channel's delay search (prs.log.delay)

local fail

local function verdict(d)
  if type(d) ~= "table" then fail("verdict: a delay estimate {corr=, distinct=, confidence=, at_edge=} expected, got %s", type(d)) end
  for _, k in ipairs { "corr", "distinct", "confidence" } do
    if type(d[k]) ~= "number" then fail("verdict: %s must be a number, got %s", k, type(d[k])) end
  end
  if d.corr < M.CORR_MIN then return "none" end
  if d.distinct < M.DISTINCT_MIN then return "ambiguous" end
  if d.at_edge then return "edge" end
  if d.confidence >= M.CONF_OK then return "ok" end
  return "weak"
end
M.verdict = verdict

-- Errors point at the user's line (the first caller outside this file and
-- outside C, such as log:compare).
fail = require("prs.errors").reporter("prs.compare", debug.getinfo(1, "S").source)

local function channels_of(sim, meas, opts)
  local list = opts.channels
  if type(list) == "string" then list = { list } end
  if list == nil then
    list = {}
    for _, n in ipairs(sim:names()) do
      if n ~= "t" and meas:has(n) then list[#list + 1] = n end
    end
    if #list == 0 then fail("the two logs share no column besides t; name channels = {...}") end
  elseif type(list) ~= "table" or #list == 0 then
    fail("channels: expected a list of column names, got %s", type(list))
  end
  for i, n in ipairs(list) do
    if type(n) ~= "string" then fail("channels[%d] is %s, not a column name", i, type(n)) end
    if n == "t" then fail("channels[%d]: t is the time base, not a channel", i) end
    if not sim:has(n) then fail("channel %q is not in the first (simulated) log", n) end
    if not meas:has(n) then fail("channel %q is not in the second (measured) log", n) end
    -- rad against deg would score nonsense; an empty unit (a foreign CSV) is not a claim
    local us, um = sim:unit(n), meas:unit(n)
    if us ~= "" and um ~= "" and us ~= um then
      fail("channel %q has unit %q in the simulated log and %q in the measured one; convert first", n, us, um)
    end
  end
  return list
end

-- The two logs on one uniform time base over their common span.
local function common_base(sim, meas, opts, chans)
  for i, L in ipairs { sim, meas } do
    if not L:has("t") then fail("log %d has no time column t", i) end
    if #L < 4 then fail("log %d has %d rows; at least 4 are needed", i, #L) end
  end
  local dts, us = sim:dt()
  local dtm, um = meas:dt()
  local ts, tm = sim:col("t"), meas:col("t")
  if opts.dt == nil and us and um and #ts == #tm and ts == tm then
    return sim, meas, dts, "the logs' own t (identical)"
  end
  local dt = opts.dt or math.max(dts or 0, dtm or 0)
  if type(dt) ~= "number" or not (dt > 0) or dt ~= dt or dt == math.huge then
    fail("dt: a positive time step in seconds, got %s", tostring(dt))
  end
  local lo = math.max(ts[1], tm[1])
  local hi = math.min(ts[#ts], tm[#tm])
  if not (hi - lo >= 3 * dt) then
    fail("the logs do not overlap in time (sim t = %g .. %g s, meas t = %g .. %g s)", ts[1], ts[#ts], tm[1], tm[#tm])
  end
  local max_samples = opts.max_samples or M.MAX_SAMPLES
  local n = math.floor((hi - lo) / dt) + 1
  if not (n <= max_samples) then
    fail("dt = %g s over the common span of %g s is %.4g samples, more than max_samples = %.4g (pass a larger dt, "
      .. "or raise the option max_samples)", dt, hi - lo, n, max_samples)
  end
  -- only t and the compared channels: resampling is linear in columns x rows
  local cols = { "t" }
  for _, ch in ipairs(chans) do cols[#cols + 1] = ch end
  return sim:select(cols):resample(dt, lo, hi), meas:select(cols):resample(dt, lo, hi),
    dt, string.format("resampled (linear) to dt = %g s over the common span", dt)
end

local function fmt_num(x, w)
  if x ~= x then return string.format("%" .. w .. "s", "-") end
  return string.format("%" .. w .. ".4g", x)
end

local function tostring_result(r)
  local out = {}
  out[#out + 1] = string.format("prs.compare: %s vs %s, %d samples, dt = %g ms, t = %g .. %g s; %s",
    r.labels[1], r.labels[2], r.n, r.dt * 1e3, r.t0, r.t1, r.base)
  if r.aligned then
    out[#out + 1] = string.format("aligned: %s shifted later by %+.3f ms (%s)", r.labels[1], r.delay * 1e3, r.align_from)
  elseif r.note then
    out[#out + 1] = r.note
  end
  out[#out + 1] = string.format("%-14s %-6s %10s %10s %8s %9s %10s %6s %6s  %s",
    "channel", "unit", "RMS err", "max err", "fit %", "raw fit %", "delay ms", "corr", "dist", "delay verdict")
  for _, c in ipairs(r.channels) do
    out[#out + 1] = string.format("%-14s %-6s %10s %10s %8s %9s %+10.3f %6.3f %6.3f  %s",
      c.channel, c.unit, fmt_num(c.rms, 10), fmt_num(c.max, 10),
      c.fit == c.fit and string.format("%8.2f", c.fit) or "       -",
      c.fit_raw == c.fit_raw and string.format("%9.2f", c.fit_raw) or "        -",
      c.delay * 1e3, c.corr, c.distinct, c.verdict)
  end
  for _, c in ipairs(r.channels) do
    if c.verdict == "ambiguous" and c.corr >= M.CORR_MIN then
      out[#out + 1] = string.format("  %s: a delay of %+.3f ms fits almost as well (corr %.5f vs %.5f)", c.channel,
        c.rival_delay * 1e3, c.second, c.corr)
    elseif c.verdict == "edge" then
      out[#out + 1] = string.format("  %s: the peak is on the edge of max_lag = %g ms: raise max_lag", c.channel,
        r.max_lag * 1e3)
    end
  end
  return table.concat(out, "\n")
end

local methods = {}

-- The two logs as they were scored: the measurement on the common time
-- base and the simulation on it, shifted by the common delay when aligned.
function methods.plot(r, opts)
  opts = opts or {}
  if type(opts) ~= "table" then fail("r:plot: options table expected, got %s", type(opts)) end
  local o = {}
  for k, v in pairs(opts) do o[k] = v end
  local shifted = r.aligned and r.aligned_log
  o[1], o[2] = shifted or r.sim_log, r.meas_log
  o.channels = o.channels or r.names
  o.labels = o.labels or { shifted and string.format("%s, shifted %+.3f ms", r.labels[1], r.delay * 1e3) or r.labels[1],
    r.labels[2] }
  o.title = o.title or string.format("%s vs %s%s", r.labels[1], r.labels[2],
    shifted and string.format(", aligned by %+.3f ms", r.delay * 1e3) or "")
  return prs.plot(o)
end

local result_mt = {
  __tostring = tostring_result,
  __index = function(r, k) return methods[k] or rawget(r, "by_name")[k] end,
}

local known = { channels = "list of names", align = "true|\"each\"|s|false", max_lag = "s", dt = "s",
  labels = "{a, b}", max_samples = "number", max_work = "number" }

local function check_opts(opts)
  local names = {}
  for k in pairs(known) do names[#names + 1] = k end
  table.sort(names)
  for k in pairs(opts) do
    if type(k) ~= "string" or not known[k] then
      fail("unknown option %s (known: %s)", type(k) == "string" and ("'" .. k .. "'") or tostring(k),
        table.concat(names, ", "))
    end
  end
  for _, k in ipairs { "max_samples", "max_work" } do
    local v = opts[k]
    if v ~= nil and (type(v) ~= "number" or not (v >= 1) or v == math.huge) then
      fail("%s: a finite number >= 1, got %s", k, tostring(v))
    end
  end
  local lb = opts.labels
  if lb ~= nil and (type(lb) ~= "table" or type(lb[1]) ~= "string" or type(lb[2]) ~= "string") then
    fail("labels: two strings {\"sim\", \"meas\"}, got %s", type(lb) == "table" and "a table without them" or type(lb))
  end
end

function M.compare(sim, meas, opts)
  if not prs.log.islog(sim) then fail("argument 1 (simulated) is %s, expected a prs.log", type(sim)) end
  if not prs.log.islog(meas) then fail("argument 2 (measured) is %s, expected a prs.log", type(meas)) end
  opts = opts or {}
  if type(opts) ~= "table" then fail("argument 3: options table expected, got %s", type(opts)) end
  check_opts(opts)
  local chans = channels_of(sim, meas, opts)
  local S, Mm, dt, base = common_base(sim, meas, opts, chans)
  local span = S:col("t")
  local n = #span
  local max_lag = opts.max_lag or math.min(1.0, 0.25 * (span[n] - span[1]))
  if type(max_lag) ~= "number" or not (max_lag >= 0) or max_lag == math.huge then
    fail("max_lag: a non-negative time in seconds, got %s", tostring(max_lag))
  end
  local labels = opts.labels or { tostring(sim.meta.source or "sim"), tostring(meas.meta.source or "meas") }

  local r = setmetatable({
    channels = {}, by_name = {}, names = chans, n = n, dt = dt, t0 = span[1], t1 = span[n], base = base,
    max_lag = max_lag, labels = labels, delay = 0, aligned = false, sim_log = S, meas_log = Mm,
  }, result_mt)

  -- delays and unaligned scores
  for _, ch in ipairs(chans) do
    local ys, ym = S:col(ch), Mm:col(ch)
    local ok, d = pcall(prs.log.delay, ys, ym, dt, max_lag, { max_work = opts.max_work or M.MAX_WORK })
    if not ok then fail("channel %s: %s", ch, (tostring(d):gsub("^prs%.log%.delay: ", ""))) end
    local raw = prs.log.score(ym, ys)
    local c = {
      channel = ch, unit = meas:unit(ch) ~= "" and meas:unit(ch) or sim:unit(ch), delay = d.delay, corr = d.corr, distinct = d.distinct,
      confidence = d.confidence, second = d.second, rival_delay = d.rival_delay, at_edge = d.at_edge,
      rms_raw = raw.rms, max_raw = raw.max, fit_raw = raw.fit,
      rms = raw.rms, max = raw.max, fit = raw.fit, n = raw.n,
    }
    c.verdict = verdict(c)
    r.channels[#r.channels + 1] = c
    r.by_name[ch] = c
  end

  -- alignment: shift the simulation by d (sim evaluated at t - d) and rescore
  local align = opts.align
  -- the original sim evaluated at the common times minus d (not a whole-
  -- sample shift: the delay is sub-sample), only the channels compared
  local sim_sel = sim:select((function()
    local cols = { "t" }
    for _, ch in ipairs(chans) do cols[#cols + 1] = ch end
    return cols
  end)())
  local shifted_by = {}
  local function shifted(d)
    if not shifted_by[d] then shifted_by[d] = sim_sel:resample(span, -d) end
    return shifted_by[d]
  end
  local function rescore(c, d)
    if d == 0 then c.shift = 0 return end -- the unaligned scores stand, exactly
    local sc = prs.log.score(Mm:col(c.channel), shifted(d):col(c.channel))
    c.rms, c.max, c.fit, c.n, c.shift = sc.rms, sc.max, sc.fit, sc.n, d
  end
  if align == true or align == "common" then
    local best
    for _, c in ipairs(r.channels) do
      if c.verdict == "ok" and (not best or c.confidence > best.confidence) then best = c end
    end
    if best and best.confidence >= M.CONF_ALIGN then
      r.delay, r.aligned = best.delay, true
      r.align_from = string.format("delay of %s, confidence %.2f", best.channel, best.confidence)
      for _, c in ipairs(r.channels) do rescore(c, best.delay) end
      r.aligned_log = best.delay == 0 and S or shifted(best.delay)
    else
      local bc = 0
      for _, c in ipairs(r.channels) do bc = math.max(bc, c.confidence) end
      r.note = string.format("not aligned: no channel's delay is trustworthy (best confidence %.2f < %.2f)", bc,
        M.CONF_ALIGN)
    end
  elseif align == "each" then
    r.aligned, r.align_from = true, "each channel by its own delay where verdict is ok"
    for _, c in ipairs(r.channels) do
      if c.verdict == "ok" then rescore(c, c.delay) end
    end
  elseif type(align) == "number" then
    if align ~= align or math.abs(align) == math.huge then fail("align: a finite delay in seconds, got %s", align) end
    r.delay, r.aligned, r.align_from = align, true, "delay given by the caller"
    for _, c in ipairs(r.channels) do rescore(c, align) end
    r.aligned_log = align == 0 and S or shifted(align)
  elseif align ~= nil and align ~= false then
    fail("align: true, \"common\", \"each\", a delay in seconds or false; got %s", tostring(align))
  end
  return r
end

setmetatable(M, { __call = function(_, ...) return M.compare(...) end })

if prs and prs.setdoc then
  local sig = "prs.compare(sim, meas [, {channels = {...}, align = true|\"each\"|delay|false, max_lag = s, dt = s, "
    .. "labels = {a, b}, max_samples = 1e7, max_work = 2e10}]) -> result"
  local doc = "Scores the simulated log against the measured one per channel: RMS and max of meas - sim, NRMSE fit % "
    .. "= 100(1 - |y - yhat|/|y - mean y|) with y = meas, and the delay of meas behind sim by normalised "
    .. "cross-correlation over +-max_lag (default min(1 s, span/4)), sub-sample by a parabola through the peak, "
    .. "with corr (peak correlation), distinct (1 - unexplained variance at the peak / at the best rival lag) and "
    .. "a verdict: ok, weak, ambiguous, edge (delay may exceed max_lag) or none (unrelated). Different time bases "
    .. "are resampled (linearly) onto a common one. align = true shifts sim by the delay of the most confident "
    .. "channel when its confidence >= 0.5 (otherwise result.note says why not); \"each\" aligns channel by channel; "
    .. "a number shifts by that many seconds. print(result) gives a table; result.motor_1.fit one figure; "
    .. "result:plot{file = ...} overlays what was scored (the simulation shifted by the common delay). "
    .. "Limits: a common time base of more than max_samples = 1e7 samples, or a delay search of more than "
    .. "max_work = 2e10 multiply-adds per channel (samples x lags), is refused before it starts (raise them in "
    .. "opts); Ctrl-C stops the search.\n"
    .. "  r = prs.compare(sim, meas, {channels = {\"motor_1\"}, align = true}); print(r)"
  prs.setdoc(M, "prs.compare", sig, doc)
  prs.setdoc(M.compare, "prs.compare.compare", sig, doc)
  prs.setdoc(M.verdict, "prs.compare.verdict", "prs.compare.verdict{corr=, distinct=, confidence=, at_edge=} -> string",
    "The verdict of a delay estimate from prs.log.delay: none (corr < prs.compare.CORR_MIN = 0.3), ambiguous "
      .. "(distinct < DISTINCT_MIN = 0.2), edge (peak on the edge of the lag window), ok (confidence >= CONF_OK = 0.5) "
      .. "or weak.")
end

return M
