#!/usr/bin/env bash
# vm_faults PRSH DRIVESIM OUTDIR — the drives' own protection on a real
# kernel bus, in one VM boot: kill -9 of prsh, NMT stop all, the link down
# and up, and late SDO answers, each against a fresh prsh-drivesim on vcan0
# (faults-guest.sh stages them, faults.lua is prsh's side), judged on the
# host from the kernel's captures (faults-check.lua).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
prsh=${1:?usage: vm_faults.sh PRSH DRIVESIM OUTDIR} sim=${2:?} out=${3:?}
src=$(cd "$here/../.." && pwd)
rm -rf "$out"; mkdir -p "$out/bin"
# stripped copies: the initramfs lives in the guest's RAM
strip -o "$out/bin/prsh" "$prsh"
strip -o "$out/bin/prsh-drivesim" "$sim"
host_prsh=$prsh
rc=0
"$here/run-in-vm" --smp 2 --mem 512 --timeout 720 --out "$out/guest" \
  --with "$out/bin/prsh" "$out/bin/prsh-drivesim" "$src/lua" "$here/faults.lua" "$here/faults-rig.lua" "$here/faults-guest.sh" \
  -- sh "$here/faults-guest.sh" "$out/bin/prsh" "$out/bin/prsh-drivesim" "$here" || rc=$?
for f in "$out"/guest/drivesim-*.log; do [ -e "$f" ] && { echo "== $(basename "$f")"; tail -12 "$f"; } >&2; done
((rc == 0)) || { echo "vm_faults: the guest side exited with $rc" >&2; exit 1; }
"$host_prsh" "$here/faults-check.lua" "$out/guest"
