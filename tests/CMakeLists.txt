# Every tests/unit/<name>_test.cpp is one GoogleTest binary; every tests/bench/<name>_bench.cpp
# one Google Benchmark binary (run by `make bench`, JSON to build/bench/). All land in build/bin/.
include(GoogleTest)
set(TCSS_TEST_LIBS tcss_scenario tcss_sim tcss_firmware tcss_control tcss_drivers tcss_hal)

file(GLOB TCSS_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*_test.cpp)
foreach(src IN LISTS TCSS_UNIT_TESTS)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_link_libraries(${name} PRIVATE ${TCSS_TEST_LIBS} nlohmann_json::nlohmann_json
                        GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE TCSS_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                             TCSS_BINARY_DIR="${CMAKE_BINARY_DIR}")
  # The test sources themselves at -O2 (the libraries they test keep -O3): at -O3 g++ 12 warns
  # falsely inside libstdc++ on string concatenation (-Wrestrict) and replaced operator new.
  target_compile_options(${name} PRIVATE $<$<CONFIG:RelWithDebInfo,Release>:-O2>)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
endforeach()

file(GLOB TCSS_BENCHES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*_bench.cpp)
foreach(src IN LISTS TCSS_BENCHES)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_link_libraries(${name} PRIVATE ${TCSS_TEST_LIBS} benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE TCSS_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endforeach()

# Script tests (shell or /usr/bin/python3) live in tests/scripts/<name>.sh and are registered
# here one by one, with the binaries they need as arguments.
file(GLOB TCSS_SCRIPT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/scripts/*_test.sh)
foreach(src IN LISTS TCSS_SCRIPT_TESTS)
  get_filename_component(name ${src} NAME_WE)
  add_test(NAME ${name} COMMAND bash ${src} ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR})
  set_tests_properties(${name} PROPERTIES LABELS script TIMEOUT 900)
endforeach()
# Tests whose processes run on real 4 ms wall-clock cycles (SCHED_FIFO where permitted) run
# alone: two of them side by side on a 2-core machine starve each other's peers (a sensor
# board silent past 120 ms is a stale board, a protocol answer late past the poll timeout a
# fault), and the jitter report loads the machine (stress-ng) and measures latency.
foreach(name jitter_test protocol_sim_test scenario_realtime_test integration_sim_test
             sensor_fault_sim_test irc5_run_test replay_cli_test)
  if(TEST ${name})
    set_tests_properties(${name} PROPERTIES RUN_SERIAL TRUE)
  endif()
endforeach()
add_subdirectory(vm)

# Small helper executables the script tests drive (build/bin/<name>), one per tests/tools/*.cpp.
file(GLOB TCSS_TEST_TOOLS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tools/*.cpp)
foreach(src IN LISTS TCSS_TEST_TOOLS)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_link_libraries(${name} PRIVATE ${TCSS_TEST_LIBS})
endforeach()
