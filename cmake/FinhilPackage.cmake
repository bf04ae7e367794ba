# The installed CMake package for out-of-tree controller plugins (docs/controller-plugins.md):
#   cmake --install build --prefix X   →  X/include/finhil/controller/plugin_abi.h,
#   X/lib/cmake/finhil/{finhilConfig,finhilConfigVersion,finhilTargets}.cmake (finhil::plugin_abi),
#   X/lib/finhil/libfinhil_builtin_plugin.so. Component `plugin_sdk` is just these
#   (cmake --install build --component plugin_sdk --prefix X).
include(CMakePackageConfigHelpers)
if(NOT TARGET finhil_plugin_abi)
  return()
endif()
set(FINHIL_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/finhil)
set(FINHIL_PLUGIN_DIR ${CMAKE_INSTALL_LIBDIR}/finhil)
file(STRINGS ${PROJECT_SOURCE_DIR}/controller/include/finhil/controller/plugin_abi.h _abi_line
     REGEX "^#define FINHIL_PLUGIN_ABI_VERSION ")
string(REGEX MATCH "[0-9]+" FINHIL_PLUGIN_ABI_VERSION "${_abi_line}")

install(TARGETS finhil_plugin_abi EXPORT finhilTargets COMPONENT plugin_sdk)
install(FILES ${PROJECT_SOURCE_DIR}/controller/include/finhil/controller/plugin_abi.h
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/finhil/controller COMPONENT plugin_sdk)
install(EXPORT finhilTargets NAMESPACE finhil:: DESTINATION ${FINHIL_CMAKE_DIR} COMPONENT plugin_sdk)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/finhilConfig.cmake.in
  ${CMAKE_BINARY_DIR}/cmake/finhilConfig.cmake
  INSTALL_DESTINATION ${FINHIL_CMAKE_DIR}
  PATH_VARS CMAKE_INSTALL_INCLUDEDIR FINHIL_PLUGIN_DIR)
# 0.x: a minor release may change the plugin ABI (the loader checks FINHIL_PLUGIN_ABI_VERSION anyway).
write_basic_package_version_file(${CMAKE_BINARY_DIR}/cmake/finhilConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/cmake/finhilConfig.cmake ${CMAKE_BINARY_DIR}/cmake/finhilConfigVersion.cmake
        DESTINATION ${FINHIL_CMAKE_DIR} COMPONENT plugin_sdk)
if(TARGET finhil_builtin_plugin)
  install(TARGETS finhil_builtin_plugin LIBRARY DESTINATION ${FINHIL_PLUGIN_DIR} COMPONENT plugin_sdk)
endif()
