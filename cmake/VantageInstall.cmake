# Installs the host, the plugins, and the SDK so that out-of-tree plugins can use
#   find_package(vantage) + vantage_add_relation_plugin(...)
include(CMakePackageConfigHelpers)

install(DIRECTORY sdk/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.hpp")
install(FILES ${CMAKE_BINARY_DIR}/sdk/include/vantage/sdk/version.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/vantage/sdk)
install(DIRECTORY core/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.hpp")

install(TARGETS vantage_sdk vantage_core EXPORT vantageTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# The test harness installs when it was built (a build of the CLI and plugins alone, as the
# README's first command makes, has none): the package then offers vantage::testing too.
install(TARGETS vantage_testing vantage_catch_main EXPORT vantageTestingTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT testing OPTIONAL
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS is_on is_in is_next_to is_located_at sees looks_at points_at reachable LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/vantage/plugins)

set(_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/vantage)
install(EXPORT vantageTargets NAMESPACE vantage:: DESTINATION ${_cmake_dir})
install(EXPORT vantageTestingTargets NAMESPACE vantage:: DESTINATION ${_cmake_dir} COMPONENT testing)
set(VANTAGE_TESTING_LIBRARY "${CMAKE_STATIC_LIBRARY_PREFIX}vantage_testing${CMAKE_STATIC_LIBRARY_SUFFIX}")
configure_package_config_file(cmake/vantageConfig.cmake.in ${CMAKE_BINARY_DIR}/vantageConfig.cmake
                              INSTALL_DESTINATION ${_cmake_dir})
write_basic_package_version_file(${CMAKE_BINARY_DIR}/vantageConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/vantageConfig.cmake ${CMAKE_BINARY_DIR}/vantageConfigVersion.cmake
              sdk/cmake/VantagePlugin.cmake cmake/VantageWarnings.cmake
        DESTINATION ${_cmake_dir})
