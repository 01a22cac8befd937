#!/usr/bin/env bash
# vm_rig PRSH DRIVESIM OUTDIR — the rig on a real kernel bus: prsh-drivesim on
# vcan0 in the VM, the Fig. 8 run and an EMCY stop, checked on the host from
# the kernel's capture (vm-rig-check.lua).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
prsh=${1:?} sim=${2:?} out=${3:?}
src=$(cd "$here/../.." && pwd)
rm -rf "$out"; mkdir -p "$out/bin"
# stripped copies: the debug info is 98% of the binaries and the initramfs
# lives in the guest's RAM
strip -o "$out/bin/prsh" "$prsh"
strip -o "$out/bin/prsh-drivesim" "$sim"
host_prsh=$prsh prsh=$out/bin/prsh sim=$out/bin/prsh-drivesim
rc=0
"$src/tests/vm/run-in-vm" --smp 2 --mem 512 --timeout 150 --out "$out/guest" \
  --with "$prsh" "$sim" "$src/lua" "$here" -- sh "$here/vm-rig-guest.sh" "$prsh" "$sim" "$here" || rc=$?
cat "$out/guest/drivesim.log" 2>/dev/null | tail -5 >&2 || :
((rc == 0)) || { echo "vm_rig: the guest side exited with $rc" >&2; exit 1; }
shopt -s nullglob
caps=("$out"/guest/candump-*.log)
((${#caps[@]} == 1)) || { echo "vm_rig: expected one candump-*.log, found ${#caps[@]}" >&2; exit 1; }
"$host_prsh" "$here/vm-rig-check.lua" "${caps[0]}" "$out/guest/fig8.csv" "$out/guest/emcy.csv" "$out/guest/emcy.txt" "$out/guest/compare.txt"
