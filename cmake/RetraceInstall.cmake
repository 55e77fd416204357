include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

get_property(retrace_modules GLOBAL PROPERTY RETRACE_MODULES)

# retrace::retrace is the one target a downstream project needs.
add_library(retrace INTERFACE)
add_library(retrace::retrace ALIAS retrace)
target_link_libraries(retrace INTERFACE ${retrace_modules})

install(TARGETS ${retrace_modules} retrace EXPORT retraceTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/retrace DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT retraceTargets NAMESPACE retrace::
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/retrace)

configure_package_config_file(cmake/retraceConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/retraceConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/retrace)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/retraceConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/retraceConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/retraceConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/retrace)
