-- tune_gains_doc.lua — runs scripts/tune_gains.lua --check and compares
-- everything it prints with doc/studies.md's "$ prsh scripts/tune_gains.lua"
-- block, but the time on its first line (the one figure that varies from
-- run to run): a change of the tuner, the model or the simulation that
-- moves a gain, a bandwidth or the number of evaluations fails here, where
-- the page's output had gone stale unnoticed before.
--
--   prsh tests/study/tune_gains_doc.lua PRSH SCRIPT DOC     (ctest study_tune_gains)
local prsh, script, doc = arg[1], arg[2], arg[3]
assert(prsh and script and doc, "usage: tune_gains_doc.lua PRSH SCRIPT DOC")

local function sh_quote(s) return "'" .. s:gsub("'", "'\\''") .. "'" end

-- the page's block: the lines after "$ prsh scripts/tune_gains.lua" up to the fence
local expect, inside = {}, false
for l in io.lines(doc) do
  if inside then
    if l:match("^```") then break end
    expect[#expect + 1] = l
  elseif l == "$ prsh scripts/tune_gains.lua" then
    inside = true
  end
end
assert(#expect > 3, doc .. ": no \"$ prsh scripts/tune_gains.lua\" block")

local p = assert(io.popen(sh_quote(prsh) .. " " .. sh_quote(script) .. " --check 2>&1", "r"))
local got = {}
for l in p:lines() do got[#got + 1] = l end
local ok, how, code = p:close()
io.write(table.concat(got, "\n"), "\n")
if not ok then error(("tune_gains.lua --check failed (%s %s)"):format(how, code)) end
-- --check adds its verdict as the last line; the page shows the run without it
assert(got[#got]:match("^tune_gains %-%-check: "), "no --check verdict on the last line")
got[#got] = nil

local function untimed(l) return (l:gsub(" in [%d.]+ s ", " in <time> s ")) end
local bad = {}
for i = 1, math.max(#expect, #got) do
  local e, g = expect[i] and untimed(expect[i]) or "<nothing>", got[i] and untimed(got[i]) or "<nothing>"
  if e:gsub("%s+$", "") ~= g:gsub("%s+$", "") then
    bad[#bad + 1] = ("line %d:\n  page: %s\n  run:  %s"):format(i, e, g)
  end
end
if #bad > 0 then
  error(doc .. "'s tune_gains output differs from the run (update the block):\n" .. table.concat(bad, "\n"))
end
print(("tune_gains_doc: the %d lines of %s's block match the run (the time aside)"):format(#expect, doc))
