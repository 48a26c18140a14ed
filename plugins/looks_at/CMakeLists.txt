vantage_add_relation_plugin(looks_at SOURCES looks_at.cpp TESTS looks_at_test.cpp)
