# cairn_web: the HTTP/WebSocket server (civetweb) over the engine API.
file(GLOB_RECURSE CAIRN_WEB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/server/*.cc)
add_library(cairn_web STATIC ${CAIRN_WEB_SOURCES})
target_include_directories(cairn_web PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(cairn_web PUBLIC cairn_engine civetweb_c PRIVATE cairn_warnings)

# The browser client (web/client): three.js and the app bundled by esbuild
# into build/web/client, from the npm packages `make setup` installs with
# `npm ci` (versions pinned in web/client/package-lock.json; no CDN).
find_program(CAIRN_NODE node)
if(NOT CAIRN_NODE)
  message(FATAL_ERROR "node (Node.js) not found: run `make setup`, which installs Debian's nodejs")
endif()
set(CAIRN_CLIENT_SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/client)
set(CAIRN_CLIENT_OUT ${CMAKE_BINARY_DIR}/web/client)
file(GLOB CAIRN_CLIENT_FILES CONFIGURE_DEPENDS ${CAIRN_CLIENT_SOURCE}/src/*)
add_custom_command(
  OUTPUT ${CAIRN_CLIENT_OUT}/app.js ${CAIRN_CLIENT_OUT}/index.html ${CAIRN_CLIENT_OUT}/style.css
  COMMAND ${CAIRN_NODE} ${CAIRN_CLIENT_SOURCE}/build.mjs ${CAIRN_CLIENT_OUT}
  DEPENDS ${CAIRN_CLIENT_FILES} ${CAIRN_CLIENT_SOURCE}/build.mjs ${CAIRN_CLIENT_SOURCE}/package-lock.json
  COMMENT "Bundling the web client (three.js + esbuild)"
  VERBATIM)
add_custom_target(cairn_web_client ALL DEPENDS ${CAIRN_CLIENT_OUT}/app.js)
