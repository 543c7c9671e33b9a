# Perception (issue 6): point-cloud I/O, virtual camera, frames, segmentation,
# and the detection pipeline on scanned stones.
cairn_add_test(perception_test
  SOURCES cloud_io_test.cc virtual_camera_test.cc frames_test.cc segmentation_test.cc
          shape_estimation_test.cc
  LIBS cairn_perception LABELS perception)
cairn_add_test(perception_detector_test SOURCES detector_test.cc LIBS cairn_perception LABELS perception)
cairn_add_test(perception_models_test SOURCES model_cache_test.cc point_cloud_model_test.cc LIBS cairn_perception LABELS perception)

# The command line, as a user runs it, on eight of the scanned stones: the
# whole library's model preparation (~1 min, rendered views) belongs to
# `cairn bench detect`, not to every CI run.
set(_library ${CMAKE_CURRENT_BINARY_DIR}/cli_library)
file(GLOB _library_stones ${CAIRN_SHARED_DIR}/stones/scanned/clean/stone_00[0-7].obj)
file(COPY ${_library_stones} DESTINATION ${_library})
set(_scene ${CMAKE_CURRENT_BINARY_DIR}/cli_scene.pcd)
add_test(NAME perception.cli.scene_synth
  COMMAND cairn scene synth --library ${_library} --stones 4 --seed 7
          -o ${_scene} --truth ${CMAKE_CURRENT_BINARY_DIR}/cli_truth.json --calib-out ${CMAKE_CURRENT_BINARY_DIR}/cli_calib.json)
set_tests_properties(perception.cli.scene_synth PROPERTIES LABELS perception FIXTURES_SETUP perception_cli_scene
  PASS_REGULAR_EXPRESSION "640x480 organized cloud")
# The bare folder's model cache goes to the user's cache: here, a folder of
# the build, emptied first, so the first detect prepares and the second reads.
set(_user_cache ${CMAKE_CURRENT_BINARY_DIR}/cli_user_cache)
add_test(NAME perception.cli.detect
  COMMAND sh -c "rm -rf '${_user_cache}' && '$<TARGET_FILE:cairn>' detect --scene '${_scene}' --library '${_library}' --calib '${CMAKE_CURRENT_BINARY_DIR}/cli_calib.json' -o '${CMAKE_CURRENT_BINARY_DIR}/cli_detections.json'")
set_tests_properties(perception.cli.detect PROPERTIES LABELS perception
  FIXTURES_REQUIRED perception_cli_scene FIXTURES_SETUP perception_cli_cache
  ENVIRONMENT "XDG_CACHE_HOME=${_user_cache}"
  PASS_REGULAR_EXPRESSION "stones? found, [0-9]+ unknown objects?, in [0-9]+ segments? .*8 models: 8 prepared in")
# A new process with the cache present prepares nothing and finds the same.
add_test(NAME perception.cli.detect_from_cache
  COMMAND sh -c "'$<TARGET_FILE:cairn>' detect --scene '${_scene}' --library '${_library}' --calib '${CMAKE_CURRENT_BINARY_DIR}/cli_calib.json' -o '${CMAKE_CURRENT_BINARY_DIR}/cli_detections_cached.json' && grep -v seconds '${CMAKE_CURRENT_BINARY_DIR}/cli_detections.json' > a.txt && grep -v seconds '${CMAKE_CURRENT_BINARY_DIR}/cli_detections_cached.json' > b.txt && cmp a.txt b.txt")
set_tests_properties(perception.cli.detect_from_cache PROPERTIES LABELS perception
  FIXTURES_REQUIRED "perception_cli_scene;perception_cli_cache"
  ENVIRONMENT "XDG_CACHE_HOME=${_user_cache}"
  PASS_REGULAR_EXPRESSION "8 models: 8 from the cache in")
# `cairn stones prepare` into a named folder, then detect reads it.
set(_named_cache ${CMAKE_CURRENT_BINARY_DIR}/cli_named_cache)
add_test(NAME perception.cli.stones_prepare
  COMMAND sh -c "rm -rf '${_named_cache}' && '$<TARGET_FILE:cairn>' stones prepare '${_library}' --model-cache '${_named_cache}' && '$<TARGET_FILE:cairn>' detect --scene '${_scene}' --library '${_library}' --model-cache '${_named_cache}'")
set_tests_properties(perception.cli.stones_prepare PROPERTIES LABELS perception
  FIXTURES_REQUIRED perception_cli_scene
  PASS_REGULAR_EXPRESSION "8 models: 8 prepared in [0-9.]+ s; cache .*cli_named_cache/detector-[0-9a-f]+\n.*8 models: 8 from the cache in")
# Unscanned stones: with half of the scene's library the other stones are
# unknown objects, added to a library of estimated stones that loads again.
set(_half_library ${CMAKE_CURRENT_BINARY_DIR}/cli_half_library)
file(GLOB _half_stones ${CAIRN_SHARED_DIR}/stones/scanned/clean/stone_00[0-3].obj)
file(COPY ${_half_stones} DESTINATION ${_half_library})
set(_estimated ${CMAKE_CURRENT_BINARY_DIR}/cli_estimated)
add_test(NAME perception.cli.detect_unknown
  COMMAND sh -c "rm -rf '${_estimated}' && '$<TARGET_FILE:cairn>' detect --scene '${_scene}' --library '${_half_library}' --add-unknown '${_estimated}' -o '${CMAKE_CURRENT_BINARY_DIR}/cli_unknown.json' && grep -q '\"added_as\": \"unknown-cli_scene-1\"' '${CMAKE_CURRENT_BINARY_DIR}/cli_unknown.json' && '$<TARGET_FILE:cairn>' stones info '${_estimated}'")
set_tests_properties(perception.cli.detect_unknown PROPERTIES LABELS perception
  FIXTURES_REQUIRED perception_cli_scene
  ENVIRONMENT "XDG_CACHE_HOME=${_user_cache}"
  PASS_REGULAR_EXPRESSION "unknown object: [0-9]+ points at .* volume [0-9]+ cm³ \\([0-9]+-[0-9]+\\), mass [0-9.]+ kg .*added as unknown-cli_scene-1.*estimated stones? added to .*unknown-cli_scene-1")
# A folder of someone's meshes is never turned into a library that hides them.
add_test(NAME perception.cli.detect_unknown_refuses_a_mesh_folder
  COMMAND sh -c "if '$<TARGET_FILE:cairn>' detect --scene '${_scene}' --library '${_half_library}' --add-unknown '${_half_library}' 2>&1; then exit 1; fi; test ! -e '${_half_library}/manifest.json' && echo 'no manifest written'")
set_tests_properties(perception.cli.detect_unknown_refuses_a_mesh_folder PROPERTIES LABELS perception
  FIXTURES_REQUIRED perception_cli_scene
  ENVIRONMENT "XDG_CACHE_HOME=${_user_cache}"
  PASS_REGULAR_EXPRESSION "cli_half_library: --add-unknown needs a stone library folder \\(with manifest.json\\) or a new or empty folder\n.*no manifest written")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/garbage.pcd "this is not a point cloud\n")
add_test(NAME perception.cli.detect_garbage_pcd_fails
  COMMAND cairn detect --scene ${CMAKE_CURRENT_BINARY_DIR}/garbage.pcd --library ${CAIRN_SHARED_DIR}/stones/scanned/clean)
set_tests_properties(perception.cli.detect_garbage_pcd_fails PROPERTIES LABELS perception WILL_FAIL TRUE)
# Exactly one line on stderr, and a non-zero exit.
add_test(NAME perception.cli.detect_garbage_pcd_message
  COMMAND sh -c "out=$('$<TARGET_FILE:cairn>' detect --scene '${CMAKE_CURRENT_BINARY_DIR}/garbage.pcd' --library '${CAIRN_SHARED_DIR}/stones/scanned/clean' 2>&1 >/dev/null); rc=$?; echo \"$out\"; [ $rc -ne 0 ] && [ $(printf '%s\\n' \"$out\" | wc -l) -eq 1 ]")
set_tests_properties(perception.cli.detect_garbage_pcd_message PROPERTIES LABELS perception)
# Bad scenes: one line each. A cloud with no finite point is an error; a
# cloud in millimetres read as metres warns (as the stone import does).
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/nan_only.pcd
  "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 2\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4\nDATA ascii\nnan nan nan\nnan nan nan\nnan nan nan\nnan nan nan\n")
add_test(NAME perception.cli.detect_nan_only_scene
  COMMAND sh -c "out=$('$<TARGET_FILE:cairn>' detect --scene '${CMAKE_CURRENT_BINARY_DIR}/nan_only.pcd' --library '${_library}' 2>&1 >/dev/null); rc=$?; echo \"$out\"; [ $rc -ne 0 ] && [ $(printf '%s\\n' \"$out\" | wc -l) -eq 1 ]")
set_tests_properties(perception.cli.detect_nan_only_scene PROPERTIES LABELS perception
  PASS_REGULAR_EXPRESSION "nan_only.pcd: contains no finite points")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/millimetres.pcd
  "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 4\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4\nDATA ascii\n0 0 800\n10 0 800\n0 10 800\n10 10 805\n")
add_test(NAME perception.cli.detect_millimetre_scene_warns
  COMMAND cairn detect --scene ${CMAKE_CURRENT_BINARY_DIR}/millimetres.pcd --library ${_library})
set_tests_properties(perception.cli.detect_millimetre_scene_warns PROPERTIES LABELS perception
  FIXTURES_REQUIRED perception_cli_cache ENVIRONMENT "XDG_CACHE_HOME=${_user_cache}"
  PASS_REGULAR_EXPRESSION "millimetres.pcd: its median range 800 m is implausible for a depth camera; the file is probably in mm")
# Without --library or --model there is nothing to find: one line.
add_test(NAME perception.cli.detect_needs_models
  COMMAND sh -c "out=$('$<TARGET_FILE:cairn>' detect --scene '${_scene}' 2>&1 >/dev/null); rc=$?; echo \"$out\"; [ $rc -ne 0 ] && [ $(printf '%s\\n' \"$out\" | wc -l) -eq 1 ]")
set_tests_properties(perception.cli.detect_needs_models PROPERTIES LABELS perception
  FIXTURES_REQUIRED perception_cli_scene
  PASS_REGULAR_EXPRESSION "no models: give --library DIR or --model FILE")
# RGB-D input: the CLI scene saved as a camera's tools save it (16-bit depth
# PNG in mm, colour PNG, Open3D-style intrinsics JSON), then detected: the
# same stones as from the PCD.
set(_rgbd ${CMAKE_CURRENT_BINARY_DIR}/cli_rgbd)
add_test(NAME perception.cli.rgbd_from_scene
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/pcd_to_depth_png.py ${_scene} ${_rgbd})
set_tests_properties(perception.cli.rgbd_from_scene PROPERTIES LABELS perception
  FIXTURES_REQUIRED perception_cli_scene FIXTURES_SETUP perception_cli_rgbd)
add_test(NAME perception.cli.detect_rgbd
  COMMAND sh -c "a=$('$<TARGET_FILE:cairn>' detect --scene '${_scene}' --library '${_library}' | grep -o '^[0-9]* stones* found') && b=$('$<TARGET_FILE:cairn>' detect --scene '${_rgbd}/depth.png' --intrinsics '${_rgbd}/intrinsics.json' --color '${_rgbd}/color.png' --library '${_library}' | grep -o '^[0-9]* stones* found') && echo \"pcd: $a; rgbd: $b\" && [ \"$a\" = \"$b\" ]")
set_tests_properties(perception.cli.detect_rgbd PROPERTIES LABELS perception
  FIXTURES_REQUIRED "perception_cli_rgbd;perception_cli_cache" ENVIRONMENT "XDG_CACHE_HOME=${_user_cache}"
  PASS_REGULAR_EXPRESSION "pcd: [1-9] stones? found; rgbd: [1-9]")
# Bad RGB-D input: one line each, naming the file and the problem.
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/intrinsics_512.json
  "{\"width\": 512, \"height\": 424, \"fx\": 365, \"fy\": 365, \"cx\": 255.5, \"cy\": 211.5}")
foreach(_case
    "no_intrinsics|--scene ${_rgbd}/depth.png|depth.png: a depth image needs --intrinsics FILE"
    "eight_bit|--scene ${_rgbd}/color.png --intrinsics ${_rgbd}/intrinsics.json|color.png: an 8-bit PNG\\; a depth image is 16-bit"
    "wrong_size|--scene ${_rgbd}/depth.png --intrinsics ${CMAKE_CURRENT_BINARY_DIR}/intrinsics_512.json|depth.png: 640x480 pixels, but the intrinsics are for 512x424"
    "bad_json|--scene ${_rgbd}/depth.png --intrinsics ${CMAKE_CURRENT_BINARY_DIR}/garbage.pcd|garbage.pcd: not valid JSON")
  string(REPLACE "|" ";" _parts "${_case}")
  list(GET _parts 0 _name)
  list(GET _parts 1 _arguments)
  list(GET _parts 2 _message)
  add_test(NAME perception.cli.rgbd_${_name}
    COMMAND sh -c "out=$('$<TARGET_FILE:cairn>' detect ${_arguments} --library '${_library}' 2>&1 >/dev/null); rc=$?; echo \"$out\"; [ $rc -ne 0 ] && [ $(printf '%s\\n' \"$out\" | wc -l) -eq 1 ]")
  set_tests_properties(perception.cli.rgbd_${_name} PROPERTIES LABELS perception
    FIXTURES_REQUIRED perception_cli_rgbd PASS_REGULAR_EXPRESSION "${_message}")
endforeach()

# The twin meets a pool stone it has no model of (issue 20): it is estimated
# from the survey of the table, planned with the wider margin, and the tower
# still completes (one run of the default pool, stone_017 unscanned).
add_test(NAME perception.cli.simulate_unscanned
  COMMAND sh -c "rm -rf '${CMAKE_CURRENT_BINARY_DIR}/sim_unscanned' && '$<TARGET_FILE:cairn>' simulate --library '${CAIRN_SHARED_DIR}/stones/scanned/clean' --unit cm --runs 1 --seed 1 --threads 2 --no-render --unscanned stone_017 -o '${CMAKE_CURRENT_BINARY_DIR}/sim_unscanned' && grep -q '\"stone\": \"stone_017\"' '${CMAKE_CURRENT_BINARY_DIR}/sim_unscanned/results.json'")
set_tests_properties(perception.cli.simulate_unscanned PROPERTIES LABELS perception TIMEOUT 300
  ENVIRONMENT "XDG_CACHE_HOME=${_user_cache}"
  PASS_REGULAR_EXPRESSION "  1  4 of 4 .* complete \\(stone_017 estimated: [0-9]+ cm³, truly [0-9]+\\)")
