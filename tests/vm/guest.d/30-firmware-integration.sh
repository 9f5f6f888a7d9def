# The walking skeleton on real SocketCAN: the firmware, the emulated main computer and the
# emulated axes computer as three processes on vcan0..vcan2. candump -L records all three
# buses; a corrupt set-point frame is injected with cansend in the middle of the run. The
# guest compares what the controller sent with what the axes computer received (set points
# must arrive unmodified, in order, none lost) and sends the summary and the frame counts
# per ID to the host (host.d/30-firmware-integration.sh checks them). No sensor boards run in
# the guest, so the firmware runs with --no-sensors (the sensor path is tested over the sim
# transport in tests/scripts/integration_sim_test.sh).
# timeout: 90
B=/opt/tcss/bin
rm -rf /tmp/it && mkdir -p /tmp/it
# A receive buffer of 4 MiB: a candump descheduled for a while under emulation keeps every frame.
candump -r 4194304 -L vcan0 vcan1 vcan2 >/tmp/it/candump.log 2>/tmp/it/candump.err &
dump=$!
# The axes computer runs until it is stopped after the firmware's last tick.
$B/tcss-sim-axes --transport socketcan --iface vcan2 --duration-s 0 --priority 0 \
  --record /tmp/it/axes.csv >/tmp/it/axes.out 2>&1 &
axes=$!
$B/tcss-firmware --transport socketcan --duration-s 4.5 --priority 0 --no-mlock --quiet --no-sensors \
  --stale-after-ms 500 --lost-after-ms 1000 --run-name vcan-vm --out /tmp/it/fw \
  --ready-file /tmp/it/fw.ready >/tmp/it/fw.out 2>&1 &
fw=$!
n=0
while [ ! -e /tmp/it/fw.ready ] && [ $n -lt 100 ]; do sleep 0.1; n=$((n + 1)); done
( sleep 1; cansend vcan1 100##1$(printf '%0128d' 0) ) &
$B/tcss-sim-controller --transport socketcan --iface vcan1 --duration-s 2.5 --priority 0 \
  --record /tmp/it/ctl.csv >/tmp/it/ctl.out 2>&1
ctl_rc=$?
wait $fw; fw_rc=$?
kill -TERM $axes 2>/dev/null
wait $axes; axes_rc=$?
sleep 0.3
kill $dump; wait $dump 2>/dev/null
tcss_info "$(cat /tmp/it/ctl.out /tmp/it/axes.out | tr '\n' ' ')"
if [ $ctl_rc -ne 0 ] || [ $fw_rc -ne 0 ] || [ $axes_rc -ne 0 ]; then
  tcss_result firmware.processes FAIL "exit codes controller=$ctl_rc firmware=$fw_rc axes=$axes_rc: $(cat /tmp/it/fw.out)"
  exit 1
fi
tcss_result firmware.processes PASS "firmware, main computer and axes computer ran on vcan0..2"
# Set points per arm, without the flags column; forwarded = axes rows without the hold flag.
for arm in 0 1; do
  awk -F, -v a=$arm 'NR > 1 && $2 == a { $3 = ""; print }' /tmp/it/ctl.csv >/tmp/it/sent$arm
  awk -F, -v a=$arm 'NR > 1 && $2 == a && $3 % 2 == 0 { $3 = ""; print }' /tmp/it/axes.csv >/tmp/it/fwd$arm
done
nsent=$(cat /tmp/it/sent0 /tmp/it/sent1 | wc -l)
# 625 ticks of 4 ms, two arms: the controller catches up after a late wake-up, none skipped.
if cmp -s /tmp/it/sent0 /tmp/it/fwd0 && cmp -s /tmp/it/sent1 /tmp/it/fwd1 && [ "$nsent" -eq 1250 ]; then
  tcss_result firmware.passthrough PASS "$nsent set points sent, all reached the axes computer unmodified and in order"
else
  tcss_result firmware.passthrough FAIL "$nsent sent; forwarded $(cat /tmp/it/fwd0 /tmp/it/fwd1 | wc -l); first difference: $(cmp /tmp/it/sent0 /tmp/it/fwd0 2>&1 | head -c 200)"
fi
echo "sent $nsent" >/tmp/it/counts
awk '{ split($3, f, "#"); n[f[1]]++ } END { for (id in n) print "id", id, n[id] }' /tmp/it/candump.log >>/tmp/it/counts
echo "lines $(wc -l </tmp/it/candump.log)" >>/tmp/it/counts
grep -m 3 ' vcan1 100##' /tmp/it/candump.log | sed 's/^/sample /' >>/tmp/it/counts
tcss_data it-counts /tmp/it/counts
tcss_data it-summary /tmp/it/fw/summary.json
