# finhil::plant — the fin actuator model, its sensors, the plant card and the disturbance schedule.
# Pure library: no I/O in the model (the card loader reads one file at setup), no threads.
finhil_library(NAME finhil_plant ALIAS finhil::plant
  SOURCES
    src/fin_actuator.cpp
    src/sensors.cpp
    src/plant_card.cpp
    src/disturbance_schedule.cpp)
target_link_libraries(finhil_plant PRIVATE yaml-cpp)
# The integrator kernels are small fixed-size loops on a latency-bound chain: -O3 unrolls them and keeps the
# state in registers (the in-process loop benchmark, docs/plant.md).
set_source_files_properties(src/fin_actuator.cpp PROPERTIES COMPILE_OPTIONS "-O3")

if(FINHIL_BUILD_TESTS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tests/CMakeLists.txt)
  add_subdirectory(tests)
endif()
if(FINHIL_BUILD_BENCHMARKS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/node/CMakeLists.txt)
  add_subdirectory(node)   # the plant node executable (owned by the node's engineer)
endif()
