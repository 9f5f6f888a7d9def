# hal/: small interfaces and their Linux implementations. Sees std and Linux only.
file(GLOB TCSS_HAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
tcss_library(tcss_hal ${TCSS_INCLUDE_ROOT_hal} ${TCSS_HAL_SOURCES})
target_link_libraries(tcss_hal ${TCSS_LIB_SCOPE} Threads::Threads rt)
