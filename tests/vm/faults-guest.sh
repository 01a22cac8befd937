#!/bin/sh
# faults-guest.sh PRSH DRIVESIM DIR — guest side of vm_faults: one boot, one
# scenario after another, each with a fresh prsh-drivesim, its own capture
# (cap-NAME.log, candump -L) and simulator log (drivesim-NAME.log):
#   kill  prsh is killed with SIGKILL while the drives run; they must stop by
#         their heartbeat consumer; their state is read afterwards by cansend
#   nmt   NMT "stop all" (000#0200) while enabled; then pre-operational and
#         the states read back
#   link  ip link set vcan0 down for 1 s, then up; the states read back
#   late  node 1 answers SDO 400 ms late (sdo_late through the simulator's
#         stdin) while prsh reads and writes 0x6081
# The host judges the captures (faults-check.lua); this script only stages.
set -e
. "$PRSH_VM_LIB"
prsh=$1 sim=$2 dir=$3
fail=0

wait_file() { # NAME TIMEOUT_S
  vm_wait_for "$2" test -e "$VM_OUT/$1" || { echo "faults-guest: no $1 after $2 s" >&2; return 1; }
}
# ask NAME: an SDO upload of each node's statusword, velocity and newest error,
# answered into the capture (the host reads them there)
ask() {
  for n in 1 2 3; do
    cansend vcan0 60$n#4041600000000000; sleep 0.05
    cansend vcan0 60$n#406C600000000000; sleep 0.05
    cansend vcan0 60$n#4003100100000000; sleep 0.05
  done
  sleep 1 # answers of a starved guest come late
}
start() { # NAME [drivesim args]: capture and simulator up, the simulator answering
  sname=$1; shift
  candump -D -L vcan0 >"$VM_OUT/cap-$sname.log" 2>"$VM_OUT/candump-$sname.err" &
  cap=$!
  vm_wait_rx vcan0 1 10
  # a 0.5 ms plant step, as the rig test: the emulated CPU keeps up
  "$sim" --bus socketcan:vcan0 --nodes 1,2,3 --h 0.0005 "$@" <"${SIM_STDIN:-/dev/null}" >"$VM_OUT/drivesim-$sname.log" 2>&1 &
  drv=$!
  vm_wait_rx vcan0 2 20
}
finish() {
  sleep 0.3
  vm_stop "$drv" >/dev/null 2>&1 || :
  sleep 0.3
  vm_stop "$cap" >/dev/null 2>&1 || :
}

# scenario NAME LAUNCH READY ACTION — one scenario in a simulator and capture
# of its own (start NAME): LAUNCH starts prsh (and sets p), READY (a
# command) says it is where the scenario wants it, then ACTION does the
# harm and asks the drives; a READY that fails fails the test. The steps
# are words, split here on purpose, so that each scenario reads as one line.
scenario() {
  start "$1"
  $2
  if $3; then $4; else fail=1; fi
  vm_stop "$p" >/dev/null 2>&1 || :
  finish
}
prsh_bg() { # SCRIPT ARG: prsh runs SCRIPT ARG in the background, its output in prsh-NAME.log
  vm_bg "prsh-$sname" "$prsh" "$dir/$1" "$2"
  p=$VM_BG_PID
}
link_bounce() { # vcan0 down for 1 s, then up
  ip link set vcan0 down
  sleep 1
  ip link set vcan0 up
}
exit_status() { # NAME TIMEOUT_S: prsh's exit status into NAME.rc, then the drives are asked
  rc=0
  vm_wait_exit "$p" "$2" || rc=$?
  echo "$rc" >"$VM_OUT/$1.rc"
  sleep 1
  ask
}

# ---- kill -9 ------------------------------------------------------------
kill_prsh() {
  sleep 1
  kill -KILL "$p" || echo "faults-guest: prsh (kill) had ended before SIGKILL" >&2
  wait "$p" 2>/dev/null || :
  sleep 1.5
  ask
}
scenario kill "prsh_bg faults.lua kill" "wait_file kill.ready 120" kill_prsh

# ---- NMT stop all -------------------------------------------------------
nmt_stop_all() {
  sleep 1
  cansend vcan0 000#0200
  sleep 1
  cansend vcan0 000#8000
  sleep 0.5
  ask
}
scenario nmt "prsh_bg faults.lua nmt" "wait_file nmt.ready 120" nmt_stop_all

# ---- link down, then up -------------------------------------------------
link_down_up() {
  sleep 1
  link_bounce
  sleep 0.5
  ask
}
scenario link "prsh_bg faults.lua link" "wait_file link.ready 120" link_down_up

# ---- late SDO answers ---------------------------------------------------
late_answers() {
  echo "1 sdo_late 400" >&3
  sleep 0.3
  : >"$VM_OUT/late.injected"
  wait_file late.clear 30 || fail=1
  echo "1 clear" >&3
  sleep 0.3
  : >"$VM_OUT/late.cleared"
  vm_wait_exit "$p" 60 || fail=1
  # the held answers drain (each 0.4 s after its request), then the drive is asked itself
  sleep 2
  cansend vcan0 601#4081600000000000
  sleep 0.5
}
fifo=/tmp/drivesim-in
mkfifo "$fifo"
exec 3<>"$fifo" # opened read-write first, so the simulator's open of its stdin does not block
SIM_STDIN=$fifo # the simulator's stdin (start reads it; prsh's is /dev/null)
scenario late "prsh_bg faults.lua late" "wait_file late.ready 60" late_answers
SIM_STDIN=
exec 3>&-

# ---- the rig (prs.rig configures the protection at enable) --------------
# wait_run NAME: the rig announced the run (NAME.go) and its first RPDO is on the bus
wait_run() { # NAME [DELAY_S, default 1]
  wait_file "$1.go" 180 || return 1
  candump -n 1 -T 30000 vcan0,201:7FF >/dev/null 2>&1 || { echo "faults-guest: no RPDO of $1's run" >&2; return 1; }
  sleep "${2:-1}"
}
signal_run() { # $sig to prsh mid-run
  kill -"$sig" "$p" || echo "faults-guest: prsh ($name) had ended before SIG$sig" >&2
  exit_status "$name" 30
}
for sig in KILL TERM HUP QUIT; do
  name=$(echo "$sig" | tr 'A-Z' 'a-z')
  export PRSH_RUN_DIR="$VM_OUT/runs-$name"
  scenario "rig$name" "prsh_bg faults-rig.lua $name" "wait_run $name" signal_run
done

# os.exit(3) with the drives enabled, right after a run
export PRSH_RUN_DIR="$VM_OUT/runs-exit"
scenario rigexit "prsh_bg faults-rig.lua exit" "wait_run exit 0" "exit_status exit 120"

# the shell closed mid-run: `prsh -i` reads its commands from a pipe whose
# writer goes away while the run streams
shell_from_pipe() {
  cfifo=/tmp/prsh-close-in
  mkfifo "$cfifo"
  "$prsh" -i <"$cfifo" >"$VM_OUT/prsh-rigclose.out" 2>"$VM_OUT/prsh-rigclose.err" &
  p=$!
  exec 4>"$cfifo"
  printf 'arg = {[0] = "faults-rig.lua", "close"}\ndofile("%s/faults-rig.lua")\n' "$dir" >&4
}
close_ready() { wait_run close 0.5 || { exec 4>&-; return 1; }; }
close_input() {
  exec 4>&- # end of input, mid-run
  : >"$VM_OUT/close.eof"
  exit_status close 120
}
export PRSH_RUN_DIR="$VM_OUT/runs-close"
scenario rigclose shell_from_pipe close_ready close_input
unset PRSH_RUN_DIR

foreign_frames() {
  for what in rpdo sync flood; do
    # soon after the start: on a starved guest the run may stop by itself later (missed TPDOs)
    wait_run "foreign-$what" 0.3 || { fail=1; break; }
    case $what in
      rpdo) cansend vcan0 201#0F0034120000 ;;                    # a stray set-point for node 1: 4660 counts/s
      sync) for i in 1 2 3 4 5 6 7 8 9 10; do cansend vcan0 080#; done ;; # a second SYNC producer
      flood) cangen vcan0 -I 7F0 -L 8 -D i -g 0 -n 3000 || : ;;  # 3000 frames of an id no node uses, back to back
    esac
    : >"$VM_OUT/foreign-$what.sent" # the burst is over: the rig may go on once its run returned
    wait_file "foreign-$what.done" 120 || { fail=1; break; }
  done
  vm_wait_exit "$p" 120 || fail=1
}
scenario rigforeign "prsh_bg faults-rig.lua foreign" true foreign_frames

rig_link_down_up() {
  link_bounce
  : >"$VM_OUT/link.up"
  vm_wait_exit "$p" 120 || fail=1
  ask
}
scenario riglink "prsh_bg faults-rig.lua link" "wait_run link" rig_link_down_up
exit "$fail"
