#!/bin/sh
# vm_prsh_sdo, guest side: a capture, a scripted SDO server for node 5, and
# prsh running prsh-sdo.lua against them on vcan0 — the shape of a rig test
# (background peers + capture + the prsh script), kept small.
# Usage (in the VM): prsh-sdo-guest.sh PRSH DIR NFRAMES — the capture ends
# by itself after NFRAMES frames (-n), so it is complete without a guessed wait.
set -e
. "$PRSH_VM_LIB"
prsh=$1 dir=$2
vm_bg capture candump -n "$3" -l vcan0
cap=$VM_BG_PID
# Node 5's SDO server, CiA 301 expedited upload: 0x1000:00 = 0x00020192, any
# other object aborts with 0x06020000 (object does not exist).
candump -L vcan0,605:7FF | while read -r _ _ f; do
  case $f in
    605#4000100000000000) cansend vcan0 585#4300100092010200 ;;
    605#40*) cansend vcan0 "585#80$(echo "$f" | cut -c7-12)00000206" ;;
  esac
done &
vm_wait_rx vcan0 2 10
"$prsh" "$dir/prsh-sdo.lua"
vm_wait_exit "$cap" 20 || { vm_stop "$cap" || :; echo "the capture did not see all $3 frames" >&2; exit 1; }
