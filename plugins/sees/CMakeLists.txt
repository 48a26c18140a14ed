vantage_add_relation_plugin(sees SOURCES sees.cpp TESTS sees_test.cpp)
