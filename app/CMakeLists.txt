# Thin executables: argument parsing and output formatting only; all logic
# lives in the libraries.
file(GLOB CAIRN_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cc)
add_executable(cairn ${CAIRN_CLI_SOURCES})
target_link_libraries(cairn PRIVATE cairn_engine cairn_ur cairn_render cairn_web CLI11::CLI11 cairn_warnings)
target_compile_definitions(cairn PRIVATE CAIRN_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  CAIRN_WEB_CLIENT_DIR="${CMAKE_BINARY_DIR}/web/client")

add_executable(cairn-studio studio/main.cc)
target_link_libraries(cairn-studio PRIVATE cairn_studio CLI11::CLI11 cairn_warnings)

set_target_properties(cairn cairn-studio PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
# Perception (issue 6): `cairn detect`, `cairn scene synth`, `cairn bench detect`.
target_link_libraries(cairn PRIVATE cairn_perception $<TARGET_NAME_IF_EXISTS:cairn_perception_open3d>)
