#!/usr/bin/env bash
# make run: a closed-loop scenario (docs/scenarios.md), by default the dual-arm tray task with two
# people approaching, in real time: tcss-firmware as its own process and the simulated world
# (emulated IRC5, IR boards, people, axes computer) in tcss-scenario, on vcan0..vcan2 when those
# interfaces exist, else on the sim transport. Writes out/<scenario>/ and prints a summary.
#   scripts/run.sh [--build DIR] [--scenario FILE] [--mode realtime|lockstep]
#                  [--transport auto|sim|socketcan] [--out DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
build=build scenario=scenarios/default.toml mode=realtime transport=auto out=out
while [ $# -gt 0 ]; do
  case $1 in
    --build) build=$2; shift 2 ;;
    --scenario) scenario=$2; shift 2 ;;
    --mode) mode=$2; shift 2 ;;
    --transport) transport=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    -h|--help) sed -n '2,7p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "run.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
bin=$build/bin
for b in tcss-scenario tcss-firmware; do
  [ -x "$bin/$b" ] || { echo "run.sh: $bin/$b missing; run make build" >&2; exit 1; }
done
[ -f "$scenario" ] || { echo "run.sh: no scenario file $scenario" >&2; exit 2; }
if [ "$mode" = realtime ] && [ "$transport" = auto ]; then
  if [ -e /sys/class/net/vcan0 ] && [ -e /sys/class/net/vcan1 ] && [ -e /sys/class/net/vcan2 ]; then
    transport=socketcan
  else
    transport=sim
    echo "run: no vcan0..vcan2 here; using the sim transport (docs/sim-transport.md)"
  fi
fi
args=(--mode "$mode" --out "$out")
[ "$mode" = realtime ] && args+=(--transport "$transport")
set +e
"$bin/tcss-scenario" "${args[@]}" "$scenario"
rc=$?
set -e
name=$(sed -n 's/^name *= *"\(.*\)".*/\1/p' "$scenario" | head -n 1)
dir=$out/$name
[ -f "$dir/summary.json" ] || exit "$rc"
ln -sfn "$name" "$out/latest"
if [ -x /usr/bin/python3 ]; then
  /usr/bin/python3 scripts/summary.py "$dir/summary.json" || true
fi
echo "run: outputs in $dir/ (frames.log, trace.csv, summary.json$( [ -f "$dir/report.html" ] && echo ", report.html"))"
exit "$rc"
