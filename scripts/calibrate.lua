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
--   prsh scripts/calibrate.lua rig [bus] [out.cal] [key=value ...]
--       the routine on the machine: enable, move to each designed
--       configuration, settle, read the encoders, measure, identify,
--       validate on held-out configurations, save, disable. bus "virtual"
--       (default): the simulated rig, whose plant is a hidden as-built
--       machine with random errors; rig:measure() is its virtual
--       instrument, and the recovered errors are printed against the
--       hidden ones. A real bus ("socketcan:can0") has no built-in
--       instrument: give poses=cmm.csv (the instrument's results, rows in
--       the designed order, read after the last configuration); the
--       script waits at each configuration for the operator
--   prsh scripts/calibrate.lua rehearse [out.cal] [key=value ...]
--       the whole routine on a virtual instrument: a machine with hidden
--       random errors (0.1-0.5 mm, 0.1-0.5 deg), then the recovered errors
--       against the hidden ones
-- keys: n=30 (rehearse, rig), free=geometry (e.g. free=geometry,offset),
--       columns=px,py,pz,psi,theta,phi (what the instrument measures),
--       folds=5, validate=other.csv (a second data set the fit has not seen),
--       seed=1 (rehearse, rig)
--   rig only: held=10 (held-out configurations for the validation, measured
--       after the fit's), move=0.5 and settle=1 (s per move and hold), window=0.25
--       (s: the encoders are averaged over the hold's last window), belt=torque|none
--       (the encoder correction for the belt's stretch, below), noise=1e-6
--       (the virtual instrument's sigma, m; 5x that in rad), hidden=geometry
--       (virtual: what the hidden machine gets wrong: geometry, scale or
--       geometry,scale), scale_error=0.005 (hidden=scale: up to that on each
--       axis's transmission ratio i_R, the plant's), enc_sigma=0.33e-6 (m, the
--       belt-corrected encoders' scatter), poses=cmm.csv (real bus), cpr=4096
--       (the encoders' increments per motor turn)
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
  io.stderr:write("usage: prsh scripts/calibrate.lua design N poses.csv | measured.csv [out.cal] | rig [bus] [out.cal] | rehearse [out.cal]\n")
  os.exit(2)
end
local opts = {n = 30, free = "geometry", folds = 5, seed = 1}
local here = debug.getinfo(1, "S").source:match("^@(.*/)") or "./"
local args = dofile(here .. "lib/script_args.lua")
local rig_settle = dofile(here .. "lib/rig_settle.lua")
local pos = args.keys("calibrate.lua", arg, 2, opts, {enc_sigma = 1, cpr = 1, columns = 1, validate = 1, held = 1, move = 1,
  settle = 1, window = 1, belt = 1, noise = 1, hidden = 1, scale_error = 1, poses = 1})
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

-- hidden errors of realistic size (0.1-0.5 mm, 0.1-0.5 deg, random signs);
-- the routine never reads them
local function hidden_errors(seed)
  math.randomseed(seed)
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
  return hidden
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
  local hidden = hidden_errors(opts.seed)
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
elseif mode == "rig" then
  -- The routine on the machine. Encoders: the rig's s_enc are the motor
  -- encoders over i_R; between motor and slider is the belt, which the
  -- flexures' static load stretches (k_belt = kt i_R^2 = 2e5 N/m ASSUMED:
  -- up to 0.6 mm in this workspace, far above what a calibration can
  -- absorb). At rest the motor torque is the belt's, so the slider is
  -- s_enc - torque i_R / k_belt (belt=torque, the default); belt=none takes
  -- the encoders as they are.
  local bus, out = pos[1] or "virtual", pos[2] or os.tmpname()
  local virtual = bus == "virtual"
  local held, tmove, tsettle, twindow = opts.held or 10, opts.move or 0.5, opts.settle or 1, opts.window or 0.25
  if not (type(twindow) == "number" and type(tsettle) == "number" and twindow > 0 and twindow <= tsettle) then
    error(("calibrate.lua: window = %s s must be in (0, settle = %s s]"):format(tostring(twindow), tostring(tsettle)))
  end
  local belt = opts.belt or "torque"
  if belt ~= "torque" and belt ~= "none" then error("calibrate.lua: belt must be torque or none") end
  local act = prs.sim.params().actuator
  local iR, kbelt = act.iR, act.kt * act.iR ^ 2
  local noise = opts.noise or 1e-6
  local sigma = {px = noise, py = noise, pz = noise, psi = 5 * noise, theta = 5 * noise, phi = 5 * noise}
  local measured = {}
  for _, c in ipairs(columns or COLS) do measured[c] = true end
  -- cpr: the encoders' increments per motor turn, which the rig converts
  -- with; on the virtual bus the simulated drives count with it too (they
  -- are the machine: src/rig/rig_virtual.c)
  local ropts = {bus = bus, model = m, counts_per_rev = opts.cpr}
  if virtual and opts.cpr then ropts.sim = {counts_per_rev = opts.cpr} end
  local hidden, hidden_scale, plant_model = {}, {1, 1, 1}, nil
  if virtual then
    local what = tostring(opts.hidden or "geometry")
    local scaled = false
    plant_model = m
    for w in what:gmatch("[^,]+") do
      if w == "geometry" then
        hidden = hidden_errors(opts.seed)
        plant_model = prs.calib.perturb(m, hidden)
      elseif w == "scale" then
        -- the machine's transmission, not the rig's belief: axis i's belt
        -- pitch or gear ratio is off, so the plant's i_R,i = i_R / scale_i
        -- while the rig converts with the nominal i_R. The slider the belt
        -- moves is then scale_i x (the encoder's angle - the belt's
        -- stretch) / i_R: scale_i multiplies the belt-corrected encoder
        -- exactly (plus a constant that A_i absorbs), as on a real machine.
        math.randomseed(opts.seed + 7)
        local e = opts.scale_error or 0.005
        for i = 1, 3 do
          hidden_scale[i] = 1 + (math.random() < 0.5 and -1 or 1) * e * (0.5 + 0.5 * math.random())
        end
        scaled = true
      else
        error("calibrate.lua: hidden must be geometry, scale or geometry,scale, not " .. w)
      end
    end
    if scaled then
      local a = {}
      for i = 1, 3 do a[i] = {iR = iR / hidden_scale[i]} end
      ropts.plant = prs.plant{model = plant_model, actuators = a}
    elseif plant_model ~= m then
      ropts.plant = plant_model
    end
  end
  local rig = prs.rig.open(ropts)
  print(rig)
  rig:enable()
  -- the instrument: the virtual rig's (the hidden plant's true pose plus
  -- noise); a real bus has none, so the measurements come from a file
  local inst_ok, inst_err = pcall(rig.measure, rig)
  local poses
  if not inst_ok then
    if not opts.poses then
      rig:disable()
      rig:close()
      io.stderr:write(("calibrate.lua: %s\n  this bus has no built-in instrument: measure each configuration with the "
        .. "CMM when the script asks, and give its results as poses=cmm.csv (px..phi, rows in the designed order; read "
        .. "after the last configuration). Nothing was measured.\n"):format(tostring(inst_err)))
      os.exit(2)
    end
    poses = opts.poses
  end
  -- The encoders at a configuration: a hold of settle s at it, averaged
  -- over its last window s, the instrument reading at its end (lib/
  -- rig_settle.lua says why), corrected for the belt's stretch.
  local function settle_read(pose)
    local r = rig_settle.read(rig, pose, {settle = tsettle, window = twindow})
    local s = {}
    for i = 1, 3 do s[i] = r.enc[i] - (belt == "torque" and r.tau[i] * iR / kbelt or 0) end
    return s
  end
  -- Where the rig settles (within an increment or two of the command) is
  -- the next move's start, which the rig checks as well: a configuration
  -- within a hair of a limit (the D-optimal design seeks the workspace's
  -- edge) can settle beyond it and refuse every move from there. Such a
  -- configuration is commanded a little nearer home, until its sliders pass
  -- m:check with 2 increments either way on each axis. This changes
  -- nothing in the identification: it takes the encoders and poses as
  -- reached, not the commanded ones.
  local inc = 2 * 2 * math.pi / ((opts.cpr or 4096) * iR)
  local function settles_inside(s0)
    for i = 1, 3 do
      for _, d in ipairs{-inc, inc} do
        local s = {s0[1], s0[2], s0[3]}
        s[i] = s[i] + d
        if m:check(s) == false then return false end
      end
    end
    return true
  end
  local home = m:home()
  local function inside(pose)
    if settles_inside(m:ik(pose)) then return pose end
    for _, f in ipairs{1e-4, 3e-4, 1e-3, 3e-3, 1e-2} do
      local q = {}
      for _, c in ipairs{"pz", "psi", "theta"} do q[c] = pose[c] + f * (home[c] - pose[c]) end
      if settles_inside(m:ik(q)) then
        print(("  at a limit: commanded %.2g %% nearer home"):format(f * 100))
        return q
      end
    end
    return pose -- left to the rig's own check
  end
  local k_meas, plant_read = 0, {}
  local function rig_measure(config)
    local ok, why = m:check(config.pose)
    if ok == false then
      print(("  skipped: %s"):format(type(why) == "table" and table.concat(why, "; ") or tostring(why)))
      return nil
    end
    local target = inside(config.pose)
    local lg, err = rig:move_to(target, {time = tmove})
    if not lg or err then error("calibrate.lua: move failed: " .. tostring(err)) end
    local s = settle_read(target)
    k_meas = k_meas + 1
    local row = {s = s}
    if poses then
      io.stderr:write(("configuration %d reached and settled: measure it, then press Enter\n"):format(k_meas))
      io.read("l")
    else
      local p = rig:measure{sigma = sigma, seed = opts.seed * 100000 + k_meas}
      for _, c in ipairs(COLS) do if measured[c] then row[c] = p[c] end end
      -- the truth the routine never uses: the plant's sliders, to say how
      -- well the encoders read them (enc_sigma's measure)
      plant_read[#plant_read + 1] = {read = s, plant = plant_model:ik(rig:measure())}
    end
    return row
  end
  local function rig_collect(configs, first)
    local rows = {}
    for _, c in ipairs(configs) do
      local r = rig_measure(c)
      if r then rows[#rows + 1] = r end
    end
    if poses then -- the instrument's file, matched by row
      local lg = prs.log.load(poses)
      for q, r in ipairs(rows) do
        local k = first + q - 1
        if k > lg:rows() then error(("calibrate.lua: %s has %d rows, configuration %d has none"):format(poses, lg:rows(), k)) end
        local v = lg:row(k)
        for _, c in ipairs(COLS) do r[c] = v[c] end
      end
    end
    return collect(rows, function(row) return row end)
  end
  local configs, rep = prs.calib.design(m, opts.n, {free = free, columns = columns})
  print(rep)
  local t0 = os.clock()
  local data = rig_collect(configs, 1)
  local vconf = prs.calib.design(m, held, {free = free, columns = columns, seed = opts.seed + 1})
  local fresh = rig_collect(vconf, data:rows() + 1)
  rig:disable()
  print(("measured %d + %d configurations"):format(data:rows(), fresh:rows()))
  -- the time taken only on a terminal: what the script prints otherwise is
  -- a pure function of its inputs (the doc session compares it)
  if prs.opt.tty(2) then io.stderr:write(("(%.1f s of CPU)\n"):format(os.clock() - t0)) end
  -- the encoders' own uncertainty enters every measured column: the rig
  -- reads whole increments (1.2 um of slider at 4096 per turn) and the
  -- belt correction the torque in steps of 1/1000 of the rated torque
  -- (0.177 mN m: 1.1 um of belt stretch), and the drive's loop dithers
  -- about the set-point by an increment; on the simulated rig the
  -- corrected slider, read as lib/rig_settle.lua reads it, scatters by
  -- 0.30-0.34 um RMS about the plant's (enc_sigma, m; measured over 40
  -- configurations x 3 axes, seeds 1-5, against the plant's true sliders,
  -- about a straight line per axis; the script prints it on the virtual
  -- bus). Through the kinematics (df/ds, RMS over the configurations) that
  -- is ~6 urad on the angles, as much as the instrument's noise. The
  -- identification weighs each column by the combined sigma, so that its
  -- standard deviations stay honest.
  local sig_s = opts.enc_sigma or 0.33e-6
  local sg, acc = {}, {}
  for _, c in ipairs(COLS) do acc[c] = 0 end
  for _, c in ipairs(configs) do
    local p0 = m:fk(c.s)
    for i = 1, 3 do
      local s1 = {c.s[1], c.s[2], c.s[3]}
      s1[i] = s1[i] + 1e-6
      local p1 = m:fk(s1, p0)
      for _, col in ipairs(COLS) do acc[col] = acc[col] + ((p1[col] - p0[col]) / 1e-6 * sig_s) ^ 2 / #configs end
    end
  end
  for c, v in pairs(sigma) do if measured[c] then sg[c] = math.sqrt(v ^ 2 + acc[c]) end end
  print(("sigma per column (instrument and encoders, um / urad): %s"):format((function()
    local t = {}
    for _, c in ipairs(COLS) do if sg[c] then t[#t + 1] = ("%s %.2f"):format(c, sg[c] * 1e6) end end
    return table.concat(t, ", ")
  end)()))
  local cal, r = prs.calib.kinematic(m, data, {free = free, folds = opts.folds, sigma = sg})
  print(r)
  local before, after = prs.calib.residuals(m, fresh), prs.calib.residuals(m, fresh, r)
  print(("validation on %d held-out configurations (RMS, um / urad; instrument noise %.3g um):"):format(fresh:rows(), noise * 1e6))
  for _, c in ipairs(COLS) do
    if after[c] then print(("  %-6s %10.3f -> %8.3f"):format(c, before[c] * 1e6, after[c] * 1e6)) end
  end
  prs.calib.save(r, out, {data = "calibrate.lua rig " .. bus})
  print("saved " .. out)
  if virtual then
    print("recovered - hidden, in standard deviations (the identification never saw the hidden machine):")
    -- the offsets have no hidden truth: they are where the homing put the
    -- encoders' zero (the belt's preload, the loop's rest: ~ -3 um on the
    -- simulated rig), so they are printed, not counted
    local worst, wname, z2, nz = 0, "-", 0, 0
    local names = {}
    for k in pairs(r.std) do names[#names + 1] = k end
    table.sort(names)
    for _, k in ipairs(names) do
      local std = r.std[k]
      local ax = k:match("^scale(%d)$")
      local truth = ax and hidden_scale[tonumber(ax)] - 1 or hidden[k] or 0
      local est = r.values[k] - r.initial[k]
      if std > 0 and k:match("^offset") then
        print(("  %-8s recovered %+10.3f +- %.3f um  (the homing's zero: not compared)"):format(k, est * 1e6, std * 1e6))
      elseif std > 0 then
        local z = (est - truth) / std
        z2, nz = z2 + z * z, nz + 1
        if math.abs(z) > worst then worst, wname = math.abs(z), k end
        if k == "L1" or k == "PB3.u" or ax then
          print(("  %-8s hidden %+10.3f  recovered %+10.3f +- %.3f %s  (%+.2f sigma)"):format(k, truth * 1e6, est * 1e6, std * 1e6,
            ax and "ppm" or "um ", z))
        end
      end
    end
    local zrms = math.sqrt(z2 / math.max(nz, 1))
    print(("  over the %d estimated parameters: RMS %.2f, largest %.2f (%s); %d combinations not identifiable"):format(
      nz, zrms, worst, wname, #r.null))
    -- the encoders against the plant's true sliders, about a straight line
    -- per axis (the offset and transmission a calibration takes out)
    local ss, nn = 0, 0
    for i = 1, 3 do
      local mx, my, n = 0, 0, #plant_read
      for _, q in ipairs(plant_read) do mx, my = mx + q.read[i] / n, my + q.plant[i] / n end
      local sxx, sxy = 0, 0
      for _, q in ipairs(plant_read) do sxx, sxy = sxx + (q.read[i] - mx) ^ 2, sxy + (q.read[i] - mx) * (q.plant[i] - my) end
      local b = sxy / sxx
      for _, q in ipairs(plant_read) do ss, nn = ss + (q.plant[i] - my - b * (q.read[i] - mx)) ^ 2, nn + 1 end
    end
    local enc_rms = math.sqrt(ss / math.max(nn - 6, 1))
    print(("the encoders against the plant's true sliders: %.2f um RMS over %d configurations x 3 axes (enc_sigma %.2f um)"):format(
      enc_rms * 1e6, #plant_read, sig_s * 1e6))
    rig:close()
    return {report = r, hidden = hidden, hidden_scale = hidden_scale, worst = worst, zrms = zrms, sg = sg, enc_sigma = sig_s, enc_rms = enc_rms,
            before = before, after = after,
            sigma = sigma, cal = cal, out = out}
  end
  rig:close()
else
  local out = pos[1] or "machine.cal"
  local measure, n = csv_measure(mode)
  local configs = {}
  for k = 1, n do configs[k] = {k = k} end
  local validate = opts.validate and prs.log.load(opts.validate) or nil
  identify_validate_save(collect(configs, measure), out, validate)
end
