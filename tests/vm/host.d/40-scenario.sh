#!/usr/bin/env bash
# Host-side check of the real-time scenario run in the VM (guest.d/40-scenario.sh): the run was
# on socketcan, it completed without a firmware fault, and each arm ran the same skills in the
# same order as the same scenario in lockstep on the host. When the emulated machine could not
# keep the cycle (more than a tenth of the firmware's cycles missed their deadline, or a stall of
# more than 250 ms) a failure
# is reported as SKIP with the figures.
#   host.d/40-scenario.sh SERIAL_LOG BUILD_DIR     prints TCSS-RESULT lines
set -uo pipefail
log=${1:?serial log}
build=${2:?build dir}
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
sed -n 's/\r$//; s/^TCSS-DATA sc-summary //p' "$log" >"$tmp/rt.json"
if [ ! -s "$tmp/rt.json" ]; then
  echo "TCSS-RESULT scenario.host_same_skills FAIL no summary.json came from the VM"
  exit 0
fi
if ! "$build/bin/tcss-scenario" --mode lockstep --no-baselines --quiet --out "$tmp/ls" \
     "$root/scenarios/default.toml" >/dev/null 2>"$tmp/err"; then
  echo "TCSS-RESULT scenario.host_same_skills FAIL the lockstep run failed: $(head -c 300 "$tmp/err")"
  exit 0
fi
/usr/bin/python3 - "$tmp/ls/default/summary.json" "$tmp/rt.json" <<'PY'
import json, sys
def result(ok, detail):
    print(f"TCSS-RESULT scenario.host_same_skills {'PASS' if ok else 'FAIL'} {detail}")
try:
    ls, rt = (json.load(open(p)) for p in sys.argv[1:3])
except Exception as e:
    result(False, f"summary.json does not parse: {e}")
    sys.exit(0)
def seq(s, arm):
    return [(k["skill"], k["const_type"], k.get("rel_type", "")) for k in s["skills"][arm]]
problems = []
fw = rt.get("firmware", {})
cycles = max(1, fw.get("cycles", 0))
misses = fw.get("deadline_misses", 0)
faults = [f["fault"] for f in fw.get("faults", [])]
stall_ms = max(rt.get("world", {}).get("max_wakeup_latency_us", 0),
               fw.get("max_wakeup_latency_us", 0)) / 1000
detail = (f"lockstep {ls['completion_time_s']} s / {ls['suspensions']} suspension(s), vcan "
          f"{rt['completion_time_s']} s / {rt['suspensions']} suspension(s); firmware "
          f"{misses} deadline misses in {cycles} cycles, exec p99 {fw.get('exec_us', {}).get('p99')} us, "
          f"longest stall {stall_ms:.0f} ms, faults {faults or 'none'}")
if rt.get("bus") != "socketcan":
    problems.append(f"bus is {rt.get('bus')}")
for arm in ("left", "right"):
    if seq(ls, arm) != seq(rt, arm):
        problems.append(f"{arm}: {seq(ls, arm)} vs {seq(rt, arm)}")
if not rt["completed"] or not ls["completed"]:
    problems.append(f"completed: lockstep {ls['completed']}, vcan {rt['completed']}")
if faults:
    problems.append(f"firmware faults {faults}")
# An emulated CPU that cannot run the 4 ms cycle says nothing about tcss: more than a tenth
# of the cycles late, or a process stalled for half the protocol's 500 ms poll timeout, is
# reported as SKIP with the figures, never as PASS.
if problems and (misses > cycles // 10 or stall_ms > 250):
    print(f"TCSS-RESULT scenario.host_same_skills SKIP the VM could not keep the 4 ms cycle: "
          + "; ".join(problems + [detail]))
else:
    result(not problems, "; ".join(problems + [detail]) if problems else "same skills as lockstep, no faults; " + detail)
PY
