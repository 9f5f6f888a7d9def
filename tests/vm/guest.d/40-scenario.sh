# The default scenario in real time on real SocketCAN: tcss-scenario runs the simulated world
# (the emulated IRC5 with the tray task, the IR boards with the two people, the axes computer)
# and starts tcss-firmware as its own process, on vcan0..vcan2. The summary goes to the host,
# where host.d/40-scenario.sh judges it: completion, faults and the skill sequence against a
# lockstep run.
# The emulated CPU is slow and its timers coarse (wake-ups late by tens of ms), so the firmware
# runs with the stream timeouts of the firmware-integration step.
# timeout: 400
B=/opt/tcss/bin
rm -rf /tmp/sc && mkdir -p /tmp/sc
cd /opt/tcss/share || exit 1
$B/tcss-scenario --mode realtime --transport socketcan --no-baselines --out /tmp/sc \
  --firmware-args "--stale-after-ms 500 --lost-after-ms 1000 --board-stale-after-ms 500 --board-lost-after-ms 3000 --no-mlock" \
  scenarios/default.toml >/tmp/sc/out.txt 2>&1
rc=$?
tcss_info "scenario: $(tr '\n' ' ' </tmp/sc/out.txt | head -c 600)"
if [ ! -s /tmp/sc/default/summary.json ]; then
  tcss_result scenario.realtime_vcan FAIL "no summary.json (exit $rc): $(tail -c 400 /tmp/sc/out.txt)"
  exit 1
fi
tcss_result scenario.realtime_vcan PASS "tcss-scenario ran on vcan0..vcan2 and exited $rc (judged on the host)"
tcss_data sc-summary /tmp/sc/default/summary.json
