# finhil::falsify — worst-case search (docs/falsify.md): one ask/tell interface, one file per
# algorithm, the in-process evaluator (plant + sensors + controller, scored like the reporter) and the output
# builders. No I/O (the CLI writes the files). NLopt (Debian libnlopt-cxx-dev, tools/setup.sh) is required:
# `--search nlopt:ALG`.
find_package(PkgConfig REQUIRED)
pkg_check_modules(NLOPT REQUIRED IMPORTED_TARGET nlopt>=2.7)
finhil_library(NAME finhil_falsify ALIAS finhil::falsify
  SOURCES
    src/search.cpp
    src/search_vertices.cpp
    src/search_random.cpp
    src/search_cmaes.cpp
    src/search_nlopt.cpp
    src/evaluate.cpp
    src/evaluate_plugin.cpp src/evaluate_bench.cpp
    src/falsify.cpp
    src/report.cpp)
target_link_libraries(finhil_falsify
  PUBLIC finhil::bench finhil::controller finhil::controller_plugin
  PRIVATE Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads PkgConfig::NLOPT)

finhil_gtest(NAME finhil_falsify_test
  SOURCES tests/falsify_test.cpp
  LIBS finhil::falsify finhil::test_alloc
  LABELS falsify
  TIMEOUT 60)
if(FINHIL_BUILD_TESTS)
  target_compile_definitions(finhil_falsify_test PRIVATE FINHIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# In-process speed: one 2 s evaluation per plant step choice, searches at -j 1 / -j 2 (docs/falsify.md).
finhil_benchmark(NAME finhil_falsify_bench
  SOURCES bench/falsify_bench.cpp
  LIBS finhil::falsify)
if(FINHIL_BUILD_BENCHMARKS)
  target_compile_definitions(finhil_falsify_bench PRIVATE FINHIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# The CLI (defined in apps/, after this folder): exit codes, outputs, rejected inputs; and --confirm on the bench
# (real processes, lockstep: DDS domain 161, udp port 45610).
if(FINHIL_BUILD_TESTS)
  add_test(NAME finhil_falsify_cli
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/tests/cli_falsify_test.sh $<TARGET_FILE:finhil>
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(finhil_falsify_cli PROPERTIES LABELS "falsify" TIMEOUT 60)
  add_test(NAME finhil_falsify_confirm
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/tests/cli_falsify_test.sh $<TARGET_FILE:finhil> confirm
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(finhil_falsify_confirm PROPERTIES
    LABELS "falsify;e2e" TIMEOUT 60 RESOURCE_LOCK finhil_bench_e2e)
  # CAN loss in the search space: every evaluation a bench run with the bench's drop fault (DDS domain 169, udp 45670)
  add_test(NAME finhil_falsify_can_loss
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/tests/can_loss_test.sh $<TARGET_FILE:finhil>
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(finhil_falsify_can_loss PROPERTIES LABELS "falsify;e2e" TIMEOUT 120)
endif()

# Controllers the bench did not design: plugins in process (the example PD plugin, the built-in
# controllers' plugin), declared certificates; and the external (bench) path's pieces that need no bus.
if(TARGET finhil_example_pd_plugin AND TARGET finhil_builtin_plugin)
  finhil_gtest(NAME finhil_falsify_plugin_test
    SOURCES tests/falsify_plugin_test.cpp
    LIBS finhil::falsify nlohmann_json::nlohmann_json
    LABELS falsify
    TIMEOUT 60)
  if(FINHIL_BUILD_TESTS)
    add_dependencies(finhil_falsify_plugin_test finhil_example_pd_plugin finhil_builtin_plugin)
    target_compile_definitions(finhil_falsify_plugin_test PRIVATE FINHIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      FINHIL_PD_PLUGIN="$<TARGET_FILE:finhil_example_pd_plugin>" FINHIL_BUILTIN_PLUGIN="$<TARGET_FILE:finhil_builtin_plugin>")
  endif()
endif()

# The CLI on plugins (in process, no bus), --confirm of a plugin's worst case on the bench (DDS domain 167, udp port
# 45650), and an external controller searched through the bench (the Python SDK's PD inside the loopback-only
# namespace of tools/netns/confine.sh; DDS domain 168, udp port 45660).
if(FINHIL_BUILD_TESTS AND TARGET finhil_example_pd_plugin AND TARGET finhil_builtin_plugin)
  set(_f2_args $<TARGET_FILE:finhil> $<TARGET_FILE:finhil_example_pd_plugin> $<TARGET_FILE:finhil_builtin_plugin>)
  add_test(NAME finhil_falsify_plugin_cli
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/tests/plugin_falsify_test.sh ${_f2_args} plugin
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(finhil_falsify_plugin_cli PROPERTIES LABELS "falsify" TIMEOUT 60)
  add_test(NAME finhil_falsify_plugin_confirm
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/tests/plugin_falsify_test.sh ${_f2_args} confirm
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(finhil_falsify_plugin_confirm PROPERTIES
    LABELS "falsify;e2e" TIMEOUT 60 RESOURCE_LOCK finhil_bench_e2e)
  add_test(NAME finhil_falsify_external
    COMMAND bash ${PROJECT_SOURCE_DIR}/tools/netns/confine.sh --capture --
            sh ${CMAKE_CURRENT_SOURCE_DIR}/tests/plugin_falsify_test.sh ${_f2_args} external
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(finhil_falsify_external PROPERTIES
    LABELS "falsify;e2e;external" SKIP_RETURN_CODE 77 TIMEOUT 120 RUN_SERIAL TRUE)
endif()
