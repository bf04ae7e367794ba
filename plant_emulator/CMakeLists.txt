# finhil::plant_model — the actuator's description: the plant card's parameter structs and loader, the load of
# eqs. (13)–(15) and the sensors' ideal calibration. What a controller design needs; no emulator.
finhil_library(NAME finhil_plant_model ALIAS finhil::plant_model
  SOURCES
    src/plant_model.cpp
    src/plant_card.cpp)
target_link_libraries(finhil_plant_model PRIVATE yaml-cpp)

# finhil::plant — the emulator: the fin actuator's dynamics, its sensor models and the disturbance schedule.
# Pure library: no I/O, no threads.
finhil_library(NAME finhil_plant ALIAS finhil::plant
  SOURCES
    src/fin_actuator.cpp
    src/sensors.cpp
    src/disturbance_schedule.cpp)
target_link_libraries(finhil_plant PUBLIC finhil::plant_model)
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
