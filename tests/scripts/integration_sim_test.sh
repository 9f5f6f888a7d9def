#!/usr/bin/env bash
# Integration: firmware + emulated main computer + emulated axes computer + simulated sensor
# boards as processes on the sim transport. Every set point the controller sent must reach the
# axes computer unmodified and in order, none lost without being counted (pass-through, eqs.
# 5.6-5.7); the sensor bus
# carries the boards' traffic, every board is heard and the empty cell gives no obstacle point.
# Usage: integration_sim_test.sh SRC_DIR BUILD_DIR
set -euo pipefail
src=$1; build=$2; bin=$build/bin
work=$(mktemp -d)
pids=()
trap 'kill "${pids[@]}" 2>/dev/null || true; rm -rf "$work"; for b in s c a; do rm -f /dev/shm/tcss-bus-it$$-$b; done' EXIT
sensor=it$$-s controller=it$$-c axes=it$$-a
# The property under test is the data path, so the stream timeouts are set wide: a stalled
# shared machine must not turn this into a test of the safety reaction (tested on the fake
# clock in supervisor_test).
# The peers run until they are stopped, after the firmware's last tick: a firmware slow to
# start must not outlive them.
"$bin/tcss-sim-axes" --transport sim --iface $axes --duration-s 0 --record "$work/axes.csv" \
  > "$work/axes.out" 2>&1 &
axes_pid=$!; pids+=($axes_pid)
"$bin/tcss-sim-boards" --transport sim --iface $sensor --axes-bus $axes --duration-s 0 \
  --cell "$src/config/cell/default.toml" --robot "$src/config/robot/yumi.toml" \
  > "$work/boards.out" 2>&1 &
boards_pid=$!; pids+=($boards_pid)
"$bin/tcss-firmware" --transport sim --sensor-bus $sensor --controller-bus $controller \
  --axes-bus $axes --duration-s 4 --stale-after-ms 500 --lost-after-ms 1000 \
  --board-stale-after-ms 500 --board-lost-after-ms 3000 --out "$work/fw" \
  --robot "$src/config/robot/yumi.toml" --cell "$src/config/cell/default.toml" \
  --quiet --ready-file "$work/fw.ready" > "$work/fw.out" 2>&1 &
fw_pid=$!; pids+=($fw_pid)
for _ in $(seq 200); do [ -e "$work/fw.ready" ] && break; sleep 0.05; done
[ -e "$work/fw.ready" ] || { echo "the firmware did not become ready"; cat "$work/fw.out"; exit 1; }
"$bin/tcss-sim-controller" --transport sim --iface $controller --duration-s 2.5 \
  --record "$work/ctl.csv" > "$work/ctl.out" 2>&1
wait $fw_pid || { echo "firmware failed"; cat "$work/fw.out"; exit 1; }
kill -TERM $axes_pid $boards_pid 2>/dev/null || true
wait $axes_pid || { echo "axes computer failed"; cat "$work/axes.out"; exit 1; }
wait $boards_pid || { echo "sensor boards failed"; cat "$work/boards.out"; exit 1; }
cat "$work/ctl.out" "$work/axes.out" "$work/boards.out"
/usr/bin/python3 - "$work" <<'PY'
import csv, json, sys
work = sys.argv[1]
def rows(name):
    with open(f"{work}/{name}") as f:
        return [r for r in csv.reader(f)][1:]
sent = rows("ctl.csv")
recv = rows("axes.csv")
key = lambda r: (r[0], r[1], tuple(r[3:]))
forwarded = [r for r in recv if int(r[2]) & 1 == 0]   # flag bit 0 = hold
held = len(recv) - len(forwarded)
# 2.5 s of 4 ms ticks, both arms: the controller catches up after a late wake-up, so it sends
# every set point of its trajectory.
assert len(sent) == 2 * 625, f"controller sent {len(sent)} set points, not 1250"
summary = json.load(open(f"{work}/fw/summary.json"))
assert summary["bus"] == "sim"
assert summary["log"]["frames_lost"] == 0, summary["log"]  # the counts below rely on it
ctl = summary["frames"]["controller"]
assert ctl["crc_errors"] == 0 and ctl["counter_errors"] == 0, ctl
# Forwarded in order and unmodified; only a stall longer than the firmware's per-tick queue
# (256 ms) may drop some, and then each is counted in `dropped`.
unmatched = 0
for arm in "01":
    s = [key(r) for r in sent if r[1] == arm]
    f = [key(r) for r in forwarded if r[1] == arm]
    i = 0
    for k, b in enumerate(f):
        while i < len(s) and s[i] != b:
            i += 1
        assert i < len(s), f"arm {arm}: forwarded set point {k} {b[:2]} was not sent, or not in order"
        i += 1
    unmatched += len(s) - len(f)
# What was not forwarded is what the firmware counts: set points beyond its per-tick queue
# (controller bus: a burst after a stall of more than 256 ms) and set points the axes bus refused
# (axes bus, beside its feedback frames' drops). A stall may cost some, never most.
axes_tx_dropped = (summary["frames"]["axes"]["dropped"] - summary["frames"]["axes"]["ring_full"]
                   - summary["frames"]["axes"]["transport_overflows"])
assert ctl["ring_full"] == 0 and ctl["transport_overflows"] == 0, ctl
assert unmatched == ctl["dropped"] + axes_tx_dropped, (unmatched, ctl, summary["frames"]["axes"])
assert unmatched <= len(sent) // 10, f"{unmatched} of {len(sent)} set points not forwarded"
assert summary["setpoints_forwarded"] == len(sent) - unmatched, summary["setpoints_forwarded"]
if unmatched:
    print(f"integration: {unmatched} set points dropped after a stall, all counted")
# python-can (Debian's python3-can) reads the firmware's candump log; its frame counts per ID
# must match the firmware's own summary.
import can
per_id = {}
for msg in can.CanutilsLogReader(f"{work}/fw/frames.log"):
    per_id[msg.arbitration_id] = per_id.get(msg.arbitration_id, 0) + 1
axes = summary["frames"]["axes"]
# Every frame received is in the log: the cycle took it (rx), the full ring dropped it
# (ring_full), or it came after the last tick took its inputs (unread).
received = lambda c: c["rx"] + c["ring_full"] + c["unread"]
assert per_id.get(0x100, 0) + per_id.get(0x101, 0) == received(ctl), (per_id, ctl)
assert per_id.get(0x080, 0) + per_id.get(0x081, 0) == axes["tx"], (per_id, axes)
# The axes computer's feedback keeps coming after the last tick: that part is unread.
assert per_id.get(0x090, 0) + per_id.get(0x091, 0) == received(axes), (per_id, axes)
sensor = summary["frames"]["sensor"]
board_frames = sum(n for i, n in per_id.items() if 0x300 <= i < 0x380)
# The boards run on past the firmware's last tick: those frames are unread.
assert board_frames == received(sensor) and sensor["unknown_id"] == 0, (board_frames, sensor)
assert sensor["crc_errors"] == 0 and sensor["counter_errors"] == 0, sensor
sensing = summary["sensing"]
assert sensing["enabled"], sensing
assert sensing["boards_configured"] == 4 and sensing["boards_heard"] == 4, sensing
assert all(b["state"] == "operational" and b["errors"] == 0 for b in sensing["boards"]), sensing
assert sensing["readings"] > 1000, sensing
# The empty cell: every beam hits the bench, an arm or nothing, and the filter explains all.
assert sensing["obstacle_points"] == 0, sensing
# (controller_lost is expected: the controller stops before the firmware does.)
assert all(f["fault"] != "sensor_lost" for f in summary["faults"]), summary["faults"]
assert sensing["max_danger_ticks"] == [0, 0], sensing
assert summary["log"]["frames_lost"] == 0, summary["log"]
assert summary["log"]["frames_written"] == sum(per_id.values()), (summary["log"], per_id)
print(f"integration: python-can read {sum(per_id.values())} frames of the firmware's log; "
      f"counts per ID match summary.json")
print(f"integration: sensor bus {sensor['rx']} frames, {sensing['boards_heard']} boards heard, "
      f"{sensing['readings']} readings, {sensing['obstacle_points']} obstacle points")
print(f"integration: {len(sent)} set points sent, {len(forwarded)} forwarded unmodified and in "
      f"order ({held} hold frames after the controller stopped)")
PY
