#!/usr/bin/env bash
# battery.sh PRSH [TIMEOUT] — run battery.lua on every target, each in its
# own prsh under a timeout, so that a crash (signal) or a hang is pinned on
# the function that caused it. Prints the failures and a summary; exits 1 on
# any.
set -u
prsh=$1; tmo=${2:-20}
here=$(cd "$(dirname "$0")" && pwd)
prsh=$(cd "$(dirname "$prsh")" && pwd)/$(basename "$prsh")
# Under ASan a request of 2^40 bytes aborts the process instead of failing
# the allocation; the API's answer to it (an out-of-memory error) is what is
# tested, so let the allocator return NULL as the release build's does.
export ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}allocator_may_return_null=1"
# in a directory of its own: functions that take a path are fed numbers and
# strings, and may legitimately create files named "0" or "x"
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work"
mapfile -t names < <("$prsh" "$here/battery.lua" list)
[ ${#names[@]} -gt 50 ] || { echo "battery: only ${#names[@]} targets found"; exit 1; }
# known failures in others' files (xfail.txt): reported, not counted
mapfile -t xfail < <(sed 's/#.*//' "$here/xfail.txt" | tr -s ' ' | grep -v '^ *$' | sed 's/ *$//')
fail=0; n=0; nx=0
for name in "${names[@]}"; do
  n=$((n + 1))
  out=$(timeout -s KILL "$tmo" "$prsh" "$here/battery.lua" run "$name" 2>&1); st=$?
  known=0
  for x in "${xfail[@]}"; do [ "$x" = "$name" ] && known=1; done
  if [ $st -ne 0 ] && [ $known -eq 1 ]; then echo "XFAIL $name (xfail.txt)"; nx=$((nx + 1)); continue; fi
  if [ $st -eq 137 ]; then echo "HANG $name: no answer within $tmo s"; fail=$((fail + 1))
  elif [ $st -gt 128 ]; then echo "CRASH $name: signal $((st - 128))"; echo "$out" | tail -5; fail=$((fail + 1))
  elif [ $st -ne 0 ]; then echo "$out" | grep -v '^ok '; fail=$((fail + 1)); fi
done
echo "battery: $n targets, $fail failing, $nx known failures (xfail.txt)"
[ $fail -eq 0 ]
