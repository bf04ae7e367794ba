# Tests of examples/ (issue 15). The example itself is a separate CMake project (examples/controllers/pd_plugin)
# built against an installed finhil; this file only registers the CTest that does so.
if(NOT TARGET finhil OR NOT TARGET finhil_builtin_plugin)
  return()
endif()
# Stage the package (cmake --install --component plugin_sdk into build/stage), configure + build the PD example
# out of tree against it, run its suite through `finhil bench run` (own DDS domain 225, udp port 45250).
add_test(NAME finhil_plugin_example_out_of_tree
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/plugin_example_test.sh ${CMAKE_BINARY_DIR} $<TARGET_FILE:finhil>
          ${CMAKE_COMMAND} ${CMAKE_CXX_COMPILER}
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(finhil_plugin_example_out_of_tree PROPERTIES
  LABELS "controller;plugin;e2e" SKIP_RETURN_CODE 77 TIMEOUT 300)
