# sim-bus/: the simulated world. Sees control/, drivers/ and hal/ (never firmware/).
file(GLOB TCSS_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER TCSS_SIM_SOURCES EXCLUDE REGEX ".*/main_[^/]*\\.cpp$")
tcss_library(tcss_sim ${TCSS_INCLUDE_ROOT_sim} ${TCSS_SIM_SOURCES})
target_link_libraries(tcss_sim ${TCSS_LIB_SCOPE} tcss_control tcss_drivers tcss_hal)

# The emulated peers' mains.
foreach(peer IN ITEMS controller axes)
  add_executable(tcss-sim-${peer} main_sim_${peer}.cpp)
  target_link_libraries(tcss-sim-${peer} PRIVATE tcss_sim)
endforeach()

# The simulated sensor boards (docs/sensor-model.md).
add_executable(tcss-sim-boards main_sim_boards.cpp)
target_link_libraries(tcss-sim-boards PRIVATE tcss_sim)

# The emulated IRC5's task-program checker (and, later, runner).
add_executable(tcss-irc5 main_irc5.cpp)
target_link_libraries(tcss-irc5 PRIVATE tcss_sim)
