# finhil::falsify — worst-case search (issue 10, docs/falsify.md): one ask/tell interface, one file per
# algorithm, the in-process evaluator (plant + sensors + controller, scored like the reporter) and the output
# builders. No I/O (the CLI writes the files).
finhil_library(NAME finhil_falsify ALIAS finhil::falsify
  SOURCES
    src/search.cpp
    src/search_vertices.cpp
    src/search_random.cpp
    src/search_cmaes.cpp
    src/evaluate.cpp
    src/falsify.cpp
    src/report.cpp)
target_link_libraries(finhil_falsify
  PUBLIC finhil::bench finhil::controller
  PRIVATE Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads)

finhil_gtest(NAME finhil_falsify_test
  SOURCES tests/falsify_test.cpp
  LIBS finhil::falsify
  LABELS falsify
  TIMEOUT 60)
if(TARGET finhil_falsify_test)
  target_compile_definitions(finhil_falsify_test PRIVATE FINHIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
