#!/usr/bin/env bash
# ctrl_c.sh PRSH — Ctrl-C at the prompt during rig:run, on a real terminal
# (tmux): the rig quick-stops all axes from the signal handler, the shell
# stays up, and the log recorded up to that moment is in rig:last_log().
# Waits poll the pane with deadlines (CI machines are slow and loaded).
set -euo pipefail
prsh=${1:?usage: ctrl_c.sh PRSH}
sock=prsh-ctrlc-$$
tm() { tmux -L "$sock" "$@"; }
trap 'tm kill-server 2>/dev/null || :' EXIT
export HOME=$(mktemp -d) # no history or rc files of the user
export PRSH_RUN_DIR=$HOME/runs # where the interrupted run's log is written
tm new-session -d -x 200 -y 50 "$prsh -E"
pane() { tm capture-pane -p -J -S -200; }
wait_for() { # pattern seconds
  local end=$((SECONDS + $2))
  until pane | grep -qE "$1"; do
    ((SECONDS < end)) || { echo "ctrl_c: timed out waiting for /$1/; the screen:" >&2; pane >&2; exit 1; }
    sleep 0.1
  done
}
wait_for '^> ' 20
tm send-keys 'm = prs.model(); rig = prs.rig.open{model = m, realtime = true}; rig:enable(); print("ENABLED")' Enter
wait_for '^ENABLED' 30
tm send-keys 'p = prs.profile.sine{amp = {2*mm, 0, 0}, offset = {m:home().pz, 0, 0}, freq = {0.5, 0, 0}, duration = 60}' Enter
# The run is real time on a kernel that is not PREEMPT_RT: on a loaded
# machine the loop may stop the run by itself (missed cycles, overruns),
# as it must, before the Ctrl-C this test is about. Then the stop's reason
# is printed and the run is tried again (three times at most).
attempt=1
while :; do
  tm send-keys "rig:enable(); rig:move_to({pz = m:home().pz}, {time = 0.2}); print('RUNNING $attempt'); log, err, kind = rig:run(p); print('NOT INTERRUPTED', kind, err)" Enter
  wait_for "^RUNNING $attempt" 30
  sleep 1.5 # let it record for a while (real time)
  if pane | grep -q '^NOT INTERRUPTED'; then
    why=$(pane | grep '^NOT INTERRUPTED' | tail -1)
    echo "ctrl_c: attempt $attempt: the run stopped by itself before Ctrl-C: $why" >&2
    case $why in *overrun*|*underrun*|*missed*) ;; *) echo "ctrl_c: not a timing stop" >&2; exit 1 ;; esac
    ((attempt < 3)) || { echo "ctrl_c: the machine is too loaded for a real-time run; the screen:" >&2; pane >&2; exit 1; }
    attempt=$((attempt + 1))
    tm send-keys C-l # the screen and its history start again, so no old line is read
    sleep 0.2
    tm clear-history
    continue
  fi
  break
done
tm send-keys C-c
wait_for 'the log of the interrupted run \([0-9]+ samples\) is rig:last_log\(\)' 20
wait_for 'interrupted' 10
tm send-keys 'print("ROWS", #rig:last_log(), rig:status()[1].state, rig:status()[2].state, rig:status()[3].state)' Enter
wait_for '^ROWS' 20
line=$(pane | grep '^ROWS' | tail -1)
read -r _ rows s1 s2 s3 <<<"$line"
fail=0
((rows >= 10 && rows < 12001)) || { echo "ctrl_c: last_log has $rows rows, expected what was recorded in the ~1.5 s before the stop (a sanitizer build may skip cycles)" >&2; fail=1; }
for s in "$s1" "$s2" "$s3"; do
  [[ $s == switch_on_disabled || $s == quick_stop ]] || { echo "ctrl_c: an axis is '$s' after Ctrl-C" >&2; fail=1; }
done
pane | grep -q '^NOT INTERRUPTED' && { echo "ctrl_c: the chunk went on after Ctrl-C" >&2; fail=1; }
saved=$(ls "$PRSH_RUN_DIR"/*-SIGINT.csv 2>/dev/null | head -1)
[[ -n $saved ]] || { echo "ctrl_c: no log in $PRSH_RUN_DIR" >&2; fail=1; }
[[ -z $saved ]] || pane | grep -qF "$saved" || { echo "ctrl_c: the prompt does not say where the log is ($saved)" >&2; fail=1; }
((fail == 0)) && echo "ctrl_c: ok: quick stop, shell alive, $rows samples kept"
exit "$fail"
