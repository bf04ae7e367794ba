# Node faults seen from the bus (docs/nodes.md "Faults of the nodes", docs/reliability.md "Node faults"):
# kill -9 of the controller (real time, lockstep) and of the bench (spawned and attached nodes) during a
# `finhil bench run`, an independent `finhil can log` listener, 2 repetitions each (< 30 s). Included from
# controller/node/CMakeLists.txt. DDS domains 138..141, CAN UDP ports 46201..46204.
# Figures over 5 repetitions: tests/faults_nodes/nodes_faults_test.sh build/bin CASE 5 /tmp/fn-CASE
if(NOT FINHIL_BUILD_TESTS)
  return()
endif()
# attach_bench_kill9: nodes started outside the bench (bench run --attach); they see a killed bench when its slot
# participant's 0.6 s lease runs out (bound 1 s, like the parent-death signal of spawned nodes).
foreach(case rt_controller_kill9 lockstep_controller_kill9 bench_kill9 attach_bench_kill9)
  add_test(NAME faults_nodes_${case}
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/nodes_faults_test.sh $<TARGET_FILE_DIR:finhil-plant> ${case} 2
            ${CMAKE_BINARY_DIR}/faults-nodes-${case}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(faults_nodes_${case} PROPERTIES LABELS "faults;nodes;process" TIMEOUT 90
    RESOURCE_LOCK finhil_nodes_cpu)
endforeach()
