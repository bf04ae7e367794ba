# finhil::hil_io — CAN contract (DBC, codec, E2E), CAN backends, bus emulation, fault injection, RT runtime.
# The source list is assembled from three parts, each with its own owner file:
#   codec.cmake  — DBC codec and E2E protection   (FINHIL_HIL_IO_CODEC_SOURCES, tests, fuzzers)
#   bus.cmake    — backends, emulation, faults    (FINHIL_HIL_IO_BUS_SOURCES, tests)
#   rt.cmake     — real-time cycle runtime        (FINHIL_HIL_IO_RT_SOURCES, tests)
#   safety.cmake — actuator safety interlocks     (FINHIL_HIL_IO_SAFETY_SOURCES, tests)
set(FINHIL_HIL_IO_CODEC_SOURCES "")
set(FINHIL_HIL_IO_BUS_SOURCES "")
set(FINHIL_HIL_IO_RT_SOURCES "")
set(FINHIL_HIL_IO_SAFETY_SOURCES "")
include(${CMAKE_CURRENT_SOURCE_DIR}/sources-codec.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/sources-bus.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/sources-rt.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/sources-safety.cmake OPTIONAL)

finhil_library(NAME finhil_hil_io ALIAS finhil::hil_io
  SOURCES ${FINHIL_HIL_IO_CODEC_SOURCES} ${FINHIL_HIL_IO_BUS_SOURCES} ${FINHIL_HIL_IO_RT_SOURCES}
          ${FINHIL_HIL_IO_SAFETY_SOURCES}
          ${CMAKE_CURRENT_SOURCE_DIR}/src/hil_io.cpp)
target_link_libraries(finhil_hil_io
  PUBLIC Boost::headers Threads::Threads
  PRIVATE ${FINHIL_HIL_IO_PRIVATE_LIBS})

# Tests, fuzzers and benchmarks of each part (they use the library target defined above).
include(${CMAKE_CURRENT_SOURCE_DIR}/codec.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/bus.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/rt.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/safety.cmake OPTIONAL)

# MCAP writer (run.mcap): its own small library in hil_io/mcap/.
add_subdirectory(mcap)
