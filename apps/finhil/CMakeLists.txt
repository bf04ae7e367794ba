# The umbrella CLI `finhil`. Each subcommand is one cmd_*.cpp that registers itself (see subcommand.hpp).
finhil_executable(NAME finhil
  SOURCES
    main.cpp
  LIBS
    CLI11::CLI11)
target_include_directories(finhil PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(finhil PRIVATE FINHIL_VERSION="${PROJECT_VERSION}")

# finhil_subcommand(<file> <library>...)
function(finhil_subcommand file)
  target_sources(finhil PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/${file})
  target_link_libraries(finhil PRIVATE ${ARGN})
endfunction()

# One line per subcommand file:
finhil_subcommand(cmd_report.cpp finhil::reports)
finhil_subcommand(cmd_plant.cpp finhil::plant)
finhil_subcommand(cmd_scenario.cpp finhil::bench)
finhil_subcommand(cmd_design.cpp finhil::controller finhil::certificate_cache)
finhil_subcommand(cmd_loop.cpp finhil::sim finhil::controller_plugin)
finhil_subcommand(cmd_can.cpp finhil::hil_io)
# `finhil bench falsify` is part of the bench subcommand (cmd_bench.cpp's hook)
finhil_subcommand(cmd_bench.cpp finhil::bench finhil::dds finhil::hil_io finhil::reports finhil::falsify)
finhil_subcommand(cmd_falsify.cpp finhil::bench finhil::dds finhil::hil_io finhil::reports finhil::falsify)
finhil_subcommand(cmd_actuator.cpp finhil::bench finhil::hil_io)
finhil_subcommand(cmd_controller.cpp finhil::bench finhil::hil_io)
finhil_subcommand(cmd_replay.cpp finhil::bench)
finhil_subcommand(cmd_security.cpp finhil::dds)

if(FINHIL_BUILD_TESTS)
  add_test(NAME finhil_cli_typos COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/tests/cli_typos_test.sh $<TARGET_FILE:finhil>
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(finhil_cli_typos PROPERTIES LABELS "cli" TIMEOUT 30)
  # DDS-Security end to end (tests/security_e2e.sh): real bench and node processes, DDS domains 146-149, CAN udp
  # ports 46400-46499. The paper case runs inside the loopback-confinement namespace with a packet capture
  # (exit 3 if anything leaves loopback; skipped where namespaces cannot be made).
  foreach(case paper foreign observer tamper)
    set(_cmd ${CMAKE_CURRENT_SOURCE_DIR}/tests/security_e2e.sh $<TARGET_FILE:finhil> ${CMAKE_BINARY_DIR}/security-e2e-${case} ${case})
    if(case STREQUAL "paper")
      set(_cmd ${PROJECT_SOURCE_DIR}/tools/netns/confine.sh --capture -- ${_cmd})
    endif()
    add_test(NAME security_e2e_${case} COMMAND ${_cmd} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(security_e2e_${case} PROPERTIES LABELS "security;process" TIMEOUT 60 SKIP_RETURN_CODE 77)
  endforeach()
endif()
