#!/bin/sh
# test_ctrl_c.sh PRSH SRC — SIGINT (what Ctrl-C sends) stops a long
# prs.opt.minimize run and a study within a second, with a message; the
# study's journal keeps the points done, and a rerun resumes from them.
set -u
prsh=$1 src=$2
dir=$(mktemp -d "${TMPDIR:-/tmp}/prsh-intr.XXXXXX")
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
busy='local function busy() local t = os.clock() while os.clock() - t < 0.005 do end end'
# 100000 evaluations of 5 ms would take 500 s; SIGINT after 1 s must end it
timeout --preserve-status -k 10 -s INT 1 "$prsh" -e "$busy prs.opt.minimize{f = function(x) busy() return x[1]^2 end, x0 = {1}, maxeval = 100000, xtol_rel = 0}" \
  >"$dir/opt.out" 2>&1
rc=$?
[ $rc = 1 ] || fail "minimize: exit status $rc (1 expected after Ctrl-C; 137 = it ignored SIGINT): $(cat "$dir/opt.out")"
grep -q 'prs.opt.minimize: .*interrupted' "$dir/opt.out" || fail "minimize: no 'interrupted' message: $(cat "$dir/opt.out")"
cat >"$dir/s.lua" <<LUA
$busy
local S = prs.sweep.study{name = "intr", out = "$dir/intr", params = {{"x", 0, 1, n = 400}},
  run = function(p) busy() busy() return {y = p.x} end}
return S:main(arg)
LUA
timeout --preserve-status -k 10 -s INT 1 "$prsh" "$dir/s.lua" >"$dir/s.out" 2>&1
rc=$?
[ $rc = 1 ] || fail "study: exit status $rc (1 expected after Ctrl-C): $(cat "$dir/s.out")"
grep -q 'interrupted' "$dir/s.out" || fail "study: no 'interrupted' message"
[ ! -e "$dir/intr.csv" ] || fail "an interrupted study wrote its CSV"
done=$(grep -c '	\.$' "$dir/intr.journal")
[ "$done" -gt 0 ] && [ "$done" -lt 400 ] || fail "journal: $done points (some, not all, expected)"
grep -q '	error	' "$dir/intr.journal" && fail "the interrupt was recorded as a point's error"
"$prsh" "$dir/s.lua" >"$dir/s2.out" 2>&1 || fail "resume: $(cat "$dir/s2.out")"
grep -q "400 points, $((400 - done)) run, $done from the journal, 0 failed" "$dir/s2.out" || fail "resume: $(cat "$dir/s2.out")"
echo "ok: SIGINT stops minimize and a study; the study resumes"
