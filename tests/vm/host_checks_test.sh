#!/usr/bin/env bash
# Feeds synthetic serial logs to the host-side checks of the vcan VM (tests/vm/host.d/) and
# expects PASS for good captures and FAIL for wrong, missing or reordered ones. Runs on the
# host under ctest (no VM needed).
#   bash tests/vm/host_checks_test.sh SRC_DIR
set -uo pipefail
src=${1:?source dir}
check="$src/tests/vm/host.d/20-candump.sh"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0

expect() {  # expect STATUS NAME LOG_CONTENT
  printf '%b' "$3" >"$tmp/log"
  local got
  got=$(bash "$check" "$tmp/log" | awk '$1 == "TCSS-RESULT" { print $3; exit }')
  if [ "$got" = "$1" ]; then echo "ok   $2"; else echo "FAIL $2: got '$got', want $1"; failures=$((failures + 1)); fi
}

good1='TCSS-DATA candump (1700000000.000100) vcan0 123#DEADBEEF'
good2='TCSS-DATA candump (1700000000.000200) vcan0 123##5112233'
expect PASS "FDF-marked FD line" "boot\n$good1\n$good2\nTCSS-VM-DONE\n"
expect PASS "BRS-only FD line, CRLF endings" "$good1\r\nTCSS-DATA candump (1700000000.000200) vcan0 123##1112233\r\n"
expect FAIL "no capture" "TCSS-VM-DONE\n"
expect FAIL "one line missing" "$good1\n"
expect FAIL "wrong payload" "TCSS-DATA candump (1700000000.000100) vcan0 123#DEADBEEE\n$good2\n"
expect FAIL "classical where FD expected" "$good1\nTCSS-DATA candump (1700000000.000200) vcan0 123#112233\n"
expect FAIL "wrong interface" "TCSS-DATA candump (1700000000.000100) vcan1 123#DEADBEEF\n$good2\n"
expect FAIL "time going backwards" "TCSS-DATA candump (1700000001.000100) vcan0 123#DEADBEEF\n$good2\n"
expect FAIL "extra line" "$good1\n$good2\n$good2\n"
[ $failures -eq 0 ] && echo "host checks: all cases behave" || echo "host checks: $failures case(s) wrong"
exit $((failures != 0))
