#!/usr/bin/env bash
# run_fuzz.sh [seconds] — builds tests/can/fuzz_can.c with clang's libFuzzer
# and ASan/UBSan and runs it for a bounded time (default 30 s) from a seed
# corpus of valid frames and log lines. Exit status non-zero on any crash,
# sanitizer report or broken invariant (the reproducer is left in $out).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
secs=${1:-30}
out=${FUZZ_OUT:-$root/build-fuzz}
command -v clang >/dev/null || { echo "run_fuzz.sh: clang not installed (Debian: clang libclang-rt-14-dev)" >&2; exit 1; }
mkdir -p "$out/corpus"
src="describe.c can_frame.c vbus.c socketcan.c sdo_client.c sdo_value.c emcy.c pdo.c od.c cia402.c master.c sdo_master.c"
clang -std=c11 -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE -g -O1 -fsanitize=fuzzer,address,undefined \
  -fno-sanitize-recover=all -I"$root/src/can" -I"$root/src/core" \
  "$here/fuzz_can.c" $(for f in $src; do echo "$root/src/can/$f"; done) "$root/src/core/error.c" -lm -o "$out/fuzz_can"
# seeds: one of each kind (first byte picks the decoder)
printf '\x00\x01\x08\x41\x00\x20\x00\x08\x00\x00\x00\x08\x00ABCDEFG\x08\x1dH\x00\x00\x00\x00\x00\x00' > "$out/corpus/sdo_client"
printf '\x01\x08\x21\x01\x20\x00\x08\x00\x00\x00\x08\x00ABCDEFG\x08\x1dH\x00\x00\x00\x00\x00\x00\x08\x40\x01\x20\x00\x00\x00\x00\x00\x08\x60' > "$out/corpus/sdo_server"
printf '\x02\x08\x11\x86\x21\x00\x00\x00\x00\x00\x02\x10\x21\x06\x37\x16\x00\x00\x01\x00\x37\x16' > "$out/corpus/emcy_pdo"
printf '\x03(1436509052.249713) can0 123#DEADBEEF\n' > "$out/corpus/candump"
printf '\x04(0000000012.000002) vcan0 12345678#R\n' > "$out/corpus/candump_rtr"
printf '\x05\x05\xFF\xFF\xFF\x7F' > "$out/corpus/sdo_value"
cd "$out"
"$out/fuzz_can" -max_total_time="$secs" -max_len=512 -timeout=5 -print_final_stats=1 "$out/corpus" 2>&1 | tail -n 15
