# firmware/: the wiring. Sees everything. The library holds all but the mains (main_*.cpp),
# so tests drive the same cycle code the binary runs.
file(GLOB TCSS_FIRMWARE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER TCSS_FIRMWARE_SOURCES EXCLUDE REGEX ".*/main_[^/]*\\.cpp$")
tcss_library(tcss_firmware ${TCSS_INCLUDE_ROOT_firmware} ${TCSS_FIRMWARE_SOURCES})
target_link_libraries(tcss_firmware ${TCSS_LIB_SCOPE} tcss_control tcss_drivers tcss_hal
                      nlohmann_json::nlohmann_json)

foreach(main_src IN ITEMS main_firmware.cpp)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${main_src})
    add_executable(tcss-firmware ${main_src})
    target_link_libraries(tcss-firmware PRIVATE tcss_firmware)
    # Last place to look for the default robot model and work cell (--help).
    target_compile_definitions(tcss-firmware PRIVATE TCSS_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  endif()
endforeach()

# Bench replay of candump logs (docs/replay.md).
add_executable(tcss-replay main_replay.cpp)
target_link_libraries(tcss-replay PRIVATE tcss_firmware)

# One tcss segment of the jitter report (make jitter, docs/timing.md).
add_executable(tcss-jitter main_jitter.cpp)
target_link_libraries(tcss-jitter PRIVATE tcss_firmware nlohmann_json::nlohmann_json)

# Offline command-line tool (JSON in, JSON out): one file per command in tools/tcss_tool/,
# each registering itself with the dispatcher (tool_registry.hpp). Init-time code only.
file(GLOB TCSS_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tools/tcss_tool/*.cpp)
add_executable(tcss-tool ${TCSS_TOOL_SOURCES})
target_include_directories(tcss-tool PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tools/tcss_tool)
target_link_libraries(tcss-tool PRIVATE tcss_firmware nlohmann_json::nlohmann_json)
