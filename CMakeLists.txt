cmake_minimum_required(VERSION 3.25)
project(finhil VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Hardware-in-the-loop test bench for an underwater-vehicle fin actuator")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

# Every executable lands in build/bin, every library in build/lib.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

option(FINHIL_BUILD_TESTS "Build the GoogleTest suite" ON)
option(FINHIL_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(FINHIL_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)

include(GNUInstallDirs)
include(cmake/FinhilTargets.cmake)

# Debian's Python with python3-can, canmatrix, msgpack, numpy (a pyenv python3 may shadow it on PATH).
set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Debian's python3 (has python3-can etc.)")
find_package(Python3 REQUIRED COMPONENTS Interpreter)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)

if(FINHIL_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()
if(FINHIL_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

# One library target per top-level folder, always all of them (the build has one shape), dependencies first.
if(FINHIL_BUILD_TESTS)
  add_subdirectory(tests/support)  # finhil::test_alloc: the real-time tests' allocation counter
endif()
foreach(c IN ITEMS plant_emulator controller hil_io idl reports bench)
  add_subdirectory(${c})
endforeach()
add_subdirectory(apps)             # the umbrella CLI `finhil`
add_subdirectory(tools)            # test helpers, stand-in actuator
include(cmake/FinhilPackage.cmake)  # find_package(finhil): the plugin SDK (docs/controller-plugins.md)
if(FINHIL_BUILD_TESTS)
  add_subdirectory(examples)       # tests of examples/ (out-of-tree build of the plugin example)
  add_subdirectory(tests/faults)   # the fault campaign (label faults) and the spawn-descriptor test
endif()

install(DIRECTORY config/ DESTINATION ${CMAKE_INSTALL_DATADIR}/finhil/config)
install(DIRECTORY scenarios/ DESTINATION ${CMAKE_INSTALL_DATADIR}/finhil/scenarios)
