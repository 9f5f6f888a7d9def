#!/usr/bin/env bash
# Host-side check of the real-time scenario run in the VM (guest.d/40-scenario.sh): the run was
# on socketcan, it completed, and each arm ran the same skills in the same order as the same
# scenario in lockstep on the host.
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
if rt.get("bus") != "socketcan":
    problems.append(f"bus is {rt.get('bus')}")
if not rt["completed"] or not ls["completed"]:
    problems.append(f"completed: lockstep {ls['completed']}, vcan {rt['completed']}")
for arm in ("left", "right"):
    if seq(ls, arm) != seq(rt, arm):
        problems.append(f"{arm}: {seq(ls, arm)} vs {seq(rt, arm)}")
detail = (f"lockstep {ls['completion_time_s']} s / {ls['suspensions']} suspension(s), vcan "
          f"{rt['completion_time_s']} s / {rt['suspensions']} suspension(s), firmware deadline "
          f"misses {rt['deadline_misses']}")
result(not problems, "; ".join(problems + [detail]) if problems else "same skills as lockstep; " + detail)
PY
