#!/usr/bin/env bash
# Host-side check of the lines candump -L captured in the VM (guest.d/20-candump.sh).
#   host.d/20-candump.sh SERIAL_LOG     prints TCSS-RESULT lines
set -uo pipefail
log=${1:?serial log}
mapfile -t lines < <(sed -n 's/\r$//; s/^TCSS-DATA candump //p' "$log")
re_ts='^\(([0-9]+)\.[0-9]{6}\) vcan0 '
# The FD flags nibble is 1 (BRS) as cansend was given it, or 5 when CANFD_FDF (0x4) is set too,
# as current can-utils and kernels mark every FD frame.
if [ ${#lines[@]} -ne 2 ]; then
  echo "TCSS-RESULT candump.host_check FAIL expected 2 captured lines, got ${#lines[@]}"
  exit 0
fi
fail=""
[[ ${lines[0]} =~ ${re_ts}123#DEADBEEF$ ]] || fail="line 1 is '${lines[0]}', not (<t>) vcan0 123#DEADBEEF"
t0=${BASH_REMATCH[1]:-0}
[[ ${lines[1]} =~ ${re_ts}123##[15]112233$ ]] || fail="${fail:+$fail; }line 2 is '${lines[1]}', not (<t>) vcan0 123##1112233"
t1=${BASH_REMATCH[1]:-0}
if [ -z "$fail" ] && [ "$t1" -lt "$t0" ]; then fail="timestamps go backwards ($t0 then $t1)"; fi
if [ -z "$fail" ]; then
  echo "TCSS-RESULT candump.host_check PASS candump -L lines: ${lines[0]} | ${lines[1]}"
else
  echo "TCSS-RESULT candump.host_check FAIL $fail"
fi
