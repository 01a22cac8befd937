#!/bin/sh
# sim_compare.sh — this tree's Fig. 8 simulation beside an earlier commit's,
# in one run: issue 14 asks the exact mode to be 3x faster than it was at
# the issue's "today" (commit 6ff2805), and a speed-up is only a figure
# when both sides run on the same machine at the same time.
#
# The base commit is checked out (detached) in a worktree under
# build-release/compare-<commit> and built there (Release, sim_bench only;
# kept for the next run). Then ROUNDS times, alternately (and each side
# first in every other round), base and current
# sim_bench "fig8 coupled" (each line itself a median of 15 runs): the
# figure printed for each line is the median over the rounds of its CPU
# time, beside the base's same line and the base's exact fully logged run
# (the issue's reference). Alternating spreads the machine's load over
# both sides alike; on a shared machine read the ratios, not the times.
# Both sides run pinned to one CPU (taskset; CPU=k, default the last
# online one): the two vCPUs of this machine ran the same binary up to
# 20 % apart (which one is slower changed over the day), and an unpinned
# run lands on either, which made every figure bimodal.
# Usage: sim_compare.sh [base-commit] (default 6ff2805; ROUNDS=5, CPU=k)
set -eu
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$here")
base=${1:-6ff2805}
rounds=${ROUNDS:-5}
case $rounds in '' | *[!0-9]*) echo "sim_compare: ROUNDS=$rounds is not a whole number" >&2; exit 2 ;; esac
sha=$(git -C "$root" rev-parse --verify --quiet "$base^{commit}") || { echo "sim_compare: no commit $base in $root" >&2; exit 2; }
short=$(echo "$sha" | cut -c1-7)
wt=$root/build-release/compare-$short
if [ ! -x "$wt/build/bench/sim_bench" ]; then
  [ -d "$wt" ] || git -C "$root" worktree add --detach -f "$wt" "$sha" >/dev/null
  cmake -S "$wt" -B "$wt/build" -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build "$wt/build" -j2 --target sim_bench >/dev/null
fi
cmake -S "$root" -B "$root/build-release" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$root/build-release" -j2 --target sim_bench >/dev/null
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT INT TERM
# one "name<TAB>cpu ms" line per benchmark line
cpu=${CPU:-$(($(getconf _NPROCESSORS_ONLN) - 1))}
case $cpu in '' | *[!0-9]*) echo "sim_compare: CPU=$cpu is not a CPU number" >&2; exit 2 ;; esac
pin() { if command -v taskset >/dev/null 2>&1; then taskset -c "$cpu" "$@"; else "$@"; fi; }
lines() { pin "$1" "fig8 coupled" | sed -n 's/^\(fig8 [^|]*[^ |]\) *wall .*| cpu *\([0-9.]*\) ms.*/\1\t\2/p'; }
r=0
while [ "$r" -lt "$rounds" ]; do # which side goes first alternates too
  if [ $((r % 2)) -eq 0 ]; then
    lines "$wt/build/bench/sim_bench" >>"$tmp/base"
    lines "$root/build-release/bench/sim_bench" >>"$tmp/now"
  else
    lines "$root/build-release/bench/sim_bench" >>"$tmp/now"
    lines "$wt/build/bench/sim_bench" >>"$tmp/base"
  fi
  r=$((r + 1))
done
median() { sort -n | awk '{ v[NR] = $1 } END { if (NR) print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
of() { awk -F '\t' -v n="$2" '$1 == n { print $2 }' "$tmp/$1" | median; }
ref=$(of base "fig8 coupled (exact)")
printf 'sim_compare: Fig. 8 coupled, 4 s at h = 0.5 ms, CPU ms (median of %d alternate rounds, on CPU %s), load %s\n' "$rounds" "$cpu" "$(cut -d' ' -f1 /proc/loadavg)"
printf '%-38s %10s %10s %9s %12s %14s\n' "line" "$short" "now" "speed-up" "vs exact@$short" "x real time"
cut -f1 "$tmp/now" | awk '!seen[$0]++' | while IFS= read -r name; do
  b=$(of base "$name") n=$(of now "$name")
  awk -v name="$name" -v b="$b" -v n="$n" -v ref="$ref" 'BEGIN {
    printf "%-38s %10s %10.2f %9s %11.2fx %13.0fx\n", name, b == "" ? "-" : sprintf("%.2f", b), n,
      b == "" ? "-" : sprintf("%.2fx", b / n), ref / n, 4000 / n }'
done
