# A PD controller plugin built against an INSTALLED finhil (docs/controller-plugins.md):
#   cmake -S examples/controllers/pd_plugin -B build-pd -DCMAKE_PREFIX_PATH=<finhil install prefix>
#   cmake --build build-pd
# gives libpd_plugin.so; select it in a scenario with
#   controller: {name: plugin, params: {library: /path/to/libpd_plugin.so, wn_hz: 20}}
cmake_minimum_required(VERSION 3.16)
project(finhil_pd_plugin LANGUAGES CXX)

find_package(finhil 0.1 REQUIRED)

add_library(pd_plugin MODULE pd_plugin.cpp)
target_link_libraries(pd_plugin PRIVATE finhil::plugin_abi)
target_compile_features(pd_plugin PRIVATE cxx_std_17)
set_target_properties(pd_plugin PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(pd_plugin PRIVATE -Wall -Wextra -Wshadow -Wconversion)
endif()
install(TARGETS pd_plugin LIBRARY DESTINATION lib)
