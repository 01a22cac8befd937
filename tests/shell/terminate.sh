#!/usr/bin/env bash
# terminate.sh PRSH — SIGTERM, SIGHUP and SIGQUIT end prsh by that signal,
# within a bounded time, even when the script swallows errors in pcall, and
# only after the Lua state is closed (a __gc writes a file: it must exist);
# os.exit closes the state too (Lua's default would not).
set -u
prsh=$1
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fail=0
for sig in TERM HUP QUIT; do
  cat > "$tmp/s.lua" <<LUA
G = setmetatable({}, {__gc = function() local f = assert(io.open("$tmp/closed.$sig", "w")); f:write("x"); f:close() end})
local f = assert(io.open("$tmp/ready.$sig", "w")); f:close()
while true do pcall(function() while true do end end) end
LUA
  "$prsh" "$tmp/s.lua" 2> "$tmp/err.$sig" & pid=$!
  for _ in $(seq 100); do [ -e "$tmp/ready.$sig" ] && break; sleep 0.05; done
  t0=$(date +%s%N)
  kill -$sig $pid
  wait $pid; st=$?
  ms=$(( ($(date +%s%N) - t0) / 1000000 ))
  want=$((128 + $(kill -l $sig)))
  [ $st -eq $want ] || { echo "SIG$sig: exit status $st, want $want"; fail=1; }
  [ -e "$tmp/closed.$sig" ] || { echo "SIG$sig: the Lua state was not closed (__gc did not run)"; fail=1; }
  grep -q "terminated by SIG$sig" "$tmp/err.$sig" || { echo "SIG$sig: no 'terminated by SIG$sig' on stderr:"; cat "$tmp/err.$sig"; fail=1; }
  [ $ms -lt 3000 ] || { echo "SIG$sig: took $ms ms"; fail=1; }
  echo "SIG$sig: status $st after $ms ms"
done
"$prsh" -e "G = setmetatable({}, {__gc = function() local f = assert(io.open('$tmp/closed.exit', 'w')); f:close() end}) os.exit(3)"
st=$?
[ $st -eq 3 ] || { echo "os.exit(3): status $st"; fail=1; }
[ -e "$tmp/closed.exit" ] || { echo "os.exit: the Lua state was not closed"; fail=1; }
exit $fail
