-- test_emcy_texts.lua SRC — every EMCY code prsh-drivesim can raise has a
-- text of its own in src/can/emcy.c, not only its class ("monitoring /
-- communication (class 0x8000)"). The codes are read out of the simulator's
-- source (its DSIM_EMCY_* names, dsim_enter_fault calls and inject
-- defaults), so a code added there without a text fails here.
local kit = dofile(arg[0]:match("^(.-tests)/[^/]+/[^/]+$") .. "/testkit.lua")("test_emcy_texts.lua")
local src = assert(arg[1], "usage: test_emcy_texts.lua SRCDIR")
local codes, where = {}, {}
local function add(hex, file)
  local c = tonumber(hex)
  if c and c ~= 0 and not codes[c] then
    codes[c] = true
    where[#where + 1] = {c, file}
  end
end
local p = assert(io.popen("ls " .. src .. "/src/drivesim/*.c " .. src .. "/src/drivesim/*.h"))
for file in p:lines() do
  local t = assert(io.open(file)):read("a")
  for hex in t:gmatch("#define%s+DSIM_EMCY_[%w_]+%s+(0x%x+)") do add(hex, file) end
  for hex in t:gmatch("dsim_enter_fault%b()") do
    local h = hex:match(",%s*(0x%x+)%s*%)$")
    if h then add(h, file) end
  end
  for hex in t:gmatch("code%s*%?%s*code%s*:%s*(0x%x+)") do add(hex, file) end -- an inject default
end
p:close()
kit.check(#where >= 8, "only %d codes found in src/drivesim: the scan is broken", #where)
table.sort(where, function(a, b) return a[1] < b[1] end)
for _, w in ipairs(where) do
  local text = prs.can.emcy_text(w[1])
  local generic = text:find("(class 0x", 1, true) or text == "unknown error class"
  print(("0x%04X  %-60s %s"):format(w[1], text, generic and ("GENERIC (raised in " .. w[2]:match("[^/]+$") .. ")") or ""))
  kit.check(not generic, "EMCY 0x%04X of prsh-drivesim has only its class for a text: %s", w[1], text)
end
kit.done()
