#!/usr/bin/env bash
# install_test.sh — `cmake --install` gives a working prsh: binary, Lua
# library found from the installed share/prsh/lua (not the source tree),
# the man page; the installed tree still works after being moved (the
# library is found relative to the executable); and the build-tree binary
# uses the source tree's lua/.  usage: install_test.sh <build dir> <source dir>
set -euo pipefail
build=$1 src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "install_test: FAILED: $*" >&2; exit 1; }

cmake --install "$build" --prefix "$tmp/usr" >/dev/null
p=$tmp/usr/bin/prsh
[ -x "$p" ] || fail "no $p"
[ -f "$tmp/usr/share/man/man1/prsh.1" ] || fail "no man page"
[ -f "$tmp/usr/share/prsh/lua/prs/pretty.lua" ] || fail "no Lua library"
man -l "$tmp/usr/share/man/man1/prsh.1" >/dev/null 2>&1 || [ ! -x /usr/bin/man ] || fail "man page does not render"

q='print(package.searchpath("prs.pretty", package.path))'
got=$(HOME=$tmp "$p" -e "$q")
[ "$got" = "$tmp/usr/share/prsh/lua/prs/pretty.lua" ] || fail "installed prsh loads $got"
got=$(HOME=$tmp "$p" -e 'print(prs.help.text "ik" :match "^m:ik")')
[ "$got" = "m:ik" ] || fail "help from the installed tree: $got"

mv "$tmp/usr" "$tmp/moved"
got=$(HOME=$tmp "$tmp/moved/bin/prsh" -e "$q")
[ "$got" = "$tmp/moved/share/prsh/lua/prs/pretty.lua" ] || fail "moved tree loads $got"

got=$(HOME=$tmp "$build/src/shell/prsh" -e "$q")
[ "$got" = "$(realpath "$src")/lua/prs/pretty.lua" ] || fail "build-tree prsh loads $got"
echo "install_test: ok"
