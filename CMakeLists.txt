cmake_minimum_required(VERSION 3.20)
# C is declared as well as C++: PCL's CMake config probes a C compiler.
project(Cairn VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Design and robotic construction of dry-stacked stone structures")

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

# Benchmarks and the planner are meaningless unoptimised: default to an
# optimised build with assertions and debug info.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(CAIRN_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(CAIRN_WERROR "Treat compiler warnings as errors" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

# Real data shared beside the checkout (scanned stones, the paper). Found from
# the source tree, never from the working directory, so CI and developers agree.
get_filename_component(CAIRN_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" ABSOLUTE)

add_library(cairn_warnings INTERFACE)
target_compile_options(cairn_warnings INTERFACE -Wall -Wextra $<$<BOOL:${CAIRN_WERROR}>:-Werror>)
if(CAIRN_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
# The libFuzzer build (`make fuzz`, tests/fuzz): every library instrumented
# for coverage and built with ASan + UBSan; undefined behaviour aborts, so
# that the fuzzer keeps the input.
option(CAIRN_FUZZ "Build the libFuzzer targets (clang; ASan + UBSan)" OFF)
if(CAIRN_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "CAIRN_FUZZ needs clang (libFuzzer): configure with CC=clang CXX=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  # lld (.ci/setup): this folder links every fuzz target and every test
  # executable with the sanitizer runtimes; ld.bfd took most of its build.
  add_link_options(-fsanitize=address,undefined -fuse-ld=lld)
endif()

# ---- third-party dependencies (all from Debian 12 packages; see .ci/setup) ----
find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
find_package(TBB REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(assimp REQUIRED)
find_package(CGAL REQUIRED)

# Bullet in double precision: stones are ~10 cm and stacks are judged on
# millimetres; single precision loses that in contact resolution.
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet-float64)
find_library(HACD_FLOAT64_LIBRARY NAMES HACD-float64 REQUIRED)

pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
pkg_check_modules(GLFW REQUIRED IMPORTED_TARGET glfw3)
set(OpenGL_GL_PREFERENCE GLVND)
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)

# Debian's civetweb CMake config references the `civetweb` binary package's
# files; finding the libraries directly avoids depending on that layout.
find_path(CIVETWEB_INCLUDE_DIR civetweb.h REQUIRED)
find_library(CIVETWEB_LIBRARY NAMES civetweb REQUIRED)
add_library(civetweb_c INTERFACE)
target_include_directories(civetweb_c INTERFACE ${CIVETWEB_INCLUDE_DIR})
target_link_libraries(civetweb_c INTERFACE ${CIVETWEB_LIBRARY} Threads::Threads)

find_path(STB_INCLUDE_DIR stb_image_write.h PATH_SUFFIXES stb REQUIRED)

# GLPK's simplex solves the rigid-block equilibrium LPs (engine/analysis);
# Debian ships no CMake config for it.
find_path(GLPK_INCLUDE_DIR glpk.h REQUIRED)
find_library(GLPK_LIBRARY NAMES glpk REQUIRED)

add_subdirectory(engine)
add_subdirectory(ui)
add_subdirectory(web)
add_subdirectory(app)

# Our own switch: some dependency configs preset CTest's BUILD_TESTING to OFF.
option(CAIRN_BUILD_TESTS "Build the tests and benchmarks" ON)
if(CAIRN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
