-- sessions.lua — runs every prsh session shown in the documentation and
-- compares what prsh prints with what the page shows, so a session in the
-- README or doc/ cannot drift from the program.
--
--   prsh -E tests/doc/sessions.lua PRSH FILE.md...    (ctest doc_sessions)
--   prsh -E tests/doc/sessions.lua --update PRSH FILE.md...
-- --update rewrites, in place, the output of every chunk that does not
-- match with what prsh printed (chunks that match, masks included, are left
-- as they are): after a change of behaviour, run it, then read the diff.
--
-- A session is a fenced block whose info string is `prsh`:
--
--   ```prsh
--   > m = prs.model()            typed at the prompt ("> " then the line)
--   > for i = 1, 2 do            a chunk that continues ...
--   >> print(i) end              ... on the ">> " prompt
--   1                            every other line: what prsh printed
--   2
--   ```
--
-- Each block runs in a fresh `PRSH -E -i` in an empty temporary directory
-- (HOME there too, no history file, COLUMNS=80, LINES=42, TERM=dumb), its
-- typed lines on stdin, stdout and stderr merged in the order written. After
-- every chunk the runner sends a marker statement, so the output is compared
-- chunk by chunk: an output that moved to another line of input is a failure
-- too. The prompt itself is not printed off a terminal; the page shows it.
--
-- Masks, for what legitimately varies from run to run (documented in
-- doc/testing.md, "Sessions in the documentation"):
--   <…>        any text within the line (also empty)
--   <…num>     a number (123, -4.5e-06, 0.1)
--   <…hex>     a hexadecimal number 0x...
--   <…date>    an ISO date and time 2026-12-13T08:36:06Z
--   <…lines>   alone on a line: any number of whole lines (also none)
-- Nothing else is ignored: trailing blanks are compared too, except that a
-- page line and a printed line that differ only in blanks at the end match
-- (editors strip them).

local args, update = {}, false
for _, a in ipairs(arg) do
  if a == "--update" then update = true else args[#args + 1] = a end
end
local prsh = assert(args[1], "usage: sessions.lua [--update] PRSH FILE.md...")
if prsh:sub(1, 1) ~= "/" then prsh = assert(os.getenv("PWD"), "PWD is not set") .. "/" .. prsh end -- sessions run elsewhere
local files = {}
for i = 2, #args do files[#files + 1] = args[i] end
assert(#files > 0, "usage: sessions.lua PRSH FILE.md...")

local MARK = "\1prsh-doc-mark\1"
local MARK_STMT = 'do io.stdout:write("' .. "\\1prsh-doc-mark\\1" .. '\\n") end'

local function sh_quote(s) return "'" .. s:gsub("'", "'\\''") .. "'" end

-- blocks of one markdown file: {line = n, chunks = {{line=, input=, expect = {...}}}}
local function parse(path)
  local f = assert(io.open(path, "r"))
  local blocks, cur, outer, n = {}, nil, nil, 0
  for l in f:lines() do
    n = n + 1
    if outer then -- inside a ```` fence: an example of the format, not a session
      if l == outer then outer = nil end
    elseif not cur then
      if l:match("^````+") then
        outer = l:match("^(````+)")
      elseif l:match("^```prsh%s*$") then
        cur = { file = path, line = n, chunks = {} }
      end
    elseif l:match("^```%s*$") then
      blocks[#blocks + 1] = cur
      cur = nil
    elseif l == ">" or l:sub(1, 2) == "> " then
      cur.chunks[#cur.chunks + 1] = { line = n, input = { l:sub(3) }, expect = {} }
    elseif l == ">>" or l:sub(1, 3) == ">> " then
      local c = cur.chunks[#cur.chunks]
      assert(c and #c.expect == 0, path .. ":" .. n .. ": a '>> ' line must follow a '> ' line")
      c.input[#c.input + 1] = l:sub(4)
    else
      local c = cur.chunks[#cur.chunks]
      assert(c, path .. ":" .. n .. ": output before the first '> ' line")
      c.expect[#c.expect + 1] = { line = n, text = l }
    end
  end
  f:close()
  assert(not cur, path .. ": unterminated ```prsh block")
  return blocks
end

-- one expected line against one printed line
local MASKS = {
  ["<…>"] = ".-",
  ["<…num>"] = "[-+]?%d*%.?%d+[eE]?[-+]?%d*",
  ["<…hex>"] = "0x%x+",
  ["<…date>"] = "%d%d%d%d%-%d%d%-%d%dT%d%d:%d%d:%d%dZ",
}
local function line_matches(want, got)
  want, got = want:gsub("%s+$", ""), got:gsub("%s+$", "")
  if not want:find("<…", 1, true) then return want == got end
  local pat, i = {}, 1
  while true do
    local s, e, tok = want:find("(<…%a*>)", i)
    if not s then
      pat[#pat + 1] = want:sub(i):gsub("%p", "%%%0")
      break
    end
    pat[#pat + 1] = want:sub(i, s - 1):gsub("%p", "%%%0")
    pat[#pat + 1] = assert(MASKS[tok], "unknown mask " .. tok)
    i = e + 1
  end
  return got:match("^" .. table.concat(pat) .. "$") ~= nil
end

-- expected lines (with <…lines>) against printed lines, by backtracking
local function lines_match(want, wi, got, gi)
  if wi > #want then return gi > #got end
  if want[wi].text:match("^<…lines>%s*$") then
    for k = gi, #got + 1 do
      if lines_match(want, wi + 1, got, k) then return true end
    end
    return false
  end
  if gi > #got or not line_matches(want[wi].text, got[gi]) then return false end
  return lines_match(want, wi + 1, got, gi + 1)
end

local function split_lines(s)
  local t = {}
  for l in s:gmatch("([^\n]*)\n") do t[#t + 1] = l end
  local rest = s:match("([^\n]*)$")
  if rest ~= "" then t[#t + 1] = rest end
  return t
end

local tmp = os.tmpname()
os.remove(tmp)
assert(os.execute("mkdir -p " .. sh_quote(tmp)))

local function run(block)
  local input = {}
  for _, c in ipairs(block.chunks) do
    for _, l in ipairs(c.input) do input[#input + 1] = l end
    input[#input + 1] = MARK_STMT
  end
  local inpath = tmp .. "/input.lua"
  local f = assert(io.open(inpath, "w"))
  f:write(table.concat(input, "\n"), "\n")
  f:close()
  local work = tmp .. "/work"
  os.execute("rm -rf " .. sh_quote(work) .. " && mkdir " .. sh_quote(work))
  local cmd = "cd " .. sh_quote(work) .. " && HOME=" .. sh_quote(work)
    .. " PRSH_HISTFILE= COLUMNS=80 LINES=42 TERM=dumb LC_ALL=C "
    .. sh_quote(prsh) .. " -E -e 'io.stdout:setvbuf(\"no\")' -i < " .. sh_quote(inpath) .. " 2>&1"
  local p = assert(io.popen(cmd, "r"))
  local out = p:read("a")
  p:close()
  local parts, i = {}, 1
  while true do
    local s, e = out:find(MARK .. "\n", i, true)
    if not s then
      parts[#parts + 1] = out:sub(i)
      break
    end
    parts[#parts + 1] = out:sub(i, s - 1)
    i = e + 1
  end
  return parts
end

local failures, nblocks, nchunks = 0, 0, 0
-- the file with the output of every mismatched chunk replaced by what was printed
local function rewrite(path, blocks)
  local lines, f = {}, assert(io.open(path, "r"))
  for l in f:lines() do lines[#lines + 1] = l end
  f:close()
  local replace = {} -- line of a chunk's last input line -> {first, last, new lines}
  for _, b in ipairs(blocks) do
    for _, c in ipairs(b.chunks) do
      if c.got then
        local first = c.line + #c.input
        replace[first] = { last = first + #c.expect - 1, new = c.got }
      end
    end
  end
  local out, i = {}, 1
  while i <= #lines do
    local r = replace[i]
    if r then
      replace[i] = nil -- used once, also when the chunk showed no output
      for _, g in ipairs(r.new) do out[#out + 1] = g end
      i = r.last + 1
    else
      out[#out + 1] = lines[i]
      i = i + 1
    end
  end
  f = assert(io.open(path, "w"))
  f:write(table.concat(out, "\n"), "\n")
  f:close()
end

for _, path in ipairs(files) do
  local blocks = parse(path)
  for _, b in ipairs(blocks) do
    nblocks = nblocks + 1
    local t0 = os.time()
    local parts = run(b)
    local bad = false
    for k, c in ipairs(b.chunks) do
      nchunks = nchunks + 1
      local got = split_lines(parts[k] or "")
      if not lines_match(c.expect, 1, got, 1) then
        bad = true
        failures = failures + 1
        io.write(string.format("FAIL %s:%d: after > %s\n", path, c.line, c.input[1]))
        io.write("  the page shows:\n")
        for _, e in ipairs(c.expect) do io.write(string.format("    %4d| %s\n", e.line, e.text)) end
        io.write("  prsh printed:\n")
        for _, g in ipairs(got) do io.write("        | ", g, "\n") end
        c.got = got
      end
    end
    if #parts > #b.chunks + 1 or (parts[#b.chunks + 1] or "") ~= "" then
      bad = true
      failures = failures + 1
      io.write(string.format("FAIL %s:%d: output after the last chunk: %q\n", path, b.line,
        table.concat(parts, "|", #b.chunks + 1)))
    end
    io.write(string.format("%s %s:%d (%d chunks, %d s)\n", bad and "not ok" or "ok", path, b.line, #b.chunks,
      os.time() - t0))
  end
  if update then rewrite(path, blocks) end
end
os.execute("rm -rf " .. sh_quote(tmp))
io.write(string.format("%d sessions, %d chunks, %d mismatches\n", nblocks, nchunks, failures))
if nblocks == 0 then
  io.write("no ```prsh blocks found: the runner would prove nothing\n")
  os.exit(1)
end
os.exit(failures == 0 and 0 or 1)
