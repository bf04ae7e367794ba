finhil_gtest(NAME finhil_plant_tests
  SOURCES test_dynamics.cpp test_sensors.cpp test_card.cpp test_schedule.cpp test_integrators.cpp
  LIBS finhil::plant
  LABELS plant unit)
# Separate binary: it replaces the global operator new to count allocations.
finhil_gtest(NAME finhil_plant_alloc_tests
  SOURCES test_alloc.cpp
  LIBS finhil::plant finhil::test_alloc
  LABELS plant unit realtime)

# `finhil plant simulate` end to end (the umbrella CLI is built by apps/; this runs once it exists).
add_test(NAME finhil_plant_simulate_cli
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_simulate_cli.py
          --finhil $<TARGET_FILE:finhil> --work ${CMAKE_CURRENT_BINARY_DIR}/cli
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(finhil_plant_simulate_cli PROPERTIES LABELS "plant;cli" TIMEOUT 60)
