# finhil::controller — the paper's four controllers, the design tool (Lyapunov, ZOH, certificates) and the
# reference generator. Pure: no I/O, no threads. It knows the actuator only through its description
# (finhil::plant_model: card parameters, load formula, sensor calibration), never the emulator.
finhil_library(NAME finhil_controller ALIAS finhil::controller
  SOURCES
    src/linalg.cpp
    src/bounding.cpp
    src/reference.cpp
    src/design.cpp
    src/design_params.cpp
    src/design_pid.cpp
    src/certificate_sampled.cpp
    src/certificate_augmented.cpp
    src/certificate_loops.cpp
    src/certificate_cache.cpp
    src/design_certificate.cpp
    src/design_full_state.cpp
    src/design_output.cpp
    src/design_observer.cpp
    src/design_report.cpp
    src/controllers.cpp)
target_link_libraries(finhil_controller
  PUBLIC finhil::plant_model Eigen3::Eigen nlohmann_json::nlohmann_json)  # json: certificate_record.hpp

# finhil::certificate_cache — the file-backed store of proved certificates (controller/cache/): I/O, so not part
# of the pure finhil_controller; `finhil design` and the controller node use it. The build identity in every key
# comes from the reporter's generated build info (version, git revision).
finhil_library(NAME finhil_certificate_cache ALIAS finhil::certificate_cache
  SOURCES cache/src/file_store.cpp)
target_include_directories(finhil_certificate_cache PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cache/include>)
target_link_libraries(finhil_certificate_cache PUBLIC finhil::controller PRIVATE finhil::reports)

add_subdirectory(sim)    # finhil::sim: the in-process closed loop (emulator + controller)

finhil_gtest(NAME finhil_controller_tests
  SOURCES
    tests/test_linalg.cpp
    tests/test_certificate.cpp
    tests/test_design.cpp
    tests/test_reference.cpp
    tests/test_controllers.cpp
    tests/test_closed_loop.cpp
    tests/test_saturation.cpp
  LIBS finhil::controller finhil::sim finhil::test_alloc nlohmann_json::nlohmann_json
  LABELS controller unit
  TIMEOUT 300)

finhil_gtest(NAME finhil_certificate_augmented_tests
  SOURCES
    tests/test_certificate_augmented.cpp
    tests/test_certificate_record.cpp
    tests/test_certificate_cache.cpp
  LIBS finhil::controller finhil::certificate_cache nlohmann_json::nlohmann_json
  LABELS controller unit
  TIMEOUT 300)

finhil_benchmark(NAME finhil_controller_bench
  SOURCES bench/bench_controller.cpp
  LIBS finhil::sim)

# ---------------------------------------------------------------------------------------------------------
# Controller plugins (docs/controller-plugins.md). The C ABI header is its own header-only target
# (installed as finhil::plugin_abi); the loader does I/O (dlopen), so it is a separate library, not part of
# the pure finhil_controller.
add_library(finhil_plugin_abi INTERFACE)
add_library(finhil::plugin_abi ALIAS finhil_plugin_abi)
target_include_directories(finhil_plugin_abi INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(finhil_plugin_abi PROPERTIES EXPORT_NAME plugin_abi)

finhil_library(NAME finhil_controller_plugin ALIAS finhil::controller_plugin
  SOURCES src/plugin_loader.cpp)
target_link_libraries(finhil_controller_plugin
  PUBLIC finhil::controller finhil::plugin_abi
  PRIVATE nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS})

# finhil_plugin_module(NAME <target> SOURCES ... [LIBS ...] [DEFINES ...]): a plugin .so in build/lib.
function(finhil_plugin_module)
  cmake_parse_arguments(A "" "NAME" "SOURCES;LIBS;DEFINES" ${ARGN})
  add_library(${A_NAME} MODULE ${A_SOURCES})
  target_link_libraries(${A_NAME} PRIVATE finhil::plugin_abi ${A_LIBS})
  target_compile_definitions(${A_NAME} PRIVATE ${A_DEFINES})
  set_target_properties(${A_NAME} PROPERTIES C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden
                                             VISIBILITY_INLINES_HIDDEN ON)
  # keep the static finhil code private to the plugin (no clash with the host's copy)
  target_link_options(${A_NAME} PRIVATE -Wl,--exclude-libs,ALL -Wl,-Bsymbolic -Wl,--no-undefined)
  finhil_warnings(${A_NAME})
endfunction()

# The four built-in controllers behind the plugin ABI (controller=NAME + its design parameters).
finhil_plugin_module(NAME finhil_builtin_plugin SOURCES plugins/builtin_plugin.cpp LIBS finhil::controller finhil::plant_model)
# (installed with the CMake package: cmake/FinhilPackage.cmake)

if(FINHIL_BUILD_TESTS)
  # The example PD plugin built in tree too (the out-of-tree build against an install is tested in examples/).
  finhil_plugin_module(NAME finhil_example_pd_plugin SOURCES ${PROJECT_SOURCE_DIR}/examples/controllers/pd_plugin/pd_plugin.cpp)
  # Bad plugins in plain C (tests/plugins/bad_plugin.c).
  set(_bad not_a_plugin abi_mismatch missing_update create_fails c_zero c_error)
  set(_i 1)
  foreach(v IN LISTS _bad)
    finhil_plugin_module(NAME finhil_test_plugin_${v} SOURCES tests/plugins/bad_plugin.c DEFINES BAD_VARIANT=${_i})
    math(EXPR _i "${_i} + 1")
  endforeach()
  finhil_gtest(NAME finhil_controller_plugin_tests
    SOURCES tests/test_plugin.cpp
    LIBS finhil::controller_plugin finhil::sim finhil::test_alloc nlohmann_json::nlohmann_json
    LABELS controller plugin unit
    TIMEOUT 300)
  add_dependencies(finhil_controller_plugin_tests finhil_builtin_plugin finhil_example_pd_plugin)
  set(_defs FINHIL_BUILTIN_PLUGIN="$<TARGET_FILE:finhil_builtin_plugin>"
            FINHIL_PD_PLUGIN="$<TARGET_FILE:finhil_example_pd_plugin>")
  foreach(v IN LISTS _bad)
    string(TOUPPER ${v} V)
    list(APPEND _defs FINHIL_TEST_PLUGIN_${V}="$<TARGET_FILE:finhil_test_plugin_${v}>")
    add_dependencies(finhil_controller_plugin_tests finhil_test_plugin_${v})
  endforeach()
  target_compile_definitions(finhil_controller_plugin_tests PRIVATE ${_defs})
endif()

add_subdirectory(node)   # finhil-controller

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
  # The certificate cache across processes (miss, hit, corrupted entry recomputed, changed parameter, off).
  add_test(NAME finhil_design_cert_cache
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/tests/cert_cache_cli_test.sh $<TARGET_FILE:finhil>
            ${CMAKE_BINARY_DIR}/test-out/cert-cache
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(finhil_design_cert_cache PROPERTIES LABELS "controller;cli" TIMEOUT 120)
  add_test(NAME finhil_loop_paper_check
    COMMAND $<TARGET_FILE:finhil> loop paper --plant config/plant/reference_fin.yaml
            --out ${CMAKE_BINARY_DIR}/test-out/paper --check
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(finhil_loop_paper_check PROPERTIES LABELS "controller;cli" TIMEOUT 120)
endif()

# The controller library knows the actuator only through finhil::plant_model: neither it nor the controller
# node may link the emulator (no reference to FinActuator, Sensors or the disturbance schedule).
if(FINHIL_BUILD_TESTS)
  add_test(NAME finhil_controller_no_emulator
    COMMAND bash -c "! nm -C \"$1\" \"$2\" | grep -E 'finhil::plant::(FinActuator|Sensors|DisturbanceSchedule)'"
            -- $<TARGET_FILE:finhil_controller> $<TARGET_FILE:finhil-controller>)
  set_tests_properties(finhil_controller_no_emulator PROPERTIES LABELS "controller;structure")
endif()
