#!/usr/bin/env bash
# The pass-through run: the firmware with its emulated peers (main computer, axes computer, sensor boards)
# as four processes, on vcan0..vcan2 when those interfaces exist, else on the sim transport.
#   scripts/passthrough.sh [--build DIR] [--duration S] [--run NAME] [--transport sim|socketcan]
# Writes out/<run>/frames.log (candump format, all three buses), out/<run>/summary.json and the
# peers' records, and prints the firmware's summary.
set -euo pipefail
cd "$(dirname "$0")/.."
build=build duration=10 run="" transport=""
while [ $# -gt 0 ]; do
  case $1 in
    --build) build=$2; shift 2 ;;
    --duration) duration=$2; shift 2 ;;
    --run) run=$2; shift 2 ;;
    --transport) transport=$2; shift 2 ;;
    -h|--help) sed -n '2,6p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "passthrough.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
bin=$build/bin
for b in tcss-firmware tcss-sim-controller tcss-sim-axes tcss-sim-boards; do
  [ -x "$bin/$b" ] || { echo "passthrough.sh: $bin/$b missing; run make build" >&2; exit 1; }
done
if [ -z "$transport" ]; then
  if [ -e /sys/class/net/vcan0 ] && [ -e /sys/class/net/vcan1 ] && [ -e /sys/class/net/vcan2 ]; then
    transport=socketcan
  else
    transport=sim
  fi
fi
run=${run:-passthrough-$(date +%Y%m%d-%H%M%S)}
out=out/$run
mkdir -p "$out"
ln -sfn "$run" out/latest
echo "run: $run on $transport (vcan0 sensor, vcan1 controller, vcan2 axes), ${duration} s -> $out/"
if [ "$transport" = sim ]; then
  echo "run: no vcan interfaces here; using the sim transport (docs/sim-transport.md)"
fi
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT INT TERM
# The peers are started first and stopped after the firmware, so that it sees a live
# controller and axes computer from its first to its last cycle.
peer_s=$(awk -v d="$duration" 'BEGIN { print d + 1.5 }')
"$bin/tcss-sim-axes" --transport "$transport" --iface vcan2 --duration-s "$peer_s" \
  --record "$out/axes.csv" >"$out/axes.out" 2>&1 &
pids+=($!)
"$bin/tcss-sim-boards" --transport "$transport" --iface vcan0 --axes-bus vcan2 \
  --duration-s "$peer_s" >"$out/boards.out" 2>&1 &
pids+=($!)
set +e
"$bin/tcss-firmware" --transport "$transport" --duration-s "$duration" --out "$out" --run-name "$run" \
  --ready-file "$out/.ready" &
fw=$!
for _ in $(seq 200); do [ -e "$out/.ready" ] && break; sleep 0.05; done
"$bin/tcss-sim-controller" --transport "$transport" --iface vcan1 --duration-s "$peer_s" \
  --record "$out/controller.csv" >"$out/controller.out" 2>&1 &
pids+=($!)
wait $fw
rc=$?
set -e
rm -f "$out/.ready"
# The peers stop cleanly on SIGTERM (their records are written then).
for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
wait "${pids[@]}" 2>/dev/null || true
pids=()
sed 's/^/  /' "$out/controller.out" "$out/axes.out" "$out/boards.out"
echo "run: frames.log $(wc -l <"$out/frames.log" 2>/dev/null || echo 0) lines, summary $out/summary.json"
exit $rc
