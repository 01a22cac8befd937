-- fig9.lua — the paper's Fig. 9 in simulation: each actuator moves as in
-- Fig. 8 (the slider amplitude that 2 mm of pz needs) with 120 deg of phase
-- between them, which tilts the platform.
--   prsh scripts/fig9.lua [out_prefix] [coupled|decoupled]
-- Writes <prefix>.csv and <prefix>.png (motor angles relative to the start
-- and motor torques of the three motors).
local prefix = arg and arg[1] or "fig9"
local coupling = arg and arg[2] or "coupled"
local fig = dofile((debug.getinfo(1, "S").source:match("^@(.*/)") or "./") .. "lib/paper_figure.lua")

local m = prs.model()
local home = m.pz_home or m:home().pz
local hi, lo = m:ik{pz = home + 2*mm}, m:ik{pz = home - 2*mm}
local amp = (hi[1] - lo[1]) / 2           -- slider amplitude of Fig. 8
local _, s_home = m:home()
local p = prs.profile.sine{space = "joint", amp = {amp, amp, amp}, offset = {s_home[1], s_home[2], s_home[3]},
                           phase = {0, 120*deg, 240*deg}, freq = 0.5, duration = 4}
local L = fig.run("Fig. 9", m, p, coupling, "paper Fig. 9: slider sines of Fig. 8 with 120 deg phase shifts", prefix)
fig.motors(L, prefix, "Fig. 9 (simulated, " .. coupling .. "): sliders 120 deg apart")
local p0, p1 = fig.range(L, "psi")
local th0, th1 = fig.range(L, "theta")
print(string.format("tilt: psi %+.3f .. %+.3f deg, theta %+.3f .. %+.3f deg", p0/deg, p1/deg, th0/deg, th1/deg))
print("wrote " .. prefix .. ".csv and " .. prefix .. ".png")
