#!/usr/bin/env bash
# tcss-replay from the command line (docs/replay.md): exit codes 0/1/2, the JSON and text
# summaries, --map, --lenient, and a short real-time replay over the sim transport to a running
# tcss-firmware (its report must be complete; no timing is asserted).
# Usage: replay_cli_test.sh SRC_DIR BUILD_DIR
set -euo pipefail
src=$1; build=$2; bin=$build/bin
work=$(mktemp -d)
trap 'rm -rf "$work"; kill $fw_pid 2>/dev/null || true; rm -f /dev/shm/tcss-bus-rp$$-*' EXIT
fw_pid=
golden=$src/tests/golden/passthrough_hold.log
replay=$bin/tcss-replay
expect_rc() {  # expect_rc RC CMD...
  local want=$1; shift
  set +e; "$@" >"$work/out" 2>"$work/err"; local rc=$?; set -e
  if [ "$rc" != "$want" ]; then
    echo "expected exit $want, got $rc: $*"; cat "$work/out" "$work/err"; exit 1
  fi
}

$replay --help | grep -q "exit status"

# 0: the golden master replays identically; JSON and text agree.
expect_rc 0 $replay "$golden" --json "$work/ok.json"
grep -q "outputs IDENTICAL" "$work/out"
/usr/bin/python3 - "$work/ok.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
assert j["result"] == "identical", j["result"]
l = j["lines"]
assert l["read"] == l["used"] + l["skipped"] + l["blank"] + l["comment"], l
c = j["comparison"]
assert c["identical"] == j["frames"]["recorded_outputs"] == j["frames"]["produced_outputs"], (c, j["frames"])
assert c["differing"] == c["missing"] == c["extra"] == 0, c
assert j["first_divergence"] is None and j["ticks"] == 250, j
PY

# 1: one recorded output changed (the 41st left set point, a byte of Q0) → differs, named.
awk '/ vcan2 080##/ { n++; if (n == 41) { p = index($0, "##") + 3 + 16; $0 = substr($0, 1, p - 1) ((substr($0, p, 1) == "0") ? "1" : "0") substr($0, p + 1) } } { print }' \
  "$golden" > "$work/changed.log"
expect_rc 1 $replay "$work/changed.log" --json "$work/changed.json"
grep -q "outputs DIFFER" "$work/out"
grep -q "first divergence: tick 40, axes bus, ID 0x080" "$work/out"
/usr/bin/python3 - "$work/changed.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
d = j["first_divergence"]
assert j["result"] == "differs" and d["kind"] == "differs", d
assert d["tick"] == 40 and d["id"] == 0x80 and d["field"] == "Q0" and d["byte"] == 8, d
assert d["recorded"] != d["produced"], d
assert j["comparison"]["differing"] == 1, j["comparison"]
PY

# 2: bad lines with file:line; --lenient skips and counts them.
{ head -n 20 "$golden"; echo "(0000000001.090000) vcan1 100##0XYZ"; tail -n +21 "$golden"; } > "$work/bad.log"
expect_rc 2 $replay "$work/bad.log" --json "$work/bad.json"
grep -q "bad.log:21:" "$work/err"
grep -q "stopped at bad input" "$work/out"
/usr/bin/python3 - "$work/bad.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
assert j["result"] == "bad_input" and j["lines"]["read"] == 21, j["lines"]
PY
expect_rc 0 $replay "$work/bad.log" --lenient --json "$work/lenient.json"
/usr/bin/python3 - "$work/lenient.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
l = j["lines"]
assert l["skipped"] == 1 and l["read"] == 1459 and l["used"] == 1458, l
assert sum(l["skipped_by_reason"].values()) == 1, l
PY
expect_rc 2 $replay "$work/no-such.log"
expect_rc 2 $replay "$golden" --map vcan1=motors
printf '(0000000001.000000) vcan1 100##0%0128d' 0 > "$work/truncated.log"
expect_rc 2 $replay "$work/truncated.log"
grep -q "truncated.log:1:" "$work/err"

# --map: a log with the bench's interface names.
sed -e 's/ vcan1 / can1 /' -e 's/ vcan2 / can2 /' "$golden" > "$work/can.log"
expect_rc 2 $replay "$work/can.log"
grep -q "'can1' is not mapped" "$work/err"
expect_rc 0 $replay "$work/can.log" --map can1=controller --map can2=axes

# Real time over the sim transport: a running firmware, the log's inputs at their times.
s=rp$$-s c=rp$$-c a=rp$$-a
"$bin/tcss-firmware" --transport sim --sensor-bus $s --controller-bus $c --axes-bus $a \
  --duration-s 4 --quiet --ready-file "$work/fw.ready" > "$work/fw.out" 2>&1 &
fw_pid=$!
for _ in $(seq 200); do [ -e "$work/fw.ready" ] && break; sleep 0.05; done
[ -e "$work/fw.ready" ] || { echo "the firmware did not become ready"; cat "$work/fw.out"; exit 1; }
set +e
$replay --realtime --transport sim --sensor-bus $s --controller-bus $c --axes-bus $a \
  "$golden" --json "$work/rt.json" > "$work/rt.out" 2>&1
rc=$?
set -e
[ "$rc" = 0 ] || [ "$rc" = 1 ] || { echo "realtime replay failed ($rc)"; cat "$work/rt.out"; exit 1; }
wait $fw_pid; fw_pid=
cat "$work/rt.out"
/usr/bin/python3 - "$work/rt.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
assert j["mode"] == "realtime"
lat = j["lateness_us"]
assert lat["frames"] == j["frames"]["inputs"] == 960, (lat, j["frames"])
assert lat["p50"] <= lat["p99"] <= lat["max"], lat
assert lat["send_failures"] == 0, lat
c = j["comparison"]
assert j["frames"]["produced_outputs"] > 0, j["frames"]
assert c["identical"] + c["differing"] + c["missing"] == j["frames"]["recorded_outputs"], c
assert c["identical"] + c["differing"] + c["extra"] == j["frames"]["produced_outputs"], c
PY
echo "replay_cli: exit codes, summaries, mapping, lenient and realtime over sim all as documented"
