#!/bin/sh
# study_bench.sh — points per second of a Fig. 8 gain study (45 points,
# scripts/study_fig8.lua's grid) on 1 and 2 shards under GNU parallel, the
# merge included, for the exact fully logged point (scripts/study_fig8.lua)
# and the fast metrics-only point (bench/study_fig8_fast.lua), beside the
# same study in one prsh without GNU parallel ("serial": what a point costs
# without the fixed start-up of Perl and of the shards, ~0.2 s of CPU).
#
# Each figure is the median of REPS runs (default 3) of
#   parallel --jobs N -N0 prsh study.lua --out P --shards N ::: $(seq N) && prsh study.lua --out P --merge N
# wall clock and CPU (user + sys of every process, prsh's start-up, Perl's
# GNU parallel and the merge included). "per core" is points per CPU
# second; "per point" is CPU ms a point against 4 ms (1000x real time for
# the 4 s simulated). On a shared machine the wall figures measure the run
# queue: read the CPU ones. Usage: study_bench.sh [prsh] (default: the
# Release build's, as ./dev bench builds it).
set -eu
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$here")
prsh=${1:-$root/build-release/src/shell/prsh}
reps=${REPS:-3}
command -v parallel >/dev/null || { echo "study_bench: GNU parallel is not installed (./dev installs it)" >&2; exit 2; }
[ -x "$prsh" ] || { echo "study_bench: no prsh at $prsh" >&2; exit 2; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT INT TERM
points=45
median() { sort -n | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
printf 'study_bench: Fig. 8 gain study, %d points, median of %d runs, load %s\n' "$points" "$reps" "$(cut -d' ' -f1 /proc/loadavg)"
printf '%-28s %6s %9s %10s %9s %14s %12s\n' "point" "shards" "wall s" "points/s" "CPU s" "points/s/core" "CPU ms/pt"
for study in "$root/scripts/study_fig8.lua:exact, every column logged" "$here/study_fig8_fast.lua:fast + metrics only"; do
  file=${study%%:*} name=${study#*:}
  for n in 0 1 2; do
    : >"$tmp/wall"; : >"$tmp/cpu"
    r=0
    while [ "$r" -lt "$reps" ]; do
      rm -f "$tmp"/b.*
      # CPU of the children: /proc/self/stat's cutime + cstime of a subshell
      # that waits for everything it starts
      s0=$(date +%s.%N)
      c=$(sh -c '
        if [ "$1" = 0 ]; then "$2" "$3" --out "$4" --no-progress >/dev/null
        else
          parallel --jobs "$1" --halt now,fail=1 -N0 "$2" "$3" --out "$4" --shards "$1" --no-progress ::: $(seq "$1") >/dev/null
          "$2" "$3" --out "$4" --merge "$1" >/dev/null
        fi
        set -- $(cat /proc/$$/stat | sed "s/.*) //")
        echo "${14} ${15}"' sh "$n" "$prsh" "$file" "$tmp/b")
      s1=$(date +%s.%N)
      tick=$(getconf CLK_TCK)
      echo "$s0 $s1" | awk '{ printf "%.3f\n", $2 - $1 }' >>"$tmp/wall"
      echo "$c $tick" | awk '{ printf "%.3f\n", ($1 + $2) / $3 }' >>"$tmp/cpu"
      r=$((r + 1))
    done
    w=$(median <"$tmp/wall") cpu=$(median <"$tmp/cpu")
    echo "$name $n $w $cpu $points" | awk -v nm="$name" '{
      n = $(NF - 3); w = $(NF - 2); c = $(NF - 1); p = $NF
      printf "%-28s %6s %9.2f %10.1f %9.2f %14.1f %12.1f\n", nm, n ? n : "serial", w, p / w, c, p / c, c / p * 1e3 }'
  done
done
