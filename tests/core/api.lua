-- api.lua — the Lua API of the model exactly as issue 2 writes it, and its
-- error paths. Run by ctest through prsh; any failed check raises.
local kit = dofile(arg[0]:match("^(.-tests)/[^/]+/[^/]+$") .. "/testkit.lua")("api.lua")
local check, near, fails = kit.check, kit.near, kit.fails

-- units
near(mm, 1e-3, 0, "mm"); near(um, 1e-6, 0, "um"); near(deg, math.pi / 180, 1e-18, "deg")
near(ms, 1e-3, 0, "ms"); near(Hz, 1, 0, "Hz"); near(prs.units.mm, mm, 0, "prs.units.mm")

-- model and params
local m = prs.model()
near(m.params.L, 0.109215, 1e-15, "Table 1 L")
near(m.params.alpha0, math.pi / 4, 1e-15, "alpha0 in rad")
check(m.params.elastic == "energy", "default elastic")
local mp = prs.model{L = 0.11, elastic = "paper"}
near(mp.params.L, 0.11, 0, "override L"); check(mp.params.elastic == "paper", "override elastic")
fails("unknown parameter 'Lx'", prs.model, {Lx = 1})
fails("must be positive", prs.model, {a = -1})
fails("parameter L must be a number", prs.model, {L = "long"})
fails("elastic", prs.model, {elastic = "both"})

-- ik / fk
local s = m:ik{pz = 78 * mm}
check(prs.mat.ismat(s) and #s == 3, "ik returns a 3-vector")
-- independent: pz = 78 mm, flat: s = a - b - sqrt(L^2 - pz^2)
local p = m.params
near(s[1], p.a - p.b - math.sqrt(p.L ^ 2 - 0.078 ^ 2), 1e-15, "ik flat")
local pose = m:fk(s)
for _, k in ipairs{"px", "py", "pz", "psi", "theta", "phi"} do check(type(pose[k]) == "number", "pose." .. k) end
near(pose.pz, 0.078, 1e-13, "fk pz")
local s2 = m:ik{pz = 77 * mm, psi = 0.5 * deg, theta = -0.3 * deg}
local q2 = m:fk({s2[1], s2[2], s2[3]}, {pz = 77 * mm})
near(q2.psi, 0.5 * deg, 1e-13, "fk psi from a table s"); near(q2.theta, -0.3 * deg, 1e-13, "fk theta")
check(tostring(pose):find("mm", 1, true), "pose prints in mm")
fails("unreachable by actuator", m.ik, m, {pz = 200 * mm})
fails("unknown pose field 'tehta'", m.ik, m, {pz = 78 * mm, tehta = 1})
fails("not a finite number", m.ik, m, {pz = 0 / 0})
fails("expected 3 numbers", m.fk, m, {1, 2})
fails("expected a number", m.fk, m, {1, "x", 3})
fails("not a finite number", m.fk, m, {0 / 0, 0, 0})
fails("expected a pose table", m.ik, m, 5)

-- parasitic, passive
local phi, px, py = m:parasitic(1 * deg, 1 * deg)
near(phi, math.atan(math.sin(deg) ^ 2 / (2 * math.cos(deg))), 1e-17, "parasitic phi (A6)")
check(type(px) == "number" and type(py) == "number", "parasitic px, py")
local pas = m:passive(m:ik{})
near(pas.alpha[1], 45 * deg, 1e-12, "alpha at home"); check(#pas.beta == 3 and #pas.beta[2] == 3, "beta shape")

-- jacobians
local J = m:jacobians(s)
check(J.plat:rows() == 6 and J.plat:cols() == 3, "plat 6x3")
check(J.alpha:rows() == 3 and J.q:cols() == 3, "alpha, q 3x3")
check(#J.beta == 3 and J.beta[1]:rows() == 3, "beta x3")
check(#J.bar == 3 and J.bar[3]:rows() == 4 and J.bar[3]:cols() == 3, "bar 4x3")
local Jd = m:jacobians(s, {0.01, 0, 0})
check(Jd.dplat and Jd.dalpha and Jd.dq and #Jd.dbeta == 3 and #Jd.dbar == 3, "derivatives with sd")
-- J_plat against a finite difference of fk, through the Lua API
local h = 1e-7
local a = m:fk{s[1] + h, s[2], s[3]}
local b = m:fk{s[1] - h, s[2], s[3]}
near(J.plat:at(3, 1), (a.pz - b.pz) / (2 * h), 1e-7, "J_plat(3,1) vs finite difference")

-- dynamics
local z = {0, 0, 0}
local F, t = m:inverse_dynamics(s, z, z, {terms = true})
check(#F == 3, "F vector")
local sum = 0
for _, k in ipairs{"sliders", "bars", "plat_trans", "plat_rot", "revolute", "spherical", "gravity", "external"} do
  check(prs.mat.ismat(t[k]), "term " .. k); sum = sum + t[k][1]
end
near(sum, F[1], 1e-12, "terms sum to F")
local Fw = m:inverse_dynamics(s, z, z, {fext = {0, 0, -10}, at = {0, 0, 0}})
-- a downward 10 N on P is carried by the three sliders: sum of J_plat(z) weighted
local Jz = J.plat
near((Fw - F)[1], 10 * Jz:at(3, 1), 1e-9, "fext at P = J_plat,z^T f")
fails("unknown option 'term'", m.inverse_dynamics, m, s, z, z, {term = true})
fails("option 'at' given without 'fext'", m.inverse_dynamics, m, s, z, z, {at = {0, 0, 0}})
local M = m:mass(s)
check(M:rows() == 3 and M:at(1, 2) == M:at(2, 1), "mass symmetric")
local T, V = m:energy(s, {0.01, 0.02, 0})
check(T > 0 and type(V) == "number", "energy")
local sdd = m:forward_dynamics(s, z, F + prs.mat{1, 0, 0})
local Mi = M:inv()
near(sdd[1], Mi:at(1, 1), 1e-9, "forward dynamics = M^-1 dF")
local f, shapes = m:modes()
near(f[1], 45.1, 0.2, "Z mode"); check(shapes:rows() == 3, "shapes")

-- issue 10: the mirror assembly below the base is refused, by m:ik and m:check
fails("other assembly mode", m.ik, m, {pz = -78 * mm})
local ok_mirror, why = m:check{pz = -78 * mm}
check(not ok_mirror and why[1]:find("other assembly mode", 1, true), "m:check refuses the mirror pose")
check(m:check{pz = 78 * mm}, "m:check passes the upper pose")
-- an unstable configuration has no modes (was -1.77 Hz)
fails("unstable configuration", function() return prs.model{kr = 0, ksf = 0, kst = 0}:modes() end)
-- huge inputs are errors naming the input, never inf or NaN
local big = {1e308, 0, 0}
fails("sd = (1e+308", m.jacobians, m, s, big)
fails("sd = (1e+308", m.inverse_dynamics, m, s, big, z)
fails("sd = (1e+308", m.energy, m, s, big)
fails("sd = (1e+308", m.forward_dynamics, m, s, big, z)
fails("sdd = (1e+308", m.inverse_dynamics, m, s, z, {1e308, 1e308, 0})
fails("sd = (1e+200", m.energy, m, s, {1e200, 0, 0})

-- as-built geometry (issue 12)
local g0 = m.geometry
check(g0.symmetric == true and #g0.A == 3 and g0.A[1][1] == p.a and g0.L[2] == p.L, "m.geometry of Table 1")
near(g0.alpha_rest[3], 45 * deg, 1e-15, "rest angle of Table 1")
local mg = prs.model{geometry = {L = {0.1093, 0.1092, 0.1091}, A = {{p.a + 0.2 * mm, 0.1 * mm, -0.3 * mm},
  {-p.a / 2, p.a * math.sqrt(3) / 2, 0.2 * mm}, {-p.a / 2, -p.a * math.sqrt(3) / 2, 0}},
  ["PB2.w"] = 0.3 * mm, ["m0_1.x"] = 0.004}}
local gg = mg.geometry
check(gg.symmetric == false, "errors take the general path")
near(gg.L[1], 0.1093, 0, "geometry L"); near(gg.PB[2][3], 0.3 * mm, 0, "geometry by name PB2.w")
near(gg.m0[1][1], 0.004, 0, "m0_1.x"); near(gg.A[1][3], -0.3 * mm, 0, "A1.z")
check(tostring(mg):find("as-built", 1, true), "tostring says as-built")
-- the flexures rest at the assembly configuration, not at 45 deg
local hp, hs = mg:home()
local _, hs_table1 = m:home()
near(hs[1], hs_table1[1], 0, "default s_rest is Table 1's home s")
local pas0 = mg:passive(hs)
for i = 1, 3 do
  near(pas0.alpha[i], gg.alpha_rest[i], 1e-12, "alpha = alpha_rest at the assembly configuration")
  for j = 1, 3 do near(pas0.beta[i][j], 0, 1e-12, "beta = 0 there") end
end
check(math.abs(gg.alpha_rest[1] - 45 * deg) > 1e-4, "the rest angle is the as-built one")
near(hp.pz, mg:fk(hs).pz, 1e-15, "home pose is the FK at s_rest")
-- IK and FK: independent check of the six constraints from the geometry table
local sg = mg:ik{pz = 78 * mm, psi = 0.4 * deg, theta = -0.3 * deg}
local q = mg:fk(sg)
near(q.pz, 78 * mm, 1e-13, "fk(ik) pz"); near(q.psi, 0.4 * deg, 1e-13, "fk(ik) psi")
local function rot(ps, th, ph)
  local Rx = prs.mat{{1, 0, 0}, {0, math.cos(ps), -math.sin(ps)}, {0, math.sin(ps), math.cos(ps)}}
  local Ry = prs.mat{{math.cos(th), 0, math.sin(th)}, {0, 1, 0}, {-math.sin(th), 0, math.cos(th)}}
  local Rz = prs.mat{{math.cos(ph), -math.sin(ph), 0}, {math.sin(ph), math.cos(ph), 0}, {0, 0, 1}}
  return Ry * Rx * Rz
end
local R = rot(q.psi, q.theta, q.phi)
for i = 1, 3 do
  local s0 = gg.s0[i] * (1 / math.sqrt((gg.s0[i]:T() * gg.s0[i]):at(1, 1)))
  local m0 = gg.m0[i] * (1 / math.sqrt((gg.m0[i]:T() * gg.m0[i]):at(1, 1)))
  local B = prs.mat{q.px, q.py, q.pz} + R * gg.PB[i]
  local CB = B - gg.A[i] - s0 * sg[i]
  near(math.sqrt((CB:T() * CB):at(1, 1)), gg.L[i], 1e-13, "bar length " .. i)
  near((CB:T() * m0):at(1, 1), 0, 1e-13, "bar " .. i .. " in its plane")
end
local phg, pxg, pyg = mg:parasitic(0.4 * deg, -0.3 * deg, 78 * mm)
near(phg, q.phi, 1e-14, "parasitic phi from the constraints"); near(pxg, q.px, 1e-14, "px")
check(mg:check{pz = 78 * mm, psi = 0.4 * deg}, "m:check with a geometry")
check(mg:check(sg), "m:check(s) with a geometry")
fails("other assembly mode", mg.ik, mg, {pz = -78 * mm})
local Fg = mg:inverse_dynamics(sg, {0.01, 0, 0}, z)
check(#Fg == 3, "inverse dynamics with a geometry")
local fg = mg:modes()
check(math.abs(fg[1] - 45.1) < 1, "modes with a geometry near Table 1's")
-- errors name the entry
fails("unknown geometry key 'Lx'", prs.model, {geometry = {Lx = 1}})
fails("geometry.A[2] must be 3 numbers", prs.model, {geometry = {A = {{1, 0, 0}, {1, 2}, {0, 0, 0}}}})
fails("geometry.L[3] must be a number", prs.model, {geometry = {L = {0.1, 0.1, "x"}}})
fails("L2 = -0.1 m must be positive", prs.model, {geometry = {L = {0.1, -0.1, 0.1}}})
fails("geometry s0_1", prs.model, {geometry = {s0 = {{0, 0, 0}, {-0.5, -0.8, 0}, {-0.5, 0.8, 0}}}})
check(prs.model{geometry = {force_general = true}}.geometry.symmetric == false, "force_general")
-- m:ik on the general geometry: the pose accessor's IK is the one m:ik
-- returns (run once), the same sliders as the symmetric closed form and as
-- m:fk back; an unreachable pose is m:ik's error
local mgen = prs.model{geometry = {force_general = true}}
local qg = {pz = 77 * mm, psi = 0.5 * deg, theta = -0.3 * deg}
local sgen, ssym = mgen:ik(qg), m:ik(qg)
for i = 1, 3 do near(sgen[i], ssym[i], 1e-12, "general m:ik = symmetric m:ik, slider " .. i) end
local back = mgen:fk(sgen)
near(back.pz, qg.pz, 1e-12, "m:fk(m:ik(q)).pz, general"); near(back.theta, qg.theta, 1e-12, "m:fk(m:ik(q)).theta, general")
fails("other assembly mode", mgen.ik, mgen, {pz = -78 * mm})
fails("unknown pose field 'tehta'", mgen.ik, mgen, {pz = 78 * mm, tehta = 1})
-- the wrench options list their keys
fails("m:inverse_dynamics: unknown option 'term' (known: fext at terms)", m.inverse_dynamics, m, s, z, z, {term = true})

-- prs.mat
local A = prs.mat{{2, 1}, {1, 3}}
local x = A:solve(prs.mat{3, 5})
near(x[1], 0.8, 1e-15, "solve"); near(x[2], 1.4, 1e-15, "solve")
local I = A * A:inv()
near(I:at(1, 1), 1, 1e-15, "inv"); near(I:at(1, 2), 0, 1e-15, "inv")
check((-A):at(2, 2) == -3 and (2 * A):at(1, 2) == 2 and (A * 2):at(1, 2) == 2, "unm, scalar")
check((A - A):at(1, 1) == 0 and (A + A):at(2, 1) == 2, "+ -")
check(A:T():at(1, 2) == 1 and #A == 2 and A:totable()[2][2] == 3, "T # totable")
check(tostring(A):find("prs.mat 2x2", 1, true), "tostring")
fails("shapes 2x2 and 3x1 differ", function() return A + prs.mat{1, 2, 3} end)
fails("inner dimensions differ", function() return A * prs.mat{1, 2, 3} end)
fails("singular", function() return prs.mat{{1, 2}, {2, 4}}:inv() end)
fails("m:at(i, j)", function() return A[1] end)
-- maxabs: the peak |a_ij| wherever it is, and a NaN is not hidden
check(prs.mat{{1, -7}, {3, 2}}:maxabs() == 7 and prs.mat{0, 0, 0}:maxabs() == 0, "maxabs")
local nanm = prs.mat{1, 0 / 0, 5}
check(nanm:maxabs() ~= nanm:maxabs(), "maxabs of a NaN entry is NaN")
check(prs.mat{0 / 0, 1, 2}:maxabs() ~= prs.mat{0 / 0, 1, 2}:maxabs(), "maxabs: NaN first")

kit.done()
