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
