# The core in parts. Each folder of src/ is an object library with the dependencies it may
# have, and sees only the headers of those: its include root holds a link to its own folder
# alone, and a target gets the roots of what it links. A wrong include fails to compile.
#
#   process     child processes the host must survive (fork, limits) -> (the system)
#   world       scene, bodies, kinematic chains, meshes             -> sdk, process
#   queries     the geometry facade: collision, visibility, reach   -> world
#   scheduling  scheduler, worker pool, occlusion culling, changes  -> queries, world, process
#   loading     plugin libraries: symbols, ABI stamp, registration  -> sdk, process
#   knowledge   knowledge base, subscriptions, publication, journal,
#               RDF, mirror (an update stream in, never the engine) -> scheduling/changes.hpp
#   binding     a deployment bound to the loaded relations           -> loading, scheduling
#   config      deployment and scenario files, YAML                 -> world
#   engine*.cpp the composition root                                -> all of them
#   host        replay, fact JSON, mirror attach (public API only)  -> (the engine's public headers)
set(_module_roots ${CMAKE_CURRENT_BINARY_DIR}/module-roots)

# vantage_core_module(NAME SOURCES... [DEPENDS module...] [LIBRARIES lib...])
function(vantage_core_module NAME)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPENDS;LIBRARIES" ${ARGN})
  file(MAKE_DIRECTORY ${_module_roots}/${NAME})
  file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/src/${NAME} ${_module_roots}/${NAME}/${NAME} SYMBOLIC)
  add_library(vantage_core_${NAME} OBJECT ${ARG_SOURCES})
  target_include_directories(vantage_core_${NAME} PUBLIC
    $<BUILD_INTERFACE:${_module_roots}/${NAME}> $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
  target_link_libraries(vantage_core_${NAME} PUBLIC vantage::sdk ${ARG_DEPENDS} PRIVATE ${ARG_LIBRARIES})
  set_target_properties(vantage_core_${NAME} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  vantage_set_warnings(vantage_core_${NAME})
  # An include that climbs out of its folder ("../") would bypass the roots: refused here.
  foreach(_source ${ARG_SOURCES})
    file(STRINGS ${_source} _climbing REGEX "^#include \"\\.\\./")
    if(_climbing)
      message(FATAL_ERROR "core/${_source}: includes with ../ (use the folder's name: \"world/scene.hpp\")")
    endif()
  endforeach()
endfunction()

# The change types alone, for the knowledge base (which must not see the scheduler).
file(MAKE_DIRECTORY ${_module_roots}/changes/scheduling)
file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/src/scheduling/changes.hpp ${_module_roots}/changes/scheduling/changes.hpp SYMBOLIC)
add_library(vantage_core_changes INTERFACE)
target_include_directories(vantage_core_changes INTERFACE $<BUILD_INTERFACE:${_module_roots}/changes>)

vantage_core_module(process
  SOURCES src/process/child.cpp)
vantage_core_module(world
  SOURCES src/world/admission.cpp src/world/bodies.cpp src/world/bounds.cpp src/world/kinematics.cpp src/world/mesh_loader.cpp src/world/mesh_importer.cpp src/world/scene.cpp
          src/world/spatial_grid.cpp src/world/urdf_check.cpp
  DEPENDS vantage_core_process
  LIBRARIES assimp::assimp ${urdfdom_LIBRARIES})
target_include_directories(vantage_core_world PRIVATE ${urdfdom_INCLUDE_DIRS})
vantage_core_module(queries
  SOURCES src/queries/geometry.cpp src/queries/collision.cpp src/queries/reach.cpp src/queries/reach_search.cpp
          src/queries/ray_scene.cpp src/queries/ray_casts.cpp src/queries/visibility/sampling.cpp src/queries/visibility/kept_views.cpp
          src/queries/visibility/pixel_grid.cpp src/queries/visibility/visibility.cpp
  DEPENDS vantage_core_world
  LIBRARIES fcl embree Threads::Threads)
vantage_core_module(beliefs
  SOURCES src/beliefs/beliefs.cpp
  DEPENDS vantage_core_queries)
vantage_core_module(scheduling
  SOURCES src/scheduling/scheduler.cpp src/scheduling/scheduler_pairs.cpp src/scheduling/scheduler_beliefs.cpp src/scheduling/worker_pool.cpp
          src/scheduling/occlusion_culling.cpp src/scheduling/watchdog.cpp src/scheduling/isolated_evaluation.cpp
  DEPENDS vantage_core_beliefs vantage_core_queries vantage_core_changes vantage_core_process
  LIBRARIES Threads::Threads)
vantage_core_module(loading
  SOURCES src/loading/plugin_loader.cpp
  DEPENDS vantage_core_process
  LIBRARIES Boost::filesystem ${CMAKE_DL_LIBS})
target_compile_definitions(vantage_core_loading PRIVATE VANTAGE_INSTALL_PLUGIN_DIR="${VANTAGE_INSTALL_PLUGIN_DIR}")
vantage_core_module(knowledge
  SOURCES src/knowledge/knowledge_base.cpp src/knowledge/query.cpp src/knowledge/journal.cpp src/knowledge/rdf.cpp src/knowledge/subscriptions.cpp src/knowledge/publication.cpp
          src/knowledge/sparql_mirror.cpp
  DEPENDS vantage_core_changes
  LIBRARIES SQLite::SQLite3 PkgConfig::SERD nlohmann_json::nlohmann_json Threads::Threads)
vantage_core_module(binding
  SOURCES src/binding/binding.cpp
  DEPENDS vantage_core_loading vantage_core_scheduling)
vantage_core_module(config
  SOURCES src/config/deployment.cpp src/config/scenario.cpp src/config/recording.cpp
  DEPENDS vantage_core_world
  LIBRARIES yaml-cpp nlohmann_json::nlohmann_json)
target_include_directories(vantage_core_config PRIVATE ${urdfdom_INCLUDE_DIRS})

# Host facilities on the engine's public API alone: the scenario replay, the one JSON form of
# facts, the mirror joined to an engine.
vantage_core_module(host
  SOURCES src/host/replay.cpp src/host/fact_json.cpp src/host/mirror_attach.cpp
  LIBRARIES nlohmann_json::nlohmann_json)

set(_modules process world queries beliefs scheduling loading binding knowledge config host)
set(_module_objects)
foreach(_m ${_modules})
  list(APPEND _module_objects $<TARGET_OBJECTS:vantage_core_${_m}>)
endforeach()

add_library(vantage_core STATIC src/engine.cpp src/engine_journal.cpp src/engine_reports.cpp ${_module_objects})
add_library(vantage::core ALIAS vantage_core)
target_include_directories(vantage_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(vantage_core PRIVATE ${urdfdom_INCLUDE_DIRS})
foreach(_m ${_modules})
  target_include_directories(vantage_core PRIVATE $<TARGET_PROPERTY:vantage_core_${_m},INTERFACE_INCLUDE_DIRECTORIES>)
endforeach()
target_link_libraries(vantage_core
  PUBLIC vantage::sdk
  PRIVATE fcl assimp::assimp embree SQLite::SQLite3 PkgConfig::SERD Threads::Threads ${urdfdom_LIBRARIES} yaml-cpp Boost::filesystem nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS})
set_target_properties(vantage_core PROPERTIES EXPORT_NAME core OUTPUT_NAME vantage_core)
vantage_set_warnings(vantage_core)

# The core's internal headers, for its own tests and the bench: every module's root, and the
# libraries their headers name. Never installed.
add_library(vantage_core_internal INTERFACE)
add_library(vantage::core_internal ALIAS vantage_core_internal)
foreach(_m ${_modules})
  target_include_directories(vantage_core_internal INTERFACE $<TARGET_PROPERTY:vantage_core_${_m},INTERFACE_INCLUDE_DIRECTORIES>)
endforeach()
target_include_directories(vantage_core_internal INTERFACE ${urdfdom_INCLUDE_DIRS})
target_link_libraries(vantage_core_internal INTERFACE vantage_core fcl embree Threads::Threads)

# The unit-test harness of the SDK (sdk/include/vantage/sdk/testing), played by the real core.
add_library(vantage_testing STATIC src/testing/harness.cpp src/testing/contract.cpp)
add_library(vantage::testing ALIAS vantage_testing)
target_link_libraries(vantage_testing PUBLIC vantage_core Catch2::Catch2 PRIVATE fcl embree)
target_include_directories(vantage_testing PRIVATE ${urdfdom_INCLUDE_DIRS})
foreach(_m ${_modules})
  target_include_directories(vantage_testing PRIVATE $<TARGET_PROPERTY:vantage_core_${_m},INTERFACE_INCLUDE_DIRECTORIES>)
endforeach()
set_target_properties(vantage_testing PROPERTIES EXPORT_NAME testing OUTPUT_NAME vantage_testing)
vantage_set_warnings(vantage_testing)

# Test and bench support, never in the library users link: the reachability ground truth
# (known-answer scenes, anthropometric working areas) and mesh import as the engine does it.
# Its headers name core internals (the scene, the reach search): what the bench may use of
# them goes through here.
file(MAKE_DIRECTORY ${_module_roots}/support)
file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/src/support ${_module_roots}/support/support SYMBOLIC)
add_library(vantage_bench_support STATIC src/support/reach_truth.cpp src/support/reach_areas.cpp src/support/mesh_import.cpp
  src/support/ray_ceiling.cpp)
add_library(vantage::bench_support ALIAS vantage_bench_support)
target_include_directories(vantage_bench_support PUBLIC ${_module_roots}/support
  $<TARGET_PROPERTY:vantage_core_queries,INTERFACE_INCLUDE_DIRECTORIES> ${urdfdom_INCLUDE_DIRS})
target_link_libraries(vantage_bench_support PUBLIC vantage_core PRIVATE fcl embree)
vantage_set_warnings(vantage_bench_support)

add_library(vantage_catch_main STATIC src/testing/catch_main.cpp)
add_library(vantage::catch_main ALIAS vantage_catch_main)
target_link_libraries(vantage_catch_main PUBLIC Catch2::Catch2)
set_target_properties(vantage_catch_main PROPERTIES EXPORT_NAME catch_main OUTPUT_NAME vantage_catch_main)
