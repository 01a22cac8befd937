#!/bin/sh
# test_slurm.sh PRSH SRC — a real one-node Slurm started (and stopped) by the
# test: small_study.lua submitted as `sbatch --array` with the exact command
# S:command("slurm", 3) prints, merged, its rows identical bit for bit to
# the same study run serially. Exit 77 (ctest: skipped) when not root or
# when slurm-wlm or munge is missing.
set -u
prsh=$1 src=$2
study=$src/tests/study/small_study.lua
[ "$(id -u)" = 0 ] || { echo "SKIP: the Slurm test starts slurmd and munged, which needs root"; exit 77; }
for c in munged slurmctld slurmd sbatch squeue sinfo; do
  command -v $c >/dev/null || { echo "SKIP: $c not found (Debian: slurm-wlm, munge; ./dev installs them)"; exit 77; }
done
. "$src/tests/study/slurm_lib.sh"
dir=$(mktemp -d "${TMPDIR:-/tmp}/prsh-slurm.XXXXXX")
chmod 755 "$dir"
cleanup() { slurm_stop; rm -rf "$dir"; }
trap cleanup EXIT
trap 'exit 1' INT TERM
fail() { echo "FAIL: $*" >&2; tail -n 30 "$dir"/log/*.log "$dir"/*.out 2>/dev/null >&2; exit 1; }
slurm_start "$dir/slurm" || fail "could not start slurm"

"$prsh" "$study" --out "$dir/ser" >/dev/null 2>&1 || fail "serial run"
cmd=$(cd "$dir" && "$prsh" "$study" --out "$dir/arr" --command slurm 3) || fail "--command slurm"
echo "$cmd"
case $cmd in *"sbatch --parsable --array=0-2 "*) ;; *) fail "not an sbatch --array command: $cmd" ;; esac
(cd "$dir" && eval "$cmd") || fail "sbatch"
for _ in $(seq 1 600); do
  [ -e "$dir/arr.csv" ] && [ -z "$(squeue -h 2>/dev/null)" ] && break
  sleep 0.2
done
[ -e "$dir/arr.csv" ] || fail "the array and its merge job did not finish in 120 s ($(squeue 2>&1))"
for i in 1 2 3; do [ -e "$dir/arr.shard-$i-of-3.csv" ] || fail "shard $i of 3 missing"; done
grep -q 'shard 2/3 (slurm)' "$dir"/arr.slurm-*_1.out || fail "array task 1 did not take its shard from SLURM_ARRAY_TASK_ID"
grep -v '^#' "$dir/ser.csv" >"$dir/a"; grep -v '^#' "$dir/arr.csv" >"$dir/b"
cmp "$dir/a" "$dir/b" || fail "the Slurm array's rows differ from the serial run's"
echo "ok: slurm array of 3, merged, rows identical to the serial run"
