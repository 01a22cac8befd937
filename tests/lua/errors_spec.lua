-- prs.errors.reporter: the fail() of Lua library modules blames the
-- caller's line with the module's prefix, and its own mistakes (a format
-- that does not match its values, wrong arguments) never surface as a
-- string.format error.
local errors = prs.errors

describe("prs.errors.reporter", function()
  local here = debug.getinfo(1, "S").source

  it("raises prefix: message at the first caller outside the module", function()
    local fail = errors.reporter("prs.x", "@not-this-file.lua")
    local ok, e = pcall(function() fail("bad %s = %d", "n", 3) end)
    assert.is_false(ok)
    assert.truthy(e:find("errors_spec.lua:%d+: prs.x: bad n = 3$"), e)
    local fail2 = errors.reporter("prs.y", here)
    ok, e = pcall(fail2, "plain")
    assert.is_false(ok)
    assert.truthy(e:find("prs.y: plain", 1, true), e)
  end)

  it("keeps the message when the format and the values do not match", function()
    local fail = errors.reporter("prs.x", "@elsewhere")
    local ok, e = pcall(fail, "%d items", "abc")
    assert.is_false(ok)
    assert.truthy(e:find("prs.x: %d items (abc)", 1, true), e)
    assert.falsy(e:find("bad argument", 1, true), e)
    ok, e = pcall(fail, nil)
    assert.is_false(ok)
    assert.truthy(e:find("prs.x: nil", 1, true), e)
  end)

  it("names its own wrong arguments", function()
    local ok, e = pcall(errors.reporter, 5, "x")
    assert.is_false(ok)
    assert.truthy(e:find("prs.errors.reporter: prefix: a string expected, got number", 1, true), e)
    ok, e = pcall(errors.reporter, "p", nil)
    assert.is_false(ok)
    assert.truthy(e:find("prs.errors.reporter: source: ", 1, true), e)
  end)
end)
