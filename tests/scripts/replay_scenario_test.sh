#!/usr/bin/env bash
# A lockstep scenario run replays to byte-identical outputs through tcss-replay (docs/replay.md):
# the default scenario (the tray task with two people) runs in tcss-scenario, its frames.log is
# replayed in lockstep with the scenario's robot model and work cell attached (sensing and the
# control stage with its law), and every output frame of the firmware on the controller and
# axes buses must come out again: zero differing, missing or extra frames. The pass-through
# firmware on the same log must differ (the comparison can fail).
# Usage: replay_scenario_test.sh SRC_DIR BUILD_DIR
set -euo pipefail
SRC=$1
BUILD=$2
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
SCEN=$SRC/scenarios/default.toml

"$BUILD/bin/tcss-scenario" --out "$OUT" --quiet --no-baselines "$SCEN"
LOG=$OUT/default/frames.log
test -s "$LOG"

# The scenario's robot and cell, relative to the scenario file's directory.
field() { sed -n "s/^$1 *= *\"\(.*\)\"/\1/p" "$SCEN" | head -1; }
ROBOT=$SRC/scenarios/$(field robot)
CELL=$SRC/scenarios/$(field cell)
LAW=$(field law)
test -f "$ROBOT" && test -f "$CELL" && test -n "$LAW"

MAPS=(--map sensor=sensor --map controller=controller --map axes=axes)
set +e
"$BUILD/bin/tcss-replay" "${MAPS[@]}" --robot "$ROBOT" --cell "$CELL" --law "$LAW" \
  --json "$OUT/replay.json" --outputs "$OUT/produced.log" "$LOG" >"$OUT/replay.txt"
rc=$?
set -e
cat "$OUT/replay.txt"
test "$rc" -eq 0 || { echo "replay exit status $rc, wanted 0 (identical)"; exit 1; }

/usr/bin/python3 - "$OUT/replay.json" "$OUT/default/summary.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
s = json.load(open(sys.argv[2]))
c = r["comparison"]
assert r["result"] == "identical", r["result"]
assert c["differing"] == 0 and c["missing"] == 0 and c["extra"] == 0, c
assert r["firmware"].startswith("sensing, control qp"), r["firmware"]
b = r["buses"]
# The firmware's set points on the axes bus and its protocol answers on the controller bus.
assert b["axes"]["recorded_outputs"] > 0 and b["controller"]["recorded_outputs"] > 0, b
assert b["sensor"]["inputs"] > 0, b
assert c["identical"] == r["frames"]["recorded_outputs"] == r["frames"]["produced_outputs"], r
assert r["frames"]["ignored"] == 0 and r["lines"]["skipped"] == 0, r
assert r["lines"]["read"] == s["frames_logged"], (r["lines"], s["frames_logged"])
# One replay tick per scenario tick (the last inputs may come after the last output).
assert abs(r["ticks"] - s["ticks"]) <= 1, (r["ticks"], s["ticks"])
print("replay_scenario_test: %d outputs identical over %d ticks" % (c["identical"], r["ticks"]))
PY
# The produced outputs are the log's outputs, line for line.
/usr/bin/python3 - "$LOG" "$OUT/produced.log" <<'PY'
import sys
# Recorded outputs: the lines of the IDs the firmware produced, in time order per bus.
prod = [l.split() for l in open(sys.argv[2])]
ids = {(p[1], p[2].split("#")[0]) for p in prod}
rec = [l.split() for l in open(sys.argv[1])]
rec = [p for p in rec if (p[1], p[2].split("#")[0]) in ids]
key = lambda p: (p[1], p[0])
assert sorted(prod, key=key) == sorted(rec, key=key), "produced outputs differ from the log"
PY

# The pass-through firmware (no sensing, no control) on the same log must not be identical.
set +e
"$BUILD/bin/tcss-replay" "${MAPS[@]}" --quiet --json "$OUT/plain.json" "$LOG"
rc=$?
set -e
test "$rc" -eq 1 || { echo "pass-through replay exit status $rc, wanted 1 (differs)"; exit 1; }
echo "replay_scenario_test: ok"
