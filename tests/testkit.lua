-- testkit.lua — the one way prsh's Lua tests check (dofile'd by each test
-- script; the busted specs in tests/lua use busted's own assertions).
--
--   local kit = dofile(arg[0]:match("^(.-tests)/[^/]+/[^/]+$") .. "/testkit.lua")("api.lua")
--   kit.check(cond, msg)        a failed check is reported with a traceback
--                               and counted; the script goes on; returns cond
--   kit.check(cond, fmt, ...)   the message is string.format(fmt, ...),
--                               formatted only when it is printed
--   kit.near(a, b, tol, msg)    |a - b| <= tol, both printed to 17 digits
--   kit.err_of(f, ...)          f's error message, or nil when f succeeds
--   kit.has(msg, s1, s2, ...)   msg contains every s (plain text)
--   kit.fails(s, f, ...)        f raises an error containing s; returns it
--   kit.done()                  raises if any check failed, else prints the
--                               count: the exit status is what ctest reads
--
-- ("name", {verbose = true}) also prints every passed check ("ok   msg"):
-- for the tests whose messages carry the measured values a document quotes.
--
-- Why not assert: one run reports every broken check, not the first; and
-- why one file: the copies of check/fails that grew in the test folders
-- had drifted (one counted, one raised at once, one lost the traceback).
return function(name, opts)
  local verbose = opts and opts.verbose
  local T = { checks = 0, failures = 0 }
  local function message(msg, ...)
    if select("#", ...) > 0 then return tostring(msg):format(...) end
    return tostring(msg)
  end
  function T.check(cond, msg, ...)
    T.checks = T.checks + 1
    if not cond then
      T.failures = T.failures + 1
      io.stderr:write("FAIL: ", message(msg, ...), "\n", debug.traceback(nil, 2), "\n")
    elseif verbose then
      print("ok   " .. message(msg, ...))
    end
    return cond
  end
  function T.near(a, b, tol, msg)
    return T.check(type(a) == "number" and type(b) == "number" and math.abs(a - b) <= tol,
      ("%s: %.17g vs %.17g (tolerance %g)"):format(msg, tonumber(a) or 0 / 0, tonumber(b) or 0 / 0, tol))
  end
  function T.err_of(f, ...)
    local ok, e = pcall(f, ...)
    if ok then return nil end
    return tostring(e)
  end
  function T.has(e, ...)
    if type(e) ~= "string" then return false end
    for _, s in ipairs({ ... }) do
      if not e:find(s, 1, true) then return false end
    end
    return true
  end
  function T.fails(pattern, f, ...)
    local e = T.err_of(f, ...)
    T.check(e ~= nil and e:find(pattern, 1, true) ~= nil,
      e and ("error '%s' lacks '%s'"):format(e, pattern) or ("expected an error containing '%s', got none"):format(pattern))
    return e
  end
  function T.done()
    if T.failures > 0 then error(("%s: %d of %d checks failed"):format(name, T.failures, T.checks), 0) end
    print(("%s: all %d checks passed"):format(name, T.checks))
  end
  return T
end
