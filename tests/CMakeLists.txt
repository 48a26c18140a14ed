# Tests of what crosses parts: real plugin loading, broken plugins, the scheduler, the
# knowledge base, incremental evaluation, bad input, examples end to end, the CLI, the
# embedding example of the docs.
add_subdirectory(fixtures/broken_plugins)

# A folder with the location plugins only, for tests of what happens when others are missing.
set(VANTAGE_LOCATION_PLUGIN_DIR ${CMAKE_CURRENT_BINARY_DIR}/location_plugins)
add_custom_target(location_plugins
  COMMAND ${CMAKE_COMMAND} -E make_directory ${VANTAGE_LOCATION_PLUGIN_DIR}
  COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:is_on> $<TARGET_FILE:is_in> $<TARGET_FILE:is_next_to>
          $<TARGET_FILE:is_located_at> ${VANTAGE_LOCATION_PLUGIN_DIR}
  DEPENDS is_on is_in is_next_to is_located_at)

set(_test_definitions
  VANTAGE_TEST_LOCATION_PLUGIN_DIR="${VANTAGE_LOCATION_PLUGIN_DIR}"
  VANTAGE_TEST_PLUGIN_DIR="${VANTAGE_PLUGIN_OUTPUT_DIR}"
  VANTAGE_TEST_FIXTURE_DIR="${VANTAGE_FIXTURE_PLUGIN_DIR}"
  VANTAGE_TEST_MISBEHAVING_DIR="${VANTAGE_MISBEHAVING_PLUGIN_DIR}"
  VANTAGE_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  VANTAGE_EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/examples"
  $<$<BOOL:${VANTAGE_SANITIZE}>:VANTAGE_SANITIZED_BUILD>)

function(vantage_add_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE vantage::core_internal vantage::testing vantage::catch_main)
  target_compile_definitions(${name} PRIVATE ${_test_definitions})
  vantage_set_warnings(${name})
  # Tests that load plugins need them built first.
  add_dependencies(${name} is_on is_in is_next_to is_located_at sees looks_at points_at reachable fixture_plugins
                   location_plugins)
  # --warn NoTests: a name CTest split or mangled runs nothing, and must fail instead.
  catch_discover_tests(${name} TEST_PREFIX "${name}: " EXTRA_ARGS --warn NoTests)
endfunction()

vantage_add_test(plugin_loading_test plugin_loading_test.cpp)
vantage_add_test(contract_test contract_test.cpp)
vantage_add_test(scheduler_test scheduler_test.cpp)
vantage_add_test(knowledge_test knowledge_test.cpp)
vantage_add_test(incremental_test incremental_test.cpp)
vantage_add_test(frame_budget_test frame_budget_test.cpp)
vantage_add_test(spatial_grid_test spatial_grid_test.cpp)
vantage_add_test(ray_scene_test ray_scene_test.cpp)
target_link_libraries(ray_scene_test PRIVATE vantage::bench_support)
vantage_add_test(config_errors_test config_errors_test.cpp)
vantage_add_test(tabletop_test tabletop_test.cpp)
vantage_add_test(beliefs_test beliefs_test.cpp)
vantage_add_test(hardening_test hardening_test.cpp)
vantage_add_test(mesh_import_test mesh_import_test.cpp)
vantage_add_test(isolation_test isolation_test.cpp)
vantage_add_test(paper_fig5_test paper_fig5_test.cpp)
vantage_add_test(paper_fig6_test paper_fig6_test.cpp)
vantage_add_test(geometry_test geometry_test.cpp)
vantage_add_test(bodies_test bodies_test.cpp)
vantage_add_test(visibility_accuracy_test visibility_accuracy_test.cpp)
vantage_add_test(kinematics_test kinematics_test.cpp)
vantage_add_test(runtime_parts_test runtime_parts_test.cpp)
vantage_add_test(reach_search_test reach_search_test.cpp)
target_link_libraries(reach_search_test PRIVATE vantage::bench_support)
if(VANTAGE_SANITIZE)  # a Debug build under sanitizers: fewer known-answer scenes, the same checks
  target_compile_definitions(reach_search_test PRIVATE VANTAGE_REACH_TRUTH_CASES=3)
endif()
vantage_add_test(serve_test serve_test.cpp)
target_link_libraries(serve_test PRIVATE vantage::serve Boost::boost)
vantage_add_test(serve_streams_test serve_streams_test.cpp)
target_link_libraries(serve_streams_test PRIVATE vantage::serve Boost::boost)

# The command line, as a user runs it.
add_test(NAME "cli: run, check, plugins and bad input"
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:vantage> ${PROJECT_SOURCE_DIR})

# Every `$ vantage ...` command the README and docs show, run and compared with what they show.
add_test(NAME "docs: the commands the pages show print what they show"
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/docs_commands_test.py $<TARGET_FILE:vantage> ${PROJECT_SOURCE_DIR})

# The embedding example of docs/embedding.md, extracted from the page itself, compiled and run.
file(READ ${PROJECT_SOURCE_DIR}/docs/embedding.md _embedding_doc)
string(FIND "${_embedding_doc}" "```cpp\n" _start)
if(_start EQUAL -1)
  message(FATAL_ERROR "docs/embedding.md has no ```cpp block")
endif()
math(EXPR _start "${_start} + 7")
string(SUBSTRING "${_embedding_doc}" ${_start} -1 _embedding_code)
string(FIND "${_embedding_code}" "\n```" _end)
string(SUBSTRING "${_embedding_code}" 0 ${_end} _embedding_code)
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/embedding_example.cpp CONTENT "${_embedding_code}\n" @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/docs/embedding.md)
add_executable(embedding_example ${CMAKE_CURRENT_BINARY_DIR}/embedding_example.cpp)
target_link_libraries(embedding_example PRIVATE vantage::core)
vantage_set_warnings(embedding_example)
add_dependencies(embedding_example is_on is_in is_next_to is_located_at)
add_test(NAME "docs: the embedding example runs" COMMAND embedding_example)
set_tests_properties("docs: the embedding example runs" PROPERTIES
                     PASS_REGULAR_EXPRESSION "\\+ \\[ACHILE\\] CUP isOn TABLE")

# A plugin built out of tree against the installed SDK (find_package(vantage)). Instrumented
# libraries cannot be linked into an uninstrumented project, so not in the sanitizer build.
if(NOT VANTAGE_SANITIZE)
  add_test(NAME "sdk: an out-of-tree plugin and an embedding program build and run against the installed package"
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/out_of_tree_test.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/embedding_example.cpp)
endif()
vantage_add_test(query_test query_test.cpp)
vantage_add_test(journal_test journal_test.cpp)
vantage_add_test(scene_restore_test scene_restore_test.cpp)
target_link_libraries(journal_test PRIVATE SQLite::SQLite3)
vantage_add_test(journal_snapshot_test journal_snapshot_test.cpp)
target_link_libraries(journal_snapshot_test PRIVATE SQLite::SQLite3)

# Crash recovery drives the command line as a separate process that it kills.
vantage_add_test(crash_recovery_test crash_recovery_test.cpp)
target_compile_definitions(crash_recovery_test PRIVATE VANTAGE_TEST_CLI="$<TARGET_FILE:vantage>")
add_dependencies(crash_recovery_test vantage)
vantage_add_test(rdf_test rdf_test.cpp)
vantage_add_test(sparql_store_test sparql_store_test.cpp)

# The bench on its smallest scene: the engine's facts must equal the naive baseline's at
# every update (no timing is judged).
if(VANTAGE_BUILD_BENCH)
  add_test(NAME "bench: smoke, the engine's facts equal the naive baseline's"
           COMMAND vantage-bench --smoke --panda ${PROJECT_SOURCE_DIR}/examples/robots/panda/panda_arm.urdf)
  # Every import of the mesh bench must succeed, in each of its three ways (exit 3 otherwise).
  add_test(NAME "bench: mesh import, in the host, the kept importer and a process per file"
           COMMAND vantage-bench --meshes 3 --mesh-dir ${PROJECT_SOURCE_DIR}/tests/data/meshes)
endif()

# The live host through the npm clients (FoxgloveClient, ws), when Node and the project's npm
# packages (npm ci, done by .ci/setup) are there. They test protocols, not memory: the
# sanitizer build runs the C++ clients of serve_test instead.
find_program(NODE_EXECUTABLE node)
if(VANTAGE_SANITIZE)
  message(STATUS "Sanitizer build: the Node tests of vantage serve run in the normal build only")
elseif(NODE_EXECUTABLE AND EXISTS ${PROJECT_SOURCE_DIR}/node_modules/@foxglove/ws-protocol)
  add_test(NAME "serve: a Foxglove client and vantage.v1 schemas (node)"
           COMMAND ${NODE_EXECUTABLE} --test ${CMAKE_CURRENT_SOURCE_DIR}/node/serve_foxglove.test.mjs
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties("serve: a Foxglove client and vantage.v1 schemas (node)" PROPERTIES
                       ENVIRONMENT "VANTAGE_BIN=$<TARGET_FILE:vantage>" TIMEOUT 180)
  # The viewer in Debian's chromium, headless (one browser run; screenshots in test-artifacts/).
  if(EXISTS ${PROJECT_SOURCE_DIR}/node_modules/playwright-core)
    add_test(NAME "serve: the viewer in a real browser (playwright, chromium)"
             COMMAND ${NODE_EXECUTABLE} --test ${CMAKE_CURRENT_SOURCE_DIR}/node/viewer.test.mjs
             WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties("serve: the viewer in a real browser (playwright, chromium)" PROPERTIES
                         ENVIRONMENT "VANTAGE_BIN=$<TARGET_FILE:vantage>;VANTAGE_ARTIFACTS=${CMAKE_BINARY_DIR}/test-artifacts"
                         TIMEOUT 180 RUN_SERIAL TRUE)
  endif()
else()
  message(STATUS "Node or node_modules missing (run npm ci): the Node tests of vantage serve are not registered")
endif()

# The Python client of docs/serve.md against a real server.
add_test(NAME "serve: the Python perception client of docs/serve.md"
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/serve_python_test.sh $<TARGET_FILE:vantage> ${PROJECT_SOURCE_DIR})
set_tests_properties("serve: the Python perception client of docs/serve.md" PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)

# A live session killed (SIGKILL) and restarted on its journal, then exported and replayed.
add_test(NAME "serve: a session killed mid-stream restarts with its scene and beliefs, and its export replays to the same facts"
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/serve_restart_test.py $<TARGET_FILE:vantage> ${PROJECT_SOURCE_DIR})
set_tests_properties("serve: a session killed mid-stream restarts with its scene and beliefs, and its export replays to the same facts"
                     PROPERTIES TIMEOUT 300)

# A module sees only the headers of the modules it may use (core/CMakeLists.txt).
add_test(NAME "layering: a core module cannot include the headers of one it may not use"
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/layering_test.sh ${CMAKE_CXX_COMPILER}
                 "$<TARGET_PROPERTY:vantage_core_knowledge,INCLUDE_DIRECTORIES>;$<TARGET_PROPERTY:Eigen3::Eigen,INTERFACE_INCLUDE_DIRECTORIES>"
                 "$<TARGET_PROPERTY:vantage_core_world,INCLUDE_DIRECTORIES>;$<TARGET_PROPERTY:Eigen3::Eigen,INTERFACE_INCLUDE_DIRECTORIES>"
                 "$<TARGET_PROPERTY:vantage_core_host,INCLUDE_DIRECTORIES>;$<TARGET_PROPERTY:Eigen3::Eigen,INTERFACE_INCLUDE_DIRECTORIES>"
                 ${PROJECT_SOURCE_DIR}/core)

# The live host against the campaign's hostile inputs (docs/reliability.md).
vantage_add_test(serve_hardening_test serve_hardening_test.cpp)
target_link_libraries(serve_hardening_test PRIVATE vantage::serve Boost::boost)
vantage_add_test(perception_doors_test perception_doors_test.cpp)
target_link_libraries(perception_doors_test PRIVATE vantage::serve)
