# finhil::hil_io — tests of the actuator safety interlocks (owner: safety, issue 6). Included by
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
    ${CMAKE_CURRENT_SOURCE_DIR}/tests/rt_alloc_guard.cpp
  LIBS finhil::hil_io
  LABELS safety hil_io
  TIMEOUT 60)
