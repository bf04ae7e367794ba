# finhil-plant — the plant emulator node (docs/nodes.md). Needs the DDS data model (idl) and hil_io.
# The FIN_CMD frame is sent from the plan's reference: the reference generator of finhil::controller.
finhil_executable(NAME finhil-plant
  SOURCES main.cpp plant_node.cpp plant_node_lockstep.cpp plant_node_realtime.cpp
  LIBS finhil::plant finhil::controller finhil::hil_io finhil::dds)
target_compile_definitions(finhil-plant PRIVATE FINHIL_VERSION="${PROJECT_VERSION}")
target_include_directories(finhil-plant PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
