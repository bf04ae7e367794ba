# finhil::test_alloc — the allocation counter of the real-time tests (include/finhil/test/alloc_guard.hpp). An
# OBJECT library: its replaced global operator new/delete must be linked into each test binary that uses it.
add_library(finhil_test_alloc OBJECT alloc_guard.cpp)
add_library(finhil::test_alloc ALIAS finhil_test_alloc)
target_include_directories(finhil_test_alloc PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
finhil_warnings(finhil_test_alloc)
