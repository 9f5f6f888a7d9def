#!/bin/sh
# Runs every test step of the vcan VM: each /tcss/guest.d/*.sh in name order, in its own shell
# with the helpers of guest-lib.sh loaded and a time limit (TCSS_STEP_TIMEOUT_S, default 60,
# or a "# timeout: N" line in the step). A step prints TCSS-RESULT lines of its own through
# tcss_result; the runner adds "step.<name>" PASS or FAIL from its exit code, so a crashed step
# is never silent. To add a test, drop a new NN-name.sh into tests/vm/guest.d/ and list the
# result names it must produce in tests/vm/expected-results.txt.
. /tcss/guest-lib.sh
cd /tmp || exit 1
for step in /tcss/guest.d/*.sh; do
  [ -f "$step" ] || continue
  name=$(basename "$step" .sh)
  name=${name#[0-9][0-9]-}
  limit=$(sed -n 's/^# timeout: *\([0-9][0-9]*\).*/\1/p' "$step" | head -n 1)
  limit=${limit:-${TCSS_STEP_TIMEOUT_S:-60}}
  echo "TCSS-STEP $name (limit ${limit} s)"
  start=$(cut -d' ' -f1 /proc/uptime)
  timeout "$limit" sh -c '. /tcss/guest-lib.sh; . "$1"' step "$step"
  rc=$?
  end=$(cut -d' ' -f1 /proc/uptime)
  took=$(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.1f", b - a }')
  if [ $rc -eq 0 ]; then
    tcss_result "step.$name" PASS "exit 0 in ${took} s"
  elif [ $rc -eq 143 ] || [ $rc -eq 124 ]; then
    tcss_result "step.$name" FAIL "timed out after ${limit} s"
  else
    tcss_result "step.$name" FAIL "exit $rc after ${took} s"
  fi
done
