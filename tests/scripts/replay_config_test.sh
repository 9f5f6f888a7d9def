#!/usr/bin/env bash
# A bench log replays to the recording firmware's outputs only with the recording firmware's
# configuration (docs/replay.md, "The firmware's configuration"): tcss-replay takes the same
# control-stage options as tcss-firmware (--qp-order, --limits, the danger thresholds, gains
# and protocol watchdogs).
#   1. The default scenario with [thresholds], [gains] and [protocol] overrides, run by
#      tcss-scenario, replays identically (exit 0) with the matching options and differs
#      (exit 1) without them.
#   2. The blind-hole scenario's one-sided limit, written as a limits file, replays
#      identically with --limits and differs without it.
#   3. Out-of-range values, an unknown QP order, a missing limits file and control options
#      without --robot/--cell are bad input (exit 2) with a sentence that names the problem.
# Usage: replay_config_test.sh SRC_DIR BUILD_DIR
set -euo pipefail
SRC=$1
BUILD=$2
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
REPLAY=$BUILD/bin/tcss-replay
ROBOT=$SRC/config/robot/yumi.toml
CELL=$SRC/config/cell/default.toml
WIRED=(--map sensor=sensor --map controller=controller --map axes=axes --robot "$ROBOT"
  --cell "$CELL" --law qp --quiet)

# replay EXPECTED_RC LOG ARGS...: runs tcss-replay and checks its exit status.
replay() {
  local want=$1 log=$2
  shift 2
  set +e
  "$REPLAY" "${WIRED[@]}" --json "$OUT/r.json" "$@" "$log" 2>"$OUT/err.txt"
  local rc=$?
  set -e
  if [ "$rc" -ne "$want" ]; then
    echo "tcss-replay $* $log: exit status $rc, wanted $want"
    cat "$OUT/err.txt"
    exit 1
  fi
}

# 1. Thresholds, gains and watchdogs. The scenario's relative paths are made absolute, so that
#    the copy can live in the temporary directory.
sed -e "s|\"\.\./|\"$SRC/|g" -e 's/^name = "default"/name = "tuned"/' "$SRC/scenarios/default.toml" \
  >"$OUT/tuned.toml"
cat >>"$OUT/tuned.toml" <<'EOF'

[thresholds]
cdf_high = 2.5

[gains]
k1 = 0.4
obstacle_memory_ms = 80

[protocol]
poll_timeout_ms = 800
completion_timeout_s = 12
EOF
"$BUILD/bin/tcss-scenario" --out "$OUT" --quiet --no-baselines "$OUT/tuned.toml"
LOG=$OUT/tuned/frames.log
test -s "$LOG"
TUNED=(--cdf-high 2.5 --k1 0.4 --obstacle-memory-ms 80 --poll-timeout-ms 800
  --completion-timeout-s 12)
replay 0 "$LOG" "${TUNED[@]}"
/usr/bin/python3 - "$OUT/r.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
c = r["comparison"]
assert r["result"] == "identical", r["result"]
assert c["identical"] > 1000 and c["differing"] == 0 and c["missing"] == 0 and c["extra"] == 0, c
print("replay_config_test: tuned scenario, %d outputs identical" % c["identical"])
PY
replay 1 "$LOG"
replay 1 "$LOG" --cdf-high 2.5 --obstacle-memory-ms 80 --poll-timeout-ms 800
# The watchdogs and the QP order reach the replayed firmware: a poll timeout shorter than the
# main computer's 100 ms poll period faults at once, and the first-order QP makes other set
# points.
replay 1 "$LOG" "${TUNED[@]}" --poll-timeout-ms 50
/usr/bin/python3 - "$OUT/r.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
assert r["result"] == "differs", r["result"]
PY
replay 1 "$LOG" "${TUNED[@]}" --qp-order first
echo "replay_config_test: without the thresholds and gains, with a 50 ms poll timeout or the" \
  "first-order QP the tuned run's outputs differ"

# 2. The blind-hole scenario's one-sided limit: its [[limit]] table is a limits file.
sed -e "s|\"\.\./|\"$SRC/|g" "$SRC/scenarios/assembly_blind_hole.toml" >"$OUT/hole.toml"
sed -n '/^\[\[limit\]\]/,/^$/p' "$SRC/scenarios/assembly_blind_hole.toml" >"$OUT/limits.toml"
grep -q '^min_m' "$OUT/limits.toml"
"$BUILD/bin/tcss-scenario" --out "$OUT" --quiet --no-baselines "$OUT/hole.toml"
HOLE=$OUT/assembly_blind_hole/frames.log
test -s "$HOLE"
replay 0 "$HOLE" --limits "$OUT/limits.toml"
replay 1 "$HOLE"
echo "replay_config_test: the blind-hole run replays identically with --limits, differs without"

# 3. Bad values are bad input, named.
bad() {
  local expect=$1
  shift
  replay 2 "$LOG" "$@"
  grep -q -- "$expect" "$OUT/err.txt" || {
    echo "tcss-replay $*: wanted '$expect' in:"
    cat "$OUT/err.txt"
    exit 1
  }
}
bad "poll timeout must be at least 1 ms" --poll-timeout-ms 0
bad "poll timeout must be at least 1 ms" --poll-timeout-ms 1e-7
bad "completion timeout" --completion-timeout-s 4000
bad "k1 must be in" --k1 1.5
bad "cdf_low < cdf_mid < cdf_high" --cdf-high 0.5
bad "needs a number" --hysteresis much
bad "qp-order must be first or second" --qp-order third
bad "missing.toml" --limits "$OUT/missing.toml"
# refused EXPECT CMD...: CMD exits 2 and says EXPECT on stderr.
refused() {
  local expect=$1
  shift
  set +e
  "$@" >/dev/null 2>"$OUT/err.txt"
  local rc=$?
  set -e
  test "$rc" -eq 2 && grep -q -- "$expect" "$OUT/err.txt" || {
    echo "$*: exit status $rc, wanted 2 with '$expect'"
    cat "$OUT/err.txt"
    exit 1
  }
}
# A control option without --robot/--cell, and tcss-firmware checks the same values before it
# opens a bus.
refused "need the sensing phase" "$REPLAY" --k1 0.3 "$LOG"
refused "poll timeout must be at least 1 ms" "$BUILD/bin/tcss-firmware" --transport sim \
  --poll-timeout-ms -3
echo "replay_config_test: bad values are refused with a sentence"
