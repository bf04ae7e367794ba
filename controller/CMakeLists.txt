# finhil::controller — the paper's four controllers, the design tool, the reference generator and the
# in-process closed loop. Pure: no I/O, no threads.
finhil_library(NAME finhil_controller ALIAS finhil::controller
  SOURCES
    src/linalg.cpp
    src/bounding.cpp
    src/reference.cpp
    src/design.cpp
    src/design_report.cpp
    src/controllers.cpp
    src/closed_loop.cpp)
target_link_libraries(finhil_controller
  PUBLIC finhil::plant Eigen3::Eigen
  PRIVATE nlohmann_json::nlohmann_json)

finhil_gtest(NAME finhil_controller_tests
  SOURCES
    tests/test_linalg.cpp
    tests/test_design.cpp
    tests/test_reference.cpp
    tests/test_controllers.cpp
    tests/test_closed_loop.cpp
    tests/alloc_guard.cpp
  LIBS finhil::controller nlohmann_json::nlohmann_json
  LABELS controller unit
  TIMEOUT 300)

finhil_benchmark(NAME finhil_controller_bench
  SOURCES bench/bench_controller.cpp
  LIBS finhil::controller)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/node/CMakeLists.txt)
  add_subdirectory(node)
endif()
