-- small_study.lua — the study the sharding tests run (tests/study): a 4 x 3
-- grid of the velocity and position loop gains, each point a short Fig. 8
-- simulation with seeded current noise (so the per-point seed matters),
-- plus a point that fails on purpose. Runs serially, under GNU parallel and
-- as a Slurm array unchanged:
--   prsh small_study.lua --out DIR/small [--shard i/n | --shards n | --merge n]
local m = prs.model()
local p = prs.profile.sine{amp = {pz = 2*mm}, freq = 0.5, duration = 0.25}
local S = prs.sweep.study{
  name = "small", out = "small", design = "grid", seed = 7,
  params = {{"controller.kV", values = {40, 55, 65, 90}}, {"controller.kP", values = {0.5, 1, 2}}},
  units = {["controller.kV"] = "1/s", ["controller.kP"] = "A s/rad", err_rms = "m", i_peak = "A"},
  run = function(pt, seed)
    if pt.controller.kV == 55 and pt.controller.kP == 2 then error("this point fails on purpose") end
    local L = prs.sim.run(m, p, {controller = pt.controller, seed = seed, current_noise = 0.01, check = false})
    local e2, ipk = 0, 0
    local pz, pzc, i1 = L:col("pz"), L:col("pz_cmd"), L:col("current_1")
    for r = 1, #L do
      e2 = e2 + (pz[r] - pzc[r])^2
      ipk = math.max(ipk, math.abs(i1[r]))
    end
    if os.getenv("SMALL_STUDY_KILL_AT") == tostring(pt.controller.kV .. "/" .. pt.controller.kP) then
      os.execute("kill -9 $PPID") -- the test kills this shard, really, mid-study
    end
    return {err_rms = math.sqrt(e2 / #L), i_peak = ipk, noise = L:at(#L, "current_1")}
  end}
return S:main(arg)
