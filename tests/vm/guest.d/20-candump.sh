# can-utils on the VM's vcan0: candump -L captures a classical and an FD frame injected with
# cansend; the captured lines go to the host (TCSS-DATA candump ...), which checks them in
# tests/vm/host.d/20-candump.sh.
# timeout: 30
candump -L vcan0 >/tmp/candump.log 2>/tmp/candump.err &
pid=$!
sleep 1
ok=1
cansend vcan0 123#DEADBEEF || ok=0
cansend vcan0 123##1112233 || ok=0
sleep 1
kill $pid
wait $pid 2>/dev/null
tcss_data candump /tmp/candump.log
lines=$(wc -l </tmp/candump.log)
if [ $ok = 1 ] && [ "$lines" -eq 2 ]; then
  tcss_result candump.capture PASS "cansend sent 2 frames, candump -L captured $lines lines"
else
  tcss_result candump.capture FAIL "cansend ok=$ok, candump captured $lines lines: $(cat /tmp/candump.err)"
  exit 1
fi
