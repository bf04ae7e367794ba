# finhil::hil_io — tests and benchmarks of the real-time runtime. Included by hil_io/CMakeLists.txt.
finhil_gtest(NAME finhil_rt_tests
  SOURCES
    ${CMAKE_CURRENT_SOURCE_DIR}/tests/rt_histogram_test.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/tests/rt_spsc_test.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/tests/rt_periodic_loop_test.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/tests/rt_watchdog_test.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/tests/rt_publisher_test.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/tests/rt_process_test.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/tests/rt_no_alloc_test.cpp
  LIBS finhil::hil_io finhil::test_alloc
  LABELS rt
  TIMEOUT 120)

# `finhil_rt_bench --period-us 1000 --seconds N [--fifo]` — prints JSON (a command, not a Google Benchmark).
finhil_executable(NAME finhil_rt_bench
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/bench/rt_bench_main.cpp
  LIBS finhil::hil_io nlohmann_json::nlohmann_json CLI11::CLI11)

# Google Benchmark micro-benchmarks (SPSC push/pop, histogram record).
finhil_benchmark(NAME finhil_rt_micro_bench
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/bench/rt_micro_bench.cpp
  LIBS finhil::hil_io)

if(FINHIL_BUILD_TESTS)
  # Smoke: the bench command runs a short real 1 kHz loop and emits valid JSON (no timing assertion).
  add_test(NAME rt_bench_smoke
    COMMAND finhil_rt_bench --period-us 1000 --seconds 0.3 --spsc-items 200000 --validate
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(rt_bench_smoke PROPERTIES LABELS "smoke;rt" TIMEOUT 60)
endif()
