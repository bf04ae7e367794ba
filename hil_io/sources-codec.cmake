# finhil::hil_io part "codec": the CAN contract (DBC mirror, codec, E2E). Owner: codec.
set(FINHIL_HIL_IO_CODEC_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/src/codec.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/e2e.cpp)
