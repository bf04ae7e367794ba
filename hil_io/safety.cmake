# finhil::hil_io — tests of the actuator safety interlocks. Included by
# hil_io/CMakeLists.txt. Deterministic: every test passes the time in (no clock, no sleep).
finhil_gtest(NAME finhil_safety_tests
  SOURCES
    ${CMAKE_CURRENT_SOURCE_DIR}/tests/safety_interlocks_test.cpp
  LIBS finhil::hil_io
  LABELS safety hil_io
  TIMEOUT 60)

# Real-time safety: no heap allocation in on_frame/poll/command (replaces the global operator new).
finhil_gtest(NAME finhil_safety_noalloc_test
  SOURCES
    ${CMAKE_CURRENT_SOURCE_DIR}/tests/safety_noalloc_test.cpp
  LIBS finhil::hil_io finhil::test_alloc
  LABELS safety hil_io
  TIMEOUT 60)

# The stand-in actuator (tools/standin_actuator/, Python, independent of this library): its packer and CRC
# against canmatrix, and the vendor conformance test run against it inside a loopback-only namespace.
if(FINHIL_BUILD_TESTS)
  add_test(NAME finhil_standin_selftest
    COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tools/standin_actuator/standin_actuator.py --self-test
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(finhil_standin_selftest PROPERTIES LABELS "safety;standin" SKIP_RETURN_CODE 77 TIMEOUT 60)
  add_test(NAME finhil_standin_conformance
    COMMAND bash ${PROJECT_SOURCE_DIR}/tools/netns/confine.sh --capture --
            bash ${PROJECT_SOURCE_DIR}/tools/standin_actuator/tests/conformance_test.sh ${Python3_EXECUTABLE}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(finhil_standin_conformance PROPERTIES
    LABELS "safety;standin" SKIP_RETURN_CODE 77 TIMEOUT 60 RESOURCE_LOCK finhil_udp_43113)
endif()
