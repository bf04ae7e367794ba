# finhil_controller_cycle — the node's per-run computation without DDS or a bus (controller_cycle.hpp): the
# controller node runs it on the bus, `finhil replay --controller` on a recorded can.log.
add_library(finhil_controller_cycle STATIC controller_cycle.cpp)
add_library(finhil::controller_cycle ALIAS finhil_controller_cycle)
target_include_directories(finhil_controller_cycle PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_features(finhil_controller_cycle PUBLIC cxx_std_20)
target_link_libraries(finhil_controller_cycle
  PUBLIC finhil::controller finhil::plant_model finhil::hil_io finhil::dds
  PRIVATE finhil::controller_plugin finhil::certificate_cache)
finhil_warnings(finhil_controller_cycle)

# finhil-controller — the controller node (docs/nodes.md). Needs the DDS data model (idl) and hil_io.
finhil_executable(NAME finhil-controller
  SOURCES main.cpp controller_node.cpp
  LIBS finhil::controller finhil::controller_plugin finhil::plant_model finhil::hil_io finhil::dds)
target_compile_definitions(finhil-controller PRIVATE FINHIL_VERSION="${PROJECT_VERSION}")
target_link_libraries(finhil-controller PRIVATE finhil::controller_cycle)
target_include_directories(finhil-controller PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# The node tests (both nodes + the test driver) live in tests/nodes/.
add_subdirectory(${PROJECT_SOURCE_DIR}/tests/nodes ${CMAKE_BINARY_DIR}/tests-nodes)
# Node faults (kill -9 of a node or of the bench, seen from the bus): label `faults`.
add_subdirectory(${PROJECT_SOURCE_DIR}/tests/faults_nodes ${CMAKE_BINARY_DIR}/tests-faults-nodes)
