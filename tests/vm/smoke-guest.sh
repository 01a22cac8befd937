#!/bin/sh
# vm_smoke, guest side: capture vcan0 with candump while cansend, canplayer
# and a loop of cansend put known frames on it; the host compares the capture.
# Usage (in the VM): smoke-guest.sh DIR NALL NFILTERED — DIR holds
# smoke-frames.txt and smoke-replay.log; NALL and NFILTERED are the frame
# counts after which each candump exits by itself (-n), which is what makes
# the capture complete without guessing how long to wait. Writes into $VM_OUT.
set -e
. "$PRSH_VM_LIB"
dir=$1
date +%s >t-begin
candump -n "$2" -l vcan0 &    # candump-<date>.log, the format the rig test uses
all=$!
# Exact-id filter in the kernel: standard id 0x123, data frames only
# (mask = CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_SFF_MASK).
candump -n "$3" -L vcan0,123:C00007FF >filtered.log &
flt=$!
vm_wait_rx vcan0 2 10
grep -v '^#' "$dir/smoke-frames.txt" | while read -r f; do cansend vcan0 "$f"; done
canplayer -I "$dir/smoke-replay.log" vcan0=can0
i=0
while [ "$i" -lt 64 ]; do
  cansend vcan0 "$(printf '42A#%02X%02X' $((i / 256)) $((i % 256)))"
  i=$((i + 1))
done
rc=0
vm_wait_exit "$all" 20 || { rc=1; vm_stop "$all" || true; }
vm_wait_exit "$flt" 20 || { rc=1; vm_stop "$flt" || true; }
date +%s >t-end
exit "$rc"
