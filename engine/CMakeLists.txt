# libcairn_engine: geometry, stones, physics, planning, perception, execution,
# project. No GL, no UI toolkit, no sockets: every face (CLI, studio, web)
# calls this same API.
file(GLOB_RECURSE CAIRN_ENGINE_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
list(FILTER CAIRN_ENGINE_SOURCES EXCLUDE REGEX "/perception/")

add_library(cairn_engine STATIC ${CAIRN_ENGINE_SOURCES})
target_include_directories(cairn_engine PUBLIC ${CMAKE_SOURCE_DIR})
target_compile_definitions(cairn_engine PUBLIC
  CAIRN_VERSION="${PROJECT_VERSION}"
  BT_USE_DOUBLE_PRECISION)
target_link_libraries(cairn_engine
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json PkgConfig::BULLET TBB::tbb Threads::Threads
  PRIVATE cairn_warnings assimp::assimp CGAL::CGAL ${HACD_FLOAT64_LIBRARY})
