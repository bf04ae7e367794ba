# finhil::hil_io — bus part: backends (socketcan, udp, inproc), emulation, fault injection, candump log.
set(FINHIL_HIL_IO_BUS_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/src/bus.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/msgpack_can.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/bus_emulation.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/emulated_transmitter.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/udp_bus.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/inproc_bus.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/socketcan_bus.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/fault_injection.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/candump_log.cpp)
