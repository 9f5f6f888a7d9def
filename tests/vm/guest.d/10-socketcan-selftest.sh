# SocketCanBus against the kernel's vcan: tests/vm/socketcan_selftest.cpp prints its own
# socketcan.* results and exits non-zero on any failure. vcan2 gets a token-bucket qdisc that
# holds about a dozen frames, so a fast sender meets ENOBUFS there; it is removed afterwards.
# (iproute2 tc by full path: busybox sh prefers its own tc applet.)
# vcan16 has MTU 16 (classical CAN only) for the not-FD-capable check.
# timeout: 60
ip link add dev vcan16 type vcan && ip link set dev vcan16 mtu 16 up ||
  tcss_info "could not create vcan16"
/usr/bin/tc qdisc add dev vcan2 root tbf rate 64kbit burst 1kb limit 1kb ||
  tcss_info "tc qdisc add on vcan2 failed"
socketcan_selftest vcan0 vcan1 vcan2
rc=$?
/usr/bin/tc qdisc del dev vcan2 root 2>/dev/null
exit $rc
