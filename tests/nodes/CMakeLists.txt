# Node tests (docs/nodes.md "Tests"): real finhil-plant / finhil-controller processes driven by the
# test-only bench stand-in finhil_run_driver. Included from controller/node/CMakeLists.txt.
if(NOT FINHIL_BUILD_TESTS)
  return()
endif()
add_executable(finhil_run_driver run_driver.cpp)
target_link_libraries(finhil_run_driver PRIVATE finhil::controller finhil::plant finhil::hil_io finhil::dds)
finhil_warnings(finhil_run_driver)
set_target_properties(finhil_run_driver PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
