-- log_compare_spec.lua — prs.compare against inserted truths: a known delay
-- (37 ms) put into a multi-sine analytically, logs on different time bases,
-- identical logs, and unrelated noise that must not be "aligned".

local function ms(t)
  return math.sin(2 * math.pi * 1.3 * t) + 0.6 * math.sin(2 * math.pi * 2.9 * t + 0.4)
    + 0.3 * math.sin(2 * math.pi * 7.1 * t + 1.1)
end

local function log_of(dt, n, t0, f)
  local L = prs.log.new { columns = { "t", "motor_1", "torque_1" }, units = { "s", "rad", "N m" }, reserve = n }
  for k = 0, n - 1 do
    local t = t0 + k * dt
    L:append { t, f(t) }
  end
  return L
end

describe("prs.compare", function()
  it("finds a 37 ms delay within a tenth of a sample and aligns it away", function()
    local sim = log_of(1e-3, 4000, 0, function(t) return ms(t), 0.1 * ms(t) end)
    local meas = log_of(1e-3, 4000, 0, function(t) return ms(t - 0.037), 0.1 * ms(t - 0.037) end)
    local r = prs.compare(sim, meas, { channels = { "motor_1", "torque_1" }, align = true })
    assert.near(0.037, r.motor_1.delay, 1e-4)
    assert.are.equal("ok", r.motor_1.verdict)
    assert.is_true(r.aligned)
    assert.near(0.037, r.delay, 1e-4)
    assert.truthy(r.motor_1.fit_raw < 90)  -- 37 ms of a 7 Hz component costs a lot unaligned
    assert.truthy(r.motor_1.fit > 99.5)    -- and almost nothing once aligned
    assert.truthy(r.torque_1.fit > 99.5)
    -- the plot of what was scored: the simulation shifted onto the measurement
    local path = os.tmpname()
    os.remove(path)
    path = path .. ".svg"
    r:plot { channels = { "motor_1" }, file = path }
    local f = assert(io.open(path))
    local svg = f:read("a")
    f:close()
    os.remove(path)
    assert.matches("motor_1 %(sim, shifted %+3[67]%.%d%d%d ms%)", svg)
    assert.matches("motor_1 (meas)", svg, 1, true)
    local s = tostring(r)
    assert.matches("motor_1", s, 1, true)
    assert.matches("aligned: sim shifted later by %+3[67]%.%d%d%d ms", s)
  end)

  it("resamples logs on different time bases onto a common one", function()
    local sim = log_of(1e-3, 5000, 0, function(t) return ms(t), 0 end)
    local meas = log_of(2.5e-3, 1600, 0.3, function(t) return 1.02 * ms(t - 0.0213), 0 end)
    local r = prs.compare(sim, meas, { channels = "motor_1", align = true })
    assert.near(2.5e-3, r.dt, 1e-15)
    assert.near(0.0213, r.motor_1.delay, 0.25e-3) -- a tenth of the common sample
    assert.near(0.3, r.t0, 1e-12)
    assert.truthy(r.motor_1.fit > 97)
  end)

  it("scores identical logs 100 % with zero delay", function()
    local sim = log_of(1e-3, 2000, 0, function(t) return ms(t), math.cos(t) end)
    local r = prs.compare(sim, sim:copy(), { align = true })
    for _, ch in ipairs { "motor_1", "torque_1" } do
      assert.are.equal(100, r[ch].fit)
      assert.are.equal(0, r[ch].rms)
      assert.are.equal(0, r[ch].delay)
    end
  end)

  it("tells unrelated noise apart from zero delay and does not align it", function()
    math.randomseed(7)
    local sim = log_of(1e-3, 3000, 0, function() return math.random() - 0.5, 0 end)
    local meas = log_of(1e-3, 3000, 0, function() return math.random() - 0.5, 0 end)
    local r = prs.compare(sim, meas, { channels = { "motor_1" }, align = true })
    assert.are.equal("none", r.motor_1.verdict)
    assert.truthy(r.motor_1.confidence < 0.1)
    assert.is_false(r.aligned)
    assert.matches("not aligned", r.note, 1, true)
  end)

  it("takes plain tables in prs.log.delay and prs.log.score", function()
    local x, y = {}, {}
    for k = 1, 400 do x[k] = ms(k * 1e-3) y[k] = ms(k * 1e-3 - 0.005) end
    local d = prs.log.delay(x, y, 1e-3, 0.05)
    assert.near(0.005, d.delay, 1e-4)
    assert.near(0.05, d.max_lag, 1e-12)
    local sc = prs.log.score({ 1, 2, 3, 4 }, { 1, 2, 3, 5 })
    assert.are.equal(0.5, sc.rms)
    assert.are.equal(1, sc.max)
  end)

  it("shifts by a given delay", function()
    local sim = log_of(1e-3, 3000, 0, function(t) return ms(t), 0 end)
    local meas = log_of(1e-3, 3000, 0, function(t) return ms(t - 0.01), 0 end)
    local r = prs.compare(sim, meas, { channels = { "motor_1" }, align = 0.01 })
    assert.truthy(r.motor_1.fit > 99.99)
  end)

  it("names what is wrong", function()
    local a = log_of(1e-3, 100, 0, function(t) return t, t end)
    local b = prs.log.new { columns = { "t", "motor_1" } }
    for k = 0, 99 do b:append { k * 1e-3, 0 } end
    local ok, e = pcall(prs.compare, a, b, { channels = { "torque_1" } })
    assert.is_false(ok)
    assert.matches("channel \"torque_1\" is not in the second (measured) log", e, 1, true)
    ok, e = pcall(prs.compare, a, 5)
    assert.is_false(ok)
    assert.matches("argument 2 (measured) is number", e, 1, true)
    local c = prs.log.new { columns = { "t", "motor_1" } }
    for k = 0, 99 do c:append { 10 + k * 1e-3, 0 } end
    ok, e = pcall(prs.compare, a, c)
    assert.is_false(ok)
    assert.matches("do not overlap in time", e, 1, true)
    local deg = prs.log.new { columns = { "t", "motor_1" }, units = { "s", "deg" } }
    for k = 0, 99 do deg:append { k * 1e-3, 0 } end
    ok, e = pcall(prs.compare, a, deg)
    assert.is_false(ok)
    assert.matches("has unit \"rad\" in the simulated log and \"deg\" in the measured one", e, 1, true)
    ok, e = pcall(prs.compare, a, b, { align = "sometimes" })
    assert.is_false(ok)
    assert.matches("align: true", e, 1, true)
  end)
end)
