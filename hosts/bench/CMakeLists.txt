# vantage-bench: the real engine against a naive baseline and the ray ceiling.
add_executable(vantage-bench main.cpp)
target_link_libraries(vantage-bench PRIVATE vantage::core CLI11::CLI11 embree)
vantage_set_warnings(vantage-bench)
