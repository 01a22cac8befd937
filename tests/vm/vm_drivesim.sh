#!/usr/bin/env bash
# vm_drivesim, host side: the standalone drive simulator (prsh-drivesim, real
# time) and prsh's master on the real kernel's vcan0, two guest CPUs as a rig
# test would use. prsh must find nodes 1-3 and take node 1 to operation
# enabled and back (drivesim-scan.lua asserts what prsh reports); the kernel's
# capture is checked against CiA 301/402 written out here: boot-up messages,
# the scan's upload requests, device types of profile 402, no answer from the
# absent node 4, and controlwords shutdown, switch on, enable operation,
# disable voltage (transitions 2, 3, 4, 9), each acknowledged.
# Usage: vm_drivesim.sh DRIVESIM PRSH LUADIR OUTDIR
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
sim=${1:?usage: vm_drivesim.sh DRIVESIM PRSH LUADIR OUTDIR} prsh=${2:?} luadir=${3:?} out=${4:?}
rm -rf "$out"; mkdir -p "$out"
fail=0
bad() { echo "vm_drivesim: FAIL: $*" >&2; fail=1; }
rc=0
"$here/run-in-vm" --smp 2 --timeout 120 --out "$out/guest" \
  --with "$sim" "$prsh" "$luadir" "$here/drivesim-scan.lua" "$here/drivesim-guest.sh" \
  -- sh "$here/drivesim-guest.sh" "$sim" "$prsh" "$here" || rc=$?
((rc == 0)) || bad "the guest side (drivesim-scan.lua) exited with $rc"
shopt -s nullglob
logs=("$out"/guest/candump-*.log)
if ((${#logs[@]} != 1)); then
  bad "expected one candump-*.log, found ${#logs[@]}"
  exit 1
fi
sed -E 's/^\([0-9.]+\) vcan0 //' "${logs[0]}" >"$out/frames"
has() { grep -qxE "$1" "$out/frames" || bad "no frame $1 on the bus ($2)"; }
for n in 1 2 3; do
  has "70$n#00" "CiA 301 boot-up of node $n"
  has "60$n#4000100000000000" "upload request of 0x1000:00 to node $n"
  has "58$n#430010009201[0-9A-F]{4}" "node $n: expedited 4-byte 0x1000 with profile 402 (0x0192) in the low word"
done
has "604#4000100000000000" "the scan asks node 4 too"
grep -qE '^584#' "$out/frames" && bad "node 4 is not on the bus, yet 0x584 answered"
# The controlword writes to node 1 (SDO download 0x6040:00, 2 bytes), in order.
{ grep -E '^601#2B406000' "$out/frames" || true; } | cut -c13-16 | tr '\n' ' ' >"$out/cw"
[[ $(cat "$out/cw") == "0600 0700 0F00 0000 " ]] ||
  bad "controlwords to node 1: $(cat "$out/cw")- want 0600 0700 0F00 0000 (shutdown, switch on, enable operation, disable voltage)"
acks=$(grep -cx '581#6040600000000000' "$out/frames" || true)
((acks >= 4)) || bad "node 1 acknowledged $acks of the 4 controlword downloads"
((fail == 0)) && echo "vm_drivesim: ok: $(wc -l <"$out/frames") frames; boot-up, scan and the CiA 402 enable/disable sequence as specified"
exit "$fail"
