# bench — finhil::bench: scenario suites (YAML → validated, expanded runs), controller and actuator profiles, and
# the orchestrator (`finhil bench run`, docs/bench.md: DDS plans and run control, the passive CAN listener, the
# records, the reports). One source list, one set of links.
finhil_library(NAME finhil_bench ALIAS finhil::bench
  SOURCES
    src/scenario.cpp
    src/scenario_entry.cpp
    src/scenario_fields.cpp
    src/scenario_parts.cpp
    src/scenario_sweep.cpp
    src/scenario_json.cpp
    src/scenario_search.cpp
    src/controller_profile.cpp
    src/controller_probe.cpp
    src/actuator_profile.cpp
    src/actuator_probe.cpp
    src/plan_msg.cpp
    src/records_writer.cpp
    src/can_recorder.cpp
    src/node_process.cpp
    src/run_slot.cpp
    src/bus_telemetry.cpp
    src/bus_integrity.cpp
    src/bus_timing.cpp
    src/orchestrator.cpp
    src/out_dir.cpp
    src/shard.cpp
    src/run_mcap.cpp
    src/replay.cpp
    src/replay_full.cpp
    src/replay_records.cpp
    ${CMAKE_CURRENT_BINARY_DIR}/finhil_idl_text.cpp)
# run.mcap: the omgidl schema text of the DDS channels is finhil.idl itself, embedded here.
file(READ ${PROJECT_SOURCE_DIR}/idl/finhil.idl FINHIL_IDL_TEXT)
configure_file(src/finhil_idl_text.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/finhil_idl_text.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/idl/finhil.idl)
target_link_libraries(finhil_bench
  PUBLIC
    finhil::plant
    finhil::controller   # scenario.hpp: the Reference is controller::Reference
    finhil::dds          # plan_msg.hpp / records_writer.hpp expose finhil::msg types
    finhil::hil_io       # actuator_profile.hpp exposes hil_io::SafetyConfig
    yaml-cpp
    nlohmann_json::nlohmann_json
  PRIVATE
    finhil::controller_plugin   # controller name `plugin`: the scenario check opens the library
    finhil::reports
    finhil::mcap
    finhil::controller_cycle)   # replay: the controller node's cycle
target_compile_definitions(finhil_bench PRIVATE FINHIL_BENCH_CHECKS_PLUGINS=1)

finhil_gtest(NAME finhil_bench_scenario_test
  SOURCES
    tests/scenario_test.cpp
    tests/scenario_bad_test.cpp
    tests/scenario_targets_test.cpp
  LIBS
    finhil::bench
  LABELS bench)
if(FINHIL_BUILD_TESTS)
  target_compile_definitions(finhil_bench_scenario_test PRIVATE
    FINHIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# Bad input that once escaped --out, hung, crashed or killed (docs/reliability.md).
finhil_gtest(NAME finhil_bench_hardening_test
  SOURCES tests/hardening_test.cpp
  LIBS finhil::bench finhil::reports nlohmann_json::nlohmann_json
  LABELS bench bad_inputs)
if(FINHIL_BUILD_TESTS)
  target_compile_definitions(finhil_bench_hardening_test PRIVATE FINHIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# The bad-input corpus (tests/bad_inputs/, 200+ cases: suites, plant cards, actuator and DDS profiles, flags,
# environment) through every command that reads each: exit 2, the key/flag named, no --out, no node started,
# within 2 s CPU / 200 MB each (docs/reliability.md). DDS domain 110, CAN port 45840 (nothing is started).
if(FINHIL_BUILD_TESTS)
  add_test(NAME finhil_bad_inputs
    COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tests/bad_inputs/run_cases.py $<TARGET_FILE:finhil>
            ${CMAKE_BINARY_DIR}/bad-inputs --domain 110 --can-port 45840
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(finhil_bad_inputs PROPERTIES LABELS "bad_inputs;bench" TIMEOUT 120)
endif()

# Controller profiles (docs/controller-contract.md): load/validate (file:line:col), apply to runs.
finhil_gtest(NAME finhil_bench_controller_profile_test
  SOURCES
    tests/controller_profile_test.cpp
  LIBS
    finhil::bench
  LABELS bench)
if(FINHIL_BUILD_TESTS)
  target_compile_definitions(finhil_bench_controller_profile_test PRIVATE FINHIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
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

# ---------------------------------------------------------------------------------------------------------
# Orchestrator tests: unit, run.mcap, and end to end with real finhil-plant / finhil-controller processes.
# run.mcap read back by an independent reader (@mcap/core under Node, tools/mcap-check/).
if(FINHIL_BUILD_TESTS)
  add_test(NAME finhil_bench_mcap_e2e
    COMMAND bash ${PROJECT_SOURCE_DIR}/tools/mcap-check/mcap_e2e.sh $<TARGET_FILE:finhil> ${CMAKE_BINARY_DIR}/mcap-e2e
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(finhil_bench_mcap_e2e PROPERTIES
    LABELS "bench;mcap;e2e" SKIP_RETURN_CODE 77 TIMEOUT 60)
endif()

finhil_gtest(NAME finhil_bench_run_mcap_test
  SOURCES tests/run_mcap_test.cpp
  LIBS finhil::bench finhil::hil_io finhil::dds finhil_mcap_test_reader nlohmann_json::nlohmann_json
  LABELS bench mcap
  TIMEOUT 60)

finhil_gtest(NAME finhil_bench_orch_test
  SOURCES
    tests/orch_unit_test.cpp
  LIBS
    finhil::bench finhil::reports finhil::hil_io
  LABELS bench orchestrator)
if(FINHIL_BUILD_TESTS)
  target_compile_definitions(finhil_bench_orch_test PRIVATE FINHIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# Shards: every scheduler's variables, conflicts, content IDs and the shard plan (docs/scale-out.md).
finhil_gtest(NAME finhil_bench_shard_test
  SOURCES tests/shard_test.cpp
  LIBS finhil::bench
  LABELS bench unit
  TIMEOUT 30)
if(FINHIL_BUILD_TESTS)
  target_compile_definitions(finhil_bench_shard_test PRIVATE FINHIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# finhil replay (bench/replay.hpp) on runs it records through the bench: real nodes, DDS domains 100-101, udp
# CAN ports 45800-45801.
finhil_gtest(NAME finhil_bench_replay_test
  SOURCES tests/replay_test.cpp
  LIBS finhil::bench finhil::hil_io nlohmann_json::nlohmann_json
  LABELS bench replay e2e
  TIMEOUT 60)
if(FINHIL_BUILD_TESTS)
  target_compile_definitions(finhil_bench_replay_test PRIVATE FINHIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    FINHIL_BIN_DIR="$<TARGET_FILE_DIR:finhil-plant>" FINHIL_EXE="$<TARGET_FILE:finhil>"
    FINHIL_REPLAY_RECORDS="${CMAKE_BINARY_DIR}/replay-e2e")
  add_dependencies(finhil_bench_replay_test finhil finhil-plant finhil-controller)
endif()

# End to end: real finhil-plant / finhil-controller processes, DDS, udp CAN, lockstep (bench/tests/orch_e2e.sh).
if(FINHIL_BUILD_TESTS)
  foreach(case paper bad_suite error_classes kill9_resume shard j2_equivalence html)
    add_test(NAME finhil_bench_orch_${case}
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/orch_e2e.sh ${case} $<TARGET_FILE:finhil>
              ${CMAKE_BINARY_DIR}/orch-e2e
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(finhil_bench_orch_${case} PROPERTIES
      LABELS "bench;orchestrator;e2e" SKIP_RETURN_CODE 77 TIMEOUT 180 RESOURCE_LOCK finhil_bench_e2e)
  endforeach()
endif()

# Run tokens, bus integrity, the outside recorder (bench/tests/integrity_e2e.sh): real nodes, DDS domains 170-177,
# CAN UDP ports 46500-46575; finhil_can_rogue is the second CAN sender of the rogue cases.
if(FINHIL_BUILD_TESTS)
  add_executable(finhil_can_rogue tests/can_rogue.cpp)   # test helper: not installed
  target_link_libraries(finhil_can_rogue PRIVATE finhil::can)
  finhil_warnings(finhil_can_rogue)
  set_target_properties(finhil_can_rogue PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  set(_integrity_helper_rogue_amp10 $<TARGET_FILE:finhil_can_rogue>)
  set(_integrity_helper_rogue_offset $<TARGET_FILE:finhil_can_rogue>)
  set(_integrity_helper_rogue_dup $<TARGET_FILE:finhil_can_rogue>)
  if(TARGET finhil_cyclone_sub)
    set(_integrity_helper_cyclone_record $<TARGET_FILE:finhil_cyclone_sub>)
  endif()
  foreach(case intrusion rogue_amp10 rogue_offset rogue_dup clean_lockstep clean_realtime e2e_off cyclone_record)
    add_test(NAME finhil_bench_integrity_${case}
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/integrity_e2e.sh ${case} $<TARGET_FILE:finhil>
              ${CMAKE_BINARY_DIR}/integrity-e2e ${_integrity_helper_${case}}
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(finhil_bench_integrity_${case} PROPERTIES
      LABELS "bench;integrity;e2e" SKIP_RETURN_CODE 77 TIMEOUT 60)
  endforeach()
endif()

# ---------------------------------------------------------------------------------------------------------
# Actuator profiles + capability negotiation (docs/actuator-contract.md): YAML → validated profile;
# Loop latency (AMP_CMD → ACT_APPLIED echo) and fault resets from CAN frames.
finhil_gtest(NAME finhil_bench_bus_timing_test
  SOURCES tests/bus_timing_test.cpp
  LIBS finhil::bench
  LABELS bench actuator)
# Bus integrity: one sender per contract id on its schedule; rogue senders, duplicates, foreign ids.
finhil_gtest(NAME finhil_bench_bus_integrity_test
  SOURCES tests/bus_integrity_test.cpp
  LIBS finhil::bench
  LABELS bench)
# negotiate(profile, run) → run/skip/error.
finhil_gtest(NAME finhil_bench_actuator_profile_test
  SOURCES tests/actuator_profile_test.cpp
  LIBS finhil::bench
  LABELS bench actuator)
if(FINHIL_BUILD_TESTS)
  target_compile_definitions(finhil_bench_actuator_profile_test PRIVATE FINHIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
# `finhil actuator check|probe` exit codes and the pre-run interlocks against the stand-in actuator
# (tools/standin_actuator/), inside a loopback-only network namespace.
if(FINHIL_BUILD_TESTS)
  add_test(NAME finhil_actuator_cli
    COMMAND bash ${PROJECT_SOURCE_DIR}/tools/netns/confine.sh --capture --
            bash ${PROJECT_SOURCE_DIR}/tools/standin_actuator/tests/actuator_cli_test.sh $<TARGET_FILE:finhil>
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(finhil_actuator_cli PROPERTIES
    LABELS "bench;actuator;standin" SKIP_RETURN_CODE 77 TIMEOUT 120)
endif()
# End to end (needs the orchestrator and the nodes): the same suite against the emulator and the stand-in
# actuator, and the interlocks firing when the stand-in misbehaves (tools/standin_actuator/tests/).
if(FINHIL_BUILD_TESTS)
  foreach(case emulator standin dryrun interlocks sigint)
    add_test(NAME finhil_actuator_swap_${case}
      COMMAND bash ${PROJECT_SOURCE_DIR}/tools/netns/confine.sh --capture --
              bash ${PROJECT_SOURCE_DIR}/tools/standin_actuator/tests/bench_swap_test.sh $<TARGET_FILE:finhil> ${case}
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(finhil_actuator_swap_${case} PROPERTIES
      # Real time against a Python real-time stand-in: run alone, so the parallel fuzzer builds at the start of
      # a ctest -j run cannot starve it (a starved start-up is an infrastructure ERROR, not an interlock).
      LABELS "bench;actuator;standin;e2e" SKIP_RETURN_CODE 77 TIMEOUT 240 RUN_SERIAL TRUE)
  endforeach()
endif()
# The shipped suites, unchanged, against the stand-in actuator in real time (SCHED_FIFO where permitted):
# `actuator check` predicts `bench run` exactly and every run meets its expect under the suite's external
# criteria (tools/standin_actuator/tests/suites_test.sh). DDS domains 134/135, udp CAN ports 46101/46102.
if(FINHIL_BUILD_TESTS)
  set(_suite_index 0)
  foreach(suite paper robustness)
    math(EXPR _domain "134 + ${_suite_index}")
    math(EXPR _port "46101 + ${_suite_index}")
    math(EXPR _suite_index "${_suite_index} + 1")
    add_test(NAME finhil_standin_suite_${suite}
      COMMAND bash ${PROJECT_SOURCE_DIR}/tools/netns/confine.sh --capture --
              bash ${PROJECT_SOURCE_DIR}/tools/standin_actuator/tests/suites_test.sh $<TARGET_FILE:finhil>
                   scenarios/${suite}.yaml ${_domain} ${_port}
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(finhil_standin_suite_${suite} PROPERTIES
      LABELS "bench;actuator;standin;e2e;realtime" SKIP_RETURN_CODE 77 TIMEOUT 120 RUN_SERIAL TRUE)
  endforeach()
endif()
# The bench's reaction to the stand-in's sensor misbehaviours (stuck pot, a clipped TACH's name, a latched fault
# and its reset, 14-bit / 2-deg-offset potentiometer calibration): DDS domains 120-123, udp CAN ports 45880-45883.
if(FINHIL_BUILD_TESTS)
  set(_sensor_case_index 0)
  foreach(case names stuck fault_reset calibration)
    math(EXPR _domain "120 + ${_sensor_case_index}")
    math(EXPR _port "45880 + ${_sensor_case_index}")
    math(EXPR _sensor_case_index "${_sensor_case_index} + 1")
    add_test(NAME finhil_actuator_sensor_${case}
      COMMAND bash ${PROJECT_SOURCE_DIR}/tools/netns/confine.sh --capture --
              bash ${PROJECT_SOURCE_DIR}/tools/standin_actuator/tests/sensor_test.sh $<TARGET_FILE:finhil> ${case}
                   ${_domain} ${_port}
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(finhil_actuator_sensor_${case} PROPERTIES
      LABELS "bench;actuator;standin;e2e" SKIP_RETURN_CODE 77 TIMEOUT 120 RUN_SERIAL TRUE)
  endforeach()
endif()
# Loop latency against the stand-in in real time (ACT_APPLIED echo, conformance C13, a 5 ms late application is
# a FAIL naming loop_latency_ms_max) and the report of a pre-run fault reset: DDS domains 130-133, udp CAN ports
# 46000-46003.
if(FINHIL_BUILD_TESTS)
  set(_latency_case_index 0)
  foreach(case healthy late fault_reset conformance)
    math(EXPR _domain "130 + ${_latency_case_index}")
    math(EXPR _port "46000 + ${_latency_case_index}")
    math(EXPR _latency_case_index "${_latency_case_index} + 1")
    add_test(NAME finhil_actuator_latency_${case}
      COMMAND bash ${PROJECT_SOURCE_DIR}/tools/netns/confine.sh --capture --
              bash ${PROJECT_SOURCE_DIR}/tools/standin_actuator/tests/latency_test.sh $<TARGET_FILE:finhil> ${case}
                   ${_domain} ${_port}
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(finhil_actuator_latency_${case} PROPERTIES
      LABELS "bench;actuator;standin;e2e" SKIP_RETURN_CODE 77 TIMEOUT 120 RUN_SERIAL TRUE)
  endforeach()
endif()
# ---------------------------------------------------------------------------------------------------------

# Worst-case search (`finhil bench falsify`, docs/falsify.md): search algorithms + the in-process
# evaluator (bench/falsify/).
add_subdirectory(falsify)

# ---------------------------------------------------------------------------------------------------------
# libFuzzer on the three loaders (scenario suites, plant cards, actuator profiles): built by clang++ inside the
# test from the loader sources (coverage there) + this build's static libraries, 15 s each, seeded from
# scenarios/, config/ and tests/bad_inputs/ (bench/fuzz/run_loader_fuzz.sh → hil_io/fuzz/run_fuzz.sh); skip (77)
# without clang++/libFuzzer.
if(FINHIL_BUILD_TESTS)
  foreach(loader scenario plant_card actuator_profile)
    add_test(NAME finhil_fuzz_${loader}
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run_loader_fuzz.sh ${loader} 15 ${CMAKE_BINARY_DIR}
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(finhil_fuzz_${loader} PROPERTIES LABELS "bench;fuzz;bad_inputs" TIMEOUT 240
                         SKIP_RETURN_CODE 77 ENVIRONMENT "FINHIL_FUZZ_DIR=${CMAKE_BINARY_DIR}/fuzz")
  endforeach()
endif()
# In-tree libFuzzer targets (the fuzz preset: clang, -DFINHIL_BUILD_FUZZERS=ON).
if(FINHIL_BUILD_FUZZERS AND CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  foreach(fz IN ITEMS bench/fuzz/fuzz_scenario bench/fuzz/fuzz_actuator_profile plant_emulator/fuzz/fuzz_plant_card)
    get_filename_component(fz_name ${fz} NAME)
    add_executable(finhil_${fz_name} ${PROJECT_SOURCE_DIR}/${fz}.cpp)
    target_link_libraries(finhil_${fz_name} PRIVATE finhil::bench)
    target_compile_options(finhil_${fz_name} PRIVATE -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all)
    target_link_options(finhil_${fz_name} PRIVATE -fsanitize=fuzzer,address,undefined)
    finhil_warnings(finhil_${fz_name})
  endforeach()
endif()
