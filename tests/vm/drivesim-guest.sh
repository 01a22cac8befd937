#!/bin/sh
# vm_drivesim, guest side: prsh-drivesim on vcan0 in the background, a
# capture, and prsh running drivesim-scan.lua.
# Usage (in the VM): drivesim-guest.sh DRIVESIM PRSH DIR
set -e
. "$PRSH_VM_LIB"
vm_bg capture candump -l vcan0
cap=$VM_BG_PID
vm_wait_rx vcan0 1 10
# --h 0.0005: a coarser plant step, as prsh-drivesim advises when it cannot
# keep real time (it cannot, under emulation on a busy machine)
vm_bg drivesim "$1" --bus socketcan:vcan0 --nodes 1,2,3 --h 0.0005
sim=$VM_BG_PID
vm_wait_rx vcan0 2 20     # the simulator's socket is open
rc=0
"$2" "$3/drivesim-scan.lua" || rc=$?
vm_stop "$sim" || echo "prsh-drivesim exited with $? on SIGTERM"
sleep 0.5                 # the capture takes the last frames off its socket (count unknown: retries)
vm_stop "$cap" || :
exit "$rc"
