#!/usr/bin/env bash
# bench_startup.sh — start-up of prsh against lua5.4, side by side
# (hyperfine, medians of repeated runs; the issue asks for at most 2x).
# usage: tests/shell/bench_startup.sh [path to prsh]   (default build/src/shell/prsh)
set -euo pipefail
prsh=${1:-build/src/shell/prsh}
json=$(mktemp)
trap 'rm -f "$json"' EXIT
export HOME=$(mktemp -d)   # no ~/.prshrc in the measurement
hyperfine -N --warmup 50 --runs "${RUNS:-1000}" --export-json "$json" \
  "lua5.4 -e ''" "$prsh -e ''" "$prsh -E -e ''" >/dev/null
python3 - "$json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))["results"]
base = r[0]["median"]
for x in r:
    print(f'{x["command"]:<45} median {x["median"]*1e3:6.2f} ms  (user+sys {1e3*(x["user"]+x["system"]):5.2f} ms)  {x["median"]/base:4.2f}x lua')
PY
rmdir "$HOME"
