-- calib_api.lua — prs.calib from Lua: design, a virtual instrument on a
-- machine with hidden errors, identification, the report, the calibration
-- file and validation, and the error paths. Run by ctest through prsh.
local kit = dofile(arg[0]:match("^(.-tests)/[^/]+/[^/]+$") .. "/testkit.lua")("calib_api.lua")
local check, fails = kit.check, kit.fails

local m = prs.model()

-- design: n checked configurations, better than random selections
local c, dr = prs.calib.design(m, 30)
check(#c == 30 and dr.n == 30 and dr.rank == 33, "30 configurations, rank 33")
check(dr.index > dr.random_index and dr.smin > dr.random_smin, ("designed %g vs random %g"):format(dr.index, dr.random_index))
for k, q in ipairs(c) do
  local ok = m:check(q.pose)
  check(ok, "designed pose " .. k .. " passes m:check")
end
check(tostring(dr):find("geometric mean of the singular values", 1, true), "design report prints")

-- hidden errors (truth): the calibration must find them
local errors = {L1 = 0.3 * mm, ["A2.z"] = -0.2 * mm, ["PB3.u"] = 0.25 * mm, ["m0_2.t1"] = 0.3 * deg}
local d = prs.calib.measure(m, c, {errors = errors, seed = 7})
check(d:rows() == 30, "30 measured rows")
local cal, r = prs.calib.kinematic(m, d)
check(r.rank == 33 and #r.null == 0, "33 of 33 identifiable from full poses")
for _, k in ipairs{"px", "py", "pz"} do
  check(r.residuals.before[k] > 5 * um, k .. " off before")
  check(r.residuals.after[k] < 1.5 * um, k .. " at the noise after: " .. r.residuals.after[k] / um)
  check(r.residuals.cv[k] < 2 * um, k .. " held out: " .. r.residuals.cv[k] / um)
end
for name, delta in pairs(errors) do
  local est = r.values[name] - r.initial[name]
  check(math.abs(est - delta) < 4 * r.std[name] + 1e-12, ("%s: %g vs %g (std %g)"):format(name, est, delta, r.std[name]))
end
check(tostring(r):find("rank 33 of 33", 1, true) and tostring(r):find("held out", 1, true), "report prints")
check(tostring(cal):find("as-built geometry", 1, true), "the calibrated model: " .. tostring(cal))
check(math.abs(cal.geometry.L[1] - (m.params.L + r.values.L1 - r.initial.L1)) < 1e-15, "its L1")

-- new measurements of the same machine: the calibration predicts them
local d2 = prs.calib.measure(m, c, {errors = errors, seed = 8})
check(prs.calib.residuals(m, d2, r).pz < 2 * um, "validation on new data")
check(prs.calib.residuals(m, d2).pz > 5 * um, "the nominal model does not")
check(math.abs(prs.calib.residuals(cal, d2).pz - prs.calib.residuals(m, d2, r).pz) < 1e-12, "the model predicts as the report")
local _, again = prs.calib.kinematic(cal, d, {folds = 0})
check(math.abs(again.residuals.before.pz - r.residuals.after.pz) < 1e-12 and again.iters <= 2, "nothing left to find")

-- partial data: three height probes (pz, psi, theta): 3 null combinations
local dp = prs.calib.measure(m, c, {errors = errors, columns = {"pz", "psi", "theta"}})
local _, rp = prs.calib.kinematic(m, dp, {folds = 0})
check(rp.rank == 30 and #rp.null == 3, "pz, psi, theta only: rank 30, 3 null, got " .. rp.rank)
check(rp.residuals.after.px == nil, "px not measured, not reported")
-- offsets with A: 3 null combinations, named in words
local _, ro = prs.calib.kinematic(m, d, {free = "geometry offset", folds = 0})
check(ro.n_free == 36 and #ro.null == 3 and ro.null[1]:find("cannot be told apart", 1, true), "offsets: 3 null")

-- the calibration file: save, load, validate from the file
local path = os.tmpname()
prs.calib.save(r, path, {note = "api test"})
local g, f = prs.calib.load(path)
check(math.abs(g.L1 - (m.params.L + (r.values.L1 - r.initial.L1))) < 1e-9, "L1 through the file")
check(f.kinematic.note == "api test" and f.kinematic.prsh == prs.version and f.std.L1 > 0, "file records")
check(math.abs(prs.calib.residuals(m, d2, path).pz - prs.calib.residuals(m, d2, r).pz) < 1e-8, "file predicts as the report")
-- prs.model{calibration = file}: the model of the file predicts as the calibrated model does
local mf = prs.model{calibration = path}
check(math.abs(mf.geometry.L[1] - g.L1) < 1e-12 and not mf.geometry.symmetric, "prs.model{calibration = file} carries L1")
local sf = {0.4e-3, 0.2e-3, 0.35e-3}
local pf, pc = mf:fk(sf), cal:fk(sf)
check(math.abs(pf.pz - pc.pz) < 1e-8 and math.abs(pf.psi - pc.psi) < 1e-7,
  ("the file's model = the calibrated model (9 digits): dpz %.3g m, dpsi %.3g rad"):format(pf.pz - pc.pz, pf.psi - pc.psi))
fails("not both", prs.model, {calibration = path, geometry = {L = {0.1, 0.1, 0.1}}})
-- [drive] written by someone else survives a new save
local fh = io.open(path, "a"); fh:write("[drive]\nnode1.sign = -1\n"); fh:close()
prs.calib.save(r, path)
local _, f2 = prs.calib.load(path)
check(f2.drive["node1.sign"] == "-1", "[drive] kept")
fh = io.open(path, "w"); fh:write("[kinematic]\nL1 = dofile('x')\n"); fh:close()
fails("line 2: L1 = 'dofile('x')' is not a finite number", prs.calib.load, path)
os.remove(path)

-- a CSV data set on disk
local csv = os.tmpname()
d:save(csv)
local _, rc = prs.calib.kinematic(m, csv, {folds = 0})
check(rc.rank == 33 and rc.data == csv, "from a CSV path")
os.remove(csv)

-- a rig log's encoder columns (the log schema's s_enc_i)
local enc = prs.log.new{columns = {"s_enc_1", "s_enc_2", "s_enc_3", "pz", "psi", "theta"}}
for k = 1, d:rows() do
  local row = d:row(k)
  enc:append{row.s_1, row.s_2, row.s_3, row.pz, row.psi, row.theta}
end
local _, re = prs.calib.kinematic(m, enc, {folds = 0})
check(re.rank == 30 and re.residuals.after.pz < 1.5 * um, "from s_enc_i columns")

-- errors name the function and the argument
fails("prs.calib.kinematic: unknown option 'fold'", prs.calib.kinematic, m, d, {fold = 3})
fails("unknown parameter or group 'L4'", prs.calib.kinematic, m, d, {free = "L4"})
fails("sigma.pz", prs.calib.kinematic, m, d, {sigma = {pz = -1}})
fails("no column s_1", prs.calib.kinematic, m, prs.log.new{columns = {"pz"}})
fails("cannot choose 500 of 400", prs.calib.design, m, 500)
fails("errors: unknown parameter 'L9'", prs.calib.measure, m, c, {errors = {L9 = 1}})
fails("configuration 2", prs.calib.measure, m, {c[1].s, 7})
check(prs.calib.measure(m, {c[1].s, c[2]}):rows() == 2, "triples and design entries alike")

kit.done()
