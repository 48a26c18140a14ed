# vantage-bench: the real engine against a naive baseline, the paper's visibility method and
# the ray ceiling.
add_executable(vantage-bench main.cpp scenes.cpp plot.cpp serve_bench.cpp reach_bench.cpp)
target_link_libraries(vantage-bench PRIVATE vantage::core vantage::serve Boost::boost CLI11::CLI11)
vantage_set_warnings(vantage-bench)
# The reachability search's known-answer scenes live in the core (core/src/reach_truth.hpp).
target_include_directories(vantage-bench PRIVATE ${PROJECT_SOURCE_DIR}/core/src ${urdfdom_INCLUDE_DIRS})
install(TARGETS vantage-bench RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
