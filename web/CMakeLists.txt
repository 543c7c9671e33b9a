# cairn_web: the HTTP/WebSocket server (civetweb) over the engine API.
file(GLOB_RECURSE CAIRN_WEB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/server/*.cc)
add_library(cairn_web STATIC ${CAIRN_WEB_SOURCES})
target_include_directories(cairn_web PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(cairn_web PUBLIC cairn_engine civetweb_c PRIVATE cairn_warnings)
