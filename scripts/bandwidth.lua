-- bandwidth.lua — the -3 dB bandwidth of pz, psi and theta (commanded to
-- reached, relative to the static gain) for Table 1's control and
-- actuators, two independent ways: the linearised sampled-data loop and
-- simulated small sines through the full nonlinear simulation.
--   prsh scripts/bandwidth.lua [out_prefix] [key=value ...]
-- key=value overrides a controller or actuator parameter, e.g. kV=100 kt=0.5;
-- sweep=0 skips the simulated sweep (the linearised loop only)
-- Writes <prefix>_freqresp.csv (f, mag_*, phase_*) and <prefix>_bode.png.
local prefix = arg and arg[1] or "bandwidth"
local controller, actuator, do_sweep = {}, {}, true
local known_c, known_a = prs.sim.params().controller, prs.sim.params().actuator
for i = 2, arg and #arg or 0 do
  local k, v = arg[i]:match("^([%w_]+)=(.+)$")
  if not k or not tonumber(v) then error("bandwidth.lua: argument " .. arg[i] .. " is not key=number") end
  if k == "sweep" then do_sweep = tonumber(v) ~= 0
  elseif known_c[k] then controller[k] = tonumber(v)
  elseif known_a[k] then actuator[k] = tonumber(v)
  else error("bandwidth.lua: unknown parameter " .. k) end
end

local m = prs.model()
local opts = {controller = controller, actuator = actuator}
local t0 = os.clock()
opts.method = "linear"
local lin = prs.sim.bandwidth(m, opts)
local t1 = os.clock()
opts.method = "sweep"
local sw = do_sweep and prs.sim.bandwidth(m, opts) or {pz = 0 / 0, psi = 0 / 0, theta = 0 / 0}
local t2 = os.clock()

local c = prs.sim.params().controller
for k, v in pairs(controller) do c[k] = v end
print(string.format("Bandwidth at home, kV = %g 1/s, kP = %g A s/rad, kI = %g A/rad, T_pos = %g ms, T_vel = %g ms",
                    c.kV, c.kP, c.kI, c.T_pos / ms, c.T_vel / ms))
print(string.format("%-6s %12s %14s %14s %8s", "DOF", "static gain", "linear [Hz]", "sweep [Hz]", "diff"))
for _, d in ipairs{"pz", "psi", "theta"} do
  if do_sweep then
    print(string.format("%-6s %12.4f %14.3f %14.3f %7.3f%%", d, lin.gain0[d], lin[d], sw[d],
                        100 * (sw[d] - lin[d]) / lin[d]))
  else
    print(string.format("%-6s %12.4f %14.3f %14s %8s", d, lin.gain0[d], lin[d], "(skipped)", ""))
  end
end
print(string.format("(linear %.2f s, sweep %.2f s of CPU)", t1 - t0, t2 - t1))

local fr = prs.sim.freqresp(m, {fmin = 0.5, fmax = 80, n = 300, controller = controller, actuator = actuator})
fr:save(prefix .. "_freqresp.csv")
prs.plot.bode(fr, {file = prefix .. "_bode.png", title = "Closed loop, commanded to reached (linearised, Table 1)"})
print("wrote " .. prefix .. "_freqresp.csv and " .. prefix .. "_bode.png")
