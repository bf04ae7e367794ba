# idl — finhil's DDS data model (finhil.idl) compiled by fastddsgen at build time, plus the thin wrapper
# finhil::dds (Participant / Writer<T> / Reader<T>, topic names, XML QoS profiles in config/dds/).

find_program(FASTDDSGEN_EXECUTABLE fastddsgen REQUIRED)

set(FINHIL_IDL_FILE ${CMAKE_CURRENT_SOURCE_DIR}/finhil.idl)
set(FINHIL_IDL_GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(FINHIL_IDL_GEN_INC ${FINHIL_IDL_GEN_DIR}/include/finhil/msg)   # included as <finhil/msg/finhil.h>
set(FINHIL_IDL_GENERATED
  ${FINHIL_IDL_GEN_INC}/finhil.h
  ${FINHIL_IDL_GEN_INC}/finhil.cxx
  ${FINHIL_IDL_GEN_INC}/finhilPubSubTypes.h
  ${FINHIL_IDL_GEN_INC}/finhilPubSubTypes.cxx)
add_custom_command(
  OUTPUT ${FINHIL_IDL_GENERATED}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${FINHIL_IDL_GEN_INC}
  COMMAND ${FASTDDSGEN_EXECUTABLE} -replace -d ${FINHIL_IDL_GEN_INC} ${FINHIL_IDL_FILE}
  DEPENDS ${FINHIL_IDL_FILE}
  COMMENT "fastddsgen: generating the finhil DDS types from finhil.idl"
  VERBATIM)
# Generated code is not ours to make warning-clean: compile it without warnings.
set_source_files_properties(
  ${FINHIL_IDL_GEN_INC}/finhil.cxx ${FINHIL_IDL_GEN_INC}/finhilPubSubTypes.cxx
  PROPERTIES COMPILE_OPTIONS "-w" GENERATED TRUE)

# Where the default profile lives: the source tree (development) and the install tree.
set(FINHIL_DDS_SOURCE_PROFILE ${PROJECT_SOURCE_DIR}/config/dds/localhost.xml)
set(FINHIL_DDS_INSTALL_PROFILE ${CMAKE_INSTALL_FULL_DATADIR}/finhil/config/dds/localhost.xml)

finhil_library(NAME finhil_dds ALIAS finhil::dds SOURCES
  src/participant.cpp
  src/endpoint.cpp
  src/profile.cpp
  src/node_host.cpp
  src/node_cli.cpp
  src/security.cpp
  ${FINHIL_IDL_GENERATED})
target_include_directories(finhil_dds SYSTEM PUBLIC
  $<BUILD_INTERFACE:${FINHIL_IDL_GEN_DIR}/include>)
target_link_libraries(finhil_dds PUBLIC fastrtps fastcdr Threads::Threads)
# DDS-Security files: CA, identities, S/MIME-signed governance/permissions (src/security.cpp)
find_package(OpenSSL 3 REQUIRED COMPONENTS Crypto)
target_link_libraries(finhil_dds PRIVATE OpenSSL::Crypto)
target_link_libraries(finhil_dds PUBLIC CLI11::CLI11 PRIVATE yaml-cpp)  # node_host/node_cli: finhil nodes
set_source_files_properties(src/profile.cpp PROPERTIES COMPILE_DEFINITIONS
  "FINHIL_DDS_SOURCE_PROFILE=\"${FINHIL_DDS_SOURCE_PROFILE}\";FINHIL_DDS_INSTALL_PROFILE=\"${FINHIL_DDS_INSTALL_PROFILE}\"")
install(TARGETS finhil_dds ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${FINHIL_IDL_GEN_INC}/finhil.h ${FINHIL_IDL_GEN_INC}/finhilPubSubTypes.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/finhil/msg)
install(FILES ${FINHIL_IDL_FILE} DESTINATION ${CMAKE_INSTALL_DATADIR}/finhil/idl)

if(FINHIL_BUILD_TESTS)
  add_subdirectory(tests)
endif()
