vantage_add_relation_plugin(points_at SOURCES points_at.cpp TESTS points_at_test.cpp)
