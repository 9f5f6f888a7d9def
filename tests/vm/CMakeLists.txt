# Programs that run inside the vcan test VM (tests/vm/run-vcan-tests.sh copies the targets of
# vm-targets.txt with their shared libraries into the initramfs). They also build in the normal
# tree so a machine with vcan can run them directly.
add_executable(socketcan_selftest socketcan_selftest.cpp)
target_link_libraries(socketcan_selftest PRIVATE tcss_hal)

# The host-side checks of the VM run, on synthetic serial logs (no VM needed).
add_test(NAME vm_host_checks COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/host_checks_test.sh
                                     ${CMAKE_SOURCE_DIR})
set_tests_properties(vm_host_checks PROPERTIES LABELS script TIMEOUT 60)
