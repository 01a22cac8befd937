-- study_fig8_fast.lua — scripts/study_fig8.lua's grid (kV x kP, 45 points
-- of the 4 s Fig. 8 simulation) with each point as a study should run it
-- when it needs only metrics: prs.sim's fast mode and metrics computed in C
-- during the run (metrics_only), plus the linearised bandwidth. Run by
-- bench/study_bench.sh beside the exact, fully logged study.
local m = prs.model()
local fig8 = prs.profile.sine{amp = {pz = 2*mm}, freq = 0.5, duration = 4}

local S = prs.sweep.study{
  name = "fig8_gains_fast", out = "fig8_gains_fast", design = "grid",
  params = {{"controller.kV", 40, 120, n = 9}, {"controller.kP", 0.5, 2.5, n = 5}},
  run = function(p, seed)
    local r = prs.sim(m, fig8, {controller = p.controller, seed = seed, check = false, fast = true, metrics_only = true})
    local bw = prs.sim.bandwidth(m, {controller = p.controller})
    return {err_rms = r.err_rms_pz, err_max = r.err_max_pz, i_peak = r.current_peak, torque_peak = r.torque_peak,
            bw_pz = bw.pz, bw_psi = bw.psi}
  end}
return S:main(arg)
