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

-- the files are read here, not with plot.lua's private read_all: the
-- evidence is read apart from the code under test, and a file reader is no
-- business of prs.plot's public (documented) functions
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

-- ---- issue 10: data, never script; units; layout; terminal query; errors ----

local function exists(path)
  local f = io.open(path, "r")
  if f then f:close() end
  return f ~= nil
end

-- a fresh name for a file that must never be created
local function canary()
  local p = os.tmpname()
  os.remove(p)
  return p .. "_PWNED"
end

local function script_of(...)
  local path = tmp(".gp")
  local args = { ... }
  local o = args[#args]
  o.script = path
  local r = prs.plot(table.unpack(args))
  assert.are.equal(path, r)
  local s = slurp(path)
  os.remove(path)
  for i = 1, 4 do os.remove(path .. "." .. i .. ".csv") end
  return s
end

-- every line of a generated script is a set/unset/plot command or the
-- continuation of a plot (data file or constant), never anything else
local function check_lines(s)
  for line in s:gmatch("[^\n]+") do
    assert.truthy(line:match("^set ") or line:match("^unset ") or line:match("^plot ")
      or line:match("^     '") or line:match("^     %-?%d"), "an unexpected script line: " .. line)
  end
end

describe("prs.plot feeds gnuplot data, never script", function()
  local evil = {}
  local function hostile(x)
    local c = canary()
    evil[#evil + 1] = c
    return (x:gsub("X", c))
  end

  it("a title, labels, ylabel, xlabel and meta source with newlines, quotes, backticks, @ run nothing", function()
    local sim, meas = logs()
    sim:set_meta("source", hostile("x\nsystem \"touch X\""))
    meas:set_meta("source", hostile("y\r!touch X\n"))
    local title = hostile("T\nsystem 'touch X'\n`touch X`\\")
    local s = script_of(sim, meas, { channels = { "motor_1" }, title = title, file = "x.png" })
    check_lines(s)
    assert.truthy(s:find("set title 'T system ''touch ", 1, true), s)
    for _, o in ipairs {
      { sim, meas, channels = { "motor_1" }, title = title, quiet = true },
      { sim, meas, channels = { "motor_1", "torque_1" }, title = hostile("@x `touch X` '; system('touch X')"),
        ylabel = hostile("\nsystem 'touch X'"), xlabel = hostile("\n!touch X"), file = tmp(".svg") },
      { sim, meas, channels = { "motor_1" }, labels = { hostile("a\n!touch X"), hostile("b'\nsystem 'touch X") },
        file = tmp(".png") },
    } do
      local r = prs.plot(o)
      assert.truthy(type(r) == "string" and #r > 0)
      if o.file then os.remove(o.file) end
      local sc = script_of(table.unpack(o, 1, #o), setmetatable({ file = o.file }, { __index = o }))
      check_lines(sc)
    end
    for _, c in ipairs(evil) do assert.is_false(exists(c), c .. " was created: a text ran as a command") end
  end)

  it("a log loaded from a CSV with a hostile meta source runs nothing", function()
    local c = canary()
    local csv = tmp(".csv")
    local f = assert(io.open(csv, "w"))
    f:write("# meta source = x\\nsystem \"touch ", c, "\"\n# units: s,rad\nt,motor_1\n0,0\n1,1\n")
    f:close()
    local L = prs.log.load(csv)
    os.remove(csv)
    local sim = logs()
    prs.plot { sim, L, channels = { "motor_1" }, quiet = true }
    check_lines(script_of(sim, L, { channels = { "motor_1" } }))
    assert.is_false(exists(c))
  end)

  it("an output file name starting with | is a file, not a pipe", function()
    local c = canary()
    local sim = logs()
    pcall(prs.plot, sim, { channels = { "motor_1" }, file = "|touch " .. c .. ".png" })
    assert.is_false(exists(c .. ".png"))
    local ok, e = pcall(prs.plot, sim, { channels = { "motor_1" }, file = "a\nb.png" })
    assert.is_false(ok)
    assert.matches("without control characters", e, 1, true)
  end)

  it("prs.plot.quote makes one single-quoted literal", function()
    assert.are.equal("'it''s system ''x'' `y` @z'", prs.plot.quote("it's\nsystem 'x'\r`y` @z"))
  end)

  it("script = path writes a script gnuplot runs by hand", function()
    local sim = logs()
    local path, png = tmp(".gp"), tmp(".png")
    assert.are.equal(path, sim:plot { channels = { "motor_1" }, file = png, script = path })
    assert.is_nil(io.open(png, "r"))
    assert.truthy(os.execute("gnuplot " .. path .. " </dev/null 2>/dev/null"))
    assert.are.equal("\137PNG", slurp(png):sub(1, 4))
    os.remove(path)
    os.remove(path .. ".1.csv")
    os.remove(png)
  end)
end)

local function simlog()
  local L = prs.log.new { columns = { "t", "pz", "psi", "motor_1", "torque_1", "px", "s_1", "motor_vel_1" },
    units = { "s", "m", "rad", "rad", "N m", "m", "m", "rad/s" } }
  for k = 0, 100 do
    local t = k * 0.01
    L:append { t, 0.0772 + 1e-3 * math.sin(t), 0.008 * math.sin(t), 2 * math.sin(t), 0.05, 1e-7, 3e-4, 10 }
  end
  return L
end

describe("prs.plot draws what an engineer reads", function()
  it("in mm, um, deg, mN m, rpm with the unit in the label, psi not on the motor angle axis", function()
    local s = script_of(simlog(), { channels = { "pz", "psi", "motor_1", "torque_1", "px", "s_1", "motor_vel_1" } })
    for _, l in ipairs { "set ylabel 'pz [mm]'", "set ylabel 'psi [deg]'", "set ylabel 'motor_1 [rad]'",
      "set ylabel 'torque_1 [mN·m]'", "set ylabel 'px [µm]'", "set ylabel 's_1 [mm]'",
      "set ylabel 'motor_vel_1 [rpm]'", "set xlabel 't [s]'", "set multiplot layout 7,1" } do
      assert.truthy(s:find(l, 1, true), l .. " in\n" .. s)
    end
    assert.truthy(s:find("using 1:($2*1000) ", 1, true), s)          -- pz in mm
    assert.truthy(s:find("using 1:($3*57.29577951308", 1, true), s)  -- psi in deg
    assert.truthy(s:find("using 1:4 ", 1, true), s)                  -- motor angle in rad
  end)

  it("lets the caller choose the unit per column, base name or quantity", function()
    local s = script_of(simlog(), { channels = { "pz", "psi", "t" }, x = "motor_1",
      units = { pz = "um", tilt = "mrad", motor = "deg" } })
    assert.truthy(s:find("set ylabel 'pz [µm]'", 1, true), s)
    assert.truthy(s:find("set ylabel 'psi [mrad]'", 1, true), s)
    assert.truthy(s:find("set xlabel 'motor_1 [deg]'", 1, true), s)
    assert.truthy(s:find("($2*1000000)", 1, true) or s:find("($2*999999.99", 1, true), s)
    local ok, e = pcall(prs.plot, simlog(), { channels = { "pz" }, units = { pz = "deg" } })
    assert.is_false(ok)
    assert.matches("units.pz = \"deg\": column \"pz\" is in m; use one of ", e, 1, true)
  end)

  it("draws the Bode -3 dB line from the static gain, with a legend entry", function()
    local fr = prs.log.new { columns = { "f", "mag_psi", "phase_psi" }, units = { "Hz", "dB", "deg" } }
    for k = 0, 60 do
      local f = 10 ^ (-1 + k * 0.05)
      fr:append { f, -2.5 - 10 * math.log(1 + (f / 20) ^ 2, 10), -math.deg(math.atan(f / 20)) }
    end
    local path = tmp(".gp")
    prs.plot.bode(fr, { script = path, file = "b.png" })
    local s = slurp(path)
    os.remove(path)
    os.remove(path .. ".1.csv")
    check_lines(s)
    assert.truthy(s:find("\n     %-5%.500%d* with lines"), s)
    assert.truthy(s:find("-3 dB from the static gain (-2.50 dB)", 1, true), s)
  end)

  it("gives overlaid traces distinct colours (no yellow) and each log its dash type", function()
    local sim, meas = logs()
    local s = script_of(sim, meas, { channels = { "motor_1" } })
    assert.falsy(s:lower():find("f0e442", 1, true))
    assert.truthy(s:find("with lines lt 1 dt 1 title 'motor_1 (sim)'", 1, true), s)
    assert.truthy(s:find("with lines lt 2 dt 2 title 'motor_1 (meas)'", 1, true), s)
    -- two logs with the same source get distinct legend labels
    local a, b = logs()
    b:set_meta("source", "sim")
    s = script_of(a, b, { channels = { "motor_1" } })
    assert.truthy(s:find("'motor_1 (sim 1)'", 1, true) and s:find("'motor_1 (sim 2)'", 1, true), s)
  end)

  it("keeps the x label off the legend below the axes", function()
    local sim, meas = logs()
    for _, ch in ipairs { { "motor_1" }, { "motor_1", "torque_1" } } do
      local path = tmp(".svg")
      prs.plot { sim, meas, channels = ch, file = path }
      local svg = slurp(path)
      os.remove(path)
      local function y_of(text)
        local y
        for ty, t in svg:gmatch("translate%([%d.]+,([%d.]+)%)[^\n]*\n%s*<text>([^<]*)</text>") do
          if t == text then y = tonumber(ty) end
        end
        return y
      end
      local xl, key = y_of("t [s]"), y_of("motor_1 (sim)")
      assert.truthy(xl and key, svg)
      if #ch == 2 then key = y_of("torque_1 (sim)") end
      assert.truthy(key - xl >= 14, string.format("x label at y = %s, legend at %s: they overlap", xl, key))
    end
  end)
end)

describe("prs.plot lists gnuplot's terminals without a pager, once, in bounded time", function()
  -- a gnuplot that records how it was called, answers the terminal query as
  -- `mode` says, and plots as the real one
  local function fake(mode)
    local dir = os.tmpname()
    os.remove(dir)
    assert(os.execute("mkdir " .. dir))
    local calls = dir .. "/calls"
    local f = assert(io.open(dir .. "/gnuplot", "w"))
    f:write("#!/bin/sh\n",
      "case \"$*\" in *GPVAL_TERMINALS*)\n",
      "  if [ \"$(readlink /proc/self/fd/0)\" = /dev/null ]; then echo query >> ", calls, "\n",
      "  else echo 'query with stdin' \"$(readlink /proc/self/fd/0)\" >> ", calls, "; fi\n",
      "  ", mode, " ;;\n",
      "*'set terminal'*) echo 'query by set terminal' >> ", calls, "; exec gnuplot \"$@\" ;;\n",
      "*) echo plot >> ", calls, "; exec gnuplot \"$@\" ;;\n",
      "esac\n")
    f:close()
    assert(os.execute("chmod +x " .. dir .. "/gnuplot"))
    return dir .. "/gnuplot", function()
      local s = slurp(calls) or ""
      return s
    end, function() os.execute("rm -rf " .. dir) end
  end

  it("asks with stdin from /dev/null and asks once", function()
    local gp, calls, clean = fake("exec gnuplot \"$@\"")
    local sim = logs()
    for _ = 1, 2 do
      local p = tmp(".png")
      sim:plot { channels = { "motor_1" }, file = p, gnuplot = gp }
      assert.are.equal("\137PNG", slurp(p):sub(1, 4))
      os.remove(p)
    end
    assert.are.equal("query\nplot\nplot\n", calls())
    clean()
  end)

  it("caches a failed query and bounds a hanging one", function()
    local gp, calls, clean = fake("exit 1")
    local sim = logs()
    for _ = 1, 2 do
      local p = tmp(".png")
      sim:plot { channels = { "motor_1" }, file = p, gnuplot = gp }
      os.remove(p)
    end
    assert.are.equal("query\nplot\nplot\n", calls())
    clean()
    local saved = prs.plot.TERMINAL_QUERY_TIMEOUT
    prs.plot.TERMINAL_QUERY_TIMEOUT = 1
    gp, calls, clean = fake("exec sleep 60")
    local t0 = os.time()
    local p = tmp(".png")
    sim:plot { channels = { "motor_1" }, file = p, gnuplot = gp }
    prs.plot.TERMINAL_QUERY_TIMEOUT = saved
    assert.truthy(os.time() - t0 <= 10, "the query was not bounded")
    assert.are.equal("\137PNG", slurp(p):sub(1, 4))
    os.remove(p)
    clean()
  end)
end)

describe("prs.plot refuses bad arguments at the entry, saying what was wrong", function()
  local function refuses(msg, ...)
    local ok, e = pcall(...)
    assert.is_false(ok)
    assert.matches(msg, e, 1, true)
    assert.falsy(e:find("attempt to", 1, true) or e:find("plot.lua", 1, true) or e:find("bad argument", 1, true))
  end

  it("names the x column that is not there, the channel that is the x axis, bad options", function()
    local sim = logs()
    refuses("prs.plot: x = \"motor_2\" is not a column of this log (columns: t, motor_1, torque_1)", sim.plot, sim,
      { x = "motor_2" })
    refuses("channels[1] = \"motor_1\" is the x axis", sim.plot, sim, { x = "motor_1", channels = { "motor_1" } })
    refuses("unknown option \"chanels\" (options: channels, ", sim.plot, sim, { chanels = { "motor_1" } })
    refuses("size: expected {width, height}", sim.plot, sim, { channels = "motor_1", size = { 1e300, 2 } })
    refuses("size: table expected, got number", sim.plot, sim, { channels = "motor_1", size = 3 })
    refuses("labels: table expected, got number", sim.plot, sim, { channels = "motor_1", labels = 3 })
    refuses("labels[2]: a string expected, got table", prs.plot, { sim, sim, channels = "motor_1", labels = { "a", {} } })
    refuses("title: string or number expected, got table", sim.plot, sim, { channels = "motor_1", title = {} })
    refuses("file: string expected, got number", sim.plot, sim, { channels = "motor_1", file = 3 })
    refuses("units: {column or quantity", sim.plot, sim, { channels = "motor_1", units = { 3 } })
    refuses("x: string expected, got number", sim.plot, sim, { x = 1 })
    refuses("channel \"nope\" is in none of the logs (columns: t, motor_1, torque_1)", sim.plot, sim,
      { channels = { "nope" } })
    refuses("options: a table expected, got number", sim.plot, sim, 5)
    refuses("unknown option \"db3\"", sim.plot, sim, { db3 = false })
    refuses("bode: channels[1] is number", prs.plot.bode, prs.log.new { columns = { "f" } }, { channels = { 1 } })
  end)

  it("through a compare result too (S:plot{x = ...})", function()
    local sim, meas = logs()
    local S = prs.compare(sim, meas, { channels = { "motor_1" } })
    refuses("channels[1] = \"motor_1\" is the x axis", function() return S:plot { x = "motor_1" } end)
    refuses("x = \"torque_1\" is not a column of log 2", function() return S:plot { x = "torque_1" } end)
  end)
end)
