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
add_library(vantage_serve STATIC server.cpp session.cpp host_core.cpp vantage_ops.cpp foxglove_bridge.cpp protocol.cpp
            foxglove_scene.cpp ${schemas_cpp})
add_library(vantage::serve ALIAS vantage_serve)
target_include_directories(vantage_serve PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vantage_serve PUBLIC vantage::core nlohmann_json::nlohmann_json PRIVATE Boost::boost Threads::Threads)
target_compile_definitions(vantage_serve PRIVATE VANTAGE_VERSION_STRING="${PROJECT_VERSION}")
vantage_set_warnings(vantage_serve)

# The viewer, served at / : its files and three.js (from the pinned npm package) copied into the
# build tree's share/vantage/web, which `vantage serve` finds beside its program.
set(VANTAGE_WEB_DIR ${CMAKE_BINARY_DIR}/share/vantage/web)
set(three_dir ${PROJECT_SOURCE_DIR}/node_modules/three)
file(GLOB web_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/web/*)
if(EXISTS ${three_dir}/build/three.module.js)
  set(vendor_commands
    COMMAND ${CMAKE_COMMAND} -E make_directory ${VANTAGE_WEB_DIR}/vendor/three/addons/controls
    COMMAND ${CMAKE_COMMAND} -E copy ${three_dir}/build/three.module.js ${three_dir}/build/three.core.js ${three_dir}/LICENSE
            ${VANTAGE_WEB_DIR}/vendor/three/
    COMMAND ${CMAKE_COMMAND} -E copy ${three_dir}/examples/jsm/controls/OrbitControls.js
            ${VANTAGE_WEB_DIR}/vendor/three/addons/controls/)
else()
  message(STATUS "node_modules/three missing (run npm ci): the viewer is served without three.js")
endif()
add_custom_command(
  OUTPUT ${VANTAGE_WEB_DIR}/index.html
  COMMAND ${CMAKE_COMMAND} -E make_directory ${VANTAGE_WEB_DIR}
  COMMAND ${CMAKE_COMMAND} -E copy ${web_files} ${VANTAGE_WEB_DIR}
  ${vendor_commands}
  DEPENDS ${web_files} ${PROJECT_SOURCE_DIR}/package-lock.json
  COMMENT "Copying the viewer and three.js")
add_custom_target(vantage_web ALL DEPENDS ${VANTAGE_WEB_DIR}/index.html)
install(DIRECTORY ${VANTAGE_WEB_DIR}/ DESTINATION ${CMAKE_INSTALL_DATADIR}/vantage/web)
