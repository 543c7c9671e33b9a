# libcairn_engine: geometry, stones, physics, planning, analysis, perception,
# execution, project. No GL, no UI toolkit, no sockets: every face (CLI, studio, web)
# calls this same API.
file(GLOB_RECURSE CAIRN_ENGINE_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
list(FILTER CAIRN_ENGINE_SOURCES EXCLUDE REGEX "/perception/")
# engine/robot/ur holds sockets (the UR driver and emulator): its own target below.
list(FILTER CAIRN_ENGINE_SOURCES EXCLUDE REGEX "/robot/ur/")

add_library(cairn_engine STATIC ${CAIRN_ENGINE_SOURCES})
target_include_directories(cairn_engine PUBLIC ${CMAKE_SOURCE_DIR})
target_compile_definitions(cairn_engine PUBLIC
  CAIRN_VERSION="${PROJECT_VERSION}"
  BT_USE_DOUBLE_PRECISION)
target_link_libraries(cairn_engine
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json PkgConfig::BULLET TBB::tbb Threads::Threads
  PRIVATE cairn_warnings assimp::assimp CGAL::CGAL ${HACD_FLOAT64_LIBRARY})
# MuJoCo (issue 16, the second physics engine) stays inside
# engine/physics/mujoco_world.cc: its headers and library are private.
find_package(mujoco REQUIRED)
target_link_libraries(cairn_engine PRIVATE mujoco::mujoco)
# GLPK stays inside engine/analysis/equilibrium.cc (no header includes it).
target_include_directories(cairn_engine SYSTEM PRIVATE ${GLPK_INCLUDE_DIR})
target_link_libraries(cairn_engine PRIVATE ${GLPK_LIBRARY})
# FCL (collision and distance) stays inside engine/robot/collision.cc and OMPL
# (RRT-Connect, path simplification) inside engine/robot/motion.cc: their
# headers are private, so no engine header pulls in FCL, libccd or Boost.
find_package(fcl REQUIRED)
find_package(ompl REQUIRED)
target_link_libraries(cairn_engine PRIVATE fcl ${OMPL_LIBRARIES})
target_include_directories(cairn_engine SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})

# ---- perception (issue 6): point clouds, virtual RGB-D camera, detection ----
# Its own library so that only it pays for PCL: PCL's headers cost ~30 s per
# translation unit, so PCL lives in a few .cc files behind Eigen-only headers,
# and its include dirs and definitions stay PRIVATE here.
find_package(PCL 1.13 REQUIRED COMPONENTS common io kdtree search features keypoints
             registration recognition sample_consensus segmentation filters surface)
file(GLOB CAIRN_PERCEPTION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/perception/*.cc)
add_library(cairn_perception STATIC ${CAIRN_PERCEPTION_SOURCES})
target_link_libraries(cairn_perception PUBLIC cairn_engine PRIVATE cairn_warnings ${PCL_LIBRARIES})
target_include_directories(cairn_perception SYSTEM PRIVATE ${PCL_INCLUDE_DIRS} ${STB_INCLUDE_DIR})
# Debian 12's PCL 1.13 is built as C++14, where its classes allocate through
# Eigen's aligned operator new (EIGEN_MAKE_ALIGNED_OPERATOR_NEW); in Cairn's
# C++17 that macro is empty, so a PCL object made inside libpcl and released
# by a template instantiated here was freed with the global operator delete
# (ASan: alloc-dealloc-mismatch in GeometricConsistencyGrouping). PCL 1.14's
# config adds this very definition for C++17 users (PCL#5793); 1.13's does
# not. No header of Cairn's passes a PCL type out of this library.
target_compile_definitions(cairn_perception PRIVATE ${PCL_DEFINITIONS} EIGEN_HAS_CXX17_OVERALIGN=0)
if(CAIRN_SANITIZE OR CAIRN_FUZZ)
  # Debian's stb_image calls memcpy(NULL, src, 0) for a zero-length PNG
  # chunk (stbi__getn): undefined by the letter of C, harmless in practice,
  # and third-party: the one UBSan check left out, for the file that
  # compiles stb_image (docs/reliability.md).
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/perception/rgbd_io.cc
                              PROPERTIES COMPILE_OPTIONS -fno-sanitize=nonnull-attribute)
endif()
find_package(OpenMP COMPONENTS CXX)
if(OpenMP_CXX_FOUND)
  target_link_libraries(cairn_perception PRIVATE OpenMP::OpenMP_CXX)
endif()

# The Open3D baseline (FPFH + RANSAC + ICP) for `cairn bench detect` only:
# a separate target so nothing else links Open3D.
find_package(Open3D QUIET)
if(Open3D_FOUND AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/perception/open3d/open3d_baseline.cc)
  # Open3D's link options name its own target, so it must be visible where
  # `cairn` links (app/), not only in this directory.
  set_target_properties(Open3D::Open3D PROPERTIES IMPORTED_GLOBAL TRUE)
  add_library(cairn_perception_open3d STATIC ${CMAKE_CURRENT_SOURCE_DIR}/perception/open3d/open3d_baseline.cc)
  target_link_libraries(cairn_perception_open3d PUBLIC cairn_perception PRIVATE cairn_warnings Open3D::Open3D)
  target_compile_definitions(cairn_perception_open3d PUBLIC CAIRN_HAVE_OPEN3D=1)
endif()

# ---- the UR driver's clients and the controller emulator (issue 17) ----
# Their own library: the only engine code that opens sockets (POSIX), so
# that cairn_engine keeps none on its link line.
file(GLOB CAIRN_UR_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/robot/ur/*.cc)
add_library(cairn_ur STATIC ${CAIRN_UR_SOURCES})
target_link_libraries(cairn_ur PUBLIC cairn_engine PRIVATE cairn_warnings Threads::Threads)
