-- plot.lua — prs.plot / log:plot / prs.plot.bode: logs drawn by gnuplot.
--
-- Why gnuplot (Debian gnuplot-nox) through files rather than a pipe: the
-- data and the script are plain files, so a failing plot can be reproduced
-- by hand with the command in the error message (keep = true leaves them),
-- and gnuplot's stderr is captured whole. Temporary files come from
-- os.tmpname (mkstemp: created atomically, private) and are removed on every
-- path, error or not.
--
-- gnuplot is fed data, never script: the numbers go through the data files
-- (written by log:save, read as data only), and every text that reaches the
-- script (titles, labels, column names, units, a log's meta source, file
-- names) goes through gq: one single-quoted gnuplot literal, in which
-- gnuplot expands neither backticks nor @macros, with control characters
-- (a newline would end the command) replaced by blanks. File names are
-- prefixed with ./ when relative, so that none starts with '|' or '<'
-- (gnuplot's pipes). script = path writes the script and data files for
-- reading or running by hand instead of running gnuplot.
--
-- Layout: one panel per quantity (platform height, tilt, motor angle,
-- torque...: psi in deg never shares an axis with motor angles), each drawn
-- in the unit engineers read (mm, um, deg, mN m; the units table below,
-- units = {pz = "um"} overrides) with the unit in the axis label; every log
-- given is overlaid in each panel, its label in the legend below the axes
-- ("motor_1 (sim)", "motor_1 (meas)"), each trace its own colour from a
-- palette readable on white and each log after the first its own dash type.
-- Text is "noenhanced" so that motor_1 is not typeset as motor with a
-- subscript 1.
--
-- The PNG terminal (pngcairo or png) is asked of gnuplot once per command,
-- with stdin from /dev/null (`set terminal` pages on a tty and waited for a
-- key), bounded by M.TERMINAL_QUERY_TIMEOUT seconds, and cached before it
-- runs, so that a failure or Ctrl-C is not repeated at every plot.

local M = {}

-- Errors point at the user's line (the first caller outside this file and
-- outside C, such as log:plot).
local fail = require("prs.errors").reporter("prs.plot", debug.getinfo(1, "S").source)

-- Text for gnuplot: one line. Control characters (\n, \r, ...) end or break
-- a command, so they become blanks.
local function oneline(s) return (tostring(s):gsub("%c", " ")) end
-- gnuplot single-quoted string: only ' needs escaping (doubled); no
-- backtick, @ or backslash processing happens inside
local function gq(s) return "'" .. oneline(s):gsub("'", "''") .. "'" end
M.quote = gq
-- a file name for gnuplot: never starting with | or < (a pipe)
local function gpath(p) return gq(p:sub(1, 1) == "/" and p or ("./" .. p)) end
-- POSIX shell single-quoted word
local function sq(s) return "'" .. tostring(s):gsub("'", "'\\''") .. "'" end

local function exists(cmd)
  if cmd:find("/", 1, true) then
    local f = io.open(cmd, "r")
    if f then f:close() return true end
    return false
  end
  return os.execute("command -v " .. sq(cmd) .. " >/dev/null 2>&1") == true
end

M.TERMINAL_QUERY_TIMEOUT = 5 -- seconds gnuplot may take to list its terminals

local terminals_of = {} -- per gnuplot command: set of terminal names (empty: unknown)
local function terminals(gp)
  if terminals_of[gp] then return terminals_of[gp] end
  local set = {}
  terminals_of[gp] = set -- cached before asking: a failed or interrupted query is not repeated
  local t = tonumber(M.TERMINAL_QUERY_TIMEOUT) or 5
  local bound = exists("timeout") and string.format("timeout -k 1 %g ", t) or ""
  local p = io.popen(bound .. sq(gp) .. " -e 'print GPVAL_TERMINALS' </dev/null 2>&1")
  local list = p and p:read("a") or ""
  if p then p:close() end
  for w in list:gmatch("%S+") do set[w] = true end
  return set
end

local function png_term(gp)
  return terminals(gp).pngcairo and "pngcairo" or "png"
end

local function read_all(path)
  local f = io.open(path, "rb")
  if not f then return nil end
  local s = f:read("a")
  f:close()
  return s
end

-- ---- units and quantities ----------------------------------------------

-- Units prsh converts between: scale to SI, by dimension (the SI unit a log
-- column carries). Typed names (um, mNm) and shown ones (µm, mN·m) both work.
local unit_defs = {
  m = { m = 1, mm = 1e-3, um = 1e-6, ["µm"] = 1e-6, nm = 1e-9 },
  rad = { rad = 1, mrad = 1e-3, urad = 1e-6, ["µrad"] = 1e-6, deg = math.pi / 180, mdeg = math.pi / 180e3,
    rev = 2 * math.pi },
  s = { s = 1, ms = 1e-3, us = 1e-6, ["µs"] = 1e-6, min = 60 },
  ["N m"] = { ["N m"] = 1, Nm = 1, ["N·m"] = 1, ["mN m"] = 1e-3, mNm = 1e-3, ["mN·m"] = 1e-3 },
  A = { A = 1, mA = 1e-3 },
  ["rad/s"] = { ["rad/s"] = 1, rpm = math.pi / 30, ["deg/s"] = math.pi / 180 },
  N = { N = 1, mN = 1e-3, kN = 1e3 },
  Hz = { Hz = 1, kHz = 1e3 },
}
local shown_as = { um = "µm", urad = "µrad", us = "µs", Nm = "N·m", ["N m"] = "N·m", mNm = "mN·m", ["mN m"] = "mN·m" }

local function unit_info(u)
  for dim, t in pairs(unit_defs) do
    if t[u] then return dim, t[u] end
  end
end

local function units_of(dim)
  local l = {}
  for u in pairs(unit_defs[dim]) do l[#l + 1] = u end
  table.sort(l)
  return table.concat(l, ", ")
end

-- What a column measures, from its name (doc/COLLAB.md: pz, psi_cmd,
-- motor_2, torque_3, ...) and the dimension of its unit, and the unit it is
-- drawn in. A column matching none keeps its own unit and shares a panel
-- with the columns of the same unit.
local quantities = {
  { key = "height", label = "platform height", bases = { pz = 1 }, dim = "m", unit = "mm" },
  { key = "translation", label = "parasitic translation", bases = { px = 1, py = 1 }, dim = "m", unit = "um" },
  { key = "tilt", label = "platform tilt", bases = { psi = 1, theta = 1 }, dim = "rad", unit = "deg" },
  { key = "rotation", label = "parasitic rotation", bases = { phi = 1 }, dim = "rad", unit = "urad" },
  { key = "slider", label = "slider position", bases = { s = 1 }, dim = "m", unit = "mm" },
  { key = "motor", label = "motor angle", bases = { motor = 1, load = 1, target = 1 }, dim = "rad", unit = "rad" },
  { key = "speed", label = "motor speed", bases = { motor_vel = 1, target = 1 }, dim = "rad/s", unit = "rpm" },
  { key = "current", label = "current", bases = { current = 1 }, dim = "A", unit = "A" },
  { key = "torque", label = "torque", bases = { torque = 1, target = 1 }, dim = "N m", unit = "mN m" },
  { key = "force", label = "force", bases = { force = 1 }, dim = "N", unit = "N" },
  { key = "time", label = "time", bases = { t = 1, t_rx = 1 }, dim = "s", unit = "s" },
}
M.quantities = quantities

-- How column col of log L is drawn: {key = panel key, unit = shown, factor, label}
local function resolve(L, col, units)
  local src = L:unit(col)
  local dim, sscale = unit_info(src)
  local base = col:gsub("_%d+$", ""):gsub("_cmd$", "")
  local q
  for _, c in ipairs(quantities) do
    if dim and c.bases[base] and c.dim == dim then q = c break end
  end
  local want, wkey
  if units then
    for _, k in ipairs { col, (col:gsub("_cmd", "")), base, q and q.key } do
      if units[k] ~= nil then want, wkey = units[k], k break end
    end
  end
  local shown = q and q.unit or src
  if want ~= nil then
    if type(want) ~= "string" then fail("units.%s: a unit name expected, got %s", wkey, type(want)) end
    if not dim then
      fail("units.%s = %q: column %q is in %q, which prsh does not convert", wkey, want, col, src)
    end
    if unit_info(want) ~= dim then
      fail("units.%s = %q: column %q is in %s; use one of %s", wkey, want, col, src, units_of(dim))
    end
    shown = want
  end
  local factor = 1
  if dim then factor = sscale / select(2, unit_info(shown)) end
  local key = q and (q.key .. "|" .. shown) or ("unit|" .. src)
  return { key = key, unit = shown_as[shown] or shown, factor = factor, label = q and q.label }
end

-- ---- the gnuplot script ------------------------------------------------

-- The terminal line for a file name (by extension) or the text terminal.
local function terminal(opts, gp)
  local file = opts.file
  local size = opts.size
  if size ~= nil then
    local ok = type(size) == "table"
    for i = 1, 2 do
      local v = ok and size[i]
      ok = ok and math.type(v) ~= nil and v >= 1 and v <= 20000 and v == math.floor(v)
    end
    if not ok then
      fail("size: expected {width, height}, whole numbers 1..20000 (pixels for files, characters for text), got %s",
        type(size) == "table" and ("{" .. tostring(size[1]) .. ", " .. tostring(size[2]) .. "}") or tostring(size))
    end
  end
  if file == nil then
    local w, h = size and size[1] or 100, size and size[2] or 30
    return string.format("set terminal dumb noenhanced size %d,%d", w, h), "text"
  end
  if type(file) ~= "string" or file == "" then fail("file: a file name ending in .png or .svg, got %s", tostring(file)) end
  if file:find("%c") then fail("file %q: a file name without control characters", file) end
  local ext = file:match("%.([%w]+)$")
  ext = ext and ext:lower()
  local w, h = size and size[1] or 1000, size and size[2] or 600
  if ext == "png" then
    local t = png_term(gp)
    local font = t == "pngcairo" and " font 'sans,10'" or ""
    return string.format("set terminal %s noenhanced size %d,%d%s", t, w, h, font), "png"
  elseif ext == "svg" then
    return string.format("set terminal svg noenhanced size %d,%d dynamic background '#ffffff'", w, h), "svg"
  elseif ext == "pdf" then
    return string.format("set terminal pdfcairo noenhanced size %gin,%gin", w / 100, h / 100), "pdf"
  end
  fail("file %q: the extension must be .png, .svg or .pdf (or give no file for a text plot)", file)
end

-- Writes the script; runs it unless opts.script. Returns the file name, the
-- text of a dumb plot, or the script's name.
local function run(lines, opts, kind, temps, script)
  local gp = opts.gnuplot or "gnuplot"
  local out = opts.file
  if kind == "text" and not opts.script then
    out = os.tmpname()
    temps[#temps + 1] = out
  end
  if out then table.insert(lines, 2, "set output " .. gpath(out)) end
  local f, ferr = io.open(script, "w")
  if not f then fail("cannot write the gnuplot script: %s", ferr) end
  f:write(table.concat(lines, "\n"), "\n")
  f:close()
  if opts.script then return script end
  local errf = os.tmpname()
  temps[#temps + 1] = errf
  local cmd = sq(gp) .. " " .. sq(script) .. " </dev/null 2>" .. sq(errf)
  local ok, how, code = os.execute(cmd)
  local err = read_all(errf) or ""
  if not ok then
    fail("gnuplot failed (%s %s) running: %s\n%s%s", tostring(how), tostring(code), cmd, err,
      opts.keep and "" or "(pass keep = true to keep the script and data files)")
  end
  local res = read_all(out)
  if not res or #res == 0 then
    fail("gnuplot wrote nothing to %s (command: %s)\n%s", out, cmd, err)
  end
  if kind == "text" then return res end
  return out
end

local function cleanup(temps, keep)
  if keep then return end
  for _, p in ipairs(temps) do os.remove(p) end
end

-- Writes columns {x, ys...} of a log to a CSV (a temporary one, or path);
-- returns its path.
local function datafile(log, cols, temps, path)
  if not path then
    path = os.tmpname()
    temps[#temps + 1] = path
  end
  log:select(cols):save(path)
  return path
end

-- Colours readable on white (Okabe-Ito without its yellow, then black and
-- brown); trace j of a panel has colour j, log i dash type i.
M.palette = { "#0072b2", "#d55e00", "#009e73", "#cc79a7", "#000000", "#56b4e9", "#e69f00", "#8c564b" }

local option_types = {
  channels = "string|table", file = "string", title = "string|number", labels = "table", x = "string",
  size = "table", ylabel = "string|number", xlabel = "string|number", gnuplot = "string", keep = "boolean",
  quiet = "boolean", units = "table", script = "string", db3 = "boolean",
}

local function check_options(opts, extra)
  local known = {}
  for k in pairs(option_types) do
    if k ~= "db3" or extra then known[#known + 1] = k end
  end
  table.sort(known)
  for k, v in pairs(opts) do
    if math.type(k) ~= "integer" then
      local want = type(k) == "string" and option_types[k]
      if not want or (k == "db3" and not extra) then
        fail("unknown option %s (options: %s)", type(k) == "string" and string.format("%q", k) or tostring(k),
          table.concat(known, ", "))
      end
      if not ("|" .. want .. "|"):find("|" .. type(v) .. "|", 1, true) then
        fail("%s: %s expected, got %s", k, want:gsub("|", " or "), type(v))
      end
    end
  end
  if opts.labels then
    for i, l in pairs(opts.labels) do
      if type(l) ~= "string" and type(l) ~= "number" then fail("labels[%s]: a string expected, got %s", tostring(i), type(l)) end
    end
  end
  if opts.units then
    for k, v in pairs(opts.units) do
      if type(k) ~= "string" or type(v) ~= "string" then
        fail("units: {column or quantity = \"unit\", ...} expected, got [%s] = %s", tostring(k), tostring(v))
      end
    end
  end
  if opts.script == "" then fail("script: a file name expected") end
end

-- legend labels of the logs (labels, else log.meta.source, else sim/meas),
-- made distinct: two logs both "simulation" become "simulation 1" and "... 2"
local function labels_of(logs, opts)
  if #logs == 1 and not opts.labels then return {} end
  local out, count = {}, {}
  for i, L in ipairs(logs) do
    local l = opts.labels and opts.labels[i]
    if l == nil and not opts.labels then l = L.meta.source end
    if l == nil then l = opts.labels and ("log " .. i) or (i == 1 and "sim" or i == 2 and "meas" or ("log " .. i)) end
    out[i] = tostring(l)
    count[out[i]] = (count[out[i]] or 0) + 1
  end
  local n = {}
  for i, l in ipairs(out) do
    if count[l] > 1 then
      n[l] = (n[l] or 0) + 1
      out[i] = l .. " " .. n[l]
    end
  end
  return out
end

-- Splits args into the logs (positional) and the options.
local function parse(extra, ...)
  local a, b = ...
  local logs, opts = {}, {}
  if prs.log.islog(a) then
    logs[1] = a
    if prs.log.islog(b) then
      logs[2] = b
      opts = select(3, ...) or {}
    else
      opts = b or {}
    end
  elseif type(a) == "table" then
    opts = a
    for i, v in ipairs(a) do
      if not prs.log.islog(v) then fail("entry %d is %s, expected a prs.log", i, type(v)) end
      logs[i] = v
    end
  else
    fail("expected prs.plot{log1 [, log2, ...], channels = {...}, file = ...}, got %s", type(a))
  end
  if type(opts) ~= "table" then fail("options: a table expected, got %s", type(opts)) end
  if #logs == 0 then fail("no log to plot: prs.plot{log, channels = {...}}") end
  check_options(opts, extra)
  return logs, opts
end

local function unitlabel(u) return (u and u ~= "") and ("[" .. u .. "]") or "" end

-- columns of a log for a message, at most 20
local function columns_text(L)
  local n = L:names()
  local s = table.concat(n, ", ", 1, math.min(#n, 20))
  return #n > 20 and (s .. ", ... (" .. #n .. " columns)") or s
end

local function num(v) return string.format("%.17g", v) end

-- panels: {{ylabel=, series = {{log=, col=, title=, factor=} | {const=, title=}}}};
-- x: the x column, xs[li] = resolve() of it in log li
-- What every front end shares: build(temps, gp) returns the script's
-- lines and the terminal's kind (data files it writes go in temps); the
-- script is written and run, the temporaries removed whatever happens, and
-- a text plot written out unless quiet.
local function draw(opts, build)
  local gp = opts.gnuplot or "gnuplot"
  if not opts.script and not exists(gp) then
    fail("gnuplot not found (command %q); install the Debian package gnuplot-nox (./dev does)", gp)
  end
  local temps = {}
  local ok, res = pcall(function()
    local lines, kind = build(temps, gp)
    local script = opts.script
    if not script then
      script = os.tmpname()
      temps[#temps + 1] = script
    end
    return run(lines, opts, kind, temps, script)
  end)
  cleanup(temps, opts.keep)
  if not ok then error(res, 0) end
  if not opts.file and not opts.quiet and not opts.script then io.write(res) end
  return res
end

local function render(logs, panels, opts, x, xs, extra)
  return draw(opts, function(temps, gp)
    local term, kind = terminal(opts, gp)
    -- legends below the axes: long labels ("motor_1 (sim, shifted +12.064 ms)")
    -- never cover a curve or squeeze the axes; "height 1" keeps the x label
    -- off the legend (gnuplot 5.4 does not count it in the bottom margin)
    local lines = { term, "set encoding utf8", "set datafile separator comma", "set grid", "set key below height 1" }
    if kind == "text" then lines[#lines] = "set key inside right top" end
    for j, c in ipairs(M.palette) do
      lines[#lines + 1] = string.format("set linetype %d lc rgb '%s' lw 1.5", j, c)
    end
    lines[#lines + 1] = string.format("set linetype cycle %d", #M.palette)
    for _, l in ipairs(extra or {}) do lines[#lines + 1] = l end
    -- one data file per log with x and every column it contributes
    local files = {}
    for li, L in ipairs(logs) do
      local cols, seen = { x }, { [x] = true }
      for _, p in ipairs(panels) do
        for _, s in ipairs(p.series) do
          if s.log == li and not seen[s.col] then cols[#cols + 1], seen[s.col] = s.col, true end
        end
      end
      if #cols > 1 then
        local idx = {}
        for i, c in ipairs(cols) do idx[c] = i end
        files[li] = { path = datafile(L, cols, temps, opts.script and (opts.script .. "." .. li .. ".csv")), idx = idx }
      end
    end
    local title = opts.title
    if #panels > 1 then
      -- fixed margins, so that the time axes of the stacked panels line up
      -- whatever the widths of tick labels and legends
      if kind ~= "text" then
        lines[#lines + 1] = "set lmargin at screen 0.09"
        lines[#lines + 1] = "set rmargin at screen 0.97"
      end
      lines[#lines + 1] = string.format("set multiplot layout %d,1 title %s", #panels, gq(title or ""))
    elseif title then
      lines[#lines + 1] = "set title " .. gq(title)
    end
    for pi, p in ipairs(panels) do
      lines[#lines + 1] = "set ylabel " .. gq(p.ylabel)
      if pi == #panels then
        lines[#lines + 1] = "set xlabel " .. gq(opts.xlabel or (x .. " " .. unitlabel(xs[1].unit)))
      else
        lines[#lines + 1] = "unset xlabel"
      end
      for _, l in ipairs(p.pre or {}) do lines[#lines + 1] = l end
      local plots = {}
      for j, s in ipairs(p.series) do
        local style = string.format("with lines lt %d dt %d", s.lt or j, s.dt or s.log or 1)
        if s.grey then style = style .. " lc rgb '#808080' lw 1" end
        if s.const then
          plots[#plots + 1] = string.format("%s %s title %s", num(s.const), style, gq(s.title))
        else
          local fdesc = files[s.log]
          local function use(i, k) return k == 1 and tostring(i) or string.format("($%d*%s)", i, num(k)) end
          plots[#plots + 1] = string.format("%s using %s:%s %s title %s", gpath(fdesc.path),
            use(fdesc.idx[x], xs[s.log].factor), use(fdesc.idx[s.col], s.factor or 1), style, gq(s.title))
        end
      end
      lines[#lines + 1] = "plot " .. table.concat(plots, ", \\\n     ")
      for _, l in ipairs(p.post or {}) do lines[#lines + 1] = l end
    end
    if #panels > 1 then lines[#lines + 1] = "unset multiplot" end
    return lines, kind
  end)
end

-- The one way prsh runs gnuplot, for the other plotting front ends
-- (prs.sweep's maps and fronts): lines is a script without its terminal,
-- which opts.file and opts.size choose here exactly as for prs.plot (PNG
-- through pngcairo when gnuplot has it); opts.script only writes the
-- script, opts.keep keeps the temporaries, opts.gnuplot names the program.
-- Returns the file name, or a text plot's text (also written to stdout
-- unless opts.quiet). Everything a caller puts in lines must already be
-- data-safe (M.quote for strings).
function M.run_script(lines, opts)
  if type(lines) ~= "table" then fail("bad argument #1 to prs.plot.run_script (a list of script lines expected, got %s)", type(lines)) end
  for i, l in ipairs(lines) do
    if type(l) ~= "string" or l:find("[\r\n]") then fail("lines[%d]: one line of gnuplot script (a string without newlines), got %s", i, type(l)) end
  end
  if opts == nil then opts = {} end
  if type(opts) ~= "table" then fail("bad argument #2 to prs.plot.run_script (an options table expected, got %s)", type(opts)) end
  check_options(opts, {})
  return draw(opts, function(_, gp)
    local term, kind = terminal(opts, gp)
    local all = { term, "set encoding utf8", "set datafile separator comma" }
    for _, l in ipairs(lines) do all[#all + 1] = l end
    return all, kind
  end)
end

-- the x column in every log, resolved
local function x_axis(logs, x, opts)
  if type(x) ~= "string" then fail("x: a column name expected, got %s", type(x)) end
  local xs = {}
  for i, L in ipairs(logs) do
    if not L:has(x) then
      fail("x = %q is not a column of %s (columns: %s)", x, #logs > 1 and ("log " .. i) or "this log", columns_text(L))
    end
    xs[i] = resolve(L, x, opts.units)
  end
  return xs
end

function M.plot(...)
  local logs, opts = parse(false, ...)
  local x = opts.x or "t"
  local xs = x_axis(logs, x, opts)
  local chans = opts.channels
  if type(chans) == "string" then chans = { chans } end
  if chans == nil then
    chans = {}
    for _, n in ipairs(logs[1]:names()) do
      if n ~= x then chans[#chans + 1] = n end
    end
    if #chans > 12 then
      fail("the log has %d columns; name the ones to plot with channels = {...}", #chans)
    end
  end
  if #chans == 0 then fail("channels: a list of column names (besides x = %q)", x) end
  local labels = labels_of(logs, opts)
  -- group by quantity (and unit drawn in), in order of first appearance
  local panels, by_key = {}, {}
  for ci, ch in ipairs(chans) do
    if type(ch) ~= "string" then fail("channels[%d] is %s, not a column name", ci, type(ch)) end
    if ch == x then fail("channels[%d] = %q is the x axis; plot it against another column with x = ...", ci, ch) end
    local any = false
    for li, L in ipairs(logs) do
      if L:has(ch) then
        any = true
        local r = resolve(L, ch, opts.units)
        local p = by_key[r.key]
        if not p then
          p = { unit = r.unit, label = r.label, names = {}, series = {} }
          by_key[r.key] = p
          panels[#panels + 1] = p
        end
        if not p.names[ch] then p.names[ch], p.names[#p.names + 1] = true, ch end
        local lab = labels[li]
        p.series[#p.series + 1] = { log = li, col = ch, factor = r.factor, title = lab and (ch .. " (" .. lab .. ")") or ch }
      end
    end
    if not any then fail("channel %q is in none of the logs (columns: %s)", ch, columns_text(logs[1])) end
  end
  for _, p in ipairs(panels) do
    local names = table.concat(p.names, ", ")
    if #names > 40 then names = p.label or "" end
    p.ylabel = opts.ylabel or ((names .. " " .. unitlabel(p.unit)):gsub("^ ", ""))
  end
  if not opts.title then
    local t = table.concat(chans, ", ")
    opts = setmetatable({ title = #t <= 60 and t or nil }, { __index = opts })
  end
  return render(logs, panels, opts, x, xs)
end

-- magnitude at the lowest frequency of a frequency-response log: the static
-- gain the -3 dB bandwidth is measured from (prs.sim.bandwidth's gain0)
local function static_gain(L, col)
  local best, g
  for i = 1, L:rows() do
    local f = L:at(i, "f")
    if f == f and (not best or f < best) then best, g = f, L:at(i, col) end
  end
  return g
end

-- Bode plot of frequency-response logs: columns f [Hz], mag_<ch> [dB],
-- phase_<ch> [deg] (doc/COLLAB.md). Several logs overlay (e.g. the
-- linearised model against a simulated sweep).
function M.bode(...)
  local logs, opts = parse(true, ...)
  for i, L in ipairs(logs) do
    if not L:has("f") then fail("bode: log %d has no column f [Hz]; frequency-response logs have f, mag_<ch>, phase_<ch>", i) end
  end
  local chans = opts.channels
  if type(chans) == "string" then chans = { chans } end
  if chans == nil then
    chans = {}
    for _, n in ipairs(logs[1]:names()) do
      local ch = n:match("^mag_(.+)$")
      if ch then chans[#chans + 1] = ch end
    end
  end
  if #chans == 0 then fail("bode: no mag_<ch> columns and no channels = {...}") end
  local labels = labels_of(logs, opts)
  local mag = { ylabel = "magnitude [dB]", series = {}, pre = { "set logscale x", "set format x '%g'" } }
  local ph = { ylabel = "phase [deg]", series = {}, pre = { "set logscale x", "set format x '%g'" } }
  local refs = {}
  for ci, ch in ipairs(chans) do
    if type(ch) ~= "string" then fail("bode: channels[%d] is %s, not a channel name", ci, type(ch)) end
    local any = false
    for li, L in ipairs(logs) do
      if L:has("mag_" .. ch) then
        any = true
        local lab = labels[li]
        local title = lab and (ch .. " (" .. lab .. ")") or ch
        mag.series[#mag.series + 1] = { log = li, col = "mag_" .. ch, title = title }
        if L:has("phase_" .. ch) then
          ph.series[#ph.series + 1] = { log = li, col = "phase_" .. ch, title = title, lt = #mag.series }
        end
        if not refs[ch] then
          local g = static_gain(L, "mag_" .. ch)
          if g and g == g then refs[ch] = { gain = g, lt = #mag.series } end
        end
      end
    end
    if not any then fail("bode: no column mag_%s in any log", ch) end
  end
  if opts.db3 ~= false then
    -- the -3 dB line that defines the bandwidth, relative to each channel's
    -- static gain (the tilts' is already about -2.5 dB); one grey line when
    -- all channels have the same
    local lo, hi = math.huge, -math.huge
    for _, ch in ipairs(chans) do
      if refs[ch] then lo, hi = math.min(lo, refs[ch].gain), math.max(hi, refs[ch].gain) end
    end
    if hi - lo <= 0.05 then
      if lo < math.huge then
        mag.series[#mag.series + 1] = { const = lo - 3, lt = 1, dt = 2, grey = true, title =
          string.format("-3 dB from the static gain (%.2f dB)", lo) }
      end
    else
      -- channels of the same static gain (psi and theta) share a line
      local groups = {}
      for _, ch in ipairs(chans) do
        local r = refs[ch]
        local g
        for _, gg in ipairs(groups) do
          if r and math.abs(gg.gain - r.gain) <= 0.05 then g = gg break end
        end
        if r and g then g.names[#g.names + 1] = ch
        elseif r then groups[#groups + 1] = { gain = r.gain, lt = r.lt, names = { ch } } end
      end
      for _, g in ipairs(groups) do
        mag.series[#mag.series + 1] = { const = g.gain - 3, lt = g.lt, dt = 2, title =
          string.format("%s: -3 dB from %.2f dB", table.concat(g.names, ", "), g.gain) }
      end
    end
  end
  local panels = { mag }
  if #ph.series > 0 then panels[2] = ph end
  local o = setmetatable({ title = opts.title or ("Bode: " .. table.concat(chans, ", ")), xlabel = "f [Hz]" },
    { __index = opts })
  local xs = {}
  for i = 1, #logs do xs[i] = { factor = 1, unit = "Hz" } end
  return render(logs, panels, o, "f", xs)
end

setmetatable(M, { __call = function(_, ...) return M.plot(...) end })

if prs and prs.setdoc then
  local sig = "prs.plot{log1 [, log2, ...], channels = {...}, file = \"x.png\"|\"x.svg\"|\"x.pdf\", title =, labels = {...}, "
    .. "x = \"t\", units = {pz = \"um\", ...}, size = {w, h}, ylabel =, xlabel =, gnuplot = cmd, keep = false, "
    .. "quiet = false, script = path} -> file | text | script"
  local doc = "Plots channels of one or more logs against t (or x) with gnuplot: one panel per quantity (platform "
    .. "height pz in mm, parasitic px, py in um, tilts psi, theta in deg, phi in urad, slider s_i in mm, motor "
    .. "angles in rad, motor speed in rpm, torque in mN m, current in A, force in N; y label \"names [unit]\"); "
    .. "units = {column | base name | quantity = unit} draws in another unit (pz = \"um\", motor = \"deg\", "
    .. "torque = \"N m\"). Every log is overlaid with its label in the legend (labels, else log.meta.source, else "
    .. "sim/meas), each trace in its own colour, each log after the first dashed. With a file: PNG (pngcairo, else "
    .. "png), SVG or PDF, returns the file name. Without: a text plot (gnuplot's dumb terminal, size in "
    .. "characters) printed and returned. script = path writes the gnuplot script there (data in path.1.csv, ...) "
    .. "instead of running gnuplot: gnuplot path draws it. Titles, labels and names reach gnuplot as quoted text "
    .. "only, never as commands. The PNG terminal is asked of gnuplot once per command, without a pager and within "
    .. "prs.plot.TERMINAL_QUERY_TIMEOUT seconds (5; raise it for a slow gnuplot). Errors name the gnuplot command "
    .. "and its message; keep = true leaves the script and data files for debugging.\n"
    .. "  prs.plot{sim, meas, channels = {\"motor_1\", \"torque_1\"}, file = \"fig8.png\", title = \"Fig. 8\"}"
  prs.setdoc(M, "prs.plot", sig, doc)
  prs.setdoc(M.plot, "prs.plot.plot", sig, doc)
  prs.setdoc(M.bode, "prs.plot.bode",
    "prs.plot.bode{frlog1 [, frlog2, ...], channels = {\"pz\", ...}, file =, title =, labels =, db3 = true, script =} "
      .. "-> file | text",
    "Bode plot of frequency-response logs (columns f [Hz], mag_<ch> [dB], phase_<ch> [deg], see doc/COLLAB.md): "
      .. "magnitude over phase, log frequency axis, a dashed line 3 dB below each channel's static gain (the "
      .. "magnitude at the lowest frequency; one grey line when they agree) with a legend entry (db3 = false "
      .. "removes it); several logs overlay, e.g. the linearised model against a simulated sweep. channels default "
      .. "to every mag_<ch>. Other options as prs.plot.\n"
      .. "  prs.plot.bode{lin, sweep, labels = {\"linearised\", \"sweep\"}, file = \"bode.png\"}")
  prs.setdoc(M.quote, "prs.plot.quote", "prs.plot.quote(text) -> 'text'",
    "Text as one gnuplot single-quoted string literal: ' doubled, control characters (newlines) as blanks; "
      .. "gnuplot expands no backtick or @macro inside. How prs.plot puts every title, label and name in its script.\n"
      .. "  print(prs.plot.quote(\"it's\\nsystem 'x'\"))  --> 'it''s system ''x'''")
  prs.setdoc(M.run_script, "prs.plot.run_script", "prs.plot.run_script(lines, {file =, size =, script =, keep =, quiet =, gnuplot =}) -> file | text",
    "Runs a gnuplot script given as a list of lines without a terminal: the terminal and size come from file "
      .. "(.png, .svg, .pdf; none = a text plot) and size exactly as for prs.plot, the script is fed no terminal input, "
      .. "and a failure raises gnuplot's own message. The lines must be data-safe: every string through prs.plot.quote. "
      .. "What prs.sweep's maps and Pareto fronts draw with.")
end

return M
