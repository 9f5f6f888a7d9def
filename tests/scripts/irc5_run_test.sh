#!/usr/bin/env bash
# tcss-irc5 --run: one second of the estop program as the controller-bus peer on a private
# sim bus; the recorded set points are both arms' frames every 4 ms with consecutive Seq,
# the right arm (the program's) moving, the left arm (no program) holding its start pose.
# Usage: irc5_run_test.sh SRC_DIR BUILD_DIR
set -euo pipefail
src=$1; build=$2; irc5=$build/bin/tcss-irc5
work=$(mktemp -d)
bus="irc5run$$"
trap 'rm -rf "$work"; rm -f "/dev/shm/tcss-bus-$bus"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
cd "$src"

rc=0
"$irc5" --run tasks/estop_button.mod --transport sim --iface "$bus" --priority 0 \
  --duration-s 1 --record "$work/rec.csv" > "$work/out.txt" 2> "$work/err.txt" || rc=$?
[ "$rc" = 0 ] || fail "--run exited $rc: $(cat "$work/err.txt")"
grep -q '^tcss-irc5: 500 set-point frames sent, 0 failures' "$work/out.txt" ||
  fail "frame counters: $(tail -1 "$work/out.txt")"
[ "$(head -1 "$work/rec.csv")" = "seq,arm,flags,q0,q1,q2,q3,q4,q5,q6,qd0,qd1,qd2,qd3,qd4,qd5,qd6" ] ||
  fail "CSV header"
awk -F, 'NR > 1 {
    if ($2 == 0) { n0++; if ($1 != n0 - 1) bad = "left seq " $1; if (NR == 2) l = $4 $5 $6 $7 $8 $9 $10;
                   else if ($4 $5 $6 $7 $8 $9 $10 != l) bad = "left arm moved" }
    if ($2 == 1) { n1++; if ($1 != n1 - 1) bad = "right seq " $1; if (n1 == 1) r = $4 $5 $6 $7 $8 $9 $10;
                   else if ($4 $5 $6 $7 $8 $9 $10 != r) moved = 1 }
  }
  END {
    if (bad != "") { print bad; exit 1 }
    if (n0 != 250 || n1 != 250) { print "rows " n0 " " n1; exit 1 }
    if (!moved) { print "right arm did not move"; exit 1 }
  }' "$work/rec.csv" || fail "recorded set points"
echo "irc5_run_test: all checks passed"
