# finhil::hil_io — actuator safety interlocks. Included by hil_io/CMakeLists.txt.
set(FINHIL_HIL_IO_SAFETY_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/src/interlocks.cpp)
