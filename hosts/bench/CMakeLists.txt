# vantage-bench: the real engine against a naive baseline, the paper's visibility method and
# the ray ceiling.
add_executable(vantage-bench main.cpp engine_bench.cpp budget_bench.cpp scenes.cpp plot.cpp serve_bench.cpp reach_bench.cpp soak_bench.cpp scale_bench.cpp mesh_bench.cpp)
# The engine's public API (with vantage/diagnostics.hpp), and the bench-support library for
# the reachability ground truth and mesh import.
target_link_libraries(vantage-bench PRIVATE vantage::core vantage::bench_support vantage::serve Boost::boost CLI11::CLI11)
vantage_set_warnings(vantage-bench)
# Installed when built: a build of the CLI and plugins alone installs without it.
install(TARGETS vantage-bench RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT bench OPTIONAL)
