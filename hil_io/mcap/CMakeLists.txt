# finhil::mcap — MCAP file writer (https://mcap.dev/spec) for run.mcap (docs/records.md). File I/O only.
finhil_library(NAME finhil_mcap ALIAS finhil::mcap SOURCES
  src/writer.cpp)
# zstd chunk compression when Debian's libzstd-dev is there (tools/setup.sh installs it); else uncompressed only.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(FINHIL_ZSTD QUIET IMPORTED_TARGET GLOBAL libzstd)
endif()
if(FINHIL_ZSTD_FOUND)
  target_link_libraries(finhil_mcap PRIVATE PkgConfig::FINHIL_ZSTD)
  target_compile_definitions(finhil_mcap PRIVATE FINHIL_MCAP_HAVE_ZSTD=1)
else()
  message(STATUS "mcap: libzstd not found: run.mcap chunks stay uncompressed")
  target_compile_definitions(finhil_mcap PRIVATE FINHIL_MCAP_HAVE_ZSTD=0)
endif()

# The MCAP reader of the tests (tests/mcap_test_reader.hpp, header only; also used by bench/tests/run_mcap_test.cpp).
if(FINHIL_BUILD_TESTS)
  add_library(finhil_mcap_test_reader INTERFACE)
  target_include_directories(finhil_mcap_test_reader INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  target_link_libraries(finhil_mcap_test_reader INTERFACE finhil::mcap)
  if(FINHIL_ZSTD_FOUND)  # it decompresses zstd chunks
    target_link_libraries(finhil_mcap_test_reader INTERFACE PkgConfig::FINHIL_ZSTD)
    target_compile_definitions(finhil_mcap_test_reader INTERFACE FINHIL_MCAP_HAVE_ZSTD=1)
  endif()
endif()
finhil_gtest(NAME finhil_mcap_test
  SOURCES tests/mcap_writer_test.cpp
  LIBS finhil::mcap finhil_mcap_test_reader
  LABELS unit mcap
  TIMEOUT 60)

# Writer throughput (build/…/finhil_mcap_bench; FINHIL_BUILD_BENCHMARKS).
finhil_benchmark(NAME finhil_mcap_bench SOURCES bench/mcap_bench.cpp LIBS finhil::mcap)
