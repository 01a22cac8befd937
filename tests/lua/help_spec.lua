-- help(): what it prints comes from the docs registry; these specs check
-- that the entry text of the bindings reaches the user (signature, units,
-- example) and the lookup rules (by value, by name, by last component,
-- search, methods of a userdata and of a constructor's product).
local text = prs.help.text

describe("help", function()
  local m = prs.model()

  it("help() lists the API, grouped, with the signatures", function()
    local s = text()
    assert.truthy(s:find("m:ik{pz=, psi=, theta=} -> s", 1, true))
    assert.truthy(s:find("prs.model([{name = value, ...}]) -> m", 1, true))
    assert.truthy(s:find("A:inv() -> A^-1", 1, true))
    assert.truthy(s:find("\nm:\n", 1, true))
  end)

  it("help(m.ik) and help 'ik' give the signature, units and example", function()
    local a, b = text(m.ik), text("ik")
    assert.are.equal(a, b)
    assert.truthy(a:find("^m:ik{pz=, psi=, theta=} %-> s\n"))
    assert.truthy(a:find("in m", 1, true))
    assert.truthy(a:find("s = m:ik{pz = 78*mm, psi = 0.5*deg}", 1, true))
  end)

  it("help(prs.model) lists the methods of what it makes", function()
    local s = text(prs.model)
    assert.truthy(s:find("methods of m:", 1, true))
    assert.truthy(s:find("  m:fk(s [, guess]) -> pose, iterations", 1, true))
  end)

  it("help(m) on the userdata lists its methods", function()
    local s = text(m)
    assert.truthy(s:find("methods:", 1, true))
    assert.truthy(s:find("  m:inverse_dynamics(", 1, true))
  end)

  it("help(prs.mat) shows its doc and contents", function()
    local s = text(prs.mat)
    assert.truthy(s:find("prs.mat.eye(n) -> I", 1, true))
  end)

  it("searches when the name is not a function", function()
    local s = text("Frobenius")
    assert.truthy(s:find("^A:norm"))
    assert.truthy(text("no-such-word-xyz"):find("^no help for"))
  end)

  it("says so for an undocumented value", function()
    assert.truthy(text(42):find("no documentation for this number", 1, true))
    assert.truthy(text(function() end):find("no documentation for this function", 1, true))
  end)

  it("wraps the doc text to 80 columns and keeps example lines as written", function()
    local s = text(m.inverse_dynamics)
    local first = true
    for line in s:gmatch("[^\n]+") do
      if not first and not line:match("^    ") then assert.is_true(#line <= 80, line) end
      first = false
    end
    assert.truthy(s:find("\n    F, t = m:inverse_dynamics(s, {0,0,0}, {0,0,0}, {terms = true}); print(t.revolute)", 1, true))
  end)

  it("the global help is documented and prints", function()
    assert.are.equal("function", type(help))
    assert.truthy(prs.doc(help))
  end)
end)

-- The Lua modules (lua/prs/*.lua) load on first use, so their docs are not in
-- the registry before: these run in a fresh prsh (this process has loaded
-- them all by now), the binary that runs the specs.
local function prsh_bin()
  local i = -1
  while arg and arg[i - 1] do i = i - 1 end
  return arg and arg[i]
end

local function sh_quote(s) return "'" .. s:gsub("'", "'\\''") .. "'" end

-- runs `prsh -e code` with stdin from /dev/null; returns output, exit code
local function fresh(code)
  local bin = assert(prsh_bin(), "no interpreter in arg[-n]")
  local p = assert(io.popen(sh_quote(bin) .. " -e " .. sh_quote(code) .. " </dev/null 2>&1; echo \"rc=$?\""))
  local out = p:read("a")
  p:close()
  local rc = tonumber(out:match("rc=(%d+)%s*$"))
  return out:gsub("rc=%d+%s*$", ""), rc
end

describe("help of lazily loaded modules", function()
  it("finds prs.compare, prs.plot and prs.plot.bode before they are loaded", function()
    local out, rc = fresh([[
      assert(not package.loaded["prs.plot"] and not package.loaded["prs.compare"], "loaded at start")
      for _, n in ipairs { "compare", "bode", "prs.plot" } do print("<" .. n .. ">" .. prs.help.text(n)) end]])
    assert.are.equal(0, rc, out)
    assert.truthy(out:find("<compare>prs.compare(sim, meas", 1, true), out)
    assert.truthy(out:find("<bode>prs.plot.bode{", 1, true), out)
    assert.truthy(out:find("<prs.plot>prs.plot{log1", 1, true), out)
  end)

  it("help() lists the functions of modules not loaded yet", function()
    local out, rc = fresh([[print(prs.help.text())]])
    assert.are.equal(0, rc, out)
    assert.truthy(out:find("\n  prs.plot.bode{", 1, true), out)
    assert.truthy(out:find("prs.compare, ", 1, true), out)
  end)

  it("a search finds text in modules not loaded yet", function()
    local out, rc = fresh([[print(prs.help.text("gnuplot"))]])
    assert.are.equal(0, rc, out)
    assert.truthy(out:find("prs.plot", 1, true), out)
  end)

  it("prs.lua_modules() lists lua/prs/*.lua", function()
    local mods = table.concat(prs.lua_modules(), " ")
    assert.truthy(mods:find("^compare errors help plot pretty"), mods)
  end)
end)

describe("prs's lazy loader", function()
  it("refuses a non-table instead of crashing (was a segfault in lua_rawset)", function()
    local out, rc = fresh([[getmetatable(prs).__index(1, "compare")]])
    assert.are.equal(1, rc, out)
    assert.truthy(out:find("bad argument #1 to prs's lazy loader __index(t, name) (table expected, got number)", 1,
      true), out)
    local ok, e = pcall(getmetatable(prs).__index, nil, "plot")
    assert.is_false(ok)
    assert.truthy(e:find("table expected, got nil", 1, true), e)
  end)

  it("gives nil for keys that name no module", function()
    local idx = getmetatable(prs).__index
    assert.is_nil(idx(prs, 1))
    assert.is_nil(idx(prs, "Plot"))
    assert.is_nil(idx(prs, "no_such_module"))
    assert.is_nil(idx(prs, ""))
    assert.are.equal("function", type(idx(prs, "plot").bode))
  end)
end)
