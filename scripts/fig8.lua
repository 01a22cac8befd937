-- fig8.lua — the paper's Fig. 8 in simulation: pz sine of 2 mm at 0.5 Hz
-- about home, Table 1's control and actuators.
--   prsh scripts/fig8.lua [out_prefix] [coupled|decoupled]
-- Writes <prefix>.csv (the full simulation log) and <prefix>.png (motor
-- angles and motor torques of the three motors). The motor angles are
-- plotted relative to their start, as the paper plots them (the log keeps
-- the absolute angle i_R s).
local prefix = arg and arg[1] or "fig8"
local coupling = arg and arg[2] or "coupled"
local fig = dofile((debug.getinfo(1, "S").source:match("^@(.*/)") or "./") .. "lib/paper_figure.lua")

local m = prs.model()
local p = prs.profile.sine{amp = {pz = 2*mm}, freq = 0.5, duration = 4}
local L = fig.run("Fig. 8", m, p, coupling, "paper Fig. 8: pz sine 2 mm, 0.5 Hz", prefix)
fig.motors(L, prefix, "Fig. 8 (simulated, " .. coupling .. "): pz = 2 mm sin(2 pi 0.5 t)")
print("wrote " .. prefix .. ".csv and " .. prefix .. ".png")
