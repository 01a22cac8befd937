#!/usr/bin/env bash
# signals.sh PRSH — every way the host stops during a rig run on the virtual
# bus (paced in real time, so that rows and wall time are comparable):
# SIGTERM, SIGHUP and SIGINT to `prsh run.lua`. Each must quick-stop, exit
# by the signal (SIGINT: status 1, as Ctrl-C in a script), and leave the log
# recorded up to the signal in $PRSH_RUN_DIR as <time>-<why>.csv, saying
# where on stderr. The row count is compared with the time from the start
# of the run to the signal at the 5 ms period, and the last row must be at
# the time of the signal (a cycle the loop skipped under load is a counted
# overrun, not a lost row: at most 5 % of them).
set -u
prsh=$1
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fail=0
for sig in TERM HUP INT; do
  dir="$tmp/runs.$sig"
  cat > "$tmp/run.lua" <<LUA
local m = prs.model()
local rig = prs.rig.open{model = m, realtime = true}
rig:enable()
local p = prs.profile.sine{amp = {1*mm, 0, 0}, offset = {m:home().pz, 0, 0}, freq = {0.5, 0, 0}, duration = 60}
local f = assert(io.open("$tmp/ready.$sig", "w")); f:close()
local log, err = rig:run(p)
print("NOT STOPPED", err)
LUA
  # A real-time run on a kernel that is not PREEMPT_RT: a loaded machine
  # may make the rig (or the drives' own RPDO deadline) stop the run by
  # itself before the signal, as it must. That is not what this test is
  # about: the reason is printed and the scenario runs again (three times
  # at most; a run that always stops by itself still fails below).
  for attempt in 1 2 3; do
    rm -rf "$tmp/ready.$sig" "$dir"
    PRSH_RUN_DIR="$dir" "$prsh" "$tmp/run.lua" 2> "$tmp/err.$sig" > "$tmp/out.$sig" & pid=$!
    for _ in $(seq 200); do [ -e "$tmp/ready.$sig" ] && break; sleep 0.05; done
    t0=$(date +%s%N)
    sleep 1.5
    t1=$(date +%s%N)
    if kill -0 $pid 2>/dev/null; then # still running: the signal is what is judged
      kill -$sig $pid
      wait $pid; st=$?
      break
    fi
    wait $pid; st=$?
    echo "SIG$sig: attempt $attempt: the run stopped by itself before the signal: $(cat "$tmp/out.$sig")"
  done
  want=$((128 + $(kill -l $sig))); [ $sig = INT ] && want=1
  [ $st -eq $want ] || { echo "SIG$sig: exit status $st, want $want"; fail=1; }
  grep -q "NOT STOPPED" "$tmp/out.$sig" && { echo "SIG$sig: the script went on after the signal:"; cat "$tmp/out.$sig" "$tmp/err.$sig"; fail=1; }
  file=$(ls "$dir"/*-SIG$sig.csv 2>/dev/null | head -1)
  if [ -z "$file" ]; then
    echo "SIG$sig: no log in $dir; stderr:"; cat "$tmp/err.$sig"; fail=1; continue
  fi
  grep -qF "saved in $file" "$tmp/err.$sig" || { echo "SIG$sig: stderr does not say where the log is:"; cat "$tmp/err.$sig"; fail=1; }
  # rows vs the time of the signal: 1.5 s at 5 ms = 300 rows after the run
  # started (the ready file is written just before rig:run)
  ms=$(( (t1 - t0) / 1000000 ))
  read -r rows gaps last_ms < <(awk -F, '/^#/ || /^t,/ || /^"t"/ {next} NF > 1 {n++; if (n > 1 && ($1 - prev) > 0.0051) g++; prev = $1} END {printf "%d %d %d\n", n, g, prev * 1000}' "$file")
  lo=$(( ms * 60 / 100 / 5 )); hi=$(( (ms + 1000) / 5 ))
  echo "SIG$sig: status $st, $rows rows up to t = $last_ms ms, signal ${ms} ms after the run began, $gaps skipped cycles: $file"
  (( rows >= lo && rows <= hi )) || { echo "SIG$sig: $rows rows, expected $lo..$hi for $ms ms at 5 ms"; fail=1; }
  (( last_ms > ms - 700 && last_ms <= ms + 300 )) || { echo "SIG$sig: the last row (t = $last_ms ms) is not at the signal ($ms ms)"; fail=1; }
  (( gaps * 20 <= rows )) || { echo "SIG$sig: $gaps skipped cycles in $rows rows"; fail=1; }
done
# os.exit with the rig still enabled after a run: disabled, the last run's
# log kept as <time>-exit.csv
cat > "$tmp/exit.lua" <<'LUA'
local m = prs.model()
local rig = prs.rig.open{model = m}
rig:enable()
local log = rig:run(prs.profile.sine{amp = {1*mm, 0, 0}, offset = {m:home().pz, 0, 0}, freq = {0.5, 0, 0}, duration = 1})
os.exit(3)
LUA
PRSH_RUN_DIR="$tmp/runs.exit" "$prsh" "$tmp/exit.lua" 2> "$tmp/err.exit"; st=$?
[ $st -eq 3 ] || { echo "os.exit(3): status $st"; fail=1; }
file=$(ls "$tmp"/runs.exit/*-exit.csv 2>/dev/null | head -1)
if [ -z "$file" ]; then
  echo "os.exit: no log in $tmp/runs.exit; stderr:"; cat "$tmp/err.exit"; fail=1
else
  rows=$(grep -cv '^#\|^t,\|^"' "$file")
  echo "os.exit: status $st, $rows rows in $file"
  [ "$rows" -eq 201 ] || { echo "os.exit: $rows rows, want 201 (1 s at 5 ms)"; fail=1; }
fi
exit $fail
