-- ident_api.lua — the option tables of prs.ident (and prs.opt, which the
-- identification drives) from Lua: the names come from the C structs' name
-- tables (src/ident/prs_ident.h, src/opt/prs_opt.h), so a typo lists the
-- known keys, a wrong type or a value outside the field's range is refused
-- with the option's name, and the defaults are the C defaults.
local kit = dofile(arg[0]:match("^(.-tests)/[^/]+/[^/]+$") .. "/testkit.lua")("ident_api.lua")
local check, fails, has = kit.check, kit.fails, kit.has

local m = prs.model()

-- typos name the known keys, from every table the call reads
local e = fails("unknown option 'harmoincs'", prs.ident.excitation, m, {harmoincs = 3})
check(has(e, "known: w_coulomb states seed tol harmonics f0 periods", "actuator", "limits", "algorithm"),
      "excitation lists its keys: " .. tostring(e))
check(select(2, e:gsub(" seed ", "")) == 1, "a key two tables share is listed once: " .. e)
e = fails("unknown option 'coherence'", prs.ident.kt, m, prs.log.new{columns = {"t"}}, {coherence = 0.9})
check(has(e, "coherence_min", "kt0", "kT", "actuators"), "kt lists its keys: " .. tostring(e))
fails("unknown option 'ampl'", prs.ident.kt_excitation, m, {ampl = 1e-5})
fails("unknown option 'stribek'", prs.ident.friction, m, prs.log.new{columns = {"t"}}, {stribek = true})

-- types and ranges, with the option's name
fails("harmonics must be a whole number, got string", prs.ident.excitation, m, {harmonics = "5"})
fails("harmonics = 1e+308 is outside 1..10", prs.ident.excitation, m, {harmonics = 1e308})
fails("harmonics = 2.5 must be an integer", prs.ident.excitation, m, {harmonics = 2.5})
fails("seed = -1 is outside 0..", prs.ident.base, m, {seed = -1})
fails("axis = 4 is outside 0..3", prs.ident.kt_excitation, m, {axis = 4})
fails("f0 must be a number (Hz), got boolean", prs.ident.kt_excitation, m, {f0 = true})
fails("w_coulomb = inf is not a finite number", prs.ident.regressor, m, m:ik{}, {0, 0, 0}, {0, 0, 0}, {w_coulomb = math.huge})
fails("rad/s must be > 0", prs.ident.base, m, {w_coulomb = 0})
fails("stribeck must be a boolean, got string", prs.ident.friction, m, prs.log.new{columns = {"t"}}, {stribeck = "yes"})
fails("algorithm must be an NLopt name", prs.ident.excitation, m, {algorithm = 1})
fails("sigma must be a number or {a1, a2, a3}", prs.ident.dynamic, m, prs.log.new{columns = {"t"}}, {sigma = "big"})

-- the defaults are the C defaults: an empty table is no table
local p1 = prs.ident.kt_excitation(m)
local p2 = prs.ident.kt_excitation(m, {})
local p3 = prs.ident.kt_excitation(m, {axis = 0, f0 = 1, f1 = 95, period = 1, periods = 4, amp = 20e-6})
check(p1:duration() == 4 and p2:duration() == 4 and p3:duration() == 4, "kt_excitation: 4 periods of 1 s by default")
local b1, b2 = prs.ident.base(m), prs.ident.base(m, {states = 200, seed = 1, tol = 0, w_coulomb = 0.5})
check(b1.rank == b2.rank and tostring(b1) == tostring(b2), "base: the defaults spelt out give the same base")

-- prs.opt.minimize reads prs_opt_problem's names
local f = function(x) return (x[1] - 1) ^ 2 end
e = fails("unknown option 'maxevals'", prs.opt.minimize, {f = f, x0 = {0}, maxevals = 10})
check(has(e, "known: ", "maxeval", "xtol_rel", "constraint_tol", "x0", "constraints"), "minimize lists its keys: " .. tostring(e))
fails("maxeval = 1e+308 is outside", prs.opt.minimize, {f = f, x0 = {0}, maxeval = 1e308})
fails("seed = -1 is outside 0..", prs.opt.minimize, {f = f, x0 = {0}, seed = -1})
fails("xtol_rel must be a number, got string", prs.opt.minimize, {f = f, x0 = {0}, xtol_rel = "tight"})
local r = prs.opt.minimize{f = f, x0 = {0}, lower = {-5}, upper = {5}, algorithm = "LN_BOBYQA"}
kit.near(r.x[1], 1, 1e-4, "minimize with the default tolerances")

kit.done()
