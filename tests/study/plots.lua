-- plots.lua — a study's plots: a 2-D grid as a heat map and as contours, a
-- scattered 2-D design as a heat map, a 1-D study as lines, a Pareto front
-- (PNG files with the PNG signature and the requested size; text plots with
-- their titles), and prs.sweep.front against a front found by hand.
-- Run: prsh plots.lua OUTDIR
local dir = arg[1] or "."
local kit = dofile(arg[0]:match("^(.-tests)/[^/]+/[^/]+$") .. "/testkit.lua")("plots")
local check = kit.check
local function png(path, w, h)
  local f = io.open(path, "rb")
  local s = f and f:read(24) or ""
  if f then f:close() end
  local pw, ph = s:byte(17) * 2^24 + s:byte(18) * 2^16 + s:byte(19) * 2^8 + s:byte(20), s:byte(21) * 2^24 + s:byte(22) * 2^16 + s:byte(23) * 2^8 + s:byte(24)
  return s:sub(1, 8) == "\137PNG\r\n\26\n" and pw == w and ph == h
end
local function f2(p) return (p.a - 1)^2 + 2 * (p.b - 0.5)^2 end
local G = prs.sweep.study{name = "g", out = dir .. "/g", progress = false, params = {{"a", 0, 2, n = 5}, {"b", 0, 1, n = 4}},
  run = function(p) if p.a == 1.5 and p.b == 0 then error("a hole") end return {f = f2(p), g = p.a + p.b} end}
local L = G:run{quiet = true}.log
check(png(prs.sweep.map(L, {x = "a", y = "b", z = "f", file = dir .. "/map.png", size = {640, 480}}), 640, 480), "heat map png")
check(png(prs.sweep.map(L, {x = "a", y = "b", z = "f", kind = "contour", file = dir .. "/contour.png"}), 900, 650), "contour png")
local t = prs.sweep.map(L, {x = "a", y = "b", z = "f", quiet = true, title = "the map title"})
check(t:find("the map title", 1, true), "text heat map has its title")
local R = prs.sweep.study{name = "r", out = dir .. "/r", progress = false, design = "lhs", n = 40, params = {{"a", 0, 2}, {"b", 0, 1}},
  run = function(p) return {f = f2(p), g = p.a + p.b} end}
local LR = R:run().log
check(png(prs.sweep.map(LR, {x = "a", y = "b", z = "f", file = dir .. "/scatter.png"}), 900, 650), "scattered map png")
local S1 = prs.sweep.study{name = "l", out = dir .. "/l", progress = false, params = {{"a", 0, 2, n = 9}},
  run = function(p) return {sq = p.a^2, lin = p.a} end}
local L1 = S1:run().log
check(png(prs.sweep.lines(L1, {x = "a", metrics = {"sq", "lin"}, file = dir .. "/lines.png"}), 1000, 600), "lines png")
t = prs.sweep.lines(L1, {x = "a", metrics = {"sq", "lin"}, quiet = true})
check(t:find("sq, lin over a", 1, true), "text lines have their title")
check(png(prs.sweep.pareto(LR, {x = "f", y = "g", file = dir .. "/pareto.png"}), 900, 650), "pareto png")
-- the front by brute force: a row is on it when no other row is at least as good in both and better in one
local front = prs.sweep.front(LR, "f", "g", {"min", "max"})
local on = {}
for _, r in ipairs(front) do on[r] = true end
for r = 1, LR:rows() do
  local dominated = false
  for q = 1, LR:rows() do
    local fq, gq, fr, gr = LR:at(q, "f"), LR:at(q, "g"), LR:at(r, "f"), LR:at(r, "g")
    if fq <= fr and gq >= gr and (fq < fr or gq > gr) then dominated = true end
  end
  check(on[r] == (not dominated) or (on[r] == nil and dominated), "front: row %d dominated %s, on front %s", r, tostring(dominated), tostring(on[r]))
end
local ok, err = pcall(prs.sweep.map, L, {x = "a", y = "nope", z = "f"})
check(not ok and tostring(err):find("nope is not a column"), "unknown column: %s", tostring(err))
kit.done()
