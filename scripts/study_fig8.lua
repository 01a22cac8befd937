-- study_fig8.lua — a gain study on the paper's Fig. 8 motion: the position
-- loop's kV against the velocity loop's kP on a 9 x 5 grid (45 points),
-- each point the whole 4 s Fig. 8 simulation (pz 2 mm sine at 0.5 Hz,
-- coupled, h = 0.5 ms) plus the linearised bandwidth. The same file runs
-- serially, on every core with GNU parallel and as a Slurm array:
--   prsh scripts/study_fig8.lua [--out prefix]          one process: prefix.csv
--   prsh scripts/study_fig8.lua --command parallel 2    print the GNU parallel command (then run it)
--   prsh scripts/study_fig8.lua --command slurm 8       print the sbatch --array command
--   prsh scripts/study_fig8.lua --submit slurm 8        submit it (and the merge job after it)
--   prsh scripts/study_fig8.lua --shard 3/8             one shard by hand; --merge 8 merges
-- prsh scripts/study_fig8.lua --plot [prefix] draws prefix.csv: a heat map of
-- the tracking error, contours of the bandwidth and the Pareto front of
-- bandwidth against peak current (prefix_*.png).
local m = prs.model()
local fig8 = prs.profile.sine{amp = {pz = 2*mm}, freq = 0.5, duration = 4}

local S = prs.sweep.study{
  name = "fig8_gains", out = "fig8_gains", design = "grid",
  params = {{"controller.kV", 40, 120, n = 9}, {"controller.kP", 0.5, 2.5, n = 5}},
  units = {["controller.kV"] = "1/s", ["controller.kP"] = "A s/rad", bw_pz = "Hz", bw_psi = "Hz",
           err_rms = "m", err_max = "m", i_peak = "A", torque_peak = "N m"},
  run = function(p, seed)
    local L = prs.sim.run(m, fig8, {controller = p.controller, seed = seed, check = false})
    -- whole columns at once (prs.mat in C), not a Lua loop over 8001 rows
    local e = L:col("pz") - L:col("pz_cmd")
    local ipk, qpk = 0, 0
    for j = 1, 3 do
      ipk = math.max(ipk, L:col("current_" .. j):maxabs())
      qpk = math.max(qpk, L:col("torque_" .. j):maxabs())
    end
    local bw = prs.sim.bandwidth(m, {controller = p.controller})
    return {err_rms = e:norm() / math.sqrt(#L), err_max = e:maxabs(), i_peak = ipk, torque_peak = qpk, bw_pz = bw.pz,
            bw_psi = bw.psi}
  end}

if arg and arg[1] == "--plot" then
  local prefix = arg[2] or S.out
  local L = prs.log.load(prefix .. ".csv")
  print(prs.sweep.map(L, {x = "controller_kV", y = "controller_kP", z = "err_rms", file = prefix .. "_err.png",
                          title = "Fig. 8: rms tracking error of pz"}))
  print(prs.sweep.map(L, {x = "controller_kV", y = "controller_kP", z = "bw_pz", kind = "contour",
                          file = prefix .. "_bw.png", title = "bandwidth of pz (linearised)"}))
  print(prs.sweep.pareto(L, {x = "bw_pz", y = "i_peak", sense = {"max", "min"}, file = prefix .. "_pareto.png",
                             title = "bandwidth against peak current"}))
  return
end
return S:main(arg)
