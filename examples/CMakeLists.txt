# Tests of examples/. The example itself is a separate CMake project (examples/controllers/pd_plugin)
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

# Plugins through the bench with the in-tree plugins (build/lib): declared certificates kept / broken, the
# built-in through the ABI; bad plugins rejected (examples/tests/plugin_bench_test.sh).
if(TARGET finhil_example_pd_plugin)
  foreach(case certificate bad)
    add_test(NAME finhil_plugin_bench_${case}
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/plugin_bench_test.sh ${case} $<TARGET_FILE:finhil>
              $<TARGET_FILE_DIR:finhil_builtin_plugin>
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(finhil_plugin_bench_${case} PROPERTIES
      LABELS "controller;plugin;e2e" SKIP_RETURN_CODE 77 TIMEOUT 180)
  endforeach()
endif()

# The in-process closed loop with a plugin: `finhil loop run --controller plugin --param library=PATH`.
if(TARGET finhil_example_pd_plugin)
  add_test(NAME finhil_plugin_loop_cli
    COMMAND $<TARGET_FILE:finhil> loop run --plant config/plant/reference_fin.yaml --controller plugin
            --param library=$<TARGET_FILE:finhil_example_pd_plugin> --param wn_hz=40 --ref-axis fin --duration 1
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(finhil_plugin_loop_cli PROPERTIES LABELS "controller;plugin;cli"
    PASS_REGULAR_EXPRESSION "fin +plugin +0\\.0[0-9]+ +0\\.[01][0-9]+" FAIL_REGULAR_EXPRESSION "error")  # rms 0.067, peak 0.099
  add_test(NAME finhil_plugin_loop_cli_not_a_plugin
    COMMAND $<TARGET_FILE:finhil> loop run --plant config/plant/reference_fin.yaml --controller plugin
            --param library=$<TARGET_FILE:finhil_test_plugin_not_a_plugin>
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(finhil_plugin_loop_cli_not_a_plugin PROPERTIES LABELS "controller;plugin;cli"
    PASS_REGULAR_EXPRESSION "finhil loop: error: controller plugin '.*not_a_plugin.so': not a finhil plugin")
endif()
