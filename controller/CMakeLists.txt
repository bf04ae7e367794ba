# finhil::controller — the paper's four controllers, the design tool, the reference generator and the
# in-process closed loop. Pure: no I/O, no threads.
finhil_library(NAME finhil_controller ALIAS finhil::controller
  SOURCES
    src/linalg.cpp
    src/bounding.cpp
    src/reference.cpp
    src/design.cpp
    src/design_params.cpp
    src/design_pid.cpp
    src/certificate_sampled.cpp
    src/design_full_state.cpp
    src/design_output.cpp
    src/design_observer.cpp
    src/design_report.cpp
    src/controllers.cpp
    src/closed_loop.cpp)
target_link_libraries(finhil_controller
  PUBLIC finhil::plant Eigen3::Eigen
  PRIVATE nlohmann_json::nlohmann_json)

finhil_gtest(NAME finhil_controller_tests
  SOURCES
    tests/test_linalg.cpp
    tests/test_certificate.cpp
    tests/test_design.cpp
    tests/test_reference.cpp
    tests/test_controllers.cpp
    tests/test_closed_loop.cpp
    tests/test_saturation.cpp
    tests/alloc_guard.cpp
  LIBS finhil::controller nlohmann_json::nlohmann_json
  LABELS controller unit
  TIMEOUT 300)

finhil_benchmark(NAME finhil_controller_bench
  SOURCES bench/bench_controller.cpp
  LIBS finhil::controller)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/node/CMakeLists.txt)
  add_subdirectory(node)
endif()

# CLI: `finhil design` prints design.json; a bad parameter exits 2 with a message naming it.
if(FINHIL_BUILD_TESTS)
  add_test(NAME finhil_design_cli_json
    COMMAND $<TARGET_FILE:finhil> design --plant config/plant/reference_fin.yaml --controller robust_output --json
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(finhil_design_cli_json PROPERTIES LABELS "controller;cli"
    PASS_REGULAR_EXPRESSION "\"certificate\".*\"spr\"")
  add_test(NAME finhil_design_cli_bad_param
    COMMAND $<TARGET_FILE:finhil> design --plant config/plant/reference_fin.yaml --controller robust_full_state
            --param epsilon=-1
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(finhil_design_cli_bad_param PROPERTIES LABELS "controller;cli" WILL_FAIL TRUE)
  add_test(NAME finhil_loop_paper_check
    COMMAND $<TARGET_FILE:finhil> loop paper --plant config/plant/reference_fin.yaml
            --out ${CMAKE_BINARY_DIR}/test-out/paper --check
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(finhil_loop_paper_check PROPERTIES LABELS "controller;cli" TIMEOUT 120)
endif()
