# finhil::mcap — MCAP file writer (https://mcap.dev/spec) for run.mcap (docs/records.md). File I/O only.
finhil_library(NAME finhil_mcap ALIAS finhil::mcap SOURCES
  src/writer.cpp)

finhil_gtest(NAME finhil_mcap_test
  SOURCES tests/mcap_writer_test.cpp
  LIBS finhil::mcap
  LABELS unit mcap
  TIMEOUT 60)
