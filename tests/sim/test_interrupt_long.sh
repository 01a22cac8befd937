#!/usr/bin/env bash
# test_interrupt_long.sh PRSH — Ctrl-C takes effect during a long C call, not
# when it returns (issue 10): a real prsh runs each call, gets SIGINT after
# a second, and must exit within a fraction of a second.
set -u
prsh=$1; fail=0
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
run() { # name, lua
  printf '%s\n' "io.stderr:write('ready\n')" "$2" > "$work/$1.lua"
  "$prsh" "$work/$1.lua" 2> "$work/$1.err" & pid=$!
  for _ in $(seq 100); do grep -q ready "$work/$1.err" 2>/dev/null && break; sleep 0.1; done
  sleep 1
  t0=$(date +%s%N); kill -INT $pid; wait $pid; st=$?; t1=$(date +%s%N)
  ms=$(( (t1 - t0) / 1000000 ))
  if [ $st -eq 0 ] || ! grep -q interrupted "$work/$1.err" || [ $ms -gt 700 ]; then
    echo "FAIL $1: status $st, stopped after $ms ms"; cat "$work/$1.err"; fail=1
  else echo "ok   $1: stopped $ms ms after SIGINT"; fi
}
run sim 'local p = prs.profile.sine{amp = {pz = 0.1*mm}, freq = 0.5, duration = 3000}
prs.sim(prs.model(), p, {log_dt = 5*ms})'
run check 'local p = prs.profile.sine{amp = {pz = 0.1*mm}, freq = 0.5, duration = 9000}
p:check(prs.model(), nil, {dt = 0.5*ms, max_samples = 1e8})'
run compare 'local m = prs.model(); local p = prs.profile.sine{amp = {pz = 0.1*mm}, freq = 1, duration = 2}
local a, b = prs.sim(m, p, {log_dt = 1e-3}), prs.sim(m, p, {log_dt = 1e-3})
io.stderr:write("ready\n")
prs.compare(a, b, {dt = 2e-6, channels = {"motor_1"}, max_lag = 0.5, max_work = 1e13})'
run sleep 'local b = prs.can.open("virtual"); prs.drivesim.attach(b, {nodes = {1, 2, 3}}); b:sleep(1200)'
exit $fail
