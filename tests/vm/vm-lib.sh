# vm-lib.sh — helpers for guest-side test scripts run by run-in-vm.
# In the guest: . "$PRSH_VM_LIB"   (busybox ash; also fine under bash)
#
# Safe under set -e (every helper returns non-zero only for a real failure).
#
# Why: a rig test starts several processes on vcan0 (simulator, capture,
# the prsh script, a cansend mid-run). Starting them is easy; starting them
# *reliably* is not: a capture started with `candump &` is not listening yet
# when the next line sends, and a fixed sleep is either flaky or slow under
# software emulation. So readiness is read from the kernel itself
# (/proc/net/can/rcvlist_*, one line per CAN_RAW receive filter), every wait
# has a deadline, and each failure says what it waited for.

# vm_rx_count IFACE — receive filters registered on IFACE right now.
vm_rx_count() {
  cat /proc/net/can/rcvlist_* 2>/dev/null | awk -v i="$1" '$1 == i { n++ } END { print n + 0 }'
}

# vm_wait_rx IFACE N [TIMEOUT_S] — wait until IFACE has at least N receive
# filters (a plain `candump IFACE` registers 1; a socket with k filters, k).
vm_wait_rx() {
  _vm_deadline=$(( $(cut -d. -f1 /proc/uptime) + ${3:-10} ))
  while [ "$(vm_rx_count "$1")" -lt "$2" ]; do
    if [ "$(cut -d. -f1 /proc/uptime)" -ge "$_vm_deadline" ]; then
      echo "vm_wait_rx: $1 has $(vm_rx_count "$1") receive filters, wanted $2, after ${3:-10} s" >&2
      return 1
    fi
    sleep 0.05
  done
}

# vm_wait_for TIMEOUT_S CMD... — run CMD every 50 ms until it succeeds.
vm_wait_for() {
  _vm_t=$1; shift
  _vm_deadline=$(( $(cut -d. -f1 /proc/uptime) + _vm_t ))
  until "$@" >/dev/null 2>&1; do
    if [ "$(cut -d. -f1 /proc/uptime)" -ge "$_vm_deadline" ]; then
      echo "vm_wait_for: '$*' still failing after $_vm_t s" >&2
      return 1
    fi
    sleep 0.05
  done
}

# vm_bg NAME CMD... — start CMD in the background, its stdout and stderr in
# $VM_OUT/NAME.log (so the host gets them back); its pid in VM_BG_PID.
vm_bg() {
  _vm_name=$1; shift
  "$@" >"$VM_OUT/$_vm_name.log" 2>&1 </dev/null &
  VM_BG_PID=$!
}

# vm_alive PID — true while PID runs (a zombie child counts as exited).
vm_alive() {
  [ -e "/proc/$1/stat" ] && [ "$(cut -d' ' -f3 "/proc/$1/stat" 2>/dev/null)" != Z ]
}

# vm_wait_exit PID TIMEOUT_S — wait for a child of this shell to exit by
# itself; its exit status, or 124 (and it keeps running) after TIMEOUT_S.
vm_wait_exit() {
  _vm_n=0
  while vm_alive "$1"; do
    if [ "$_vm_n" -ge $(( $2 * 20 )) ]; then
      echo "vm_wait_exit: pid $1 still running after $2 s" >&2
      return 124
    fi
    sleep 0.05
    _vm_n=$((_vm_n + 1))
  done
  wait "$1"
}

# vm_stop PID [TIMEOUT_S] — SIGTERM, wait up to TIMEOUT_S (default 5) for it
# to exit, then SIGKILL; returns the process's exit status (143 = died of
# SIGTERM). Only for children of this shell (started with vm_bg or &).
vm_stop() {
  kill -TERM "$1" 2>/dev/null || :
  _vm_n=0
  while vm_alive "$1" && [ "$_vm_n" -lt $(( ${2:-5} * 20 )) ]; do
    sleep 0.05
    _vm_n=$((_vm_n + 1))
  done
  kill -KILL "$1" 2>/dev/null || :
  wait "$1"
}
