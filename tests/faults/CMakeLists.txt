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
