-- log_spec.lua — prs.log from Lua: construction, exact CSV round trip,
-- errors that name file:line:column, slice/resample, and that an
-- independent reader (gnuplot) sees the same numbers in the file.

local function bits(x) return string.pack("<d", x) end

local function errmsg(fn, ...)
  local ok, err = pcall(fn, ...)
  assert.is_false(ok)
  return tostring(err)
end

local function tmp(ext)
  local p = os.tmpname()
  os.remove(p)
  return p .. (ext or "")
end

local awkward = {
  0.0, -0.0, 1 / 3, -2 / 3, 0.1, 2.0 ^ -1074, 2.0 ^ -1022 - 2.0 ^ -1074, 2.0 ^ -1022, 1.7976931348623157e308,
  -1.7976931348623157e308, 1e308, 1e-300, 123456789012345678, 2.0 ^ 53 + 2, math.pi, 0.1 + 0.2, 1e23, 1e22,
  math.huge, -math.huge,
}

local function make()
  local L = prs.log.new { columns = { "t", "s_1", "motor_1" }, units = { "s", "m", "rad" },
    meta = { profile = "sine 2 mm 0.5 Hz", controller = "k_V = 40\nline two" } }
  for i, v in ipairs(awkward) do L:append { (i - 1) * 1e-3, v, -v } end
  L:append { #awkward * 1e-3, 0 / 0, 1 }
  return L
end

describe("prs.log", function()
  it("builds a log from tables and reads it back", function()
    local L = make()
    assert.are.equal(#awkward + 1, #L)
    assert.are.equal(#awkward + 1, L:rows())
    assert.are.equal("s_1", L:names()[2])
    assert.are.equal("rad", L:units().motor_1)
    assert.are.equal("m", L:unit("s_1"))
    local c = L:col("s_1")
    assert.is_true(prs.mat.ismat(c))
    assert.are.equal(#awkward + 1, #c)
    assert.are.equal(bits(1 / 3), bits(c[3]))
    assert.are.equal("sine 2 mm 0.5 Hz", L.meta.profile)
    L:append { t = 1, s_1 = 2, motor_1 = 3 }
    assert.are.equal(3, L:at(#L, "motor_1"))
  end)

  it("round-trips every double bit for bit through save/load", function()
    local L = make()
    local path = tmp(".csv")
    L:save(path)
    local M = prs.log.load(path)
    os.remove(path)
    assert.are.equal(#L, #M)
    for _, name in ipairs(L:names()) do
      local a, b = L:col(name), M:col(name)
      for i = 1, #a do
        if a[i] ~= a[i] then
          assert.is_true(b[i] ~= b[i]) -- NaN stays NaN
        else
          assert.are.equal(bits(a[i]), bits(b[i]))
        end
      end
      assert.are.equal(L:unit(name), M:unit(name))
    end
    assert.are.equal("k_V = 40\nline two", M.meta.controller)
    assert.are.equal(bits(-0.0), bits(M:col("s_1")[2]))
  end)

  it("keeps metadata set through the live log.meta view", function()
    local L = make()
    L.meta.operator = "rig A"
    L:set_meta("prsh", prs.version)
    local n = 0
    for k, v in pairs(L.meta) do n = n + 1 assert.are.equal(L.meta[k], v) end
    assert.are.equal(4, n)
    local path = tmp(".csv")
    L:save(path)
    local M = prs.log.load(path)
    os.remove(path)
    assert.are.equal("rig A", M.meta.operator)
    assert.are.equal(prs.version, M.meta.prsh)
  end)

  it("adds a derived column as a new log", function()
    local L = make()
    local rel = {}
    for i = 1, #L do rel[i] = L:at(i, "t") * 2 end
    local W = L:with("t2", rel, "s")
    assert.are.equal(4, W:cols())
    assert.are.equal(3, L:cols())
    assert.are.equal("s", W:unit("t2"))
    assert.are.equal(bits(L:at(5, "s_1")), bits(W:at(5, "s_1")))
    assert.are.equal(rel[7], W:at(7, "t2"))
    assert.are.equal(L.meta.profile, W.meta.profile)
    assert.matches("already has a column \"t\"", errmsg(L.with, L, "t", rel), 1, true)
    assert.matches("3 values for a log of 21 rows", errmsg(L.with, L, "u", { 1, 2, 3 }), 1, true)
  end)

  it("summarises itself on one screen", function()
    local s = tostring(make())
    assert.matches("21 rows x 3 columns", s, 1, true)
    assert.matches("motor_1 [rad]", s, 1, true)
    assert.matches("t = 0 s .. 20 ms", s, 1, true)
    assert.matches("meta:[%w ]* profile", s)
    assert.matches("meta:[%w ]* controller", s)
    local lines = select(2, s:gsub("\n", "")) + 1
    assert.truthy(lines <= 24)
  end)

  it("slices and resamples on t (linear interpolation)", function()
    local L = prs.log.new { columns = { "t", "y" }, units = { "s", "m" } }
    for k = 0, 10 do L:append { k * 0.1, 3 * k * 0.1 + 1 } end
    local S = L:slice(0.25, 0.65)
    assert.are.equal(4, #S)
    assert.are.equal(3 * 0.1, S:at(1, "t"))
    local R = L:resample(0.025)
    assert.are.equal(41, #R)
    for i = 1, #R do
      local t = R:at(i, "t")
      assert.near(3 * t + 1, R:at(i, "y"), 1e-14)
    end
    local T = L:resample { 0.05, 0.15 } -- at given times (a table), with and without an offset
    assert.near(3 * 0.05 + 1, T:at(1, "y"), 1e-14)
    local Sh = L:resample({ 0.05, 0.15 }, 0.1) -- L shifted 0.1 s earlier, sampled at 0.05 and 0.15
    assert.near(3 * 0.25 + 1, Sh:at(2, "y"), 1e-14)
    assert.are.equal(0.15, Sh:at(2, "t"))
    local G = L:resample(0.5, -0.5, 0.5) -- explicit grid reaching before the log
    assert.is_true(G:at(1, "y") ~= G:at(1, "y"))
    assert.near(2.5, G:at(3, "y"), 1e-15)
  end)

  it("writes a file gnuplot reads by column name (an independent reader)", function()
    local L = prs.log.new { columns = { "t", "x" }, units = { "s", "m" }, meta = { note = "x" } }
    local sum = 0
    for k = 0, 99 do
      local x = math.sin(k) / 3
      L:append { k * 1e-3, x }
      sum = sum + x
    end
    local path = tmp(".csv")
    L:save(path)
    local p = io.popen("gnuplot -e \"set datafile separator comma; stats '" .. path ..
      "' using 'x' nooutput; print sprintf('%d %.15g', STATS_records, STATS_sum)\" 2>&1")
    local out = p:read("a")
    p:close()
    os.remove(path)
    local n, s = out:match("(%d+) (%S+)")
    assert.are.equal("100", n)
    assert.near(sum, tonumber(s), 1e-12)
  end)

  it("names file, line and column of malformed files", function()
    local cases = {
      { "", ":1: empty file" },
      { "1,2\n3,4\n", ":1:1: missing header" },
      { "t,x\n0,1\n0.1\n", ":3:4: 1 cells, but the header has 2 columns" },
      { "t,x\n0,1\n0.1,oops\n", ":3:5: column 2 (x): \"oops\" is not a number" },
      { "t,x\n0,1,2\n", ":2:5: more cells" },
    }
    for _, c in ipairs(cases) do
      local path = tmp(".csv")
      local f = assert(io.open(path, "w"))
      f:write(c[1])
      f:close()
      local e = errmsg(prs.log.load, path)
      os.remove(path)
      assert.matches(path .. c[2], e, 1, true)
    end
    assert.matches("cannot open", errmsg(prs.log.load, "/nonexistent/x.csv"), 1, true)
  end)

  it("refuses bad input with errors that name it", function()
    assert.matches("bad argument #1", errmsg(prs.log.new, 5), 1, true)
    assert.matches("columns missing", errmsg(prs.log.new, {}), 1, true)
    assert.matches("\"a b\": names are identifiers", errmsg(prs.log.new, { columns = { "t", "a b" } }), 1, true)
    assert.matches("appears twice", errmsg(prs.log.new, { columns = { "t", "t" } }), 1, true)
    assert.matches("2 units for 3 columns", errmsg(prs.log.new, { columns = { "t", "x", "y" }, units = { "s", "m" } }), 1, true)
    local L = prs.log.new { columns = { "t", "x" } }
    assert.matches("value 2 (x) is string", errmsg(L.append, L, { 0, "one" }), 1, true)
    assert.matches("3 values for 2 columns", errmsg(L.append, L, { 0, 1, 2 }), 1, true)
    assert.matches("no value for column \"x\"", errmsg(L.append, L, { t = 0 }), 1, true)
    assert.matches("\"y\" is not a column", errmsg(L.append, L, { t = 0, x = 1, y = 2 }), 1, true)
    assert.matches("no column \"nope\" in the log (columns: t, x)", errmsg(L.col, L, "nope"), 1, true)
    assert.matches("prs.log expected", errmsg(L.col, {}, "x"), 1, true)
    assert.matches("no time column", errmsg(prs.log.new { columns = { "x" } }.resample, prs.log.new { columns = { "x" } }, 0.1), 1, true)
    assert.matches("dt must be", errmsg(L.resample, L, -1), 1, true)
    assert.matches("metadata cannot be removed", errmsg(function() L.meta.k = nil end), 1, true)
    assert.matches("No such file or directory", errmsg(L.save, L, "/nonexistent/dir/x.csv"), 1, true)
  end)
end)

-- issue 10: bounds and honest errors of the log API
describe("prs.log bounds and errors", function()
  it("reserve is a hint with a stated limit, not gigabytes pre-faulted", function()
    local t0 = os.clock()
    local L = prs.log.new { columns = { "t", "x" }, reserve = 2 ^ 28 }
    assert.is_true(os.clock() - t0 < 5) -- pre-faulting 4 GiB took 16 s
    L:append { 0, 1 }
    assert.are.equal(1, #L)
    local m = errmsg(prs.log.new, { columns = { "t" }, reserve = 2 ^ 40 })
    assert.is_truthy(m:find("reserve = 1099511627776 rows: a log holds at most 2147483647 rows", 1, true), m)
    m = errmsg(prs.log.new, { columns = { "t" }, reserve = 2 ^ 31 })
    assert.is_truthy(m:find("reserve = 2147483648 rows", 1, true), m)
    assert.is_falsy(m:find("-2147483648", 1, true), m)
  end)
  it("takes 100,000 columns in linear time", function()
    local c = {}
    for i = 1, 100000 do c[i] = "c" .. i end
    local t0 = os.clock()
    local L = prs.log.new { columns = c }
    assert.are.equal(100000, L:cols())
    assert.is_true(L:has("c99999"))
    assert.are.equal(100000, #L:select(c):names())
    assert.is_true(os.clock() - t0 < 5) -- the quadratic name check took over 100 s
  end)
  it("names the row and the row count", function()
    local L = prs.log.new { columns = { "t", "x" } }
    L:append { 0, 1 }
    local m = errmsg(L.row, L, math.maxinteger)
    assert.is_truthy(m:find("row 9223372036854775807 is outside the log's rows 1..1", 1, true), m)
    m = errmsg(L.at, L, math.mininteger, "x")
    assert.is_truthy(m:find("row -9223372036854775808 is outside", 1, true), m)
  end)
  it("refuses NaN and a time that does not increase", function()
    local L = prs.log.new { columns = { "t", "x" } }
    assert.is_truthy(errmsg(L.append, L, { 0 / 0, 1 }):find("is not a finite time (row 1)", 1, true))
    assert.is_truthy(errmsg(L.append, L, { t = math.huge, x = 1 }):find("not a finite time", 1, true))
    L:append { 1, 1 }
    local m = errmsg(L.append, L, { 0.5, 1 })
    assert.is_truthy(m:find("t = 0.5 s at row 2 does not increase: row 1 has t = 1 s", 1, true), m)
    assert.is_truthy(errmsg(L.append, L, { 1, 1 }):find("does not increase", 1, true))
    assert.are.equal(1, #L)
    -- a log without t takes any values
    local N = prs.log.new { columns = { "x" } }
    N:append { 0 / 0 }
    N:append { -1 }
    assert.are.equal(2, #N)
  end)
  it("takes a unit only as a string", function()
    local L = prs.log.new { columns = { "t", "x" } }
    assert.is_truthy(errmsg(L.unit, L, "x", 0 / 0):find("string", 1, true))
    assert.are.equal("", L:unit("x"))
    assert.is_truthy(errmsg(L.with, L, "y", {}, 5):find("string", 1, true))
    assert.are.equal("m", L:unit("x", "m"))
  end)
  it("says why a file cannot be saved", function()
    local L = prs.log.new { columns = { "t" } }
    local m = errmsg(L.save, L, "/proc/self/mem")
    assert.is_truthy(m:find("/proc/self/mem: is in the kernel's /proc or /sys file system", 1, true), m)
    assert.is_falsy(m:find("No such file", 1, true), m)
    m = errmsg(L.save, L, "/tmp")
    assert.is_truthy(m:find("/tmp: is a directory", 1, true), m)
    m = errmsg(L.save, L, "/nonexistent_dir_prs/x.csv")
    assert.is_truthy(m:find("the folder /nonexistent_dir_prs: No such file or directory", 1, true), m)
    L:save("/dev/null") -- a device is written in place
  end)
  it("says a log was closed, not 'bad argument #-1001001'", function()
    local L = prs.log.new { columns = { "t" } }
    local meta = L.meta
    do
      local C <close> = L
    end
    local m = errmsg(function() return meta.x end)
    assert.is_truthy(m:find("closed or collected", 1, true), m)
    assert.is_falsy(m:find("#-1001001", 1, true), m)
    m = errmsg(function() return L:rows() end)
    assert.is_truthy(m:find("closed or collected", 1, true), m)
    assert.are.equal("prs.log (freed)", tostring(L))
  end)
  it("reads files within documented limits, raised by read_limits", function()
    local lim = prs.log.read_limits()
    assert.are.equal(16777216, lim.max_line)
    assert.are.equal(4294967296, lim.max_size)
    local p = tmp(".csv")
    local f = assert(io.open(p, "w"))
    f:write("t,pz,psi,theta\n0,0.077,0,0\n1,0.077,0,0\n")
    f:close()
    prs.log.read_limits { max_size = 20 }
    local m1 = errmsg(prs.log.load, p)
    local m2 = errmsg(prs.profile.csv, p)
    prs.log.read_limits(lim)
    assert.is_truthy(m1:find(":2: the file is larger than 20 bytes, the limit (raise it: prs.log.read_limits{max_size = n})", 1, true), m1)
    assert.is_truthy(m2:find(":2: the file is larger than 20 bytes", 1, true), m2)
    assert.are.equal(2, #prs.log.load(p))
    assert.is_truthy(errmsg(prs.log.read_limits, { max_lines = 1 }):find("unknown option 'max_lines'", 1, true))
    assert.is_truthy(errmsg(prs.log.read_limits, { max_line = 0 }):find("max_line: a whole number of bytes", 1, true))
    os.remove(p)
    for _, bad in ipairs { "/dev/zero", "/proc/self/status", "/tmp" } do
      assert.is_truthy(errmsg(prs.log.load, bad):find(bad .. ": is a ", 1, true))
      assert.is_truthy(errmsg(prs.profile.csv, bad):find(bad .. ": is a ", 1, true))
    end
  end)
end)
