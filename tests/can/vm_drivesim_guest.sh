#!/bin/sh
# can_vm_drivesim, guest side: prsh-drivesim as three drives on vcan0, and
# prsh driving them over the real kernel's SocketCAN with vm_drivesim.lua;
# candump captures the bus. Two faults come from the simulator's two
# injection paths: --inject 3:emcy:0x5530@0 (scheduled by the command line,
# before prsh starts, so the master finds node 3 in fault) and a line on
# the simulator's stdin, written by the test through a FIFO once it has
# streamed (so the EMCY's order relative to the enable is not a race with
# a loaded machine's clock, which is what failed CI with @4).
# Usage (in the VM, through run-in-vm): vm_drivesim_guest.sh PRSH DRIVESIM DIR
set -e
. "$PRSH_VM_LIB"
prsh=$1 dsim=$2 dir=$3
cd "$VM_OUT"
vm_bg capture candump -l vcan0
cap=$VM_BG_PID
fifo=$VM_OUT/drivesim.stdin
rm -f "$fifo"
mkfifo "$fifo"
exec 3<>"$fifo" # held open: the simulator's stdin never sees end of file while the test writes
"$dsim" --bus socketcan:vcan0 --nodes 1,2,3 --h 0.0005 --heartbeat 100 --inject 3:emcy:0x5530@0 --duration 100 \
  >"$VM_OUT/drivesim.log" 2>&1 <"$fifo" &
sim=$!
vm_wait_rx vcan0 3 20
rc=0
DRIVESIM_STDIN=$fifo "$prsh" "$dir/vm_drivesim.lua" || rc=$?
vm_stop "$sim" || :
vm_stop "$cap" || :
exec 3>&-
exit $rc
