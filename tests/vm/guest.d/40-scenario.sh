# The default scenario in real time on real SocketCAN: tcss-scenario runs the simulated world
# (the emulated IRC5 with the tray task, the IR boards with the two people, the axes computer)
# and starts tcss-firmware as its own process, on vcan0..vcan2. The summary goes to the host,
# where host.d/40-scenario.sh compares its skill sequence and completion with a lockstep run.
# timeout: 240
B=/opt/tcss/bin
rm -rf /tmp/sc && mkdir -p /tmp/sc
cd /opt/tcss/share || exit 1
$B/tcss-scenario --mode realtime --transport socketcan --no-baselines --out /tmp/sc \
  scenarios/default.toml >/tmp/sc/out.txt 2>&1
rc=$?
tcss_info "scenario: $(tr '\n' ' ' </tmp/sc/out.txt | head -c 600)"
if [ ! -s /tmp/sc/default/summary.json ]; then
  tcss_result scenario.realtime_vcan FAIL "no summary.json (exit $rc): $(tail -c 400 /tmp/sc/out.txt)"
  exit 1
fi
if [ $rc -eq 0 ]; then
  tcss_result scenario.realtime_vcan PASS "the default scenario completed in real time on vcan0..vcan2"
else
  tcss_result scenario.realtime_vcan FAIL "tcss-scenario exited $rc"
fi
tcss_data sc-summary /tmp/sc/default/summary.json
