-- test_workflow.lua — scripts/identify_dynamics.lua on the simulated rig
-- (ctest ident_workflow): a hidden machine that is not the model, identified
-- from the rig's 5 ms log; the well-determined base parameters within 3
-- sigma of the hidden truth, the validation fit from the nominal model's to
-- >= 95 %, and the machine file read back the same.
local kit = dofile(arg[0]:match("^(.-tests)/[^/]+/[^/]+$") .. "/testkit.lua")("ident_workflow", {verbose = true})
local check = kit.check
local src = arg[1] or "."
local out = os.tmpname()
local f = io.open(out, "w") -- a machine file with a kinematic section first: it must survive
f:write("[kinematic]\nnote = kept\n\n[dynamic]\nold.key = 1\n\n[drive]\nnode = 1\n")
f:close()
arg = {"rehearse", out, "seed=1", "calibration=" .. out}
local R = dofile(src .. "/scripts/identify_dynamics.lua")
local n = 0
for j, z in pairs(R.zs) do
  n = n + 1
  check(math.abs(z) <= 3, ("base %d (%s) within 3 sigma of the hidden truth: %+.2f"):format(j, R.report.base[j].name, z))
end
check(n >= 9, ("at least the 9 actuator parameters are well determined (%d)"):format(n))
for i = 1, 3 do
  check(R.fit_id[i] >= 95 and R.fit_id[i] > R.fit_nom[i],
        ("axis %d validation torque fit %.1f %% -> %.1f %% (>= 95)"):format(i, R.fit_nom[i], R.fit_id[i]))
end
-- the file: [kinematic] kept, [dynamic] replaced, reads back the same plant and model
local text = io.open(out):read("a")
check(text:find("note = kept", 1, true) and text:find("node = 1", 1, true),
      "the other sections are kept")
check(not text:find("old.key", 1, true), "the old [dynamic] section is replaced")
local m = prs.model{calibration = out}
local pl = prs.plant.load(out):params()
for _, k in ipairs{"Mplat", "kr", "ksf", "kst", "Iw"} do
  check(m.params[k] == R.pi[k], ("prs.model{calibration}.params.%s = the identified %.17g"):format(k, R.pi[k]))
end
check(prs.model{calibration = out, kr = 50}.params.kr == 50, "a parameter given by name overrides the file")
for i = 1, 3 do
  local a = pl.axes[i].actuator
  check(math.abs(a.J1 + a.J2 - R.pi["Ja_" .. i]) <= 1e-15 * R.pi["Ja_" .. i] * 10, ("axis %d Ja read back"):format(i))
  check(a.c1 == R.pi["c_" .. i], ("axis %d c read back"):format(i))
end
local bad = io.open(out .. ".bad", "w")
bad:write("[dynamic]\nmodel.Mplatt = 1\n")
bad:close()
local ok, err = pcall(prs.model, {calibration = out .. ".bad"})
check(not ok and tostring(err):find("Mplatt") and tostring(err):find(":2:"), "a misspelt model key names file:line: " .. tostring(err))
os.remove(out .. ".bad")
os.remove(out)
kit.done()
