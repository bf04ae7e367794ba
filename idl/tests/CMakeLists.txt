# idl tests: unit tests (gtest), two-process pub/sub, late joiner, liveliness, loopback confinement, Cyclone interop.
add_executable(finhil_dds_tool dds_tool.cpp)   # test helper: not installed
target_link_libraries(finhil_dds_tool PRIVATE finhil::dds)
finhil_warnings(finhil_dds_tool)
set_target_properties(finhil_dds_tool PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)

finhil_gtest(NAME test_dds SOURCES test_dds.cpp LIBS finhil::dds LABELS "dds;unit" TIMEOUT 60)
finhil_gtest(NAME test_security SOURCES test_security.cpp LIBS finhil::dds LABELS "dds;unit;security" TIMEOUT 60)

set(_dds_script ${CMAKE_CURRENT_SOURCE_DIR}/dds_process_test.sh)
set(_confine ${PROJECT_SOURCE_DIR}/tools/netns/confine.sh)
# Each test on its own domain id, so that `ctest -j` cannot mix them even across partitions.
function(finhil_dds_process_test name domain)
  add_test(NAME ${name} COMMAND ${CMAKE_COMMAND} -E env FINHIL_DDS_DOMAIN=${domain} ${ARGN}
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(${name} PROPERTIES LABELS "dds;integration" TIMEOUT 60 SKIP_RETURN_CODE 77)
endfunction()
finhil_dds_process_test(dds_pubsub_two_process 150 ${_dds_script} pubsub $<TARGET_FILE:finhil_dds_tool>)
finhil_dds_process_test(dds_late_joiner 151 ${_dds_script} late-joiner $<TARGET_FILE:finhil_dds_tool>)
finhil_dds_process_test(dds_liveliness_kill9 152 ${_dds_script} liveliness $<TARGET_FILE:finhil_dds_tool>)
finhil_dds_process_test(dds_liveliness_stall 156 ${_dds_script} stall $<TARGET_FILE:finhil_dds_tool>)
# Loopback confinement of the DEFAULT profile: the pub/sub run inside a namespace with a veth "LAN"; any
# packet on it fails the test (exit 3).
finhil_dds_process_test(dds_loopback_confined 153
  ${_confine} --capture -- ${_dds_script} pubsub $<TARGET_FILE:finhil_dds_tool>)
# The same with the SHM transport removed from the profile: user data over UDPv4 on 127.0.0.1 too.
finhil_dds_process_test(dds_loopback_confined_udp 155
  ${_confine} --capture -- ${_dds_script} pubsub-udp $<TARGET_FILE:finhil_dds_tool>)

# Cyclone DDS interoperability: the same finhil.idl through Cyclone's idlc into a C subscriber.
find_package(CycloneDDS QUIET)
find_program(CYCLONEDDS_IDLC idlc)
if(CycloneDDS_FOUND AND CYCLONEDDS_IDLC)
  set(_cyc_dir ${CMAKE_CURRENT_BINARY_DIR}/cyclone)
  add_custom_command(
    OUTPUT ${_cyc_dir}/finhil.c ${_cyc_dir}/finhil.h
    COMMAND ${CMAKE_COMMAND} -E make_directory ${_cyc_dir}
    COMMAND ${CYCLONEDDS_IDLC} -l c -x final -o ${_cyc_dir} ${PROJECT_SOURCE_DIR}/idl/finhil.idl
    DEPENDS ${PROJECT_SOURCE_DIR}/idl/finhil.idl
    COMMENT "Cyclone idlc: finhil.idl -> C"
    VERBATIM)
  set_source_files_properties(${_cyc_dir}/finhil.c PROPERTIES COMPILE_OPTIONS "-w" GENERATED TRUE)
  add_executable(finhil_cyclone_sub cyclone_sub.c ${_cyc_dir}/finhil.c)
  target_include_directories(finhil_cyclone_sub SYSTEM PRIVATE ${_cyc_dir})
  target_link_libraries(finhil_cyclone_sub PRIVATE CycloneDDS::ddsc)
  finhil_warnings(finhil_cyclone_sub)
  set_target_properties(finhil_cyclone_sub PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  finhil_dds_process_test(dds_cyclone_interop 154
    ${_confine} --capture -- ${_dds_script} cyclone $<TARGET_FILE:finhil_dds_tool> $<TARGET_FILE:finhil_cyclone_sub>)
  finhil_dds_process_test(dds_cyclone_unregister 178
    ${_confine} --capture -- ${_dds_script} cyclone-unregister $<TARGET_FILE:finhil_dds_tool> $<TARGET_FILE:finhil_cyclone_sub>)
else()
  message(STATUS "finhil idl: Cyclone DDS (cyclonedds-dev, idlc) not found — dds_cyclone_interop test skipped")
endif()
