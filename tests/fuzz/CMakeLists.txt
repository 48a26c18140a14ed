# libFuzzer targets (clang only: configure with CMAKE_CXX_COMPILER=clang++ and VANTAGE_FUZZ=ON).
# The whole build is instrumented for coverage and AddressSanitizer (VANTAGE_FUZZ adds
# -fsanitize=fuzzer-no-link,address everywhere; VANTAGE_FUZZ_SANITIZERS=undefined puts
# UndefinedBehaviorSanitizer in its place); each target links libFuzzer's main.
# Seed corpora: corpus/<target>/. Runs: .ci/fuzz (seconds each), docs/reliability.md.
set(VANTAGE_FUZZ_TARGETS fuzz_scenario fuzz_deployment fuzz_urdf fuzz_urdf_graph fuzz_journal fuzz_rdf fuzz_mesh fuzz_mesh_answer fuzz_update)
foreach(target IN LISTS VANTAGE_FUZZ_TARGETS)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE vantage::core_internal)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  vantage_set_warnings(${target})
endforeach()
# The live host's update messages: its protocol reader.
target_link_libraries(fuzz_update PRIVATE vantage::serve)
add_custom_target(fuzz_targets DEPENDS ${VANTAGE_FUZZ_TARGETS})
