# finhil::hil_io part "codec": tests, the DBC equivalence proof, fuzzers. Included by hil_io/CMakeLists.txt.
set(FINHIL_CODEC_DIR ${CMAKE_CURRENT_SOURCE_DIR})

finhil_gtest(NAME finhil_codec_tests
  SOURCES
    ${FINHIL_CODEC_DIR}/tests/codec_crc_test.cpp
    ${FINHIL_CODEC_DIR}/tests/codec_signal_test.cpp
    ${FINHIL_CODEC_DIR}/tests/codec_messages_test.cpp
    ${FINHIL_CODEC_DIR}/tests/codec_e2e_test.cpp
    ${FINHIL_CODEC_DIR}/tests/codec_noalloc_test.cpp
  LIBS finhil::hil_io finhil::test_alloc
  LABELS unit hil_io codec
  TIMEOUT 60)

if(FINHIL_BUILD_TESTS)
  # JSON-lines driver of the codec for the DBC ⇄ C++ equivalence test (a test helper, not installed).
  add_executable(finhil_codec_probe ${FINHIL_CODEC_DIR}/tests/codec_probe.cpp)
  target_link_libraries(finhil_codec_probe PRIVATE finhil::hil_io nlohmann_json::nlohmann_json)
  finhil_warnings(finhil_codec_probe)

  # The DBC loads in canmatrix without warnings and equals the constexpr tables; canmatrix-encoded frames
  # equal the C++ codec's bytes and decode to the same values (seeded random values + range ends).
  add_test(NAME hil_io.codec.dbc_equivalence
    COMMAND ${Python3_EXECUTABLE} ${FINHIL_CODEC_DIR}/tests/dbc_equivalence.py
            --dbc ${FINHIL_CODEC_DIR}/fin_actuator.dbc --probe $<TARGET_FILE:finhil_codec_probe>
            --samples 300 --seed 20261213
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(hil_io.codec.dbc_equivalence PROPERTIES LABELS "hil_io;codec;python" TIMEOUT 120
                       SKIP_RETURN_CODE 77)

  # libFuzzer on every frame decoder, built by clang++ from source inside the test (default build is g++).
  # 20 s, seeded; skips (77) when clang++ or libFuzzer is missing.
  add_test(NAME hil_io.codec.fuzz_frames
    COMMAND bash ${FINHIL_CODEC_DIR}/fuzz/run_fuzz.sh ${FINHIL_CODEC_DIR}/fuzz/fuzz_frames.cpp 20
            ${FINHIL_CODEC_DIR}/src/codec.cpp ${FINHIL_CODEC_DIR}/src/e2e.cpp
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(hil_io.codec.fuzz_frames PROPERTIES LABELS "hil_io;codec;fuzz" TIMEOUT 240
                       SKIP_RETURN_CODE 77 ENVIRONMENT "FINHIL_FUZZ_DIR=${CMAKE_BINARY_DIR}/fuzz")
endif()

# In-tree libFuzzer targets (clang only): -DFINHIL_BUILD_FUZZERS=ON -DCMAKE_CXX_COMPILER=clang++
if(FINHIL_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(WARNING "FINHIL_BUILD_FUZZERS needs clang (CMAKE_CXX_COMPILER=clang++); fuzzers not built")
  else()
    add_executable(finhil_fuzz_frames ${FINHIL_CODEC_DIR}/fuzz/fuzz_frames.cpp
                   ${FINHIL_CODEC_DIR}/src/codec.cpp ${FINHIL_CODEC_DIR}/src/e2e.cpp)
    target_include_directories(finhil_fuzz_frames PRIVATE ${FINHIL_CODEC_DIR}/include)
    target_compile_features(finhil_fuzz_frames PRIVATE cxx_std_20)
    target_compile_options(finhil_fuzz_frames PRIVATE -g -O1 -fsanitize=fuzzer,address,undefined
                           -fno-sanitize-recover=all)
    target_link_options(finhil_fuzz_frames PRIVATE -fsanitize=fuzzer,address,undefined)
    finhil_warnings(finhil_fuzz_frames)
  endif()
endif()
