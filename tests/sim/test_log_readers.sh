#!/bin/sh
# test_log_readers.sh — other tools read prsh's log CSV as documented in
# README.md ("The CSV file"), and get the very doubles prsh wrote.
#
# The truth is a second file prsh writes next to the log: the bit pattern of
# every value as 16 hex digits (string.pack), compared with what the reader
# parsed (pandas: struct.pack; Octave: num2hex). gnuplot is checked on a sum
# by column name (it plots; it has no bit-exact output to compare).
# usage: test_log_readers.sh PRSH gnuplot|pandas|octave   (exit 77: tool absent)
set -eu
prsh=$1
tool=$2
dir=$(mktemp -d /tmp/prs_log_readers_XXXXXX)
trap 'rm -rf "$dir"' EXIT

"$prsh" -e "
local L = prs.log.new{columns = {'t', 'x', 'motor_1'}, units = {'s', 'm', 'rad'},
  meta = {profile = 'readers test', note = 'a = b, with a comma'}}
local hex = assert(io.open('$dir/bits.txt', 'w'))
local function h(v) return string.format('%016x', string.unpack('<i8', string.pack('<d', v))) end
local awk = {0.0, -0.0, 1/3, 2^-1074, 2^-1022, 1.7976931348623157e308, 1e23, 0.1 + 0.2, -2/3, 123456789012345678}
math.randomseed(5)
local sum = 0
for i = 1, 3000 do
  local v
  if i <= #awk then v = awk[i] else
    repeat v = string.unpack('<d', string.pack('<i8', math.random(math.mininteger, math.maxinteger))) until v == v and math.abs(v) < math.huge
  end
  local m = math.sin(i) * 2.5
  sum = sum + m
  L:append{(i - 1) * 1e-3, v, m}
  hex:write(h(v), ' ', h(m), '\n')
end
hex:close()
L:save('$dir/x.csv')
local s = assert(io.open('$dir/sum.txt', 'w')); s:write(string.format('%.17g', sum)); s:close()
"
hl=$(sed -n '1s/.*, \([0-9]*\) header lines.*/\1/p' "$dir/x.csv")

case "$tool" in
gnuplot)
  command -v gnuplot >/dev/null || exit 77
  got=$(gnuplot -e "set datafile separator comma; stats '$dir/x.csv' using 'motor_1' nooutput; print sprintf('%d %.17g', STATS_records, STATS_sum)" 2>&1)
  want=$(cat "$dir/sum.txt")
  /usr/bin/python3 - "$got" "$want" <<'EOF' || awk -v g="$got" -v w="$want" 'BEGIN { split(g, a, " "); d = a[2] - w; if (a[1] != 3000 || d > 1e-9 || d < -1e-9) { print "gnuplot: " g ", want 3000 " w; exit 1 } }'
import sys
n, s = sys.argv[1].split()
if int(n) != 3000 or abs(float(s) - float(sys.argv[2])) > 1e-9:
    sys.exit("gnuplot read %s, want 3000 rows summing to %s" % (sys.argv[1], sys.argv[2]))
EOF
  ;;
pandas)
  /usr/bin/python3 -c 'import pandas' 2>/dev/null || exit 77
  /usr/bin/python3 - "$dir" <<'EOF'
import struct, sys
import pandas as pd
d = sys.argv[1]
df = pd.read_csv(d + "/x.csv", comment="#", float_precision="round_trip")
assert list(df.columns) == ["t", "x", "motor_1"], list(df.columns)
bits = [l.split() for l in open(d + "/bits.txt")]
h = lambda v: struct.pack(">d", v).hex()
bad = [(i, h(a), b[0]) for i, (a, b) in enumerate(zip(df["x"], bits)) if h(a) != b[0]]
bad += [(i, h(a), b[1]) for i, (a, b) in enumerate(zip(df["motor_1"], bits)) if h(a) != b[1]]
if len(df) != 3000 or bad:
    sys.exit("pandas: %d rows, %d values differ, first %s" % (len(df), len(bad), bad[:3]))
EOF
  ;;
octave)
  command -v octave >/dev/null || exit 77
  octave --no-gui --quiet --no-window-system --eval "
    S = importdata('$dir/x.csv', ',', $hl);
    assert(isequal(S.colheaders, {'t', 'x', 'motor_1'}));
    assert(size(S.data, 1) == 3000);
    f = fopen('$dir/oct.txt', 'w');
    for i = 1:3000, fprintf(f, '%s %s\n', num2hex(S.data(i, 2)), num2hex(S.data(i, 3))); end
    fclose(f);" 2>&1 | grep -v 'execution_exception' || true
  [ -s "$dir/oct.txt" ] || { echo "octave wrote nothing"; exit 1; }
  cmp "$dir/oct.txt" "$dir/bits.txt" || { echo "octave: values differ from what prsh wrote"; diff "$dir/oct.txt" "$dir/bits.txt" | head; exit 1; }
  ;;
*) echo "unknown tool $tool"; exit 2 ;;
esac
echo "$tool reads the log exactly as documented"
