#!/usr/bin/env bash
# make run: a closed-loop scenario (docs/scenarios.md), by default the dual-arm tray task with two
# people approaching, in real time: tcss-firmware as its own process and the simulated world
# (emulated IRC5, IR boards, people, axes computer) in tcss-scenario, on vcan0..vcan2 when those
# interfaces exist, else on the sim transport. Writes out/<scenario>/ and prints a summary.
#   scripts/run.sh [--build DIR] [--scenario FILE] [--mode realtime|lockstep]
#                  [--transport auto|sim|socketcan] [--out DIR] [--firmware-args "..."]
# On a kernel without PREEMPT_RT the firmware's stream timeouts are raised to 20/60 ms (stalls of
# a non-real-time machine are not lost streams); --firmware-args "" keeps the defaults.
set -euo pipefail
cd "$(dirname "$0")/.."
build=build scenario=scenarios/default.toml mode=realtime transport=auto out=out fwargs=unset
while [ $# -gt 0 ]; do
  case $1 in
    --build) build=$2; shift 2 ;;
    --scenario) scenario=$2; shift 2 ;;
    --mode) mode=$2; shift 2 ;;
    --transport) transport=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --firmware-args) fwargs=$2; shift 2 ;;
    -h|--help) sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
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
if [ "$mode" = realtime ]; then
  args+=(--transport "$transport")
  if [ "$fwargs" = unset ]; then
    if [ "$(cat /sys/kernel/realtime 2>/dev/null)" = 1 ]; then
      fwargs=""
    else
      fwargs="--stale-after-ms 20 --lost-after-ms 60"
      echo "run: this kernel is not PREEMPT_RT; firmware stream timeouts raised to 20/60 ms (--firmware-args \"\" for the defaults)"
    fi
  fi
  [ -n "$fwargs" ] && args+=(--firmware-args "$fwargs")
fi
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
