-- log_plot_spec.lua — prs.plot / log:plot / prs.plot.bode through gnuplot:
-- the files are checked by their own format (PNG signature and IHDR size,
-- SVG markup), the text plot by its title, failures by their messages, and
-- the temporary files by watching os.tmpname.
-- luacheck: ignore 122 (os.tmpname is wrapped on purpose, and restored)

local function tmp(ext)
  local p = os.tmpname()
  os.remove(p)
  return p .. ext
end

local function slurp(path)
  local f = io.open(path, "rb")
  if not f then return nil end
  local s = f:read("a")
  f:close()
  return s
end

local function logs()
  local sim = prs.log.new { columns = { "t", "motor_1", "torque_1" }, units = { "s", "rad", "N m" }, meta = { source = "sim" } }
  local meas = prs.log.new { columns = { "t", "motor_1" }, units = { "s", "rad" }, meta = { source = "meas" } }
  for k = 0, 400 do
    local t = k * 5e-3
    sim:append { t, 2.5 * math.sin(math.pi * t), 0.1 * math.cos(math.pi * t) }
    meas:append { t, 2.4 * math.sin(math.pi * (t - 0.04)) }
  end
  return sim, meas
end

-- records the temporary files the plot makes, to check they are removed
local function watching(fn)
  local made, real = {}, os.tmpname
  os.tmpname = function() local p = real() made[#made + 1] = p return p end
  local ok, err = pcall(fn)
  os.tmpname = real
  for _, p in ipairs(made) do
    assert.is_nil(io.open(p, "r"))
  end
  assert.truthy(#made > 0)
  if not ok then error(err, 0) end
end

describe("prs.plot", function()
  it("writes a valid PNG overlaying two logs, of the asked size", function()
    local sim, meas = logs()
    local path = tmp(".png")
    watching(function()
      assert.are.equal(path, prs.plot { sim, meas, channels = { "motor_1", "torque_1" }, file = path, title = "Fig. 8",
        size = { 800, 500 } })
    end)
    local png = slurp(path)
    os.remove(path)
    assert.are.equal("\137PNG\r\n\26\n", png:sub(1, 8))
    assert.are.equal("IHDR", png:sub(13, 16))
    local w, h = string.unpack(">I4>I4", png, 17)
    assert.are.equal(800, w)
    assert.are.equal(500, h)
    assert.truthy(#png > 5000)
  end)

  it("writes SVG with the title, units and legend", function()
    local sim, meas = logs()
    local path = tmp(".svg")
    sim:plot { channels = { "motor_1" }, file = path, title = "motor angle" }
    local svg = slurp(path)
    os.remove(path)
    assert.matches("<svg", svg, 1, true)
    assert.matches("motor angle", svg, 1, true)
    assert.matches("motor_1 [rad]", svg, 1, true)
    path = tmp(".svg")
    sim:plot(meas, { channels = { "motor_1" }, file = path })
    svg = slurp(path)
    os.remove(path)
    assert.matches("motor_1 (meas)", svg, 1, true)
    assert.matches("motor_1 (sim)", svg, 1, true)
  end)

  it("draws on the terminal when no file is named", function()
    local sim = logs()
    local txt
    watching(function() txt = sim:plot { channels = { "motor_1" }, title = "a text plot", quiet = true } end)
    assert.matches("a text plot", txt, 1, true)
    assert.matches("t [s]", txt, 1, true)
    assert.truthy(select(2, txt:gsub("\n", "")) >= 20)
  end)

  it("draws Bode plots of frequency-response logs", function()
    local fr = prs.log.new { columns = { "f", "mag_pz", "phase_pz" }, units = { "Hz", "dB", "deg" } }
    for k = 0, 60 do
      local f = 10 ^ (-1 + k * 0.05)
      local w = f / 20
      fr:append { f, -10 * math.log(1 + w * w, 10), -math.deg(math.atan(w)) }
    end
    local path = tmp(".png")
    prs.plot.bode { fr, file = path }
    local png = slurp(path)
    os.remove(path)
    assert.are.equal("\137PNG\r\n\26\n", png:sub(1, 8))
    local txt = prs.plot.bode(fr, { quiet = true })
    assert.matches("Bode: pz", txt, 1, true)
    local ok, e = pcall(prs.plot.bode, prs.log.new { columns = { "t" } })
    assert.is_false(ok)
    assert.matches("no column f [Hz]", e, 1, true)
  end)

  it("says when gnuplot is missing or fails, naming the command", function()
    local sim = logs()
    local ok, e = pcall(sim.plot, sim, { channels = { "motor_1" }, gnuplot = "/nonexistent/gnuplot", quiet = true })
    assert.is_false(ok)
    assert.matches("gnuplot not found (command \"/nonexistent/gnuplot\")", e, 1, true)
    watching(function()
      ok, e = pcall(sim.plot, sim, { channels = { "motor_1" }, gnuplot = "false", quiet = true })
    end)
    assert.is_false(ok)
    assert.matches("gnuplot failed", e, 1, true)
    assert.matches("running: 'false' '", e, 1, true)
  end)

  it("refuses bad requests", function()
    local sim = logs()
    local ok, e = pcall(sim.plot, sim, { channels = { "nope" } })
    assert.is_false(ok)
    assert.matches("channel \"nope\" is in none of the logs", e, 1, true)
    ok, e = pcall(sim.plot, sim, { channels = { "motor_1" }, file = "x.jpg" })
    assert.is_false(ok)
    assert.matches("must be .png, .svg or .pdf", e, 1, true)
    ok, e = pcall(prs.plot, 42)
    assert.is_false(ok)
    assert.matches("prs.plot{log1", e, 1, true)
  end)
end)
