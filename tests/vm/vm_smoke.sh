#!/usr/bin/env bash
# vm_smoke, host side: boot the VM, let smoke-guest.sh capture known frames
# with candump, and compare the capture byte for byte with smoke-expected.log
# (written by hand from the log format, not produced by the tools under test),
# the canplayer replay and a counter burst generated here; check the kernel
# receive timestamps too. Usage: vm_smoke.sh OUTDIR
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
out=${1:?usage: vm_smoke.sh OUTDIR}
rm -rf "$out"; mkdir -p "$out"
fail=0
bad() { echo "vm_smoke: FAIL: $*" >&2; fail=1; }

# The expected capture, without timestamps.
{
  grep -v '^#' "$here/smoke-expected.log"
  sed -E 's/^\([0-9.]+\) can0 /vcan0 /' "$here/smoke-replay.log"
  for ((i = 0; i < 64; i++)); do printf 'vcan0 42A#%02X%02X\n' $((i / 256)) $((i % 256)); done
} >"$out/expected"
grep -E '^vcan0 123#' "$out/expected" | grep -v '#R' >"$out/expected-filtered"
nall=$(wc -l <"$out/expected") nflt=$(wc -l <"$out/expected-filtered")

rc=0
"$here/run-in-vm" --timeout 60 --out "$out/guest" \
  --with "$here/smoke-guest.sh" "$here/smoke-frames.txt" "$here/smoke-replay.log" \
  -- sh "$here/smoke-guest.sh" "$here" "$nall" "$nflt" || rc=$?
((rc == 0)) || bad "the guest side exited with $rc"

shopt -s nullglob
logs=("$out"/guest/candump-*.log)
if ((${#logs[@]} != 1)); then
  bad "expected one candump-*.log from candump -l, found ${#logs[@]}"
else
  log=${logs[0]}
  # Every line: (seconds.microseconds) iface frame
  if grep -vqE '^\([0-9]{10}\.[0-9]{6}\) vcan0 [0-9A-F]{3,8}##?[0-9A-FR]*$' "$log"; then
    bad "lines not in candump log format:"; grep -vE '^\([0-9]{10}\.[0-9]{6}\) vcan0 ' "$log" | head >&2
  fi
  sed -E 's/^\([0-9.]+\) //' "$log" >"$out/got"
  if ! diff -u "$out/expected" "$out/got" >"$out/diff"; then
    bad "capture differs from the expected frames (- expected, + captured; first 60 lines of $out/diff):"; head -60 "$out/diff" >&2
  fi
  # Kernel timestamps: non-decreasing, and inside the guest's wall-clock
  # window of the capture (whole seconds, so one second of slack).
  t0=$(cat "$out/guest/t-begin") t1=$(cat "$out/guest/t-end")
  if ! awk -v t0="$t0" -v t1="$t1" '
      { t = substr($1, 2, length($1) - 2) + 0
        if (t < t0 || t > t1 + 1) { printf "line %d: time %.6f outside [%d, %d]\n", NR, t, t0, t1 + 1; bad = 1 }
        if (NR > 1 && t < p) { printf "line %d: time %.6f before the previous %.6f\n", NR, t, p; bad = 1 }
        p = t }
      END { exit bad }' "$log" >&2; then
    bad "receive timestamps"
  fi
fi
if [[ -f $out/guest/filtered.log ]]; then
  sed -E 's/^\([0-9.]+\) //' "$out/guest/filtered.log" >"$out/got-filtered"
  diff -u "$out/expected-filtered" "$out/got-filtered" >&2 || bad "the exact-id filter 123:C00007FF let through other frames or lost some"
else
  bad "no filtered.log from the guest"
fi
((fail == 0)) && echo "vm_smoke: ok: $nall frames captured byte-exact, $nflt through the exact-id filter, timestamps in order"
exit "$fail"
