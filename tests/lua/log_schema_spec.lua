-- log_schema_spec.lua — the one log schema: the version is written and read
-- back, logs written before the schema (fixtures in tests/sim/fixtures,
-- made by the simulation, the rig and p:sample as they were before the
-- schema) load with today's names, and the simulation's encoder pose is the
-- FK of its own motor columns, computed here independently through m:fk.

local here = debug.getinfo(1, "S").source:match("^@(.*)/[^/]*$") or "."
local fixtures = here .. "/../sim/fixtures/"

local function tmp(ext)
  local p = os.tmpname()
  os.remove(p)
  return p .. (ext or "")
end

local function same_list(a, b, what)
  assert.are.equal(#a, #b, what .. ": lengths")
  for i = 1, #a do assert.are.equal(a[i], b[i], what .. "[" .. i .. "]") end
end

local m = prs.model()
local home = m:home()
local p = prs.profile.sine { amp = { 1 * mm, 0, 0 }, offset = { home.pz, 0, 0 }, freq = { 2, 0, 0 }, duration = 0.1 }

describe("the log schema", function()
  it("is stamped into every simulated log and p:sample, and read back from a file", function()
    local L = prs.sim.run(m, p, { log_dt = 5e-3 })
    assert.are.equal(tostring(prs.log.schema().version), L.meta.schema)
    assert.are.equal("2", L.meta.schema)
    assert.are.equal("simulation", L.meta.source)
    assert.are.equal("2", p:sample(0.01).meta.schema)
    local path = tmp(".csv")
    L:save(path)
    local B = prs.log.load(path)
    os.remove(path)
    assert.are.equal("2", B.meta.schema)
    assert.is_nil(B.meta.schema_from) -- a current log is not mapped
    same_list(L:names(), B:names(), "names")
  end)

  it("gives every column a writer uses a unit and a meaning", function()
    local S = prs.log.schema()
    local by = {}
    for _, c in ipairs(S.columns) do
      assert.is_true(#c.doc > 10, c.name)
      for i = 1, 3 do by[(c.name:gsub("<i>", tostring(i)))] = c end
    end
    local L = prs.sim.run(m, p, { log_dt = 5e-3 })
    for _, n in ipairs(L:names()) do
      assert.is_truthy(by[n], "column " .. n .. " is not in the schema")
      if by[n].unit ~= "" then assert.are.equal(by[n].unit, L:unit(n), n) end
    end
  end)

  it("logs the true pose and the encoder pose of a simulation, the latter = m:fk(motor_i / iR)", function()
    -- quantised encoders, so that the encoder pose differs from the true one by more than rounding
    local L = prs.sim.run(m, p, { log_dt = 5e-3, encoder_counts = 4096 })
    for _, n in ipairs { "pz", "psi", "theta", "px", "py", "phi", "s_1", "pz_enc", "psi_enc", "theta_enc", "px_enc",
      "py_enc", "phi_enc", "s_enc_1" } do
      assert.is_true(L:has(n), n)
    end
    local iR = {}
    for i = 1, 3 do iR[i] = tonumber(L.meta["actuator" .. i .. ".iR"]) end
    local worst, differs = 0, 0
    for r = 1, #L do
      local s = {}
      for i = 1, 3 do s[i] = L:at(r, "motor_" .. i) / iR[i] end
      local q = m:fk(s)
      for _, k in ipairs { "pz", "psi", "theta", "px", "py", "phi" } do
        worst = math.max(worst, math.abs(q[k] - L:at(r, k .. "_enc")))
        differs = math.max(differs, math.abs(L:at(r, k) - L:at(r, k .. "_enc")))
      end
      for i = 1, 3 do worst = math.max(worst, math.abs(s[i] - L:at(r, "s_enc_" .. i))) end
    end
    assert.is_true(worst < 1e-12, ("encoder pose vs m:fk of the motor columns: %g"):format(worst))
    assert.is_true(differs > 1e-9, ("the true and encoder poses are different quantities: %g"):format(differs))
  end)

  it("loads a simulated log written before the schema with its names", function()
    local L = prs.log.load(fixtures .. "old_sim_v1.csv")
    assert.are.equal("2", L.meta.schema)
    assert.are.equal("1", L.meta.schema_from)
    for _, n in ipairs { "s_1", "motor_1", "pz", "psi", "theta" } do assert.is_true(L:has(n), n) end
    assert.is_false(L:has("pz_enc"))
  end)

  it("maps a rig log written before the schema: its pose and sliders were the encoders'", function()
    local L = prs.log.load(fixtures .. "old_rig_v1.csv")
    assert.are.equal("2", L.meta.schema)
    assert.are.equal("1", L.meta.schema_from)
    for _, n in ipairs { "pz", "psi", "theta", "px", "py", "phi", "s_1", "s_2", "s_3" } do
      assert.is_false(L:has(n), n .. " should have been renamed")
      local new = n:match("^s_(%d)$") and ("s_enc_" .. n:sub(3)) or (n .. "_enc")
      assert.is_true(L:has(new), new)
    end
    for _, n in ipairs { "t", "t_rx", "motor_1", "torque_1", "status_1", "target_1", "pz_cmd" } do
      assert.is_true(L:has(n), n .. " keeps its name")
    end
    -- the packed config string, split into the schema's keys
    assert.are.equal(tonumber(L.meta.config:match("kV=(%S+)")), tonumber(L.meta["controller.kV"]))
    local iR = tonumber(L.meta["actuator1.iR"])
    assert.is_true(math.abs(iR - 2 * math.pi * 14 / 0.07) < 1e-9, tostring(iR))
    assert.is_truthy(tonumber(L.meta["controller.kff"]))
    assert.is_truthy(tonumber(L.meta["drive.counts_per_rev"]))
    -- what the mapping claims: pz_enc is the FK of the encoder sliders
    local worst = 0
    for r = 1, #L do
      local s = {}
      for i = 1, 3 do s[i] = L:at(r, "motor_" .. i) / iR end
      worst = math.max(worst, math.abs(m:fk(s).pz - L:at(r, "pz_enc")), math.abs(s[1] - L:at(r, "s_enc_1")))
    end
    assert.is_true(worst < 1e-12, tostring(worst))
  end)

  it("leaves a log without a source (p:sample, any CSV) as it was", function()
    local L = prs.log.load(fixtures .. "old_sample_v1.csv")
    same_list({ "t", "pz_cmd", "psi_cmd", "theta_cmd" }, L:names(), "names")
    assert.is_nil(L.meta.schema)
  end)

  it("compares a simulation with an old rig log like with like (pz_enc against pz_enc)", function()
    local S = prs.sim.run(m, p, { log_dt = 5e-3 })
    local R = prs.log.load(fixtures .. "old_rig_v1.csv")
    local r = prs.compare(S, R, { align = false })
    local names = {}
    for _, n in ipairs(r.names) do names[n] = true end
    assert.is_true(names.pz_enc and names.psi_enc and names.s_enc_1 and names.motor_1, table.concat(r.names, " "))
    assert.is_nil(names.pz, "the true pose has no rig counterpart")
    assert.is_nil(names.s_1)
    assert.is_true(r.pz_enc.fit > 90, ("pz_enc fit %.1f %%"):format(r.pz_enc.fit))
  end)

  it("refuses a schema newer than this prsh", function()
    local path = tmp(".csv")
    local L = prs.log.new { columns = { "t" }, meta = { schema = "99", source = "simulation" } }
    L:append { 0 }
    L:save(path)
    local ok, err = pcall(prs.log.load, path)
    os.remove(path)
    assert.is_false(ok)
    assert.matches("schema 99 is newer", tostring(err), 1, true)
  end)
end)
