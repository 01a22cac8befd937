#!/usr/bin/env bash
# vm_prsh_sdo, host side: prsh's CANopen master over the real kernel's
# SocketCAN in the VM. The kernel's capture (candump -l) must equal
# prsh-sdo-expected.log, written by hand from CiA 301, frame for frame; and
# prsh's own record (bus:record) must hold the same frames.
# Usage: vm_prsh_sdo.sh PRSH LUADIR OUTDIR
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
prsh=${1:?usage: vm_prsh_sdo.sh PRSH LUADIR OUTDIR} luadir=${2:?} out=${3:?}
rm -rf "$out"; mkdir -p "$out"
fail=0
bad() { echo "vm_prsh_sdo: FAIL: $*" >&2; fail=1; }
grep -v '^#' "$here/prsh-sdo-expected.log" >"$out/expected"
rc=0
"$here/run-in-vm" --timeout 90 --out "$out/guest" \
  --with "$prsh" "$luadir" "$here/prsh-sdo.lua" "$here/prsh-sdo-guest.sh" \
  -- sh "$here/prsh-sdo-guest.sh" "$prsh" "$here" "$(wc -l <"$out/expected")" || rc=$?
((rc == 0)) || bad "the guest side (prsh-sdo.lua) exited with $rc"
shopt -s nullglob
logs=("$out"/guest/candump-*.log)
if ((${#logs[@]} == 1)); then
  sed -E 's/^\([0-9.]+\) //' "${logs[0]}" >"$out/got"
  diff -u "$out/expected" "$out/got" >&2 || bad "the kernel's capture differs from CiA 301's frames (- expected, + on the bus)"
else
  bad "expected one candump-*.log, found ${#logs[@]}"
fi
if [[ -f $out/guest/prsh-record.log ]]; then
  # prsh's record names the frames as the kernel does, whatever it calls the bus
  sed -E 's/^\([0-9.]+\) [^ ]+ //' "$out/guest/prsh-record.log" >"$out/record"
  sed -E 's/^vcan0 //' "$out/expected" >"$out/expected-frames"
  diff -u "$out/expected-frames" "$out/record" >&2 || bad "prsh's bus:record differs from the frames on the bus"
  # causal: each answer (0x58x) is recorded at or after its request (0x60x)
  # — sent frames carry the kernel's time of their echo, not a clock read
  # after send() returned
  awk '{ t = substr($1, 2, length($1) - 2) + 0; split($3, f, "#"); id = f[1] }
       id ~ /^60/ { req = t }
       id ~ /^58/ { if (t < req) { printf "answer %s at %.6f precedes its request at %.6f\n", $3, t, req; bad = 1 } }
       END { exit bad }' "$out/guest/prsh-record.log" >&2 || bad "prsh's record is not causal"
else
  bad "prsh wrote no bus:record file"
fi
((fail == 0)) && echo "vm_prsh_sdo: ok: $(wc -l <"$out/expected") frames on vcan0 as CiA 301 has them, prsh's record agrees"
exit "$fail"
