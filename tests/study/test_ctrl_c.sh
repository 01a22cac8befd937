#!/bin/sh
# test_ctrl_c.sh PRSH SRC — SIGINT (what Ctrl-C sends) stops a long
# prs.opt.minimize run and a study, with a message; the study's journal
# keeps the points done (the interrupt is not a point's error), and a rerun
# resumes from them. SIGINT is sent once the work is under way (a marker
# file, the journal's first point), so a slow build (ASan) is not a race.
set -u
prsh=$1 src=$2
dir=$(mktemp -d "${TMPDIR:-/tmp}/prsh-intr.XXXXXX")
pid=""
trap '[ -n "$pid" ] && kill -9 "$pid" 2>/dev/null; rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
# wait_for FILE PATTERN: up to 60 s for a line matching PATTERN in FILE
wait_for() { for _ in $(seq 1 600); do grep -q "$2" "$1" 2>/dev/null && return 0; sleep 0.1; done; return 1; }
# interrupt: SIGINT to $pid, then at most 10 s for it to end; its status in $rc
interrupt() {
  kill -INT "$pid"
  for _ in $(seq 1 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  kill -0 "$pid" 2>/dev/null && fail "$1: still running 10 s after SIGINT"
  wait "$pid"; rc=$?; pid=""
}
busy='local function busy() local t = os.clock() while os.clock() - t < 0.005 do end end'
# 100000 evaluations of 5 ms would take 500 s (DIRECT runs to maxeval)
"$prsh" -e "$busy local n = 0 prs.opt.minimize{f = function(x) n = n + 1 if n == 3 then local h = io.open('$dir/started', 'w') h:write('x\n') h:close() end busy() return (x[1] - 0.3)^2 end, x0 = {1}, lower = {0}, upper = {2}, algorithm = 'GN_DIRECT_L', maxeval = 100000, xtol_rel = 0}" \
  >"$dir/opt.out" 2>&1 &
pid=$!
wait_for "$dir/started" x || fail "minimize did not start"
interrupt minimize
[ $rc = 1 ] || fail "minimize: exit status $rc (1 expected after Ctrl-C): $(cat "$dir/opt.out")"
grep -q 'prs.opt.minimize: .*interrupted' "$dir/opt.out" || fail "minimize: no 'interrupted' message: $(cat "$dir/opt.out")"
cat >"$dir/s.lua" <<LUA
$busy
local S = prs.sweep.study{name = "intr", out = "$dir/intr", params = {{"x", 0, 1, n = 100}},
  run = function(p) busy() return {y = p.x} end}
return S:main(arg)
LUA
"$prsh" "$dir/s.lua" >"$dir/s.out" 2>&1 &
pid=$!
wait_for "$dir/intr.journal" '	\.$' || fail "the study did not start"
interrupt study
[ $rc = 1 ] || fail "study: exit status $rc (1 expected after Ctrl-C): $(cat "$dir/s.out")"
grep -q 'interrupted' "$dir/s.out" || fail "study: no 'interrupted' message"
[ ! -e "$dir/intr.csv" ] || fail "an interrupted study wrote its CSV"
done=$(grep -c '	\.$' "$dir/intr.journal")
[ "$done" -gt 0 ] && [ "$done" -lt 100 ] || fail "journal: $done points (some, not all, expected)"
grep -q '	error	' "$dir/intr.journal" && fail "the interrupt was recorded as a point's error"
"$prsh" "$dir/s.lua" >"$dir/s2.out" 2>&1 || fail "resume: $(cat "$dir/s2.out")"
grep -q "100 points, $((100 - done)) run, $done from the journal, 0 failed" "$dir/s2.out" || fail "resume: $(cat "$dir/s2.out")"
echo "ok: SIGINT stops minimize and a study; the study resumes"
