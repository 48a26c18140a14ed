add_executable(vantage main.cpp)
target_link_libraries(vantage PRIVATE vantage::core vantage::serve CLI11::CLI11 nlohmann_json::nlohmann_json)
vantage_set_warnings(vantage)
install(TARGETS vantage RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
