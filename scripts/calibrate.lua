-- calibrate.lua — the kinematic calibration routine: design, measure,
-- identify, validate, save (doc/calibration.md).
--
--   prsh scripts/calibrate.lua design N poses.csv [key=value ...]
--       choose N configurations inside the checked workspace and write them
--       (s_1..s_3 and the nominal pose) for the measuring machine's program
--   prsh scripts/calibrate.lua measured.csv [out.cal] [key=value ...]
--       identify from a CSV of real measurements (s_1..s_3 as the encoders
--       read them, px..phi as measured, NaN or absent = not measured),
--       validate, and save the calibration file (default machine.cal)
--   prsh scripts/calibrate.lua rehearse [out.cal] [key=value ...]
--       the whole routine on a virtual instrument: a machine with hidden
--       random errors (0.1-0.5 mm, 0.1-0.5 deg), then the recovered errors
--       against the hidden ones
-- keys: n=30 (rehearse), free=geometry (e.g. free=geometry,offset),
--       columns=px,py,pz,psi,theta,phi (what the instrument measures),
--       folds=5, validate=other.csv (a second data set the fit has not seen),
--       seed=1 (rehearse)
--
-- The measuring step is one function, measure(config, k) -> row, so that the
-- routine is the same whoever measures: the CSV implementation below returns
-- the k-th row of the measuring machine's file (its rows in the designed
-- order); the virtual instrument returns the hidden machine's pose with
-- noise. On the rig, measure(config) will move to config.s, settle, and
-- return rig:measure() = {s = {s1, s2, s3} (m, the encoders after settling),
-- px, py, pz (m), psi, theta, phi (rad): the instrument's pose, NaN where it
-- does not measure} — see doc/calibration.md, "On the machine".
local mode = arg and arg[1]
if not mode then
  io.stderr:write("usage: prsh scripts/calibrate.lua design N poses.csv | measured.csv [out.cal] | rehearse [out.cal]\n")
  os.exit(2)
end
local opts = {n = 30, free = "geometry", folds = 5, seed = 1}
local pos = {}
for i = 2, #arg do
  local k, v = arg[i]:match("^([%w_]+)=(.*)$")
  if k then
    if opts[k] == nil and k ~= "columns" and k ~= "validate" then error("calibrate.lua: unknown key " .. k) end
    opts[k] = tonumber(v) or v
  else
    pos[#pos + 1] = arg[i]
  end
end
local columns
if opts.columns then
  columns = {}
  for c in tostring(opts.columns):gmatch("[^,]+") do columns[#columns + 1] = c end
end
local free = tostring(opts.free):gsub(",", " ")
local m = prs.model()
local COLS = {"px", "py", "pz", "psi", "theta", "phi"}

-- the data set from measure(config, k) over the configurations
local function collect(configs, measure)
  local names, units = {"s_1", "s_2", "s_3"}, {"m", "m", "m"}
  for _, c in ipairs(COLS) do names[#names + 1] = c; units[#units + 1] = c:match("^p") and "m" or "rad" end
  local data = prs.log.new{columns = names, units = units, meta = {name = "calibrate.lua"}}
  for k, config in ipairs(configs) do
    local row = measure(config, k)
    local v = {row.s[1], row.s[2], row.s[3]}
    for _, c in ipairs(COLS) do v[#v + 1] = row[c] or 0 / 0 end
    data:append(v)
  end
  return data
end

-- measure() from the measuring machine's CSV, matched by row
local function csv_measure(path)
  local lg = prs.log.load(path)
  return function(_, k)
    if k > lg:rows() then error(("calibrate.lua: %s has %d rows, configuration %d has none"):format(path, lg:rows(), k)) end
    local r = lg:row(k)
    return {s = {r.s_1, r.s_2, r.s_3}, px = r.px, py = r.py, pz = r.pz, psi = r.psi, theta = r.theta, phi = r.phi}
  end, lg:rows()
end

-- measure() from a virtual instrument on a machine with hidden errors
local function virtual_measure(errors, seed)
  return function(config, k)
    local lg = prs.calib.measure(m, {config}, {errors = errors, columns = columns, seed = seed * 100000 + k})
    local r = lg:row(1)
    return {s = config.s, px = r.px, py = r.py, pz = r.pz, psi = r.psi, theta = r.theta, phi = r.phi}
  end
end

local function identify_validate_save(data, out, validate)
  local cal, r = prs.calib.kinematic(m, data, {free = free, folds = opts.folds})
  print(r)
  if validate then
    local before, after = prs.calib.residuals(m, validate), prs.calib.residuals(m, validate, r)
    print("validation on a data set the fit has not seen (RMS, um / urad):")
    for _, c in ipairs(COLS) do
      if after[c] then print(("  %-6s %10.3f -> %8.3f"):format(c, before[c] * 1e6, after[c] * 1e6)) end
    end
  end
  prs.calib.save(r, out)
  print("saved " .. out)
  return cal, r
end

if mode == "design" then
  local n, out = tonumber(pos[1]), pos[2]
  if not n or not out then error("calibrate.lua design N poses.csv") end
  local configs, rep = prs.calib.design(m, n, {free = free, columns = columns})
  print(rep)
  local lg = prs.log.new{columns = {"s_1", "s_2", "s_3", "pz", "psi", "theta"}, units = {"m", "m", "m", "m", "rad", "rad"},
                         meta = {name = "calibration poses (nominal)"}}
  for _, c in ipairs(configs) do lg:append{c.s[1], c.s[2], c.s[3], c.pose.pz, c.pose.psi, c.pose.theta} end
  lg:save(out)
  print(("wrote %d configurations to %s"):format(n, out))
elseif mode == "rehearse" then
  local out = pos[1] or os.tmpname()
  -- hidden errors of realistic size; the routine never reads them
  math.randomseed(opts.seed)
  local hidden = {}
  local function pm(lo, hi) local v = lo + (hi - lo) * math.random(); return math.random() < 0.5 and -v or v end
  for i = 1, 3 do
    for _, a in ipairs{"x", "y", "z"} do hidden["A" .. i .. "." .. a] = pm(0.1, 0.5) * mm end
    for _, a in ipairs{"u", "v", "w"} do hidden["PB" .. i .. "." .. a] = pm(0.1, 0.5) * mm end
    hidden["L" .. i] = pm(0.1, 0.5) * mm
    for _, t in ipairs{"s0_" .. i .. ".t1", "s0_" .. i .. ".t2", "m0_" .. i .. ".t1", "m0_" .. i .. ".t2"} do
      hidden[t] = pm(0.1, 0.5) * deg
    end
  end
  local configs, rep = prs.calib.design(m, opts.n, {free = free, columns = columns})
  print(rep)
  local data = collect(configs, virtual_measure(hidden, opts.seed))
  local fresh = collect(prs.calib.design(m, opts.n, {free = free, columns = columns, seed = opts.seed + 1}),
                        virtual_measure(hidden, opts.seed + 1))
  local _, r = identify_validate_save(data, out, fresh)
  -- honest standard deviations: estimate - hidden, in standard deviations
  local worst, name = 0, nil
  for k, std in pairs(r.std) do
    if std > 0 then
      local z = math.abs((r.values[k] - r.initial[k]) - (hidden[k] or 0)) / std
      if z > worst then worst, name = z, k end
    end
  end
  if #r.null == 0 then
    print(("largest |estimate - hidden| / std over the parameters: %.2f (%s)"):format(worst, name or "-"))
  else -- a parameter in an unidentifiable combination keeps its initial part of it: no per-parameter comparison
    print(("%d combinations are not identifiable: the parameters are not compared one by one"):format(#r.null))
  end
  -- recovered: the fresh poses are predicted to the instrument's noise
  local after = prs.calib.residuals(m, fresh, r)
  for _, c in ipairs(COLS) do
    if after[c] and after[c] > 2 * r.sigma[c] then
      io.stderr:write(("calibrate.lua: not recovered: %s predicted to %.3g, noise %.3g\n"):format(c, after[c], r.sigma[c]))
      os.exit(1)
    end
  end
  print("recovered: every measured column of the fresh poses within 2 sigma")
else
  local out = pos[1] or "machine.cal"
  local measure, n = csv_measure(mode)
  local configs = {}
  for k = 1, n do configs[k] = {k = k} end
  local validate = opts.validate and prs.log.load(opts.validate) or nil
  identify_validate_save(collect(configs, measure), out, validate)
end
