# Programs that run inside the vcan test VM (tests/vm/run-vcan-tests.sh builds them statically in
# build-static/ and copies build-static/bin/ into the initramfs). They also build in the normal
# tree so a machine with vcan can run them directly.
add_executable(socketcan_selftest socketcan_selftest.cpp)
target_link_libraries(socketcan_selftest PRIVATE tcss_hal)
