# bench — finhil::bench: scenario suites (YAML → validated, expanded runs; no DDS in this part) and, later,
# the orchestrator. The plant card is loaded and validated through finhil::plant (plant_card.hpp).
if(NOT TARGET finhil::plant)
  message(STATUS "bench: finhil::plant not available (add plant_emulator to FINHIL_COMPONENTS); skipping finhil::bench")
  return()
endif()

finhil_library(NAME finhil_bench ALIAS finhil::bench
  SOURCES
    src/scenario.cpp
    src/scenario_json.cpp)
target_link_libraries(finhil_bench
  PUBLIC
    finhil::plant
    yaml-cpp
    nlohmann_json::nlohmann_json)

finhil_gtest(NAME finhil_bench_scenario_test
  SOURCES
    tests/scenario_test.cpp
    tests/scenario_bad_test.cpp
  LIBS
    finhil::bench
  LABELS bench)
if(TARGET finhil_bench_scenario_test)
  target_compile_definitions(finhil_bench_scenario_test PRIVATE
    FINHIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# The shipped suites validate against docs/scenario-schema.json (Debian's python3-jsonschema + python3-yaml).
if(FINHIL_BUILD_TESTS)
  add_test(NAME finhil_bench_scenario_schema
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tests/check_schema.py
            ${PROJECT_SOURCE_DIR}/docs/scenario-schema.json
            ${PROJECT_SOURCE_DIR}/scenarios/paper.yaml
            ${PROJECT_SOURCE_DIR}/scenarios/robustness.yaml
            --bad-dir ${CMAKE_CURRENT_SOURCE_DIR}/tests/schema_bad
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(finhil_bench_scenario_schema PROPERTIES
    LABELS "bench" SKIP_RETURN_CODE 77 TIMEOUT 60)
endif()

# `finhil scenario check/expand` exit codes and messages (the CLI is defined in apps/, after this folder).
if(FINHIL_BUILD_TESTS)
  add_test(NAME finhil_bench_scenario_cli
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/tests/cli_scenario_test.sh $<TARGET_FILE:finhil>
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(finhil_bench_scenario_cli PROPERTIES LABELS "bench" TIMEOUT 60)
endif()
