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

if(FINHIL_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(FINHIL_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
add_subdirectory(node)   # finhil-plant
