# tools — filled in by its owner

# ---------------------------------------------------------------------------------------------------------
# the Python controller SDK (tools/controller_sdk/) and an external controller under test, end to end
# through `finhil bench run` (docs/controller-contract.md). Inside a loopback-only network namespace (python-can
# joins its multicast group on the default-route interface), like the stand-in actuator's tests.
if(FINHIL_BUILD_TESTS)
  add_test(NAME finhil_controller_sdk_selftest
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/controller_sdk/examples/pd.py --self-test)
  set_tests_properties(finhil_controller_sdk_selftest PROPERTIES LABELS "controller_sdk;python" SKIP_RETURN_CODE 77
                       TIMEOUT 60)
  if(TARGET finhil AND TARGET finhil-plant)
    foreach(case lockstep realtime faults prerun fin_cmd probe)
      add_test(NAME finhil_external_${case}
        COMMAND bash ${PROJECT_SOURCE_DIR}/tools/netns/confine.sh --capture --
                bash ${CMAKE_CURRENT_SOURCE_DIR}/controller_sdk/tests/external_test.sh $<TARGET_FILE:finhil> ${case}
        WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
      set_tests_properties(finhil_external_${case} PROPERTIES
        LABELS "bench;controller_sdk;external;e2e" SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL TRUE)
    endforeach()
    add_test(NAME finhil_controller_profile_plugin
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/controller_sdk/tests/external_test.sh $<TARGET_FILE:finhil> plugin
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(finhil_controller_profile_plugin PROPERTIES
      LABELS "bench;controller_sdk;e2e" SKIP_RETURN_CODE 77 TIMEOUT 200 RUN_SERIAL TRUE)
  endif()
endif()

# The stand-in actuator (tools/standin_actuator/, Python, independent of finhil's code): its packer and CRC
# against canmatrix, and the vendor conformance test run against it inside a loopback-only namespace.
if(FINHIL_BUILD_TESTS)
  add_test(NAME finhil_standin_selftest
    COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tools/standin_actuator/standin_actuator.py --self-test
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(finhil_standin_selftest PROPERTIES LABELS "safety;standin" SKIP_RETURN_CODE 77 TIMEOUT 60)
  add_test(NAME finhil_standin_conformance
    COMMAND bash ${PROJECT_SOURCE_DIR}/tools/netns/confine.sh --capture --
            bash ${PROJECT_SOURCE_DIR}/tools/standin_actuator/tests/conformance_test.sh ${Python3_EXECUTABLE}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(finhil_standin_conformance PROPERTIES
    LABELS "safety;standin" SKIP_RETURN_CODE 77 TIMEOUT 60 RESOURCE_LOCK finhil_udp_43113)
endif()

# ---------------------------------------------------------------------------------------------------------
# finhil_udp_rtt: the raw UDP multicast round trip on 127.0.0.1 between two processes, the floor
# tools/rt-compare.sh compares the nodes' lockstep tick with (docs/realtime.md "Timing near the machine's floor").
add_executable(finhil_udp_rtt rt_compare/udp_rtt.cpp)
finhil_warnings(finhil_udp_rtt)
set_target_properties(finhil_udp_rtt PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
