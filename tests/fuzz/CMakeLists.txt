# Fuzz targets (docs/reliability.md). One source of truth for each target:
# its name and its seed corpora. In the normal build, cairn_fuzz_replay runs
# every target over its seeds and its kept regressions as a ctest (label
# fuzz); in the fuzz build (CAIRN_FUZZ, clang, `make fuzz`) each target is
# its own libFuzzer binary, and fuzz-targets.txt tells tests/fuzz/run_fuzz
# where its seeds are.
set(CAIRN_FUZZ_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_target.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/files_fuzz.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/protocols_fuzz.cc)
set(CAIRN_FUZZ_LIBS cairn_web cairn_ur cairn_perception cairn_engine)

# cairn_fuzz_target(NAME [SEEDS folder…]): the committed corpus
# tests/fuzz/corpus/NAME, the kept regressions tests/fuzz/regressions/NAME
# (inputs a fuzzer once broke Cairn with), and any folders of the project's
# own files that make good seeds (paths from the source root).
set(CAIRN_FUZZ_TARGET_LINES "")
function(cairn_fuzz_target name)
  cmake_parse_arguments(ARG "" "" "SEEDS" ${ARGN})
  set(folders ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  foreach(seed ${ARG_SEEDS})
    list(APPEND folders ${CMAKE_SOURCE_DIR}/${seed})
  endforeach()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    list(APPEND folders ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  endif()
  if(CAIRN_FUZZ)
    add_executable(fuzz_${name} ${CMAKE_CURRENT_SOURCE_DIR}/libfuzzer_entry.cc
                   $<TARGET_OBJECTS:cairn_fuzz_targets>)
    target_compile_definitions(fuzz_${name} PRIVATE CAIRN_FUZZ_NAME="${name}")
    target_link_libraries(fuzz_${name} PRIVATE cairn_fuzz_targets cairn_warnings)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    set_target_properties(fuzz_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
    add_dependencies(cairn_fuzz_all fuzz_${name})
  endif()
  add_test(NAME fuzz_replay.${name} COMMAND cairn_fuzz_replay ${name} ${folders})
  set_tests_properties(fuzz_replay.${name} PROPERTIES LABELS fuzz)
  list(JOIN folders " " joined)
  set(CAIRN_FUZZ_TARGET_LINES "${CAIRN_FUZZ_TARGET_LINES}${name} ${joined}\n" PARENT_SCOPE)
endfunction()

# The targets are compiled once and linked into every binary as objects (an
# archive would drop their registrations: nothing refers to them by name).
add_library(cairn_fuzz_targets OBJECT ${CAIRN_FUZZ_SOURCES})
target_link_libraries(cairn_fuzz_targets PUBLIC ${CAIRN_FUZZ_LIBS} PRIVATE cairn_warnings)
add_executable(cairn_fuzz_replay ${CMAKE_CURRENT_SOURCE_DIR}/replay_main.cc
               $<TARGET_OBJECTS:cairn_fuzz_targets>)
target_link_libraries(cairn_fuzz_replay PRIVATE cairn_fuzz_targets cairn_warnings)
if(CAIRN_FUZZ)
  add_custom_target(cairn_fuzz_all)
endif()

cairn_fuzz_target(mesh_obj SEEDS assets/stones/default)
cairn_fuzz_target(mesh_ply)
cairn_fuzz_target(mesh_stl)
cairn_fuzz_target(mesh_gltf)
cairn_fuzz_target(library_manifest)
cairn_fuzz_target(cloud_pcd)
cairn_fuzz_target(cloud_ply)
cairn_fuzz_target(rgbd_intrinsics)
cairn_fuzz_target(rgbd_depth_png)
cairn_fuzz_target(plan)
cairn_fuzz_target(project)
cairn_fuzz_target(cell SEEDS assets/cells)
cairn_fuzz_target(journal)
cairn_fuzz_target(web_api)
cairn_fuzz_target(urscript)
cairn_fuzz_target(rtde)

file(WRITE ${CMAKE_BINARY_DIR}/fuzz-targets.txt "${CAIRN_FUZZ_TARGET_LINES}")
