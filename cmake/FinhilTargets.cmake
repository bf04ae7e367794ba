# Shared helpers for finhil targets.

# Warnings every target is built with.
function(finhil_warnings target)
  target_compile_options(${target} PRIVATE
    $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wshadow -Wconversion -Wpedantic>
    $<$<COMPILE_LANGUAGE:C>:-Wall -Wextra -Wshadow -Wconversion>)
endfunction()

# finhil_library(NAME <name> ALIAS <finhil::x> SOURCES ... )
function(finhil_library)
  cmake_parse_arguments(A "" "NAME;ALIAS" "SOURCES" ${ARGN})
  add_library(${A_NAME} ${A_SOURCES})
  add_library(${A_ALIAS} ALIAS ${A_NAME})
  target_include_directories(${A_NAME} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_features(${A_NAME} PUBLIC cxx_std_20)
  finhil_warnings(${A_NAME})
endfunction()

# finhil_executable(NAME <name> SOURCES ... LIBS ...) — installed, lands in build/bin.
function(finhil_executable)
  cmake_parse_arguments(A "" "NAME" "SOURCES;LIBS" ${ARGN})
  add_executable(${A_NAME} ${A_SOURCES})
  target_link_libraries(${A_NAME} PRIVATE ${A_LIBS})
  finhil_warnings(${A_NAME})
  install(TARGETS ${A_NAME} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endfunction()

# finhil_gtest(NAME <name> SOURCES ... LIBS ... [LABELS ...]) — GoogleTest via CTest.
function(finhil_gtest)
  cmake_parse_arguments(A "" "NAME;TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  if(NOT FINHIL_BUILD_TESTS)
    return()
  endif()
  add_executable(${A_NAME} ${A_SOURCES})
  target_link_libraries(${A_NAME} PRIVATE ${A_LIBS} GTest::gtest GTest::gtest_main)
  finhil_warnings(${A_NAME})
  set_target_properties(${A_NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  if(NOT A_TIMEOUT)
    set(A_TIMEOUT 120)
  endif()
  # gtest_discover_tests cannot pass a list property (the labels after the first would be lost), so the
  # labels are set by a script CTest includes after the discovered tests (it sees ${name}_TESTS).
  if(NOT A_LABELS)
    set(A_LABELS unit)
  endif()
  list(GET A_LABELS 0 first_label)
  gtest_discover_tests(${A_NAME}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    PROPERTIES LABELS "${first_label}" TIMEOUT ${A_TIMEOUT}
    DISCOVERY_TIMEOUT 60)
  list(LENGTH A_LABELS n_labels)
  if(n_labels GREATER 1)
    set(label_script ${CMAKE_CURRENT_BINARY_DIR}/${A_NAME}_labels.cmake)
    file(WRITE ${label_script}
      "foreach(t IN LISTS ${A_NAME}_TESTS)\n  set_tests_properties(\"\${t}\" PROPERTIES LABELS \"${A_LABELS}\")\nendforeach()\n")
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${label_script})
  endif()
endfunction()

# finhil_benchmark(NAME <name> SOURCES ... LIBS ...)
function(finhil_benchmark)
  cmake_parse_arguments(A "" "NAME" "SOURCES;LIBS" ${ARGN})
  if(NOT FINHIL_BUILD_BENCHMARKS)
    return()
  endif()
  add_executable(${A_NAME} ${A_SOURCES})
  target_link_libraries(${A_NAME} PRIVATE ${A_LIBS} benchmark::benchmark)
  finhil_warnings(${A_NAME})
endfunction()
