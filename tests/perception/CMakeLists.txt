# Perception (issue 6): point-cloud I/O, virtual camera, frames, segmentation,
# and the detection pipeline on scanned stones.
cairn_add_test(perception_test
  SOURCES cloud_io_test.cc virtual_camera_test.cc frames_test.cc segmentation_test.cc
  LIBS cairn_perception LABELS perception)
cairn_add_test(perception_detector_test SOURCES detector_test.cc LIBS cairn_perception LABELS perception)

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
add_test(NAME perception.cli.detect
  COMMAND cairn detect --scene ${_scene} --library ${_library}
          --calib ${CMAKE_CURRENT_BINARY_DIR}/cli_calib.json -o ${CMAKE_CURRENT_BINARY_DIR}/cli_detections.json)
set_tests_properties(perception.cli.detect PROPERTIES LABELS perception FIXTURES_REQUIRED perception_cli_scene
  PASS_REGULAR_EXPRESSION "stones? found in")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/garbage.pcd "this is not a point cloud\n")
add_test(NAME perception.cli.detect_garbage_pcd_fails
  COMMAND cairn detect --scene ${CMAKE_CURRENT_BINARY_DIR}/garbage.pcd --library ${CAIRN_SHARED_DIR}/stones/scanned/clean)
set_tests_properties(perception.cli.detect_garbage_pcd_fails PROPERTIES LABELS perception WILL_FAIL TRUE)
# Exactly one line on stderr, and a non-zero exit.
add_test(NAME perception.cli.detect_garbage_pcd_message
  COMMAND sh -c "out=$('$<TARGET_FILE:cairn>' detect --scene '${CMAKE_CURRENT_BINARY_DIR}/garbage.pcd' --library '${CAIRN_SHARED_DIR}/stones/scanned/clean' 2>&1 >/dev/null); rc=$?; echo \"$out\"; [ $rc -ne 0 ] && [ $(printf '%s\\n' \"$out\" | wc -l) -eq 1 ]")
set_tests_properties(perception.cli.detect_garbage_pcd_message PROPERTIES LABELS perception)
