# Fault tests (docs/reliability.md, "The fault campaign"). The spawn test is a unit test of the default suite;
# the campaign's cases (label `faults`, opt-in: ctest -L faults) start real benches and nodes on DDS domains
# 142-145 and CAN UDP ports 46300-46399.
if(NOT FINHIL_BUILD_TESTS)
  return()
endif()
add_executable(finhil_fd_lister fd_lister.cpp)
finhil_warnings(finhil_fd_lister)
set_target_properties(finhil_fd_lister PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
finhil_gtest(NAME finhil_faults_spawn_test SOURCES spawn_fds_test.cpp LIBS finhil::bench TIMEOUT 60)
target_compile_definitions(finhil_faults_spawn_test PRIVATE FINHIL_FD_LISTER="$<TARGET_FILE:finhil_fd_lister>")
add_dependencies(finhil_faults_spawn_test finhil_fd_lister)
finhil_gtest(NAME finhil_faults_full_disk_test SOURCES full_disk_test.cpp LIBS finhil::bench finhil::reports TIMEOUT 60)
target_compile_definitions(finhil_faults_full_disk_test PRIVATE FINHIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The fault campaign: one CTest per case (tests/faults/campaign.py --list), label `faults`. Opt-in: a case runs
# only with FINHIL_FAULTS=1 in the environment (`FINHIL_FAULTS=1 ctest --test-dir build -L faults`), else it
# skips; the whole label takes about 4 minutes here (26 cases, 200 s of runs). The cases share DDS domains 142/143 (RESOURCE_LOCK).
# Cases whose behaviour another part of the bench still lacks are DISABLED below, each with what is missing.
find_program(FINHIL_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
execute_process(COMMAND ${FINHIL_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/campaign.py --list
  OUTPUT_VARIABLE faults_cases OUTPUT_STRIP_TRAILING_WHITESPACE)
string(REPLACE "\n" ";" faults_cases "${faults_cases}")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/campaign.py)
# Always run (the default suite, about 15 s together): the cases this part of the bench guarantees.
set(faults_default kill9_plant-lockstep kill9_plant-realtime full_disk-realtime)
# Not yet: case -> the missing behaviour.
# (none at present)
foreach(case IN LISTS faults_cases)
  string(REPLACE "-" "_" tname "faults_${case}")
  set(gate env FINHIL_FAULTS=1)
  if(case IN_LIST faults_default)
    set(gate)
  endif()
  add_test(NAME ${tname}
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_case.sh $<TARGET_FILE:finhil> ${CMAKE_BINARY_DIR}/faults ${case} ${gate})
  set_tests_properties(${tname} PROPERTIES LABELS "faults;process" TIMEOUT 120 SKIP_RETURN_CODE 77
    RESOURCE_LOCK finhil_faults_domains)
  if(DEFINED faults_disabled_${case})
    set_tests_properties(${tname} PROPERTIES DISABLED TRUE)  # see faults_disabled_${case} above
  endif()
endforeach()
