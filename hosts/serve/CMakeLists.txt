# vantage serve: the live host (HTTP + WebSocket, vantage.v1 and foxglove.websocket.v1).
file(GLOB schema_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/schemas/*/*.json)
set(schemas_cpp ${CMAKE_CURRENT_BINARY_DIR}/schemas.cpp)
add_custom_command(
  OUTPUT ${schemas_cpp}
  COMMAND ${CMAKE_COMMAND} -DSCHEMA_DIR=${CMAKE_CURRENT_SOURCE_DIR}/schemas -DOUTPUT=${schemas_cpp}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_schemas.cmake
  DEPENDS ${schema_files} ${CMAKE_CURRENT_SOURCE_DIR}/embed_schemas.cmake
  COMMENT "Embedding the protocol schemas")

find_package(Threads REQUIRED)
add_library(vantage_serve STATIC server.cpp protocol.cpp foxglove_scene.cpp ${schemas_cpp})
add_library(vantage::serve ALIAS vantage_serve)
target_include_directories(vantage_serve PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vantage_serve PUBLIC vantage::core nlohmann_json::nlohmann_json PRIVATE Boost::boost Threads::Threads)
target_compile_definitions(vantage_serve PRIVATE VANTAGE_VERSION_STRING="${PROJECT_VERSION}")
vantage_set_warnings(vantage_serve)
