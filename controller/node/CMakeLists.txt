# finhil-controller — the controller node (docs/nodes.md). Needs the DDS data model (idl) and hil_io.
finhil_executable(NAME finhil-controller
  SOURCES main.cpp controller_node.cpp
  LIBS finhil::controller finhil::controller_plugin finhil::plant finhil::hil_io finhil::dds)
target_compile_definitions(finhil-controller PRIVATE FINHIL_VERSION="${PROJECT_VERSION}")
target_include_directories(finhil-controller PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# The node tests (both nodes + the test driver) live in tests/nodes/.
add_subdirectory(${PROJECT_SOURCE_DIR}/tests/nodes ${CMAKE_BINARY_DIR}/tests-nodes)
