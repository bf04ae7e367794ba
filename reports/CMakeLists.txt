# finhil::reports — the practical-stability reporter: a pure function of run records on disk
# (docs/records.md) → JUnit XML, JSON, self-contained HTML, Markdown (docs/reports.md). No DDS.

set(FINHIL_REPORT_ASSETS_HPP ${CMAKE_CURRENT_BINARY_DIR}/generated/finhil_report_assets.hpp)
add_custom_command(
  OUTPUT ${FINHIL_REPORT_ASSETS_HPP}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/generated
  COMMAND ${CMAKE_COMMAND} -DOUT=${FINHIL_REPORT_ASSETS_HPP}
          -DCSS=${CMAKE_CURRENT_SOURCE_DIR}/assets/report.css -DJS=${CMAKE_CURRENT_SOURCE_DIR}/assets/report.js
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/assets/report.css ${CMAKE_CURRENT_SOURCE_DIR}/assets/report.js
          ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
  COMMENT "Embedding HTML report assets"
  VERBATIM)

# The git revision and version the report metadata names (rewritten at every build, touched only on change).
set(FINHIL_BUILD_INFO_CPP ${CMAKE_CURRENT_BINARY_DIR}/generated/build_info.cpp)
add_custom_target(finhil_build_info
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/generated
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${FINHIL_BUILD_INFO_CPP} -DVERSION=${PROJECT_VERSION}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/build_info.cmake
  BYPRODUCTS ${FINHIL_BUILD_INFO_CPP}
  COMMENT "git revision for the report metadata"
  VERBATIM)

finhil_library(NAME finhil_reports ALIAS finhil::reports
  SOURCES
    ${CMAKE_CURRENT_SOURCE_DIR}/src/records.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/atomic_file.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/score.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/score_records.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/score_certificate.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/score_assumptions.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/score_metrics.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/score_criteria.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/score_json.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/report.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/merge.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/html.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/html_interactive.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/diff.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/metadata.cpp
    ${FINHIL_BUILD_INFO_CPP}
    ${FINHIL_REPORT_ASSETS_HPP})
add_dependencies(finhil_reports finhil_build_info)
target_include_directories(finhil_reports PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(finhil_reports PUBLIC nlohmann_json::nlohmann_json finhil::controller PRIVATE finhil::plant)

# ---- tests ----
finhil_gtest(NAME finhil_reports_tests
  SOURCES
    ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_score.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_loop_latency.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_score_certificate.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_report_output.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_merge.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_diff.cpp
  LIBS finhil::reports finhil::controller finhil::plant
  LABELS reports unit
  TIMEOUT 60)
if(FINHIL_BUILD_TESTS)
  target_compile_definitions(finhil_reports_tests PRIVATE
    FINHIL_TEST_PLANT_CARD="${PROJECT_SOURCE_DIR}/config/plant/reference_fin.yaml")
endif()

# The criterion names (and expect values) of the reporter, the bench's scenario validator and
# docs/scenario-schema.json are the same lists (finhil::bench is defined after this folder; the name resolves at
# generate time).
finhil_gtest(NAME finhil_criteria_lists_test
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_criteria_lists.cpp
  LIBS finhil::reports finhil_bench
  LABELS reports unit
  TIMEOUT 30)
if(FINHIL_BUILD_TESTS)
  target_compile_definitions(finhil_criteria_lists_test PRIVATE
    FINHIL_SCENARIO_SCHEMA="${PROJECT_SOURCE_DIR}/docs/scenario-schema.json"
    FINHIL_TEST_PLANT_CARD="${PROJECT_SOURCE_DIR}/config/plant/reference_fin.yaml")
endif()

if(FINHIL_BUILD_TESTS)
  # Independent check: margin and entry time recomputed with NumPy from the CSV + design.json, compared with
  # `finhil report`'s JSON.
  add_test(NAME reports_independent_numpy
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tests/check_independent.py --finhil $<TARGET_FILE:finhil>
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(reports_independent_numpy PROPERTIES LABELS "reports;integration" TIMEOUT 60 SKIP_RETURN_CODE 77)
  # The HTML report in headless Chromium: screenshot non-trivial, plots rendered (DOM), titles present.
  add_test(NAME reports_html_chromium
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tests/check_html_chromium.py --finhil $<TARGET_FILE:finhil>
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(reports_html_chromium PROPERTIES LABELS "reports;integration" TIMEOUT 120 SKIP_RETURN_CODE 77)
  # `finhil report` / `finhil report merge` exit codes and outputs.
  add_test(NAME reports_cli
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tests/check_cli.py --finhil $<TARGET_FILE:finhil>
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(reports_cli PROPERTIES LABELS "reports;integration" TIMEOUT 60)
  # Shards end to end: 4 `finhil bench run` processes, each through another scheduler's variables, merged into the
  # unsharded report; a missing and a duplicated shard named run by run (DDS domains 105-109, CAN ports 45820-45839).
  add_test(NAME reports_shards_e2e
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tests/check_shards_e2e.py --finhil $<TARGET_FILE:finhil>
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(reports_shards_e2e PROPERTIES LABELS "reports;e2e" TIMEOUT 60 SKIP_RETURN_CODE 77)
endif()
