#!/usr/bin/env bash
# make jitter, short: one A/B round pair per condition (idle and under stress-ng), 1 s segments,
# then the report's completeness and self-consistency check (counts add up, every percentile
# present and ordered, ratios consistent), and that the tcss segments did the default
# scenario's work: sensing and the QP control stage attached, the IR boards' readings reaching
# set points, the tray task's set points forwarded. Never a timing threshold.
# Usage: jitter_test.sh SRC_DIR BUILD_DIR
set -euo pipefail
src=$1; build=$2
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
bash "$src/scripts/jitter.sh" --build "$build" --out "$work/jitter" --duration 2 --rounds 2 \
  > "$work/run.out" 2>&1 || { cat "$work/run.out"; exit 1; }
cat "$work/jitter/report.txt"
/usr/bin/python3 "$src/scripts/jitter_report.py" --check "$work/jitter/report.json"
/usr/bin/python3 - "$work/jitter/report.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
assert r["config"]["scenario"].endswith("default.toml"), r["config"]
for cond, c in r["conditions"].items():
    t = c["tcss"]
    assert t["firmware"] == "sensing, control qp", (cond, t["firmware"])
    assert t["sensor_latency_us"]["counts"]["matched"] > 0, (cond, t["sensor_latency_us"])
    assert t["setpoint_latency_us"]["counts"]["sent_in_window"] > 0, (cond, t["setpoint_latency_us"])
PY
# The check itself must be able to fail: a report whose counts do not add up is refused.
/usr/bin/python3 - "$work/jitter/report.json" "$work/broken.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
r["conditions"]["idle"]["tcss"]["wakeup_latency_us"]["samples"] += 1
r["conditions"]["idle"]["ratio_tcss_to_cyclictest"]["p99"] = -1
r["conditions"]["idle"]["tcss"]["sensor_latency_us"]["counts"]["unmatched"] += 1
json.dump(r, open(sys.argv[2], "w"))
PY
cp "$work/jitter/report.txt" "$work/jitter/jitter.png" "$work/"
if /usr/bin/python3 "$src/scripts/jitter_report.py" --check "$work/broken.json" > "$work/broken.out"; then
  echo "the check accepted a broken report"; exit 1
fi
grep -q "histogram sums" "$work/broken.out" && grep -q "ratio p99" "$work/broken.out" &&
  grep -q "sensor readings" "$work/broken.out"
echo "jitter: short A/B report complete and self-consistent; a broken one is refused"
