-- paper_figure.lua — what the scripts of the paper's time-domain figures
-- (fig8.lua, fig9.lua) share: the checked run saved as CSV, and the figure
-- of the three motors the paper draws (angles relative to their start,
-- torques) with the ranges it is read by. Not a script of its own: each
-- figure script loads it beside itself, so that both figures are computed
-- and printed the one same way.
--   local fig = dofile(debug.getinfo(1, "S").source:match("^@(.*/)") .. "lib/paper_figure.lua")
local M = {}

-- the profile checked against the model (a figure never runs refused
-- motion), simulated with the coupling asked, saved as prefix.csv
function M.run(what, m, p, coupling, experiment, prefix)
  local ok, why = p:check(m)
  if not ok then error(what .. " profile refused:\n" .. table.concat(why, "\n"), 2) end
  local L = prs.sim(m, p, {coupling = coupling})
  L.meta.experiment = experiment
  L:save(prefix .. ".csv")
  return L
end

-- min and max of column c after the first 0.5 s: the sine starts with a
-- velocity step, and the torque spike that costs is not what the flexures need
function M.range(lg, c)
  local lo, hi = math.huge, -math.huge
  for i = 1, #lg do
    if lg:at(i, "t") >= 0.5 then
      local v = lg:at(i, c)
      lo, hi = math.min(lo, v), math.max(hi, v)
    end
  end
  return lo, hi
end

-- the motor angles relative to the start, as the paper plots them (the log
-- keeps the absolute angle i_R s), and the torques: plotted into
-- prefix.png, their ranges printed; returns that log
function M.motors(L, prefix, title)
  local rel = prs.log.new{columns = {"t", "motor_1", "motor_2", "motor_3", "torque_1", "torque_2", "torque_3"},
                          units = {"s", "rad", "rad", "rad", "N m", "N m", "N m"}, reserve = #L}
  local t, m1, m2, m3 = L:col("t"), L:col("motor_1"), L:col("motor_2"), L:col("motor_3")
  local q1, q2, q3 = L:col("torque_1"), L:col("torque_2"), L:col("torque_3")
  for i = 1, #L do
    rel:append{t[i], m1[i] - m1[1], m2[i] - m2[1], m3[i] - m3[1], q1[i], q2[i], q3[i]}
  end
  rel:plot{channels = {"motor_1", "motor_2", "motor_3", "torque_1", "torque_2", "torque_3"},
           file = prefix .. ".png", title = title}
  for i = 1, 3 do
    local a0, a1 = M.range(rel, "motor_" .. i)
    local t0, t1 = M.range(rel, "torque_" .. i)
    print(string.format("t > 0.5 s, motor %d: angle %+.3f .. %+.3f rad, torque %+.4f .. %+.4f N m", i, a0, a1, t0, t1))
  end
  return rel
end

return M
