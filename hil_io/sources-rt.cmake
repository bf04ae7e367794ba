# finhil::hil_io — real-time cycle runtime sources. Included by hil_io/CMakeLists.txt.
set(FINHIL_HIL_IO_RT_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/src/rt_clock.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/rt_histogram.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/rt_periodic_loop.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/rt_process.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/rt_publisher.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/rt_realtime_setup.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/rt_watchdog.cpp)
