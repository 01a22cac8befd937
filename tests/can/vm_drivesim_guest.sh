#!/bin/sh
# can_vm_drivesim, guest side: prsh-drivesim as three drives on vcan0 (with
# an EMCY injected by its command line at 4 s), and prsh driving them over
# the real kernel's SocketCAN with vm_drivesim.lua; candump captures the bus.
# Usage (in the VM, through run-in-vm): vm_drivesim_guest.sh PRSH DRIVESIM DIR
set -e
. "$PRSH_VM_LIB"
prsh=$1 dsim=$2 dir=$3
cd "$VM_OUT"
vm_bg capture candump -l vcan0
cap=$VM_BG_PID
vm_bg drivesim "$dsim" --bus socketcan:vcan0 --nodes 1,2,3 --h 0.0005 --heartbeat 100 --inject 2:emcy:0x2310@4 --duration 100
sim=$VM_BG_PID
vm_wait_rx vcan0 3 20
rc=0
"$prsh" "$dir/vm_drivesim.lua" || rc=$?
vm_stop "$sim" || :
vm_stop "$cap" || :
exit $rc
