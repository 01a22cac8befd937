-- Every function a user can reach from prs has a doc: the C bindings'
-- prs_lua_fn tables, the userdata metatables (and their methods tables),
-- and every Lua module under lua/prs/ (loaded here through prs.<name>).
-- A new binding or module function without documentation fails this.
local function lua_modules()
  local names, seen = {}, {}
  for tmpl in package.path:gmatch("[^;]+") do
    local dir = tmpl:match("^(.*)%?%.lua$")
    if dir then
      local p = io.popen('ls "' .. dir .. 'prs" 2>/dev/null')
      if p then
        for f in p:lines() do
          local n = f:match("^([%w_]+)%.lua$")
          if n and not seen[n] then
            seen[n] = true
            names[#names + 1] = n
          end
        end
        p:close()
      end
    end
  end
  table.sort(names)
  return names
end

local function walk(v, where, seen, missing)
  local t = type(v)
  if t == "function" then
    if not prs.doc(v) then missing[#missing + 1] = where end
    return
  end
  if t ~= "table" or seen[v] then return end
  seen[v] = true
  for k, x in pairs(v) do
    if type(k) == "string" and not k:match("^__") then
      walk(x, where .. (where:match("[:]$") and "" or ".") .. k, seen, missing)
    end
  end
end

describe("documentation", function()
  it("finds the Lua modules on disk", function()
    local mods = lua_modules()
    assert.truthy(#mods >= 2, "expected at least pretty and help")
  end)

  it("covers everything reachable from prs, the metatables and the Lua modules", function()
    local seen, missing = {}, {}
    for _, name in ipairs(lua_modules()) do
      local ok, mod = pcall(function() return prs[name] end)
      assert.is_true(ok, "prs." .. name .. " fails to load: " .. tostring(mod))
      assert.is_not_nil(mod, "prs." .. name .. " returned nothing")
    end
    walk(prs, "prs", seen, missing)
    local reg = debug.getregistry()
    for k, mt in pairs(reg) do
      if type(k) == "string" and k:match("^prs%.") and type(mt) == "table" and k ~= "prs.docs" then
        walk(mt, "metatable " .. k .. ":", seen, missing)
      end
    end
    walk({ help = help }, "", seen, missing)
    table.sort(missing)
    assert.are.same({}, missing)
  end)

  it("every entry has a signature and a text", function()
    for _, d in ipairs(prs.docs()) do
      assert.is_true(type(d.sig) == "string" and #d.sig > 0, d.name)
      assert.is_true(type(d.doc) == "string" and #d.doc > 0, d.name .. " has an empty doc")
    end
  end)

  -- Examples are asked for but not enforced yet: list who lacks one.
  local without = {}
  for _, d in ipairs(prs.docs()) do
    if not d.doc:find("\n  ", 1, true) then without[#without + 1] = d.name end
  end
  if #without > 0 then
    pending(#without .. " documented functions have no example line: " .. table.concat(without, ", "))
  end

  it("would notice an undocumented function", function()
    local seen, missing = {}, {}
    walk({ f = function() end, g = prs.doc }, "probe", seen, missing)
    assert.are.same({ "probe.f" }, missing)
  end)
end)
