#!/usr/bin/env bash
# vm_harness — tests of run-in-vm itself, so the VM tests built on it can be
# trusted: what goes in comes out unchanged, the exit status is the guest
# command's, a hung command is killed and still reports, and each way the
# harness can fail ends fast with a message that names the cause.
#   vm_harness.sh OUTDIR             round trip (one boot)
#   vm_harness.sh --timeout OUTDIR   a command that hangs (one boot)
#   vm_harness.sh --errors OUTDIR    set-up failures (one short boot)
set -uo pipefail
here=$(cd "$(dirname "$0")" && pwd)
vm=$here/run-in-vm
mode=roundtrip
case "${1:-}" in --timeout) mode=timeout; shift ;; --errors) mode=errors; shift ;; esac
out=${1:?usage: vm_harness.sh [--timeout|--errors] OUTDIR}
rm -rf "$out"; mkdir -p "$out"
fail=0 checks=0
check() { # description, command...
  local what=$1; shift
  checks=$((checks + 1))
  if "$@"; then echo "ok   $what"; else echo "FAIL $what"; fail=$((fail + 1)); fi
}
has() { grep -qF -- "$2" "$1" || { echo "  '$2' not in $1:"; sed 's/^/  | /' "$1"; return 1; }; }
secs() { date +%s; }

roundtrip() {
  # A file with every byte value and a name that needs quoting, in a
  # directory with a space: it must arrive and come back bit for bit.
  local d="$out/in dir"
  mkdir -p "$d"
  { for ((i = 0; i < 256; i++)); do printf "\\$(printf '%03o' "$i")"; done
    head -c 100000 /dev/urandom; } >"$d/it's.bin"
  # Arguments that sh would mangle if they were not quoted right.
  local args=('two words' "it's" 'a"b' '$HOME' 'back\slash' $'new\nline' '' '*')
  cat >"$out/guest.sh" <<'EOF'
printf '[%s]\n' "$@"
echo "to stderr" >&2
echo "env: $PRSH_TEST_VAR|$ASAN_OPTIONS"
ip link show vcan1 | grep -q 'UP' && echo "vcan1 up"
cp "$IN" "$VM_OUT/copy.bin"
mkdir -p "$VM_OUT/sub/dir" && echo nested >"$VM_OUT/sub/dir/f.txt"
# left running on purpose: the harness must stop it (TERM, so it can flush)
sh -c 'trap "echo flushed >$VM_OUT/bg.txt; exit 0" TERM; : >/tmp/bg.ready; while :; do sleep 0.1; done' 2>/dev/null &
sleep 1000 &
# wait until its trap is installed (the emulated guest can take longer than
# any fixed sleep to get there); then leave it running
n=0; while [ ! -e /tmp/bg.ready ] && [ "$n" -lt 200 ]; do sleep 0.05; n=$((n + 1)); done
printf 'no newline at the end'
exit 42
EOF
  local t0 rc=0
  t0=$(secs)
  ASAN_OPTIONS='a=1 b=2' "$vm" --timeout 60 --vcan 2 --out "$out/got" --with "$d/it's.bin" "$out/guest.sh" \
    --env 'PRSH_TEST_VAR=x y'"'"'z' --env "IN=$d/it's.bin" \
    -- sh "$out/guest.sh" "${args[@]}" >"$out/stdout" 2>"$out/stderr" || rc=$?
  local t1; t1=$(secs)
  { printf '[%s]\n' "${args[@]}"; echo "to stderr"; echo "env: x y'z|a=1 b=2"; echo "vcan1 up"
    printf 'no newline at the end'; } >"$out/stdout.want"
  check "exit status of the guest command (42) passed back" test "$rc" = 42
  check "stdout+stderr byte-exact, incl. quoting of 8 awkward arguments and no final newline" \
    cmp "$out/stdout.want" "$out/stdout"
  check "a 100 kB binary file in with --with and back through --out, bit for bit" \
    cmp "$d/it's.bin" "$out/got/copy.bin"
  check "nested directories of \$VM_OUT come back" test "$(cat "$out/got/sub/dir/f.txt" 2>&1)" = nested
  check "a process left running got SIGTERM and could write its file" test "$(cat "$out/got/bg.txt" 2>&1)" = flushed
  check "a leftover 'sleep 1000' did not hold the run up (took $((t1 - t0)) s)" test $((t1 - t0)) -lt 90
  check "the timing line is printed" has "$out/stderr" "boot+modules+vcan"
  grep 'run-in-vm:' "$out/stderr" | sed 's/^/  /'
}

hang() {
  cat >"$out/guest.sh" <<'EOF'
echo started
echo partial >"$VM_OUT/partial.txt"
sleep 600
echo "not reached"
EOF
  local t0 t1 rc=0
  t0=$(secs)
  "$vm" --timeout 5 --out "$out/got" --with "$out/guest.sh" -- sh "$out/guest.sh" >"$out/stdout" 2>"$out/stderr" || rc=$?
  t1=$(secs)
  check "a command past --timeout exits 124" test "$rc" = 124
  check "and says so" has "$out/stderr" "did not finish within --timeout 5 s"
  check "its output up to the kill still comes back" test "$(cat "$out/stdout")" = started
  check "and its files" test "$(cat "$out/got/partial.txt" 2>&1)" = partial
  check "within boot + 5 s + margin (took $((t1 - t0)) s)" test $((t1 - t0)) -lt 100
}

errors() {
  local rc t0 t1 kdir pkg
  expect() { # name, want-in-stderr, max seconds, run-in-vm args...
    local name=$1 want=$2 max=$3; shift 3
    rc=0; t0=$(secs)
    "$@" >"$out/$name.out" 2>"$out/$name.err" </dev/null || rc=$?
    t1=$(secs)
    check "$name: exit 125" test "$rc" = 125
    check "$name: message '$want'" has "$out/$name.err" "$want"
    check "$name: within $max s (took $((t1 - t0)) s)" test $((t1 - t0)) -le "$max"
  }
  expect no-command "no command given" 5 "$vm" --
  expect missing-with "--with /nonexistent/prsh-file: no such file" 5 "$vm" --with /nonexistent/prsh-file -- true
  expect unknown-module "module 'no-such-module' is not in" 5 "$vm" --modules no-such-module -- true
  # No network: apt cannot connect (a proxy on a closed local port), the
  # cache is empty. Must fail at once, naming the package and the way out.
  expect offline "cannot fetch the kernel package" 60 env PRSH_VM_CACHE="$out/empty-cache" \
    PRSH_VM_APT_OPTS="-o Acquire::http::Proxy=http://127.0.0.1:9 -o Acquire::https::Proxy=http://127.0.0.1:9 -o Acquire::Retries=0" \
    "$vm" --fetch
  check "offline: says how to supply the .deb by hand" has "$out/offline.err" "PRSH_VM_KERNEL_DEB"
  # A binary whose shared library is missing on the host: named, not shipped broken.
  echo 'int vmh_x(void) { return 0; }' >"$out/x.c"
  echo 'int vmh_x(void); int main(void) { return vmh_x(); }' >"$out/m.c"
  cc -shared -fPIC -o "$out/libvmhx.so" "$out/x.c" && cc -o "$out/needs-lib" "$out/m.c" -L"$out" -lvmhx
  expect missing-lib "needs libvmhx.so, which ldd cannot find" 5 "$vm" --with "$out/needs-lib" -- true
  expect bad-deb "is not a readable .deb" 5 env PRSH_VM_KERNEL_DEB="$out/nothing.deb" "$vm" --fetch

  # A module that the guest kernel refuses: a copy of the cache with a
  # corrupt vcan.ko. The guest must report which module and why.
  kdir=$("$vm" --fetch) || { check "kernel cache available" false; return; }
  pkg=$(basename "$kdir")
  mkdir -p "$out/bad-cache"
  cp -r "$kdir" "$out/bad-cache/$pkg"
  head -c 4096 /dev/zero >"$out/bad-cache/$pkg/modules/vcan.ko"
  expect bad-module "guest set-up failed: insmod vcan.ko" 120 \
    env PRSH_VM_CACHE="$out/bad-cache" PRSH_VM_KERNEL_PKG="$pkg" "$vm" -- true
  # A kernel image qemu cannot boot: qemu ends, run-in-vm says so.
  head -c 65536 /dev/urandom >"$out/bad-cache/$pkg/vmlinuz"
  rm -f "$out/bad-cache/$pkg/vmlinux"
  expect bad-kernel "qemu exited while waiting for the guest to boot" 30 \
    env PRSH_VM_CACHE="$out/bad-cache" PRSH_VM_KERNEL_PKG="$pkg" "$vm" -- true
  # A boot that cannot finish in time is cut off, and qemu with it.
  expect boot-timeout "timed out after 1s waiting for the guest to boot" 15 "$vm" --boot-timeout 1 -- true
}

case $mode in roundtrip) roundtrip ;; timeout) hang ;; errors) errors ;; esac
echo "$((checks - fail)) passed, $fail failed"
((fail == 0))
