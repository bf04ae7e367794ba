# The umbrella CLI `finhil`. Each subcommand is one cmd_*.cpp that registers itself (see subcommand.hpp).
# Add a subcommand: add its file and the library it needs here (explicit lists).
finhil_executable(NAME finhil
  SOURCES
    main.cpp
  LIBS
    CLI11::CLI11)
target_include_directories(finhil PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(finhil PRIVATE FINHIL_VERSION="${PROJECT_VERSION}")
