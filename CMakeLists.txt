cmake_minimum_required(VERSION 3.25)
project(tcss VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

option(TCSS_SANITIZE "address, undefined or thread" "")

add_compile_options(-Wall -Wextra -Werror -Wshadow -Wnon-virtual-dtor
                    -Wcast-align -Woverloaded-virtual)
# No code reads errno after a math call: sqrt becomes one instruction instead of a call with
# an errno branch. Results are unchanged (IEEE sqrt is exactly rounded either way).
add_compile_options(-fno-math-errno)
# -O3 in the optimised builds: the short fixed loops of the QP solver and the kinematics are
# vectorised and unrolled (docs/replay.md, "Fifth round"). Without -ffast-math the compiler keeps
# every floating-point operation and its order, so the outputs are the same bit for bit.
add_compile_options($<$<CONFIG:RelWithDebInfo,Release>:-O3>)
if(CMAKE_BUILD_TYPE STREQUAL "Debug")
  # Eigen's malloc guard: Eigen asserts if it allocates while the guard is off (STYLE.md 7).
  add_compile_definitions(EIGEN_RUNTIME_NO_MALLOC)
endif()
if(TCSS_SANITIZE STREQUAL "address")
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
elseif(TCSS_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(ccd REQUIRED)
find_package(Threads REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)

# Dependency rule (docs/architecture.md): each library sees only its own headers and those of
# the libraries it links. Each gets a private include root holding one symlink named after it,
# so `#include "control/x.hpp"` resolves only where control is a declared dependency.
function(tcss_include_root name folder)
  set(root ${CMAKE_BINARY_DIR}/include/${name})
  file(MAKE_DIRECTORY ${root})
  if(NOT EXISTS ${root}/${name})
    file(CREATE_LINK ${CMAKE_SOURCE_DIR}/${folder} ${root}/${name} SYMBOLIC)
  endif()
  set(TCSS_INCLUDE_ROOT_${name} ${root} PARENT_SCOPE)
endfunction()

# A library from the .cpp files a glob finds; header-only while it has none.
function(tcss_library target root)
  set(sources ${ARGN})
  if(sources)
    add_library(${target} STATIC ${sources})
    target_include_directories(${target} PUBLIC ${root})
    set(TCSS_LIB_SCOPE PUBLIC PARENT_SCOPE)
  else()
    add_library(${target} INTERFACE)
    target_include_directories(${target} INTERFACE ${root})
    set(TCSS_LIB_SCOPE INTERFACE PARENT_SCOPE)
  endif()
endfunction()

tcss_include_root(control control)
tcss_include_root(hal hal)
tcss_include_root(drivers drivers)
tcss_include_root(firmware firmware)
tcss_include_root(sim sim-bus)
tcss_include_root(scenario scenario)

add_subdirectory(control)
add_subdirectory(hal)
add_subdirectory(drivers)
add_subdirectory(firmware)
add_subdirectory(sim-bus)
add_subdirectory(scenario)

enable_testing()
add_subdirectory(tests)
