#!/usr/bin/env bash
# Integration in real time: the emulated IRC5 running a shipped task program (tcss-irc5 --run
# --channels can), the firmware with its control stage and protocol server, the emulated axes
# computer and the simulated sensor boards (empty cell), as processes on the sim transport.
# The task must run to completion through the protocol (activation, transition,
# deactivation answered by the firmware), with no suspension and no firmware fault.
# Usage: protocol_sim_test.sh SRC_DIR BUILD_DIR
set -euo pipefail
src=$1; build=$2; bin=$build/bin
work=$(mktemp -d); trap 'rm -rf "$work"; for b in s c a; do rm -f /dev/shm/tcss-bus-pt$$-$b; done' EXIT
sensor=pt$$-s controller=pt$$-c axes=pt$$-a
"$bin/tcss-sim-axes" --transport sim --iface $axes --duration-s 120 > "$work/axes.out" 2>&1 &
axes_pid=$!
"$bin/tcss-sim-boards" --transport sim --iface $sensor --axes-bus $axes --duration-s 120 \
  --cell "$src/config/cell/default.toml" --robot "$src/config/robot/yumi.toml" \
  > "$work/boards.out" 2>&1 &
boards_pid=$!
# The peers outlive the task (they are stopped when tcss-irc5 is done): a slowed task must
# not lose its protocol partner mid-skill. Wide stream timeouts: a stalled shared machine must not turn this into a test of the
# safety reaction (tested on the fake clock).
"$bin/tcss-firmware" --transport sim --sensor-bus $sensor --controller-bus $controller \
  --axes-bus $axes --duration-s 120 --stale-after-ms 500 --lost-after-ms 2000 \
  --board-stale-after-ms 1000 --board-lost-after-ms 5000 --out "$work/fw" \
  --robot "$src/config/robot/yumi.toml" --cell "$src/config/cell/default.toml" \
  --ready-file "$work/fw.ready" --trace "$work/fw/trace.csv" > "$work/fw.out" 2>&1 &
fw_pid=$!
for _ in $(seq 200); do [ -e "$work/fw.ready" ] && break; sleep 0.05; done
[ -e "$work/fw.ready" ] || { echo "the firmware did not become ready"; cat "$work/fw.out"; exit 1; }
sleep 0.5  # the boards' first frames: no sensor board is stale when the task starts
rc=0
"$bin/tcss-irc5" --run "$src/tasks/estop_button.mod" --channels can --transport sim \
  --duration-s 90 \
  --robot "$src/config/robot/yumi.toml" \
  --iface $controller > "$work/irc5.out" 2>&1 || rc=$?
kill -TERM $fw_pid 2>/dev/null || true
wait $fw_pid || true
kill -TERM $axes_pid $boards_pid 2>/dev/null || true
wait $axes_pid $boards_pid 2>/dev/null || true
cat "$work/irc5.out"
grep -E "control:|faults" "$work/fw.out" || true
[ "$rc" = 0 ] || { echo "FAIL: tcss-irc5 exited $rc"; cat "$work/fw.out"; exit 1; }
grep -q 'skill 1 "222111" start' "$work/irc5.out" || { echo "FAIL: skill 1 not reported"; exit 1; }
grep -q 'skill 2 "333331" start' "$work/irc5.out" || { echo "FAIL: skill 2 not reported"; exit 1; }
grep -q 'PROC main ended' "$work/irc5.out" || { echo "FAIL: the program did not end"; exit 1; }
if ! grep -q ' 0 suspensions' "$work/irc5.out"; then
  # Keep what a diagnosis needs: the firmware's frames.log replays offline (docs/replay.md)
  # and its trace says which ticks saw danger, obstacle points or a stale board.
  keep="$build/Testing/protocol_sim_test.failed"; rm -rf "$keep"; mkdir -p "$keep"
  cp -r "$work"/* "$keep/"
  echo "FAIL: the empty cell suspended the task (artefacts kept in $keep)"
  /usr/bin/python3 - "$work/fw/summary.json" "$work/fw/trace.csv" <<'PY'
import csv, json, sys
s = json.load(open(sys.argv[1]))
print("sensing:", {k: s["sensing"][k] for k in ("obstacle_points", "max_obstacle_points",
      "max_danger_ticks", "no_pose_readings")}, "boards:",
      [(b["board"], b["state"], b["frames_lost"]) for b in s["sensing"]["boards"]])
print("control:", s["control"], "late wake-ups:", s["late_wakeups"],
      "max wake-up latency us:", s["max_wakeup_latency_us"])
rows = [r for r in csv.DictReader(open(sys.argv[2]))
        if float(r["danger_l"]) > 0 or float(r["danger_r"]) > 0 or r["forced_l"] == "1"
        or r["forced_r"] == "1" or r["obstacle_points"] != "0"]
print(len(rows), "ticks with danger, obstacle points or a stale board; the first 20:")
for r in rows[:20]:
    print(" ", {k: r[k] for k in ("tick", "t_due_ns", "danger_l", "danger_r", "csm_l", "csm_r",
          "obstacle_points", "forced_l", "forced_r")})
PY
  exit 1
fi
grep -q 'control: qp' "$work/fw.out" || { echo "FAIL: the firmware did not run the QP law"; cat "$work/fw.out"; exit 1; }
echo "protocol_sim_test: the task ran to completion against the firmware"
