#!/usr/bin/env bash
# run_fuzz_readers.sh [seconds] — builds tests/fuzz/fuzz_readers.c with
# clang's libFuzzer and ASan/UBSan and runs it for a bounded time (default
# 30 s) over the log CSV and profile CSV readers, from a seed corpus of the
# fixtures in tests/sim/fixtures and hand-written malformed files. Exit
# status non-zero on any crash, sanitizer report or broken invariant (the
# reproducer is left in $out).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
secs=${1:-30}
out=${FUZZ_OUT:-$root/build-fuzz}/readers
command -v clang >/dev/null || { echo "run_fuzz_readers.sh: clang not installed (Debian: clang libclang-rt-14-dev)" >&2; exit 1; }
mkdir -p "$out/corpus"
src="src/sim/log.c src/sim/log_csv.c src/sim/log_schema.c src/sim/text_lines.c src/sim/profile.c src/sim/profile_csv.c src/core/error.c src/core/params.c"
clang -std=c11 -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE -D_GNU_SOURCE -g -O1 -fsanitize=fuzzer,address,undefined \
  -fno-sanitize-recover=all -I"$root/src/sim" -I"$root/src/core" \
  "$here/fuzz_readers.c" $(for f in $src; do echo "$root/$f"; done) -lm -o "$out/fuzz_readers"
# seeds: byte 0 picks the reader (even: log, odd: profile), the rest is the file
i=0
for f in "$root"/tests/sim/fixtures/*.csv; do
  { printf '\x00'; head -c 20000 "$f"; } > "$out/corpus/log_fixture_$i"
  { printf '\x01'; head -c 20000 "$f"; } > "$out/corpus/profile_fixture_$i"
  i=$((i + 1))
done
seed() { printf "$2" > "$out/corpus/$1"; }
seed log_ok '\x00# prsh-log 1, 4 header lines\n# meta note = a\\x01b\\n\n# units: s,m\nt,x\n0,0.1\n1e-3,NaN\n2e-3,-Inf\n'
seed log_ragged '\x00t,x\n0,1,2\n1\n'
seed log_bad_escape '\x00# meta k = \\q\n# units: s\nt\n0\n'
seed log_units_count '\x00# units: s,m,rad\nt,x\n0,1\n'
seed log_nul '\x00t,x\n0,\x001\n'
seed log_crlf_bom '\x00\xef\xbb\xbft,x\r\n0,1\r\n'
seed log_dup '\x00t,t\n0,1\n'
seed log_range '\x001e999,x\nt,x\n1e999,1\n'
seed log_old_rig '\x00# meta source = rig\nt,s_1,s_2,s_3,pz\n0,0,0,0,0.077\n'
seed prof_ok '\x01t,pz [m],psi,theta\n0,0.077,0,0\n0.5,0.0772,0.001,0\n'
seed prof_joint '\x01t,s_cmd_1,s_cmd_2,s_cmd_3,s_1,s_2,s_3\n0,0,0,0,0,0,0\n1,1e-4,1e-4,1e-4,0,0,0\n'
seed prof_dup '\x01t,pz,psi,theta,pz_cmd,pz_cmd,psi_cmd,theta_cmd\n0,0,0,0,0,0,0,0\n'
seed prof_back '\x01t,pz,psi,theta\n1,0,0,0\n0.5,0,0,0\n'
seed prof_lead '\x01t,pz,psi,theta\n  # x\n\f\n0,0,0,0\n'
seed prof_empty_name '\x01t,,pz,psi,theta\n0,0,0,0,0\n'
cd "$out"
"$out/fuzz_readers" -max_total_time="$secs" -max_len=8192 -timeout=5 -rss_limit_mb=2048 -print_final_stats=1 "$out/corpus" 2>&1 | tail -n 15
