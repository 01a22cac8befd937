#!/bin/sh
# test_shards.sh PRSH SRC MODE — the same study (small_study.lua) run
# serially and sharded gives the same rows bit for bit.
#   MODE = shards    3 shards by --shard i/n, merged; a failing point is
#                    reported with its error; a merge with a shard missing fails
#   MODE = resume    a shard killed (SIGKILL) mid-study, a torn line appended
#                    to its journal, resumed: it skips the points done and the
#                    merged result is the serial one
#   MODE = parallel  2 shards under GNU parallel (PARALLEL_SEQ, --shards 2)
# Exit 77 (ctest: skipped) when GNU parallel is not installed.
set -u
prsh=$1 src=$2 mode=$3
study=$src/tests/study/small_study.lua
dir=$(mktemp -d "${TMPDIR:-/tmp}/prsh-study.XXXXXX")
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
rows() { grep -v '^#' "$1"; } # the names and the numbers; metadata says when and how it ran
same() { rows "$1" >"$dir/a" && rows "$2" >"$dir/b" && cmp "$dir/a" "$dir/b" || { diff "$dir/a" "$dir/b" | head; fail "$3: rows differ from the serial run"; }; }

"$prsh" "$study" --out "$dir/ser" >"$dir/ser.out" 2>"$dir/ser.err" || fail "serial run: $(cat "$dir/ser.err")"
[ "$(rows "$dir/ser.csv" | wc -l)" = 13 ] || fail "serial: 12 rows expected"

case $mode in
shards)
  grep -q 'point 6 (seed [0-9]*) failed: .*this point fails on purpose' "$dir/ser.err" || fail "the failing point was not reported: $(cat "$dir/ser.err")"
  grep -q '^6	[0-9]*	.*this point fails on purpose$' "$dir/ser.errors" || fail "no error text in ser.errors"
  grep -q '^6,[0-9]*,55,2,0,NaN,NaN,NaN$' "$dir/ser.csv" || fail "the failed point's row is not ok = 0 with NaN metrics"
  # progress: silent when stdout is not a terminal, one line redrawn in place on one
  ! grep -q "$(printf '\r')" "$dir/ser.out" && ! grep -q 'done,' "$dir/ser.out" || fail "progress written to a pipe"
  if command -v script >/dev/null; then
    script -qec "'$prsh' '$study' --out '$dir/tty'" /dev/null >"$dir/tty.out" 2>&1 || fail "run on a pty"
    grep -q "$(printf '\r')small: 12/12 done, 1 failed, [0-9.]* points/s" "$dir/tty.out" || fail "no progress line on a terminal: $(cat -A "$dir/tty.out")"
  fi
  for i in 1 2 3; do "$prsh" "$study" --out "$dir/sh" --shard $i/3 >/dev/null 2>&1 || fail "shard $i/3"; done
  "$prsh" "$study" --out "$dir/sh" --merge 3 || fail "merge"
  same "$dir/ser.csv" "$dir/sh.csv" "3 shards"
  grep -q '^6	' "$dir/sh.errors" || fail "the merged errors lack point 6"
  rm "$dir/sh.shard-2-of-3.csv"
  if "$prsh" "$study" --out "$dir/sh" --merge 3 2>"$dir/m.err"; then fail "a merge with a shard missing succeeded"; fi
  grep -q '4 of 12 points missing (2, 5, 8, 11)' "$dir/m.err" || fail "merge error: $(cat "$dir/m.err")"
  ;;
resume)
  # shard 1/2 runs points 1, 3, 5, 7, ...: killed inside point 7 (kV = 65, kP = 0.5)
  SMALL_STUDY_KILL_AT=65/0.5 "$prsh" "$study" --out "$dir/re" --shard 1/2 >/dev/null 2>&1
  rc=$?
  [ $rc = 137 ] || fail "the shard was not killed (status $rc)"
  [ ! -e "$dir/re.shard-1-of-2.csv" ] || fail "a killed shard wrote its CSV"
  [ "$(grep -c '	\.$' "$dir/re.shard-1-of-2.journal")" = 3 ] || fail "3 points in the journal expected: $(cat "$dir/re.shard-1-of-2.journal")"
  printf '7\t621900835\tok\terr_rms=0.5;i_peak=1' >>"$dir/re.shard-1-of-2.journal" # torn: killed while writing
  "$prsh" "$study" --out "$dir/re" --shard 1/2 >"$dir/re.out" 2>&1 || fail "resume: $(cat "$dir/re.out")"
  grep -q '6 points, 3 run, 3 from the journal' "$dir/re.out" || fail "resume did not skip the done points: $(cat "$dir/re.out")"
  "$prsh" "$study" --out "$dir/re" --shard 2/2 >/dev/null 2>&1 || fail "shard 2/2"
  "$prsh" "$study" --out "$dir/re" --merge 2 || fail "merge"
  same "$dir/ser.csv" "$dir/re.csv" "killed and resumed"
  printf '#prsh-study-journal 1 0123456789abcdef\n1\t1\tok\tx=1\t\t.\n' >"$dir/other.journal" # another study's journal
  if "$prsh" "$study" --out "$dir/other" >"$dir/other.out" 2>&1; then fail "another study's journal was resumed"; fi
  grep -q 'is the journal of another study' "$dir/other.out" || fail "other journal: $(cat "$dir/other.out")"
  ;;
parallel)
  command -v parallel >/dev/null || { echo "SKIP: GNU parallel is not installed (Debian: parallel; ./dev installs it)"; exit 77; }
  parallel --will-cite --jobs 2 --halt now,fail=1 -N0 "$prsh" "$study" --out "$dir/par" --shards 2 ::: 1 2 >/dev/null 2>&1 || fail "parallel"
  [ -e "$dir/par.shard-1-of-2.csv" ] && [ -e "$dir/par.shard-2-of-2.csv" ] || fail "parallel: a shard file is missing (PARALLEL_SEQ?)"
  "$prsh" "$study" --out "$dir/par" --merge 2 || fail "merge"
  same "$dir/ser.csv" "$dir/par.csv" "GNU parallel"
  ;;
*) fail "mode $mode" ;;
esac
echo "ok: $mode"
