-- plot.lua — prs.plot / log:plot / prs.plot.bode: logs drawn by gnuplot.
--
-- Why gnuplot (Debian gnuplot-nox) through files rather than a pipe: the
-- data and the script are plain files, so a failing plot can be reproduced
-- by hand with the command in the error message (keep = true leaves them),
-- and gnuplot's stderr is captured whole. Temporary files come from
-- os.tmpname (mkstemp: created atomically, private) and are removed on every
-- path, error or not.
--
-- Layout: one panel per unit (motor angles and torques of a run are two
-- stacked panels, never one axis mixing rad and N m); every log given is
-- overlaid in each panel, its label in the legend below the axes
-- ("motor_1 (sim)", "motor_1 (meas)"). Text is "noenhanced" so that motor_1 is not typeset
-- as motor with a subscript 1.

local M = {}

-- Errors point at the user's line (the first caller outside this file and
-- outside C, such as log:plot).
local fail = require("prs.errors").reporter("prs.plot", debug.getinfo(1, "S").source)

-- gnuplot single-quoted string: only ' needs escaping (doubled)
local function gq(s) return "'" .. tostring(s):gsub("'", "''") .. "'" end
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

local png_terminal = {} -- per gnuplot command: "pngcairo" or "png"
local function png_term(gp)
  if png_terminal[gp] then return png_terminal[gp] end
  local p = io.popen(sq(gp) .. " -e 'set terminal' 2>&1")
  local list = p and p:read("a") or ""
  if p then p:close() end
  png_terminal[gp] = list:find("pngcairo", 1, true) and "pngcairo" or "png"
  return png_terminal[gp]
end

local function read_all(path)
  local f = io.open(path, "rb")
  if not f then return nil end
  local s = f:read("a")
  f:close()
  return s
end

-- The terminal line for a file name (by extension) or the text terminal.
local function terminal(opts, gp)
  local file = opts.file
  local size = opts.size
  if size ~= nil and (type(size) ~= "table" or type(size[1]) ~= "number" or type(size[2]) ~= "number") then
    fail("size: expected {width, height} (pixels for files, characters for text), got %s", tostring(size))
  end
  if file == nil then
    local w, h = size and size[1] or 100, size and size[2] or 30
    return string.format("set terminal dumb noenhanced size %d,%d", w, h), "text"
  end
  if type(file) ~= "string" or file == "" then fail("file: a file name ending in .png or .svg, got %s", tostring(file)) end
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

-- Runs a gnuplot script made of lines; data files are already written.
-- Returns the file name, or the text of a dumb plot.
local function run(lines, opts, kind, temps)
  local gp = opts.gnuplot or "gnuplot"
  local script = os.tmpname()
  temps[#temps + 1] = script
  local errf = os.tmpname()
  temps[#temps + 1] = errf
  local out = opts.file
  if kind == "text" then
    out = os.tmpname()
    temps[#temps + 1] = out
  end
  table.insert(lines, 2, "set output " .. gq(out))
  local f = assert(io.open(script, "w"))
  f:write(table.concat(lines, "\n"), "\n")
  f:close()
  local cmd = sq(gp) .. " " .. sq(script) .. " 2>" .. sq(errf)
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

-- Writes columns {x, ys...} of a log to a temporary CSV; returns its path.
local function datafile(log, cols, temps)
  local path = os.tmpname()
  temps[#temps + 1] = path
  log:select(cols):save(path)
  return path
end

local function label_of(log, i, opts, nlogs)
  if opts.labels then return opts.labels[i] or ("log " .. i) end
  if nlogs == 1 then return nil end
  return log.meta.source or (i == 1 and "sim" or i == 2 and "meas" or ("log " .. i))
end

-- Splits args into the logs (positional) and the options.
local function parse(...)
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
  return logs, opts
end

local function unitlabel(u) return (u and u ~= "") and ("[" .. u .. "]") or "" end

-- panels: {{ylabel=, series = {{log=, col=, title=}}}}; x: name of the x column
local function render(logs, panels, opts, x, extra)
  local gp = opts.gnuplot or "gnuplot"
  if not exists(gp) then
    fail("gnuplot not found (command %q); install the Debian package gnuplot-nox (./dev does)", gp)
  end
  local temps = {}
  local ok, res = pcall(function()
    local term, kind = terminal(opts, gp)
    -- legends below the axes: long labels ("motor_1 (sim, shifted +12.064 ms)")
    -- never cover a curve or squeeze the axes
    local lines = { term, "set datafile separator comma", "set grid", "set key below" }
    if kind == "text" then lines[#lines] = "set key inside right top" end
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
        files[li] = { path = datafile(L, cols, temps), idx = idx }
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
    local xu = logs[1]:unit(x)
    for pi, p in ipairs(panels) do
      lines[#lines + 1] = "set ylabel " .. gq(p.ylabel)
      if pi == #panels then
        lines[#lines + 1] = "set xlabel " .. gq(opts.xlabel or (x .. " " .. unitlabel(xu)))
      else
        lines[#lines + 1] = "unset xlabel"
      end
      for _, l in ipairs(p.pre or {}) do lines[#lines + 1] = l end
      local plots = {}
      for _, s in ipairs(p.series) do
        local fdesc = files[s.log]
        plots[#plots + 1] = string.format("%s using %d:%d with lines lw 1.5 title %s", gq(fdesc.path), fdesc.idx[x],
          fdesc.idx[s.col], gq(s.title))
      end
      lines[#lines + 1] = "plot " .. table.concat(plots, ", \\\n     ")
      for _, l in ipairs(p.post or {}) do lines[#lines + 1] = l end
    end
    if #panels > 1 then lines[#lines + 1] = "unset multiplot" end
    return run(lines, opts, kind, temps)
  end)
  cleanup(temps, opts.keep)
  if not ok then error(res, 0) end
  if not opts.file and not opts.quiet then io.write(res) end
  return res
end

function M.plot(...)
  local logs, opts = parse(...)
  local x = opts.x or "t"
  for i, L in ipairs(logs) do
    if not L:has(x) then fail("log %d has no column %q for the x axis", i, x) end
  end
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
  if type(chans) ~= "table" or #chans == 0 then fail("channels: a list of column names") end
  -- group by unit, in order of first appearance
  local panels, by_unit = {}, {}
  for ci, ch in ipairs(chans) do
    if type(ch) ~= "string" then fail("channels[%d] is %s, not a column name", ci, type(ch)) end
    local any = false
    for li, L in ipairs(logs) do
      if L:has(ch) then
        any = true
        local u = L:unit(ch)
        local p = by_unit[u]
        if not p then
          p = { unit = u, names = {}, series = {} }
          by_unit[u] = p
          panels[#panels + 1] = p
        end
        if not p.names[ch] then p.names[ch], p.names[#p.names + 1] = true, ch end
        local lab = label_of(L, li, opts, #logs)
        p.series[#p.series + 1] = { log = li, col = ch, title = lab and (ch .. " (" .. lab .. ")") or ch }
      end
    end
    if not any then fail("channel %q is in none of the logs", ch) end
  end
  for _, p in ipairs(panels) do
    local names = table.concat(p.names, ", ")
    if #names > 40 then names = "" end
    p.ylabel = opts.ylabel or ((names .. " " .. unitlabel(p.unit)):gsub("^ ", ""))
  end
  if not opts.title then
    local t = table.concat(chans, ", ")
    opts = setmetatable({ title = #t <= 60 and t or nil }, { __index = opts })
  end
  return render(logs, panels, opts, x)
end

-- Bode plot of frequency-response logs: columns f [Hz], mag_<ch> [dB],
-- phase_<ch> [deg] (doc/COLLAB.md). Several logs overlay (e.g. the
-- linearised model against a simulated sweep).
function M.bode(...)
  local logs, opts = parse(...)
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
  if type(chans) ~= "table" or #chans == 0 then fail("bode: no mag_<ch> columns and no channels = {...}") end
  local mag = { ylabel = "magnitude [dB]", series = {}, pre = { "set logscale x", "set format x '%g'" } }
  local ph = { ylabel = "phase [deg]", series = {}, pre = { "set logscale x", "set format x '%g'" } }
  if opts.db3 ~= false then
    -- the -3 dB line that defines the bandwidth
    mag.pre[#mag.pre + 1] = "set arrow 1 from graph 0, first -3 to graph 1, first -3 nohead dashtype 2 lc rgb '#808080'"
    ph.pre[#ph.pre + 1] = "unset arrow 1"
  end
  for _, ch in ipairs(chans) do
    local any = false
    for li, L in ipairs(logs) do
      if L:has("mag_" .. ch) then
        any = true
        local lab = label_of(L, li, opts, #logs)
        local title = lab and (ch .. " (" .. lab .. ")") or ch
        mag.series[#mag.series + 1] = { log = li, col = "mag_" .. ch, title = title }
        if L:has("phase_" .. ch) then
          ph.series[#ph.series + 1] = { log = li, col = "phase_" .. ch, title = title }
        end
      end
    end
    if not any then fail("bode: no column mag_%s in any log", ch) end
  end
  local panels = { mag }
  if #ph.series > 0 then panels[2] = ph end
  local o = setmetatable({ title = opts.title or ("Bode: " .. table.concat(chans, ", ")), xlabel = "f [Hz]" },
    { __index = opts })
  return render(logs, panels, o, "f")
end

setmetatable(M, { __call = function(_, ...) return M.plot(...) end })

if prs and prs.setdoc then
  local sig = "prs.plot{log1 [, log2, ...], channels = {...}, file = \"x.png\"|\"x.svg\"|\"x.pdf\", title =, labels = {...}, "
    .. "x = \"t\", size = {w, h}, ylabel =, gnuplot = cmd, keep = false, quiet = false} -> file | text"
  local doc = "Plots channels of one or more logs against t (or x) with gnuplot: one panel per unit (y label "
    .. "\"names [unit]\"), every log overlaid with its label in the legend (labels, else log.meta.source, else "
    .. "sim/meas). With a file: PNG (pngcairo, else png), SVG or PDF, returns the file name. Without: a text plot "
    .. "(gnuplot's dumb terminal, size in characters) printed and returned. Errors name the gnuplot command and "
    .. "its message; keep = true leaves the script and data files for debugging.\n"
    .. "  prs.plot{sim, meas, channels = {\"motor_1\", \"torque_1\"}, file = \"fig8.png\", title = \"Fig. 8\"}"
  prs.setdoc(M, "prs.plot", sig, doc)
  prs.setdoc(M.plot, "prs.plot.plot", sig, doc)
  prs.setdoc(M.bode, "prs.plot.bode",
    "prs.plot.bode{frlog1 [, frlog2, ...], channels = {\"pz\", ...}, file =, title =, labels =, db3 = true} -> file | text",
    "Bode plot of frequency-response logs (columns f [Hz], mag_<ch> [dB], phase_<ch> [deg], see doc/COLLAB.md): "
      .. "magnitude over phase, log frequency axis, a dashed -3 dB line (db3 = false removes it); several logs "
      .. "overlay, e.g. the linearised model against a simulated sweep. channels default to every mag_<ch>.\n"
      .. "  prs.plot.bode{lin, sweep, labels = {\"linearised\", \"sweep\"}, file = \"bode.png\"}")
end

return M
