vantage_add_relation_plugin(is_on SOURCES is_on.cpp TESTS is_on_test.cpp)
