vantage_add_relation_plugin(is_in SOURCES is_in.cpp TESTS is_in_test.cpp)
