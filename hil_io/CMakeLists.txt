# hil_io — the actuator's I/O, as three libraries (one include tree, finhil/hil_io/…):
#   finhil::can    — the CAN contract (DBC mirror, codec, E2E), the bus backends (socketcan, udp, inproc) and their
#                    factory, bus emulation, fault injection, candump logs
#   finhil::rt     — the real-time runtime (clock, periodic loop, SPSC rings, publisher, histogram, watchdog,
#                    realtime setup, process helpers)
#   finhil::safety — the actuator safety interlocks (pure, real-time safe)
# finhil::hil_io links all three (what the nodes and the bench use). The MCAP writer is finhil::mcap (mcap/).

finhil_library(NAME finhil_can ALIAS finhil::can
  SOURCES
    src/codec.cpp
    src/e2e.cpp
    src/bus.cpp
    src/bus_factory.cpp
    src/msgpack_can.cpp
    src/bus_emulation.cpp
    src/emulated_transmitter.cpp
    src/udp_bus.cpp
    src/inproc_bus.cpp
    src/socketcan_bus.cpp
    src/fault_injection.cpp
    src/candump_log.cpp)
target_link_libraries(finhil_can PUBLIC Boost::headers Threads::Threads)

finhil_library(NAME finhil_rt ALIAS finhil::rt
  SOURCES
    src/rt_clock.cpp
    src/rt_histogram.cpp
    src/rt_periodic_loop.cpp
    src/rt_process.cpp
    src/rt_publisher.cpp
    src/rt_realtime_setup.cpp
    src/rt_watchdog.cpp)
target_link_libraries(finhil_rt PUBLIC Threads::Threads)

finhil_library(NAME finhil_safety ALIAS finhil::safety
  SOURCES src/interlocks.cpp src/safety_config.cpp)
target_link_libraries(finhil_safety PUBLIC finhil::can)

finhil_library(NAME finhil_hil_io ALIAS finhil::hil_io
  SOURCES src/hil_io.cpp)
target_link_libraries(finhil_hil_io PUBLIC finhil::can finhil::rt finhil::safety)

add_subdirectory(mcap)

# ---------------------------------------------------------------- tests, benchmarks, fuzzers
finhil_gtest(NAME finhil_codec_tests
  SOURCES
    tests/codec_crc_test.cpp
    tests/codec_signal_test.cpp
    tests/codec_messages_test.cpp
    tests/codec_applied_test.cpp
    tests/codec_e2e_test.cpp
    tests/codec_noalloc_test.cpp
  LIBS finhil::can finhil::test_alloc
  LABELS unit hil_io codec
  TIMEOUT 60)

finhil_gtest(NAME finhil_bus_tests
  SOURCES
    tests/bus_uri_test.cpp
    tests/bus_msgpack_test.cpp
    tests/bus_emulation_test.cpp
    tests/bus_candump_test.cpp
    tests/bus_backend_test.cpp
    tests/bus_socketcan_test.cpp
    tests/bus_fault_test.cpp
  LIBS finhil::can
  LABELS unit hil_io bus
  TIMEOUT 60)

# No allocation in send()/poll() of every backend and of the fault injector.
finhil_gtest(NAME finhil_bus_rt_tests
  SOURCES tests/bus_no_alloc_test.cpp
  LIBS finhil::can finhil::test_alloc
  LABELS unit hil_io bus rt
  TIMEOUT 60)

finhil_gtest(NAME finhil_rt_tests
  SOURCES
    tests/rt_histogram_test.cpp
    tests/rt_spsc_test.cpp
    tests/rt_periodic_loop_test.cpp
    tests/rt_trigger_test.cpp
    tests/rt_watchdog_test.cpp
    tests/rt_publisher_test.cpp
    tests/rt_process_test.cpp
    tests/rt_node_counters_test.cpp
    tests/rt_no_alloc_test.cpp
  LIBS finhil::rt finhil::test_alloc
  LABELS rt
  TIMEOUT 120)

# Deterministic: every test passes the time in (no clock, no sleep).
finhil_gtest(NAME finhil_safety_tests
  SOURCES tests/safety_interlocks_test.cpp tests/safety_config_test.cpp
  LIBS finhil::safety
  LABELS safety hil_io
  TIMEOUT 60)

# Real-time safety: no heap allocation in on_frame/poll/command.
finhil_gtest(NAME finhil_safety_noalloc_test
  SOURCES tests/safety_noalloc_test.cpp
  LIBS finhil::safety finhil::test_alloc
  LABELS safety hil_io
  TIMEOUT 60)

# One-way latency / frames/s through the udp backend between two processes (prints JSON; docs/can-bus.md).
finhil_executable(NAME finhil_can_bench
  SOURCES bench/can_bench.cpp
  LIBS finhil::can)

# `finhil_rt_bench --period-us 1000 --seconds N [--fifo]` — prints JSON (a command, not a Google Benchmark).
finhil_executable(NAME finhil_rt_bench
  SOURCES bench/rt_bench_main.cpp
  LIBS finhil::rt nlohmann_json::nlohmann_json CLI11::CLI11)

# Google Benchmark micro-benchmarks (SPSC push/pop, histogram record).
finhil_benchmark(NAME finhil_rt_micro_bench
  SOURCES bench/rt_micro_bench.cpp
  LIBS finhil::rt)

if(FINHIL_BUILD_TESTS)
  # JSON-lines driver of the codec for the DBC ⇄ C++ equivalence test (a test helper, not installed).
  add_executable(finhil_codec_probe tests/codec_probe.cpp)
  target_link_libraries(finhil_codec_probe PRIVATE finhil::can nlohmann_json::nlohmann_json)
  finhil_warnings(finhil_codec_probe)

  # The DBC loads in canmatrix without warnings and equals the constexpr tables; canmatrix-encoded frames
  # equal the C++ codec's bytes and decode to the same values (seeded random values + range ends).
  add_test(NAME hil_io.codec.dbc_equivalence
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tests/dbc_equivalence.py
            --dbc ${CMAKE_CURRENT_SOURCE_DIR}/fin_actuator.dbc --probe $<TARGET_FILE:finhil_codec_probe>
            --samples 300 --seed 20261213
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(hil_io.codec.dbc_equivalence PROPERTIES LABELS "hil_io;codec;python" TIMEOUT 120
                       SKIP_RETURN_CODE 77)

  # libFuzzer on every frame decoder and on the bus decoders (msgpack, candump text), built by clang++ from
  # source inside the test (the default build is g++). 20 s each, seeded; skip (77) without clang++/libFuzzer.
  add_test(NAME hil_io.codec.fuzz_frames
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run_fuzz.sh ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/fuzz_frames.cpp 20
            ${CMAKE_CURRENT_SOURCE_DIR}/src/codec.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/e2e.cpp
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(hil_io.codec.fuzz_frames PROPERTIES LABELS "hil_io;codec;fuzz" TIMEOUT 240
                       SKIP_RETURN_CODE 77 ENVIRONMENT "FINHIL_FUZZ_DIR=${CMAKE_BINARY_DIR}/fuzz")
  add_test(NAME hil_io.bus.fuzz_msgpack
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run_fuzz.sh ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/fuzz_msgpack.cpp 20
            ${CMAKE_CURRENT_SOURCE_DIR}/src/msgpack_can.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/candump_log.cpp
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(hil_io.bus.fuzz_msgpack PROPERTIES LABELS "hil_io;bus;fuzz" TIMEOUT 240
                       SKIP_RETURN_CODE 77 ENVIRONMENT "FINHIL_FUZZ_DIR=${CMAKE_BINARY_DIR}/fuzz")

  # python-can udp_multicast <-> finhil udp backend, both directions, inside a network namespace whose only
  # multicast route is lo (python-can joins on the default-route interface); the capture on the veth proves
  # that nothing left loopback (confine.sh exits 3 otherwise).
  add_test(NAME hil_io.bus.pycan_interop
    COMMAND bash ${PROJECT_SOURCE_DIR}/tools/netns/confine.sh --capture --
            ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tests/bus_pycan_interop.py --finhil $<TARGET_FILE:finhil>
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(hil_io.bus.pycan_interop PROPERTIES LABELS "hil_io;bus;python;netns" TIMEOUT 90
                       SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)

  # Loopback confinement: the default udp URI stays on lo (0 packets on the veth), and a control run on the
  # veth is caught by the capture.
  add_test(NAME hil_io.bus.loopback_confinement
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/bus_confinement.sh $<TARGET_FILE:finhil>
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(hil_io.bus.loopback_confinement PROPERTIES LABELS "hil_io;bus;netns" TIMEOUT 90
                       SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)

  # Smoke: the bench command runs a short real 1 kHz loop and emits valid JSON (no timing assertion).
  add_test(NAME rt_bench_smoke
    COMMAND finhil_rt_bench --period-us 1000 --seconds 0.3 --spsc-items 200000 --validate
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(rt_bench_smoke PROPERTIES LABELS "smoke;rt" TIMEOUT 60)
endif()

# In-tree libFuzzer target (clang only): -DFINHIL_BUILD_FUZZERS=ON -DCMAKE_CXX_COMPILER=clang++
if(FINHIL_BUILD_FUZZERS AND CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  add_executable(finhil_fuzz_frames fuzz/fuzz_frames.cpp src/codec.cpp src/e2e.cpp)
  target_include_directories(finhil_fuzz_frames PRIVATE include)
  target_compile_features(finhil_fuzz_frames PRIVATE cxx_std_20)
  target_compile_options(finhil_fuzz_frames PRIVATE -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all)
  target_link_options(finhil_fuzz_frames PRIVATE -fsanitize=fuzzer,address,undefined)
  finhil_warnings(finhil_fuzz_frames)
elseif(FINHIL_BUILD_FUZZERS)
  message(WARNING "FINHIL_BUILD_FUZZERS needs clang (CMAKE_CXX_COMPILER=clang++); fuzzers not built")
endif()
