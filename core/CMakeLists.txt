add_library(vantage_core STATIC
  src/bodies.cpp
  src/deployment.cpp
  src/engine.cpp
  src/geometry.cpp
  src/kinematics.cpp
  src/reach.cpp
  src/reach_truth.cpp
  src/journal.cpp
  src/knowledge_base.cpp
  src/mesh_loader.cpp
  src/plugin_loader.cpp
  src/rdf.cpp
  src/sparql_mirror.cpp
  src/ray_scene.cpp
  src/replay.cpp
  src/scenario.cpp
  src/scene.cpp
  src/scheduler.cpp
  src/worker_pool.cpp)
add_library(vantage::core ALIAS vantage_core)
target_include_directories(vantage_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(vantage_core
  PUBLIC vantage::sdk
  PRIVATE fcl assimp::assimp embree SQLite::SQLite3 PkgConfig::SERD Threads::Threads ${urdfdom_LIBRARIES} yaml-cpp Boost::filesystem nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS})
target_include_directories(vantage_core PRIVATE ${urdfdom_INCLUDE_DIRS})
target_compile_definitions(vantage_core PRIVATE VANTAGE_INSTALL_PLUGIN_DIR="${VANTAGE_INSTALL_PLUGIN_DIR}")
set_target_properties(vantage_core PROPERTIES EXPORT_NAME core OUTPUT_NAME vantage_core)
vantage_set_warnings(vantage_core)

# The unit-test harness of the SDK (sdk/include/vantage/sdk/testing), played by the real core.
add_library(vantage_testing STATIC src/testing/harness.cpp)
add_library(vantage::testing ALIAS vantage_testing)
target_link_libraries(vantage_testing PUBLIC vantage_core PRIVATE fcl embree)
target_include_directories(vantage_testing PRIVATE ${urdfdom_INCLUDE_DIRS})
set_target_properties(vantage_testing PROPERTIES EXPORT_NAME testing OUTPUT_NAME vantage_testing)
vantage_set_warnings(vantage_testing)

add_library(vantage_catch_main STATIC src/testing/catch_main.cpp)
add_library(vantage::catch_main ALIAS vantage_catch_main)
target_link_libraries(vantage_catch_main PUBLIC Catch2::Catch2)
set_target_properties(vantage_catch_main PROPERTIES EXPORT_NAME catch_main OUTPUT_NAME vantage_catch_main)
