# drivers/: one folder per device family (wire codecs, link state machines). Sees hal/ only.
file(GLOB TCSS_DRIVERS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cpp)
tcss_library(tcss_drivers ${TCSS_INCLUDE_ROOT_drivers} ${TCSS_DRIVERS_SOURCES})
target_link_libraries(tcss_drivers ${TCSS_LIB_SCOPE} tcss_hal)
