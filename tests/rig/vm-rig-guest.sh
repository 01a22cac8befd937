#!/bin/sh
# vm-rig-guest.sh PRSH DRIVESIM DIR — guest side of vm_rig: capture the bus,
# start the simulated drives on vcan0, run vm-rig.lua.
set -e
. "$PRSH_VM_LIB"
prsh=$1 sim=$2 dir=$3
vm_bg capture candump -l vcan0
cap=$VM_BG_PID
# a 0.5 ms plant step: half the work of the default, so that the emulated CPU keeps up
vm_bg drivesim "$sim" --bus socketcan:vcan0 --nodes 1,2,3 --h 0.0005
drv=$VM_BG_PID
vm_wait_rx vcan0 2 20
# ready when node 3 answers an SDO upload of 0x1000 (candump -l buffers its
# file, so the capture cannot tell)
answers() {
  rm -f /tmp/probe
  candump -n 1 -T 400 vcan0,583:7FF >/tmp/probe &
  p=$!
  vm_wait_rx vcan0 3 5
  cansend vcan0 603#4000100000000000
  wait "$p" || :
  grep -q 583 /tmp/probe
}
vm_wait_for 20 answers
rc=0
"$prsh" "$dir/vm-rig.lua" || rc=$?
sleep 0.2
vm_stop "$drv" || :
vm_stop "$cap" || :
exit "$rc"
