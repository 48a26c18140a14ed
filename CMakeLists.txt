cmake_minimum_required(VERSION 3.22)
project(vantage VERSION 0.1.0 DESCRIPTION "Situation assessment for human-robot interaction" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(VANTAGE_BUILD_TESTS "Build the tests" ON)
option(VANTAGE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(VANTAGE_TSAN "Build with ThreadSanitizer (for the threaded tests)" OFF)
option(VANTAGE_BUILD_BENCH "Build vantage-bench (and its smoke test)" ON)

include(GNUInstallDirs)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake ${CMAKE_CURRENT_SOURCE_DIR}/sdk/cmake)

# The build tree has the install layout, so programs find plugins the same way in both.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(VANTAGE_PLUGIN_OUTPUT_DIR ${CMAKE_BINARY_DIR}/lib/vantage/plugins)
set(VANTAGE_INSTALL_PLUGIN_DIR ${CMAKE_INSTALL_FULL_LIBDIR}/vantage/plugins)

if(VANTAGE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(VANTAGE_TSAN)
  # -Wno-tsan: Boost.Asio fences, which ThreadSanitizer does not model, warn in every file using it.
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer -Wno-tsan)
  add_link_options(-fsanitize=thread)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(fcl 0.7 REQUIRED)
find_package(assimp 5.2 REQUIRED)
find_package(embree 3.13 REQUIRED)
find_package(urdfdom REQUIRED)
find_package(Boost 1.74 REQUIRED COMPONENTS filesystem)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SERD REQUIRED IMPORTED_TARGET serd-0)  # RDF syntaxes (Turtle, N-Quads)
find_package(Catch2 2.13 REQUIRED)  # the SDK's unit-test harness is part of the SDK

include(VantageWarnings)
include(VantagePlugin)
if(VANTAGE_BUILD_TESTS)
  include(CTest)
  include(Catch)
endif()

add_subdirectory(sdk)
add_subdirectory(core)
add_subdirectory(plugins)
add_subdirectory(hosts)

if(VANTAGE_BUILD_TESTS)
  add_subdirectory(tests)
endif()

include(VantageInstall)
