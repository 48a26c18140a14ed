vantage_add_relation_plugin(reachable SOURCES reachable.cpp TESTS reachable_test.cpp)
