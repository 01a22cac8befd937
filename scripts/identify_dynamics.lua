-- identify_dynamics.lua — the dynamic identification routine on the machine:
-- design the excitation, run it, identify, save into the machine's parameter
-- file, validate against the nominal model (doc/identification.md, "On the
-- rig").
--
--   prsh scripts/identify_dynamics.lua rig [bus] [out.cal] [key=value ...]
--       bus "virtual" (default): the simulated rig, whose plant is a hidden
--       machine that is not the model (heavier platform, softer revolute
--       flexures, more motor inertia and viscous friction, Coulomb friction
--       at the motor, a stiff but compliant belt); the identified
--       parameters are printed against the hidden ones at the end. A real
--       bus ("socketcan:can0"): the prototype; nothing is hidden and nothing
--       is compared with a truth.
--   prsh scripts/identify_dynamics.lua rehearse [out.cal] [key=value ...]
--       the same as "rig virtual"
--
-- The steps: prs.ident.excitation designs two periodic excitations (seed and
-- seed + 1: one to identify from, one to validate on); the rig moves to the
-- start of each at rest and runs it (rig:run: one log row per SYNC);
-- prs.ident.dynamic identifies the base parameters from the first log
-- (periodic averaging and spectral differentiation, the first period
-- dropped); the identified machine (the nominal parameters with each well
-- determined base parameter's leading parameter moved so that the
-- combination takes the identified value) is written into the [dynamic]
-- section of out.cal, keeping its other sections (a kinematic calibration
-- stays); the file is read back (prs.plant.load and prs.model{calibration =
-- out.cal}) and the validation run is simulated with CiA 402 timing with the
-- nominal model and with the identified plant, and compared with the rig's
-- log (prs.compare, torque columns).
--
-- keys: seed=1, maxeval=150 (NLopt evaluations per excitation), harmonics=5,
--       f0=0.5 (Hz), periods=5, w_coulomb=0.05 (rad/s: the Coulomb law's
--       width, the plant's tanh regularisation), kt=1.5 (N m/rad: the belt the
--       identified plant is simulated with; the identification assumes a
--       rigid belt, and the 5 ms rig log cannot show the belt: give
--       prs.ident.kt's value from the drives' recorder; the default is the
--       rehearsal's hidden belt, taken as known: kt=1 instead gives a
--       validation fit of about 91 % instead of 98 %), rel=0.5 (a base parameter whose sd exceeds rel x |value|
--       is "poorly determined" and keeps its nominal value), plot=file.png
--       (measured, nominal and identified torque of axis 1), calibration=file
--       (the model: a kinematic calibration; default Table 1's)
--   virtual only: belt=stiff|default (the hidden belt: kt_hidden=1.5 N m/rad,
--       or Table 1's assumed 0.127), kt_hidden=1.5, coulomb=0.002 (N m at the
--       motor), and the factors Mplat=1.3 kr=0.7 J1=1.1 c1=1.5
--
-- Returns (to a caller using dofile with arg set) a table with the report,
-- the hidden truth as base parameters, the fits and the file.
local mode = arg and arg[1]
if mode ~= "rig" and mode ~= "rehearse" then
  io.stderr:write("usage: prsh scripts/identify_dynamics.lua rig [bus] [out.cal] [key=value ...] | rehearse [out.cal] [key=value ...]\n")
  os.exit(2)
end
local opts = {seed = 1, maxeval = 150, harmonics = 5, f0 = 0.5, periods = 5, w_coulomb = 0.05, kt = 1.5, rel = 0.5, iterations = 3,
              belt = "stiff", kt_hidden = 1.5, coulomb = 0.002, Mplat = 1.3, kr = 0.7, J1 = 1.1, c1 = 1.5}
local args = dofile((debug.getinfo(1, "S").source:match("^@(.*/)") or "./") .. "lib/script_args.lua")
local pos = args.keys("identify_dynamics.lua", arg, 2, opts, {plot = 1, calibration = 1})
local bus, out
if mode == "rehearse" then bus, out = "virtual", pos[1] else bus, out = pos[1] or "virtual", pos[2] end
out = out or "machine.cal"
local virtual = bus == "virtual"
if opts.belt ~= "stiff" and opts.belt ~= "default" then error("identify_dynamics.lua: belt must be stiff or default") end

local m = opts.calibration and prs.model{calibration = opts.calibration} or prs.model()
local act = prs.sim.params().actuator
local nominal = prs.ident.params(m)
local iopts = {w_coulomb = opts.w_coulomb}

-- the hidden machine (virtual only): the identification never reads it
local hidden, truth
if virtual then
  local P = m.params
  local hm = prs.model{Mplat = opts.Mplat * P.Mplat, kr = opts.kr * P.kr, calibration = opts.calibration}
  hidden = prs.plant{model = hm, actuator = {J1 = opts.J1 * act.J1, c1 = opts.c1 * act.c1,
                                             kt = opts.belt == "stiff" and opts.kt_hidden or act.kt},
                     friction = {motor = {coulomb = opts.coulomb, eps = opts.w_coulomb}}}
  truth = prs.ident.params(hm, {actuator = {J1 = opts.J1 * act.J1, c1 = opts.c1 * act.c1}})
  for i = 1, 3 do truth["fc_" .. i] = opts.coulomb end
end

-- 1. the excitations
local eo = {maxeval = opts.maxeval, harmonics = opts.harmonics, f0 = opts.f0, periods = opts.periods}
eo.seed = opts.seed
local p_id, info = prs.ident.excitation(m, eo)
eo.seed = opts.seed + 1
local p_val = prs.ident.excitation(m, eo)
print(("excitation: %s, condition number %.3g -> %.3g, nominal peak torque %.3g N m"):format(tostring(p_id), info.cond0,
                                                                                              info.cond, info.tau_peak))

-- 2. on the rig
local ropts = {bus = bus, model = m, plant = hidden}
local ok, rig = pcall(prs.rig.open, ropts)
if not ok then
  io.stderr:write(("identify_dynamics.lua: cannot open the rig on %s: %s\nNothing moved.\n"):format(bus, tostring(rig)))
  os.exit(2)
end
print(rig)
rig:enable()
local function run_on_rig(p, what)
  local e0 = p:eval(0)
  local start = m:fk{e0.s1, e0.s2, e0.s3}
  local _, err = rig:move_to(start, {time = 1})
  if err then error(("identify_dynamics.lua: move to the start of the %s excitation: %s"):format(what, err)) end
  -- at rest before the excitation: a hold of the start, not a second
  -- move_to (that is a quintic from where the encoders stand)
  local _, derr = rig:run(prs.profile.dwell{space = "joint", at = {e0.s1, e0.s2, e0.s3}, duration = 0.5})
  if derr then error(("identify_dynamics.lua: the hold before the %s excitation: %s"):format(what, derr)) end
  local lg, rerr = rig:run(p)
  if rerr then
    rig:disable()
    rig:close()
    error(("identify_dynamics.lua: the %s run stopped: %s"):format(what, rerr))
  end
  -- hold the last set-point until the machine has settled on it (the next
  -- move starts from the measured pose and must not jump from the hold)
  local e1 = p:eval(p:duration())
  local _, herr = rig:run(prs.profile.dwell{space = "joint", at = {e1.s1, e1.s2, e1.s3}, duration = 0.5})
  if herr then error(("identify_dynamics.lua: the hold after the %s run: %s"):format(what, herr)) end
  return lg
end
local L = run_on_rig(p_id, "identification")
local V = run_on_rig(p_val, "validation")
rig:disable()
local dt = L:at(2, "t") - L:at(1, "t")
print(("measured: %d + %d rows, one per SYNC (%.1f ms)"):format(L:rows(), V:rows(), dt * 1e3))
for _, c in ipairs{"t", "motor_1", "motor_2", "motor_3", "torque_1", "torque_2", "torque_3"} do
  if not L:has(c) then
    rig:close()
    error("identify_dynamics.lua: the rig's log has no column " .. c .. ": nothing identified")
  end
end

-- 3. identification (first period dropped: the start from rest)
local T = info.period
local r = prs.ident.dynamic(m, L, {period = T, skip = T, harmonics = info.harmonics, validate = V,
                                   w_coulomb = opts.w_coulomb})
print(r)
local base = prs.ident.base(m, iopts)

-- 4. the identified machine: nominal parameters, each well-determined base
-- parameter's leading parameter moved by (value - nominal) of the
-- combination, so that the plant has exactly those base parameters where
-- they are determined and the nominal ones elsewhere
local applied = {}
for j, b in ipairs(r.base) do
  -- determined, and physical (every lead but an offset sums positive quantities)
  applied[j] = b.sd <= opts.rel * math.abs(b.value) and (b.value > 0 or base[j].lead:match("^tau0") ~= nil)
end
local names = {"Mplat", "Iu", "Iv", "Iw", "Mb", "IbG", "Mi", "kr", "ksf", "kst"}
local function physical(pib)
  local pi = {}
  for k, v in pairs(nominal) do pi[k] = v end
  for j, b in ipairs(r.base) do
    if applied[j] then pi[base[j].lead] = pi[base[j].lead] + (pib[j] - b.nominal) end
  end
  return pi
end
local function plant_of(pi)
  local mp = {calibration = opts.calibration}
  for _, n in ipairs(names) do mp[n] = pi[n] end
  local acts, axes = {}, {}
  for i = 1, 3 do
    acts[i] = {J1 = pi["Ja_" .. i] - act.J2, c1 = pi["c_" .. i], kt = opts.kt}
    axes[i] = {friction = {motor = {coulomb = math.max(0, pi["fc_" .. i]), eps = opts.w_coulomb}}}
    if acts[i].J1 <= 0 then error(("identify_dynamics.lua: identified Ja_%d = %g leaves no motor inertia"):format(i, pi["Ja_" .. i])) end
  end
  return prs.plant{model = prs.model(mp), actuators = acts, axes = axes}
end
-- What one row per SYNC does to the estimate: the drive reports the torque
-- at one phase of the 5 ms position loop's staircase (just before the next
-- set-point with CiA 402 timing), where the velocity loop's answer to each
-- set-point step (proportional to the acceleration) has decayed: the
-- inertia comes out biased (about -40 % here), the viscous term a little.
-- The log cannot show the rest of the period, so the bias is corrected by
-- indirect inference: the identified machine is simulated with the rig's
-- timing and sampled at the rig's instants, identified the same way, and
-- the difference to the rig's estimate is added, until the two agree.
local pib = {}
for j, b in ipairs(r.base) do pib[j] = b.value end
local io_ = {period = T, skip = T, harmonics = info.harmonics, w_coulomb = opts.w_coulomb}
for it = 1, opts.iterations do
  local S = prs.sim(m, p_id, {cia402_timing = true, plant = plant_of(physical(pib)), log_dt = dt})
  local rs = prs.ident.dynamic(m, S, io_)
  local worst = 0
  for j, b in ipairs(r.base) do
    if applied[j] then
      local d = b.value - rs.base[j].value
      pib[j] = pib[j] + d
      worst = math.max(worst, math.abs(d) / b.sd)
    end
  end
  print(("SYNC-sampling correction %d: largest change %.3g sigma"):format(it, worst))
end
local pi = physical(pib)
local plant_id = plant_of(pi)

-- 5. save: the plant's [dynamic] lines (model.*, geometry.*, axis<i>.*, what
-- prs.plant.load reads) plus the identification's records (ident.*) replace
-- the [dynamic] section of out; its other sections stay as they were
local function save_dynamic(path)
  local tmp = os.tmpname()
  plant_id:save(tmp)
  local dyn, sect = {}, nil
  for line in io.lines(tmp) do
    local s = line:match("^%[(%w+)%]%s*$")
    if s then sect = s elseif sect == "dynamic" and line:match("^[%a_]") then dyn[#dyn + 1] = line end
  end
  os.remove(tmp)
  local function rec(k, v) dyn[#dyn + 1] = ("ident.%s = %s"):format(k, v) end
  rec("data", ("identify_dynamics.lua %s, seed %d, %d rows at %.4g s"):format(bus, opts.seed, L:rows(), dt))
  rec("date", os.date("!%Y-%m-%dT%H:%M:%SZ"))
  rec("method", ("%s, %d periods of %g s, %d harmonics"):format(r.method, r.periods, T, r.harmonics))
  rec("w_coulomb", ("%.17g"):format(opts.w_coulomb))
  for i = 1, 3 do rec("sigma" .. i, ("%.6g"):format(r.sigma[i])) end
  for i = 1, 3 do rec("tau0_" .. i, ("%.6g +- %.2e"):format(pi["tau0_" .. i], r.base[#r.base - 3 * (3 - i)].sd)) end
  for i = 1, 3 do
    rec("fit_nominal" .. i, ("%.2f"):format(r.validation.fit_nominal[i]))
    rec("fit" .. i, ("%.2f"):format(r.validation.fit[i]))
  end
  rec("sync_correction", ("%d iterations of indirect inference (identify_dynamics.lua)"):format(opts.iterations))
  for j, b in ipairs(r.base) do
    rec("b" .. j, ("%.9g +- %.2e"):format(applied[j] and pib[j] or b.value, b.sd))
    rec("b" .. j .. ".name", b.name)
    rec("b" .. j .. ".applied", applied[j] and "yes" or "no (poorly determined: nominal kept)")
  end
  local lines, had = {}, false
  local f = io.open(path, "r")
  if f then
    local skip = false
    for line in f:lines() do
      local s = line:match("^%[(%w+)%]%s*$")
      if s then skip = s == "dynamic" end
      if s == "dynamic" then
        had = true
        lines[#lines + 1] = line
        for _, d in ipairs(dyn) do lines[#lines + 1] = d end
        lines[#lines + 1] = ""
      elseif not skip then
        lines[#lines + 1] = line
      end
    end
    f:close()
  end
  if not had then
    if #lines == 0 then lines[1] = "# prsh machine parameter file. SI units. Loading it runs no code." end
    lines[#lines + 1] = ""
    lines[#lines + 1] = "[dynamic]"
    for _, d in ipairs(dyn) do lines[#lines + 1] = d end
  end
  local w = assert(io.open(path .. ".tmp", "w"))
  w:write(table.concat(lines, "\n"), "\n")
  w:close()
  assert(os.rename(path .. ".tmp", path))
end
save_dynamic(out)
-- read back: the file is what the simulation below uses
local plant_file = prs.plant.load(out)
local m_file = prs.model{calibration = out}
print(("saved %s ([dynamic]: model.*, axis<i>.*, ident.*); read back: Mplat %.4g kg, kr %.4g N m/rad"):format(
  out, m_file.params.Mplat, m_file.params.kr))

-- 6. validation: simulated (CiA 402 timing) against the rig's log
local so = {cia402_timing = true}
local S_nom = prs.sim(m, p_val, so)
so.plant = plant_file
local S_id = prs.sim(m, p_val, so)
local ch = {"torque_1", "torque_2", "torque_3"}
local Vs = V:slice(T)
local c_nom = prs.compare(S_nom:slice(T), Vs, {channels = ch})
local c_id = prs.compare(S_id:slice(T), Vs, {channels = ch})
local fit_nom, fit_id, fit_hid = {}, {}, {}
local c_hid = hidden and prs.compare(prs.sim(m, p_val, {cia402_timing = true, plant = hidden}):slice(T), Vs, {channels = ch})
for i, c in ipairs(ch) do
  fit_nom[i], fit_id[i] = c_nom[c].fit, c_id[c].fit
  if c_hid then fit_hid[i] = c_hid[c].fit end
end
print(("validation (prs.sim with cia402_timing vs the rig, after the first period): torque fit nominal %.1f %.1f %.1f %%, identified %.1f %.1f %.1f %%"):format(
  fit_nom[1], fit_nom[2], fit_nom[3], fit_id[1], fit_id[2], fit_id[3]))
if c_hid then
  print(("  the hidden machine itself simulated the same way: %.1f %.1f %.1f %% (what the simulation can reach)"):format(
    fit_hid[1], fit_hid[2], fit_hid[3]))
end
if opts.plot then
  prs.plot{Vs:select{"t", "torque_1"}, S_nom:slice(T):select{"t", "torque_1"}, S_id:slice(T):select{"t", "torque_1"},
           labels = {"measured", "nominal", "identified"}, channels = {"torque_1"}, file = opts.plot,
           title = "validation: torque of axis 1"}
  print("plot: " .. opts.plot)
end

-- 7. against the hidden truth (virtual only)
local zs, tb = {}, {}
if virtual then
  print("identified - hidden, in standard deviations (well-determined base parameters; the identification never saw the hidden machine):")
  -- the truth's base parameters: the same combinations of the hidden pi
  -- (the hidden machine differs from the nominal only in leading
  -- parameters, so each combination moves by its lead's difference)
  for _, k in ipairs(base.dependent) do
    if truth[k] ~= nominal[k] then error("identify_dynamics.lua: the hidden machine changes " .. k .. ", which enters only through others") end
  end
  for j, b in ipairs(r.base) do tb[j] = b.nominal + truth[base[j].lead] - nominal[base[j].lead] end
  for j, b in ipairs(r.base) do
    if applied[j] then
      zs[j] = (pib[j] - tb[j]) / b.sd
      print(("  %2d  %-36s hidden %12.5g  identified %12.5g +- %-9.2g (%+.2f sigma; raw %+.2f)"):format(j, b.name, tb[j],
        pib[j], b.sd, zs[j], (b.value - tb[j]) / b.sd))
    end
  end
end
rig:close()
return {report = r, pib = pib, tb = tb, base = base, applied = applied, truth = truth, zs = zs, fit_nom = fit_nom, fit_id = fit_id, fit_hid = fit_hid,
        out = out, plant = plant_file, model = m_file, nominal = nominal, pi = pi}
