# vantage-bench: the real engine against a naive baseline, the paper's visibility method and
# the ray ceiling.
add_executable(vantage-bench main.cpp scenes.cpp plot.cpp serve_bench.cpp)
target_link_libraries(vantage-bench PRIVATE vantage::core vantage::serve Boost::boost CLI11::CLI11)
vantage_set_warnings(vantage-bench)
