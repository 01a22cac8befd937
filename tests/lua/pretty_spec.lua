-- prs.pretty: the expected strings are written by hand from the rules in
-- the module's header (sorted keys, array part first, limits, cycles).
local pretty = prs.pretty

describe("prs.pretty.format", function()
  it("prints scalars as lua does, strings raw at the top and quoted inside", function()
    assert.are.equal("42", pretty.format(42))
    assert.are.equal("0.5", pretty.format(0.5))
    assert.are.equal("nil", pretty.format(nil))
    assert.are.equal("true", pretty.format(true))
    assert.are.equal("a\nb", pretty.format("a\nb"))
    assert.are.equal('{"a\\nb", "q\\"", "\\001"}', pretty.format({ "a\nb", 'q"', "\1" }))
    assert.are.equal("nan", pretty.format(0 / 0))
  end)

  it("puts the array part first, then keys sorted, numbers before strings", function()
    assert.are.equal("{10, 20, [5] = 50, a = 1, b = 2, [\"not id\"] = 3}",
      pretty.format({ 10, 20, b = 2, a = 1, [5] = 50, ["not id"] = 3 }))
    assert.are.equal("{}", pretty.format({}))
    assert.are.equal("{[true] = 1}", pretty.format({ [true] = 1 }))
    assert.are.equal('{["end"] = 1}', pretty.format({ ["end"] = 1 }))
  end)

  it("cuts at the depth limit with the count of what is hidden", function()
    local t = { a = { b = { c = { d = { 1, 2, 3 } } } } }
    assert.are.equal("{a = {b = {c = {d = {...3}}}}}", pretty.format(t))
    assert.are.equal("{a = {...1}}", pretty.format(t, { depth = 1 }))
  end)

  it("cuts at the item limit", function()
    local t = {}
    for i = 1, 10 do t[i] = i end
    assert.are.equal("{1, 2, 3, ... (7 more)}", pretty.format(t, { items = 3 }))
  end)

  it("marks cycles and still prints shared tables twice", function()
    local t = { name = "x" }
    t.self = t
    local s = pretty.format(t)
    assert.truthy(s:match("^{name = \"x\", self = <cycle: table 0x%x+>}$"), s)
    local shared = { 1 }
    assert.are.equal("{{1}, {1}}", pretty.format({ shared, shared }))
  end)

  it("breaks long tables over indented lines", function()
    local s = pretty.format({ alpha = string.rep("a", 30), beta = string.rep("b", 30) }, { width = 40 })
    assert.are.equal('{\n  alpha = "' .. string.rep("a", 30) .. '",\n  beta = "' .. string.rep("b", 30) .. '"\n}', s)
  end)

  it("uses __tostring, indenting its lines when nested, and survives one that fails", function()
    local obj = setmetatable({}, { __tostring = function() return "line1\nline2" end })
    assert.are.equal("line1\nline2", pretty.format(obj))
    assert.are.equal("{\n  k = line1\n  line2\n}", pretty.format({ k = obj }))
    local bad = setmetatable({}, { __tostring = function() error("broken") end })
    assert.truthy(pretty.format(bad):match("^<error in __tostring: .*broken>$"))
  end)

  it("keeps a __tostring summary to one screen", function()
    local lines = {}
    for i = 1, 100 do lines[i] = "row " .. i end
    local big = setmetatable({}, { __tostring = function() return table.concat(lines, "\n") end })
    local s = pretty.format(big, { lines = 10 })
    local n = select(2, s:gsub("\n", "")) + 1
    assert.are.equal(11, n)
    assert.truthy(s:match("\nrow 10\n%.%.%. %(90 more lines%)$"), s)
  end)

  it("prints a prs.mat aligned and a pose in mm and degrees, raw in SI", function()
    local A = prs.mat({ { 1, 2.5 }, { -3, 4 } })
    assert.are.equal(tostring(A), pretty.format(A))
    assert.truthy(pretty.format(A):match("^prs.mat 2x2\n +1  2.5\n +%-3 +4$"))
    local m = prs.model()
    local p = m:fk(m:ik({ pz = 78 * mm, psi = 1 * deg }))
    assert.truthy(pretty.format(p):match("^pose{pz = 78.000000 mm, psi = 1.000000 deg"))
    local raw = pretty.raw(p)
    local pz = tonumber(raw:match("pz = ([%d.e-]+)"))
    assert.is_near(0.078, pz, 1e-12)
    local psi = tonumber(raw:match("psi = ([%d.e-]+)"))
    assert.is_near(math.pi / 180, psi, 1e-12)
  end)

  it("shows a documented function by its signature", function()
    assert.are.equal("function m:ik{pz=, psi=, theta=} -> s", pretty.format(prs.model().ik))
    assert.truthy(pretty.format(print):match("^function: "))
  end)
end)

describe("prs.pretty.repl", function()
  it("tab-separates single-line results and stacks multi-line ones", function()
    assert.are.equal("1\tnil\ttwo", pretty.repl(1, nil, "two"))
    assert.are.equal("x\nprs.mat 1x1\n  3", pretty.repl("x", prs.mat({ 3 })))
  end)
end)

describe("prs.pretty refuses bad options by name and survives odd values", function()
  local function refuses(msg, fn, ...)
    local ok, e = pcall(fn, ...)
    assert.is_false(ok)
    assert.truthy(e:find(msg, 1, true), e)
    assert.falsy(e:find("attempt to", 1, true) or e:find("pretty.lua", 1, true), e)
  end

  it("names the option that is wrong, in the call or in prs.pretty.options", function()
    refuses("prs.pretty: format: options: a table expected, got number", pretty.format, {}, 5)
    refuses("prs.pretty: raw: options: a table expected, got string", pretty.raw, {}, "x")
    refuses("prs.pretty: opts.depth must be a whole number >= 0, got \"x\"", pretty.format, { {} }, { depth = "x" })
    refuses("prs.pretty: opts.items must be a whole number >= 0, got -1", pretty.format, { 1 }, { items = -1 })
    refuses("prs.pretty: opts.width must be a whole number >= 0", pretty.format, { a = 1 }, { width = {} })
    refuses("prs.pretty: opts.raw must be true or false, got 1", pretty.format, {}, { raw = 1 })
    refuses("prs.pretty: format: unknown option \"dept\" (options: depth, items, lines, raw, width)", pretty.format,
      {}, { dept = 1 })
    local saved = pretty.options.depth
    pretty.options.depth = "deep"
    local ok, e = pcall(pretty.format, { {} })
    pretty.options.depth = saved
    assert.is_false(ok)
    assert.truthy(e:find("prs.pretty: prs.pretty.options.depth must be a whole number >= 0, got \"deep\"", 1, true), e)
    assert.are.equal("{{}}", pretty.format({ {} }))
  end)

  it("prints keys whose __tostring fails and tables whose __len fails", function()
    local bad = setmetatable({}, { __tostring = function() error("boom") end })
    local s = pretty.format({ [bad] = 1, [{}] = 2 })
    assert.truthy(s:find("error in __tostring", 1, true), s)
    assert.are.equal("{}", pretty.format(setmetatable({}, { __len = function() error("len") end })))
    assert.are.equal("{1, 2}", pretty.format(setmetatable({ 1, 2 }, { __len = function() return 99 end })))
  end)
end)
