find_package(GTest REQUIRED)
include(GoogleTest)

# cairn_add_test(NAME SOURCES a.cc b.cc LIBS lib… [LABELS l…])
# One GoogleTest executable; each TEST becomes its own ctest entry.
function(cairn_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main cairn_warnings)
  target_compile_definitions(${name} PRIVATE
    CAIRN_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    CAIRN_SHARED_DIR="${CAIRN_SHARED_DIR}"
    CAIRN_BINARY_DIR="${CMAKE_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${ARG_LABELS}")
endfunction()

# Each area keeps its tests in tests/<area>/ with its own CMakeLists.txt.
file(GLOB CAIRN_TEST_AREAS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/CMakeLists.txt)
foreach(area_file ${CAIRN_TEST_AREAS})
  get_filename_component(area_dir ${area_file} DIRECTORY)
  add_subdirectory(${area_dir})
endforeach()
