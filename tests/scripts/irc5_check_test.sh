#!/usr/bin/env bash
# tcss-irc5 --check and --dry-run: the shipped task programs pass and list their skills in
# program order; a broken program fails with exit 2 and a file:line:col: prefix; --help works;
# the dry run completes the shipped programs and reports each skill with its times.
# Usage: irc5_check_test.sh SRC_DIR BUILD_DIR
set -euo pipefail
src=$1; build=$2; irc5=$build/bin/tcss-irc5
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
cd "$src"

# --help: exit 0 and a usage line
"$irc5" --help > "$work/help.txt" || fail "--help exited $?"
grep -q '^usage: tcss-irc5 --check PROGRAM' "$work/help.txt" || fail "--help prints no usage"
grep -q -- '--dry-run PROGRAM' "$work/help.txt" || fail "--help has no --dry-run"

# Good programs: exit 0 and exactly the expected skill lines.
expect_ok() {  # expect_ok EXPECTED_FILE PROGRAM...
  local want=$1; shift
  local rc=0
  "$irc5" --check "$@" > "$work/out.txt" 2> "$work/err.txt" || rc=$?
  [ "$rc" = 0 ] || { cat "$work/err.txt"; fail "--check $* exited $rc"; }
  diff -u "$want" "$work/out.txt" || fail "--check $* printed other skills"
}
cat > "$work/pal.txt" <<'OUT'
tasks/palletising.mod: T_ROB_L: skill 1 "222111" (line 23), skill 2 "233333" (line 29), skill 3 "222331" (line 36), skill 4 "233333" (line 45), skill 5 "222111" (line 52)
OUT
expect_ok "$work/pal.txt" tasks/palletising.mod
cat > "$work/estop.txt" <<'OUT'
tasks/estop_button.mod: T_ROB_R: skill 1 "222111" (line 16), skill 2 "333331" (line 23)
OUT
expect_ok "$work/estop.txt" tasks/estop_button.mod
cat > "$work/tray.txt" <<'OUT'
tasks/tray_left.mod: T_ROB_L: skill 1 "222111" (line 26), skill 2 "222331" rel "333333" (line 35), skill 3 "222111" (line 49)
tasks/tray_right.mod: T_ROB_R: skill 1 "222111" (line 26), skill 2 "222331" rel "333333" (line 35), skill 3 "222111" (line 49)
OUT
expect_ok "$work/tray.txt" tasks/tray_left.mod tasks/tray_right.mod
# Two independent single-arm programs check together too (one per arm).
cat "$work/pal.txt" "$work/estop.txt" > "$work/both.txt"
expect_ok "$work/both.txt" tasks/palletising.mod tasks/estop_button.mod

# The dual-arm example of docs/task-language.md checks, with its right-arm twin.
awk '/^## Example: a dual-arm skill/{f=1} f&&/^```$/{n++; next} f&&n==1{print}' \
  docs/task-language.md > "$work/doc_left.mod"
sed 's/MODULE T_ROB_L/MODULE T_ROB_R/; s/150,/-150,/' "$work/doc_left.mod" > "$work/doc_right.mod"
cat > "$work/doc.txt" <<OUT
$work/doc_left.mod: T_ROB_L: skill 1 "222111" (line 9), skill 2 "222331" rel "333333" (line 14)
$work/doc_right.mod: T_ROB_R: skill 1 "222111" (line 9), skill 2 "222331" rel "333333" (line 14)
OUT
expect_ok "$work/doc.txt" "$work/doc_left.mod" "$work/doc_right.mod"

# Bad programs: exit 2, nothing on stdout, one line file:line:col: message on stderr.
expect_error() {  # expect_error PREFIX PROGRAM...
  local prefix=$1; shift
  local rc=0
  "$irc5" --check "$@" > "$work/out.txt" 2> "$work/err.txt" || rc=$?
  [ "$rc" = 2 ] || fail "--check $* exited $rc, expected 2"
  [ ! -s "$work/out.txt" ] || fail "--check $* printed skills despite the error"
  [ "$(wc -l < "$work/err.txt")" = 1 ] || { cat "$work/err.txt"; fail "not one error line"; }
  grep -q "^$prefix" "$work/err.txt" || { cat "$work/err.txt"; fail "expected prefix $prefix"; }
}
sed 's/constType := "233333";/constType := "23x333";/' tasks/palletising.mod > "$work/bad_type.mod"
expect_error "$work/bad_type.mod:29:21: invalid constraint type 'x' for z" "$work/bad_type.mod"
sed 's/MoveL inserted, v50/MoveL insertd, v50/' tasks/palletising.mod > "$work/bad_target.mod"
expect_error "$work/bad_target.mod:33:11: undeclared target 'insertd'; did you mean inserted?" \
  "$work/bad_target.mod"
# The right arm forgets SyncMoveOff: its own check finds the unclosed block first.
grep -v 'SyncMoveOff' tasks/tray_right.mod > "$work/tray_right.mod"
expect_error "$work/tray_right.mod:45:5: WaitSyncTask inside the SyncMoveOn block" \
  tasks/tray_left.mod "$work/tray_right.mod"
# The left arm alone cannot synchronise.
expect_error "tasks/tray_left.mod:32:5: WaitSyncTask synchronises with T_ROB_R" tasks/tray_left.mod
# The first error stops the check: a good program after a bad one is not listed.
expect_error "$work/bad_type.mod:29:21:" "$work/bad_type.mod" tasks/estop_button.mod
expect_error "$work/missing.mod:0:0: cannot open" "$work/missing.mod"

# Usage errors: a program without a mode, CAN channels (not in this build): exit 2.
rc=0; "$irc5" tasks/palletising.mod 2> "$work/err.txt" || rc=$?
[ "$rc" = 2 ] || fail "a program without a mode exited $rc, expected 2"
grep -q 'give --check, --dry-run or --run' "$work/err.txt" || fail "no mode: no hint"
rc=0; "$irc5" --dry-run --channels can tasks/palletising.mod 2> "$work/err.txt" || rc=$?
[ "$rc" = 2 ] || fail "--channels can exited $rc, expected 2"
grep -qx 'tcss-irc5: --channels can needs --run (see tcss-irc5 --help)' "$work/err.txt" ||
  fail "--channels can: wrong message"

# --dry-run: the shipped programs run to completion in virtual time; each skill is reported
# with its types and start/end times, in program order.
rc=0; "$irc5" --dry-run tasks/palletising.mod > "$work/dry.txt" 2> "$work/err.txt" || rc=$?
[ "$rc" = 0 ] || fail "--dry-run palletising exited $rc: $(cat "$work/err.txt")"
grep -o 'skill [0-9] "[0-9]*"' "$work/dry.txt" | tr '\n' ' ' > "$work/skills.txt"
[ "$(cat "$work/skills.txt")" = 'skill 1 "222111" skill 2 "233333" skill 3 "222331" skill 4 "233333" skill 5 "222111" ' ] ||
  fail "--dry-run skills: $(cat "$work/skills.txt")"
[ "$(grep -c ' start [0-9.]* s end [0-9.]* s$' "$work/dry.txt")" = 5 ] || fail "--dry-run: no start/end times"
rc=0; "$irc5" --dry-run tasks/tray_left.mod tasks/tray_right.mod --stop-polls 7:8 \
  > "$work/dry2.txt" 2> "$work/err.txt" || rc=$?
[ "$rc" = 0 ] || fail "--dry-run tray exited $rc: $(cat "$work/err.txt")"
grep -q ' 1 suspensions' "$work/dry2.txt" || fail "--stop-polls did not suspend"
rc=0; "$irc5" --dry-run tasks/tray_left.mod 2> /dev/null || rc=$?
[ "$rc" = 2 ] || fail "--dry-run of one arm of a dual-arm task exited $rc, expected 2"

rc=0; "$irc5" --check 2> /dev/null || rc=$?; [ "$rc" = 2 ] || fail "--check without files: $rc"
rc=0; "$irc5" --frobnicate 2> /dev/null || rc=$?; [ "$rc" = 2 ] || fail "unknown option: $rc"
echo "irc5_check_test: all checks passed"
