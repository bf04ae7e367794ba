# Node tests (docs/nodes.md "Tests"): real finhil-plant / finhil-controller processes driven by the
# test-only bench stand-in finhil_run_driver. Included from controller/node/CMakeLists.txt.
if(NOT FINHIL_BUILD_TESTS)
  return()
endif()
add_executable(finhil_run_driver run_driver.cpp)
target_link_libraries(finhil_run_driver PRIVATE finhil::sim finhil::hil_io finhil::dds)
finhil_warnings(finhil_run_driver)
set_target_properties(finhil_run_driver PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)

# Process-level node tests (each < ~15 s; bounded by TIMEOUT).
foreach(case lockstep_identity lockstep_repeat serve_many tach_filtered late_joiner bad_config bad_plan kill9 realtime)
  add_test(NAME nodes_${case}
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/nodes_test.sh $<TARGET_FILE_DIR:finhil-plant> $<TARGET_FILE_DIR:finhil_run_driver> ${case}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(nodes_${case} PROPERTIES LABELS "nodes;process" TIMEOUT 60 SKIP_RETURN_CODE 77
    RESOURCE_LOCK finhil_nodes_cpu)
endforeach()

# The paper suite in real time on the emulator (finhil bench run; SCHED_FIFO 80 + mlockall where permitted):
# every run meets its expect, no E2E error or timeout. Alone (RUN_SERIAL): real time on a loaded 2-core box.
# DDS domain 116, CAN udp port 45861.
add_test(NAME nodes_realtime_paper
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/realtime_paper_test.sh $<TARGET_FILE:finhil> ${CMAKE_BINARY_DIR}/nodes-realtime-paper
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(nodes_realtime_paper PROPERTIES LABELS "nodes;process;realtime" TIMEOUT 120 RUN_SERIAL TRUE)

# Multi-host: bench, plant and controller in three network namespaces on a bridge (lan profile, udp CAN
# across the bridge). Skips (77) where namespaces cannot be created.
add_test(NAME nodes_multihost
  COMMAND ${PROJECT_SOURCE_DIR}/tools/netns/multihost.sh run $<TARGET_FILE_DIR:finhil-plant> $<TARGET_FILE_DIR:finhil_run_driver> --duration 1
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(nodes_multihost PROPERTIES LABELS "nodes;process;netns" TIMEOUT 90 SKIP_RETURN_CODE 77
  RESOURCE_LOCK finhil_nodes_cpu)
