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
    ${FINHIL_BUS_DIR}/tests/bus_fault_test.cpp
  LIBS finhil::hil_io
  LABELS unit hil_io bus
  TIMEOUT 60)

# One-way latency / frames/s through the udp backend between two processes (prints JSON; docs/can-bus.md).
finhil_executable(NAME finhil_can_bench
  SOURCES ${FINHIL_BUS_DIR}/bench/can_bench.cpp
  LIBS finhil::hil_io)

if(FINHIL_BUILD_TESTS)
  # python-can udp_multicast <-> finhil udp backend, both directions, inside a network namespace whose only
  # multicast route is lo (python-can joins on the default-route interface); the capture on the veth proves
  # that nothing left loopback (confine.sh exits 3 otherwise).
  add_test(NAME hil_io.bus.pycan_interop
    COMMAND bash ${PROJECT_SOURCE_DIR}/tools/netns/confine.sh --capture --
            ${Python3_EXECUTABLE} ${FINHIL_BUS_DIR}/tests/bus_pycan_interop.py --finhil $<TARGET_FILE:finhil>
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(hil_io.bus.pycan_interop PROPERTIES LABELS "hil_io;bus;python;netns" TIMEOUT 90
                       SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)

  # Loopback confinement: the default udp URI stays on lo (0 packets on the veth), and a control run on the
  # veth is caught by the capture.
  add_test(NAME hil_io.bus.loopback_confinement
    COMMAND bash ${FINHIL_BUS_DIR}/tests/bus_confinement.sh $<TARGET_FILE:finhil>
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(hil_io.bus.loopback_confinement PROPERTIES LABELS "hil_io;bus;netns" TIMEOUT 90
                       SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)

  # libFuzzer on the bus decoders (msgpack, candump text), 20 s, via the codec part's generic runner.
  add_test(NAME hil_io.bus.fuzz_msgpack
    COMMAND bash ${FINHIL_BUS_DIR}/fuzz/run_fuzz.sh ${FINHIL_BUS_DIR}/fuzz/fuzz_msgpack.cpp 20
            ${FINHIL_BUS_DIR}/src/msgpack_can.cpp ${FINHIL_BUS_DIR}/src/candump_log.cpp
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(hil_io.bus.fuzz_msgpack PROPERTIES LABELS "hil_io;bus;fuzz" TIMEOUT 240
                       SKIP_RETURN_CODE 77 ENVIRONMENT "FINHIL_FUZZ_DIR=${CMAKE_BINARY_DIR}/fuzz")
endif()

# No allocation in send()/poll() of every backend and of the fault injector (uses the rt part's test
# allocation counter, which replaces operator new in its own binary).
finhil_gtest(NAME finhil_bus_rt_tests
  SOURCES
    ${FINHIL_BUS_DIR}/tests/bus_no_alloc_test.cpp
  LIBS finhil::hil_io finhil::test_alloc
  LABELS unit hil_io bus rt
  TIMEOUT 60)
