# finhil::hil_io part "bus": tests, interop/confinement checks, fuzzer and benchmark of the CAN backends,
# the bus emulation and the fault injection. Included by hil_io/CMakeLists.txt.
set(FINHIL_BUS_DIR ${CMAKE_CURRENT_SOURCE_DIR})

finhil_gtest(NAME finhil_bus_tests
  SOURCES
    ${FINHIL_BUS_DIR}/tests/bus_uri_test.cpp
    ${FINHIL_BUS_DIR}/tests/bus_msgpack_test.cpp
    ${FINHIL_BUS_DIR}/tests/bus_emulation_test.cpp
    ${FINHIL_BUS_DIR}/tests/bus_candump_test.cpp
    ${FINHIL_BUS_DIR}/tests/bus_backend_test.cpp
    ${FINHIL_BUS_DIR}/tests/bus_socketcan_test.cpp
  LIBS finhil::hil_io
  LABELS unit hil_io bus
  TIMEOUT 60)
