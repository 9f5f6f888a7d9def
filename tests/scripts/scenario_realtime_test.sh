#!/usr/bin/env bash
# The default scenario in real time over the sim transport (tcss-firmware as its own process,
# the simulated world in tcss-scenario, each on its own 4 ms wall-clock cycle) against the same
# scenario in lockstep: both complete and run the same skills in the same order on each arm.
# The firmware raises no fault. Timings may differ (this machine's wake-ups are late by up to tens of ms); they are printed,
# not asserted.
set -euo pipefail
SRC=$1
BUILD=$2
BIN=$BUILD/bin/tcss-scenario
OUT=$(mktemp -d)
tag=tcss-rt-$$
cleanup() { rm -rf "$OUT"; rm -f /dev/shm/tcss-bus-$tag-*; }
trap cleanup EXIT

"$BIN" --mode lockstep --no-baselines --quiet --out "$OUT/lockstep" "$SRC/scenarios/default.toml"
set +e
# This shared machine stalls whole processes for up to ~17 ms (docs/timing.md), and longer while
# other tests build or run beside this one: longer than the firmware's 14 ms lost-stream timeout
# for a real-time target. The run uses 50 / 200 ms so that a stall of the world is not a lost
# controller; the firmware's faults are printed either way.
"$BIN" --mode realtime --transport sim --buses "$tag-s,$tag-c,$tag-a" --no-baselines \
  --firmware-args "--stale-after-ms 50 --lost-after-ms 200" \
  --out "$OUT/realtime" "$SRC/scenarios/default.toml"
rc=$?
set -e
test -s "$OUT/realtime/default/summary.json" || { echo "no summary.json (exit $rc)"; exit 1; }
for f in frames.log trace.csv firmware/summary.json; do
  test -s "$OUT/realtime/default/$f" || { echo "realtime: missing $f"; exit 1; }
done
/usr/bin/python3 - "$OUT/lockstep/default/summary.json" "$OUT/realtime/default/summary.json" <<'PY'
import json, sys
ls, rt = (json.load(open(p)) for p in sys.argv[1:3])
problems = []
if rt["mode"] != "realtime" or rt["bus"] != "sim":
    problems.append(f"mode {rt['mode']} bus {rt['bus']}")
for name, s in (("lockstep", ls), ("realtime", rt)):
    if not s["completed"]:
        problems.append(f"{name} did not complete: {s.get('irc5_error', '')}")
def seq(s, arm):
    return [(k["skill"], k["const_type"], k.get("rel_type", "")) for k in s["skills"][arm]]
def ran(s, arm):
    return all(k["start_s"] is not None and k["end_s"] is not None for k in s["skills"][arm])
for arm in ("left", "right"):
    if seq(ls, arm) != seq(rt, arm):
        problems.append(f"{arm}: lockstep skills {seq(ls, arm)} vs realtime {seq(rt, arm)}")
    if not ran(rt, arm) or not ran(ls, arm):
        problems.append(f"{arm}: a skill never started or ended")
if rt["firmware"]["faults"]:
    problems.append(f"firmware faults {[f['fault'] for f in rt['firmware']['faults']]}")
frames = rt["frames"]
if min(frames[b] for b in ("sensor", "controller", "axes")) == 0:
    problems.append(f"a bus carried nothing: {frames}")
print(f"lockstep: completed in {ls['completion_time_s']} s, {ls['suspensions']} suspension(s), "
      f"min distance {ls['min_distance_m']:.3f} m")
print(f"realtime: completed in {rt['completion_time_s']} s, {rt['suspensions']} suspension(s), "
      f"min distance {rt['min_distance_m']:.3f} m, firmware deadline misses "
      f"{rt['deadline_misses']}, world late wake-ups {rt['world']['late_wakeups']}")
for arm in ("left", "right"):
    for a, b in zip(ls["skills"][arm], rt["skills"][arm]):
        print(f"  {arm} skill {a['skill']} {a['const_type']}: lockstep {a['start_s']}-{a['end_s']} s, "
              f"realtime {b['start_s']}-{b['end_s']} s")
fw = rt["firmware"]
print(f"firmware: faults {fw['faults']}, late wake-ups {fw['late_wakeups']}, max wake-up latency "
      f"{fw['max_wakeup_latency_us']} us, world max {rt['world']['max_wakeup_latency_us']} us")
if problems:
    print("FAIL: " + "; ".join(problems))
    sys.exit(1)
PY
test "$rc" -eq 0 || { echo "tcss-scenario --mode realtime exited $rc"; exit 1; }
echo "scenario_realtime_test: ok"
