#!/usr/bin/env bash
# make jitter: timing-jitter report of the firmware's real 4 ms cycle against cyclictest.
#   scripts/jitter.sh [--build DIR] [--out DIR] [--duration S] [--rounds N] [--priority P]
#                     [--no-load] [--transport sim|socketcan] [--scenario FILE]
# For each condition (idle, then under stress-ng load) it alternates A/B/A/B...: A = the
# firmware's rx, control and telemetry tasks (tcss-jitter: the real runtime and cycle with
# sensing and the control stage) doing the scenario's work (default scenarios/default.toml):
# tcss-irc5 running its task programs on the controller bus, tcss-sim-boards with its people
# and tcss-sim-axes; B = cyclictest with the same period, SCHED_FIFO priority and mlockall.
# Each tool runs --duration seconds per condition in total, split into --rounds segments.
# Writes OUT/report.json, OUT/report.txt, OUT/jitter.png (docs/timing.md).
set -euo pipefail
cd "$(dirname "$0")/.."
build=build out="" duration=${DURATION_S:-10} rounds=2 prio=80 loads="idle load" transport=sim
scenario=scenarios/default.toml
while [ $# -gt 0 ]; do
  case $1 in
    --build) build=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --duration) duration=$2; shift 2 ;;
    --rounds) rounds=$2; shift 2 ;;
    --priority) prio=$2; shift 2 ;;
    --no-load) loads="idle"; shift ;;
    --transport) transport=$2; shift 2 ;;
    --scenario) scenario=$2; shift 2 ;;
    -h|--help) sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "jitter.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
out=${out:-$build/jitter}
bin=$build/bin
for b in tcss-jitter tcss-irc5 tcss-sim-boards tcss-sim-axes; do
  [ -x "$bin/$b" ] || { echo "jitter.sh: $bin/$b missing; run make build" >&2; exit 1; }
done
for t in cyclictest stress-ng; do
  command -v $t >/dev/null || { echo "jitter.sh: $t missing; run make deps (rt-tests, stress-ng)" >&2; exit 1; }
done
/usr/bin/python3 -c 'import matplotlib' 2>/dev/null ||
  { echo "jitter.sh: python3-matplotlib missing; run make deps" >&2; exit 1; }
# Whole seconds per segment (cyclictest -D takes whole seconds), at least 1.
seg=$(awk -v d="$duration" -v r="$rounds" 'BEGIN { s = int(d / r); print (s < 1 ? 1 : s) }')
period_us=4000
# The scenario's robot, cell and task programs (paths relative to the scenario file); its
# people are read by tcss-sim-boards --scenario itself.
scen_paths=$(/usr/bin/python3 - "$scenario" <<'PY'
import os, sys, tomllib
s = tomllib.load(open(sys.argv[1], "rb"))["scenario"]
rel = lambda p: os.path.normpath(os.path.join(os.path.dirname(sys.argv[1]), p))
print(rel(s["robot"]), rel(s["cell"]), *[rel(t) for t in s["tasks"]])
PY
) || { echo "jitter.sh: cannot read the scenario $scenario" >&2; exit 1; }
read -r robot cell tasks <<<"$scen_paths"
# The people's clock: short segments start where the first person walks up (the default
# scenario's operator sets off at 6 s), so the danger field and the QP law have work to do.
people_from=${JITTER_PEOPLE_FROM_S:-$(awk -v s="$seg" 'BEGIN { print (s < 20 ? 5 : 0) }')}
load_cmd=${JITTER_LOAD:-"stress-ng --cpu 2 --vm 1 --vm-bytes 64M --switch 1 --quiet"}

rm -rf "$out"
mkdir -p "$out/segments"
names=jt$$
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  rm -f /dev/shm/tcss-bus-$names-*
}
trap cleanup EXIT INT TERM

run_tcss() {  # run_tcss DIR
  local dir=$1 s=$names-s c=$names-c a=$names-a
  mkdir -p "$dir"
  rm -f /dev/shm/tcss-bus-$names-*
  local peer_s=$((seg + 2))
  "$bin/tcss-sim-axes" --transport "$transport" --iface $a --duration-s $peer_s \
    >"$dir/axes.out" 2>&1 &
  local ax=$!
  pids+=($ax)
  "$bin/tcss-sim-boards" --transport "$transport" --iface $s --axes-bus $a --scenario "$scenario" \
    --people-from-s "$people_from" --duration-s $peer_s >"$dir/boards.out" 2>&1 &
  local bd=$!
  pids+=($bd)
  "$bin/tcss-jitter" --transport "$transport" --sensor-bus $s --controller-bus $c --axes-bus $a \
    --robot "$robot" --cell "$cell" --duration-s "$seg" --priority "$prio" --out "$dir" \
    --ready-file "$dir/.ready" >"$dir/jitter.out" 2>&1 &
  local fw=$!
  for _ in $(seq 200); do [ -e "$dir/.ready" ] && break; sleep 0.05; done
  # shellcheck disable=SC2086 # the task programs are separate words
  "$bin/tcss-irc5" --run $tasks --robot "$robot" --channels can --transport "$transport" \
    --iface $c --duration-s $peer_s >"$dir/irc5.out" 2>&1 &
  local ct=$!
  pids+=($ct)
  wait $fw || { echo "jitter.sh: tcss-jitter failed"; cat "$dir/jitter.out"; exit 1; }
  kill -TERM $ax $bd $ct 2>/dev/null || true
  wait $ax $bd $ct 2>/dev/null || true
  rm -f "$dir/.ready"
}

run_cyclictest() {  # run_cyclictest DIR
  local dir=$1
  mkdir -p "$dir"
  cyclictest -m -p "$prio" -i $period_us -t 1 -D "$seg" -q -h 20000 \
    --json="$dir/cyclictest.json" >"$dir/cyclictest.out" 2>&1
}

echo "jitter: $seg s segments, $rounds rounds per tool and condition ($loads), period ${period_us} us, FIFO $prio -> $out/"
for cond in $loads; do
  load_pid=""
  if [ "$cond" = load ]; then
    total=$(( (seg + 3) * 2 * rounds + 10 ))
    $load_cmd --timeout ${total}s >"$out/segments/stress-ng.out" 2>&1 &
    load_pid=$!
    pids+=($load_pid)
    sleep 1
  fi
  for r in $(seq "$rounds"); do
    echo "jitter: $cond round $r: A tcss"
    run_tcss "$out/segments/$cond-tcss-$r"
    echo "jitter: $cond round $r: B cyclictest"
    run_cyclictest "$out/segments/$cond-cyclictest-$r"
  done
  if [ -n "$load_pid" ]; then
    kill -TERM "$load_pid" 2>/dev/null || true
    wait "$load_pid" 2>/dev/null || true
  fi
done
cat >"$out/segments/config.json" <<EOF
{"period_us": $period_us, "priority": $prio, "segment_s": $seg, "rounds": $rounds,
 "duration_s_per_tool_and_condition": $((seg * rounds)), "conditions": "$(echo $loads)",
 "load_command": "$load_cmd", "transport": "$transport",
 "scenario": "$scenario", "people_from_s": $people_from,
 "kernel": "$(uname -r)", "kernel_version": "$(uname -v)", "cpus": $(nproc),
 "date": "$(date -u +%Y-%m-%dT%H:%M:%SZ)"}
EOF
/usr/bin/python3 scripts/jitter_report.py "$out"
cat "$out/report.txt"
