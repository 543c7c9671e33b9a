# cairn_render: the OpenGL 3.3 core renderer shared by the studio, `cairn
# render`, web thumbnails and the screenshot tests; headless through EGL.
file(GLOB_RECURSE CAIRN_RENDER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/render/*.cc)
add_library(cairn_render STATIC ${CAIRN_RENDER_SOURCES})
target_include_directories(cairn_render PUBLIC ${CMAKE_SOURCE_DIR} PRIVATE ${STB_INCLUDE_DIR})
target_compile_definitions(cairn_render PUBLIC GL_GLEXT_PROTOTYPES EGL_EGLEXT_PROTOTYPES)
target_link_libraries(cairn_render
  PUBLIC cairn_engine OpenGL::OpenGL OpenGL::EGL PkgConfig::GLFW
  PRIVATE cairn_warnings)

# cairn_studio: the Dear ImGui design tool over the engine and the renderer.
file(GLOB_RECURSE CAIRN_STUDIO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/studio/*.cc)
add_library(cairn_studio STATIC ${CAIRN_STUDIO_SOURCES})
target_include_directories(cairn_studio PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(cairn_studio
  PUBLIC cairn_render PkgConfig::IMGUI PkgConfig::GLFW ${CMAKE_DL_LIBS}
  PRIVATE cairn_warnings)
