# control/: pure math. Sees Eigen, libccd and std only (no hal/, drivers/, firmware/).
file(GLOB TCSS_CONTROL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
tcss_library(tcss_control ${TCSS_INCLUDE_ROOT_control} ${TCSS_CONTROL_SOURCES})
target_link_libraries(tcss_control ${TCSS_LIB_SCOPE} Eigen3::Eigen ccd tomlplusplus::tomlplusplus)
