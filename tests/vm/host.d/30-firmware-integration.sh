#!/usr/bin/env bash
# Host-side check of the firmware integration run in the VM (guest.d/30-firmware-integration.sh):
# summary.json says socketcan, every set point forwarded, exactly the one injected corrupt
# frame counted as a CRC error; candump -L saw the controller's and the firmware's frames.
#   host.d/30-firmware-integration.sh SERIAL_LOG     prints TCSS-RESULT lines
set -uo pipefail
log=${1:?serial log}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
sed -n 's/\r$//; s/^TCSS-DATA it-summary //p' "$log" >"$tmp/summary.json"
sed -n 's/\r$//; s/^TCSS-DATA it-counts //p' "$log" >"$tmp/counts"
if [ ! -s "$tmp/summary.json" ]; then
  echo "TCSS-RESULT firmware.host_summary FAIL no summary.json came from the VM"
  echo "TCSS-RESULT firmware.host_candump FAIL no frame counts came from the VM"
  exit 0
fi
/usr/bin/python3 - "$tmp" <<'PY'
import json, sys
d = sys.argv[1]
def result(name, ok, detail):
    print(f"TCSS-RESULT {name} {'PASS' if ok else 'FAIL'} {detail}")
try:
    s = json.load(open(f"{d}/summary.json"))
except Exception as e:
    result("firmware.host_summary", False, f"summary.json does not parse: {e}")
    s = None
counts = {}
sent = 0
for line in open(f"{d}/counts"):
    p = line.split()
    if p and p[0] == "id":
        counts[p[1].upper()] = int(p[2])
    elif p and p[0] == "sent":
        sent = int(p[1])
if s is not None:
    c = s["frames"]["controller"]
    problems = []
    if s["bus"] != "socketcan": problems.append(f"bus is {s['bus']}")
    if s["setpoints_forwarded"] != sent: problems.append(f"forwarded {s['setpoints_forwarded']} of {sent}")
    if c["crc_errors"] != 1: problems.append(f"crc_errors {c['crc_errors']} (1 corrupt frame injected)")
    if c["rx"] != sent + 1: problems.append(f"controller rx {c['rx']}, expected {sent} + 1 injected")
    timing = (f"(late wake-ups {s['late_wakeups']}, catch-up {s['catch_up_ticks']}, "
              f"skipped {s['skipped_ticks']}, controller dropped {c['dropped']})")
    result("firmware.host_summary", not problems,
           "; ".join(problems + [timing]) if problems else
           f"socketcan, {sent} forwarded, the injected frame counted as 1 CRC error {timing}")
# candump -L: the controller's frames plus the injected one on 0x100/0x101, the firmware's
# set points on 0x080/0x081 (at least as many as were sent), feedback on 0x090/0x091.
ctl = counts.get("100", 0) + counts.get("101", 0)
fwd = counts.get("080", 0) + counts.get("081", 0)
fb = counts.get("090", 0) + counts.get("091", 0)
ok = ctl == sent + 1 and fwd >= sent and fb > 0
result("firmware.host_candump", ok, f"candump -L saw {ctl} controller frames (sent {sent} + 1 injected), "
       f"{fwd} firmware set points, {fb} feedback frames")
PY
