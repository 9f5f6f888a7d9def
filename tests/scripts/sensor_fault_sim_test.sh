#!/usr/bin/env bash
# Integration: fault injection on the sensor bus. tcss-sim-boards silences board 2 (right arm)
# from 1 s on; the firmware must flag the right arm at maximum danger, then raise sensor_lost
# and hold the right arm, while the left arm's boards stay operational (docs/safety.md).
# Run twice: the fault given on the command line (--silent-board), then as a scenario file's
# [[fault]] table (--scenario, with the people's clock started at 0.5 s: scenario time 1.5 s).
# Usage: sensor_fault_sim_test.sh SRC_DIR BUILD_DIR
set -euo pipefail
src=$1; build=$2; bin=$build/bin
work=$(mktemp -d)
pids=()
trap 'kill "${pids[@]}" 2>/dev/null || true; rm -rf "$work"; for b in s c a; do rm -f /dev/shm/tcss-bus-sf$$-$b; done' EXIT
sensor=sf$$-s controller=sf$$-c axes=sf$$-a
cat > "$work/fault.toml" <<EOF
[scenario]
name = "fault"
duration_s = 5
robot = "$src/config/robot/yumi.toml"
cell = "$src/config/cell/default.toml"
tasks = ["$src/tasks/tray_left.mod"]
[[fault]]
board = 2
from_s = 1.5
to_s = 10.5
EOF
for mode in cli scenario; do
if [ $mode = cli ]; then
  fault_args=(--silent-board 2 --silent-from 1.0 --silent-to 10)
else
  fault_args=(--scenario "$work/fault.toml" --people-from-s 0.5)
fi
rm -rf "$work/fw" "$work/fw.ready"
# The peers run until they are stopped after the firmware's last tick (a firmware slow to
# start must not outlive them).
"$bin/tcss-sim-axes" --transport sim --iface $axes --duration-s 0 > "$work/axes.out" 2>&1 &
axes_pid=$!; pids+=($axes_pid)
"$bin/tcss-sim-boards" --transport sim --iface $sensor --axes-bus $axes --duration-s 0 \
  --robot "$src/config/robot/yumi.toml" --cell "$src/config/cell/default.toml" \
  "${fault_args[@]}" > "$work/boards.out" 2>&1 &
boards_pid=$!; pids+=($boards_pid)
# Stream and board-stale thresholds widened: a stalled shared machine must not look like a
# fault of the other boards; the lost timeout stays at its 1 s default.
"$bin/tcss-firmware" --transport sim --sensor-bus $sensor --controller-bus $controller \
  --axes-bus $axes --duration-s 4 --stale-after-ms 500 --lost-after-ms 1000 \
  --board-stale-after-ms 400 --robot "$src/config/robot/yumi.toml" \
  --cell "$src/config/cell/default.toml" --out "$work/fw" --quiet \
  --ready-file "$work/fw.ready" > "$work/fw.out" 2>&1 &
fw_pid=$!; pids+=($fw_pid)
for _ in $(seq 200); do [ -e "$work/fw.ready" ] && break; sleep 0.05; done
[ -e "$work/fw.ready" ] || { echo "the firmware did not become ready"; cat "$work/fw.out"; exit 1; }
"$bin/tcss-sim-controller" --transport sim --iface $controller --duration-s 4 > "$work/ctl.out" 2>&1
wait $fw_pid || { echo "firmware failed"; cat "$work/fw.out"; exit 1; }
kill -TERM $axes_pid $boards_pid 2>/dev/null || true
wait $axes_pid $boards_pid
pids=()
cat "$work/boards.out"
/usr/bin/python3 - "$work" $mode <<'PY'
import json, sys
s = json.load(open(f"{sys.argv[1]}/fw/summary.json"))
sensing = s["sensing"]
state = {b["board"]: b["state"] for b in sensing["boards"]}
assert state[2] == "lost", state
assert state[0] == "operational" and state[1] == "operational", state  # the left arm's boards
assert any(f["fault"] == "sensor_lost" for f in s["faults"]), s["faults"]
assert sensing["max_danger_ticks"][1] > 0, sensing
assert s["hold_frames"] > 0, s["hold_frames"]
print(f"sensor fault ({sys.argv[2]}): board 2 lost, sensor_lost raised at {[f['t_s'] for f in s['faults'] if f['fault'] == 'sensor_lost'][0]:.2f} s, "
      f"right arm at max danger for {sensing['max_danger_ticks'][1]} ticks, {s['hold_frames']} hold frames")
PY
done
