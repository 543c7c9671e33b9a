# The renderer: camera and image maths without OpenGL, then real frames
# through EGL headless (Mesa's surfaceless llvmpipe on CPU machines; no
# DISPLAY needed), compared with the references in tests/golden/.
cairn_add_test(render_unit_test SOURCES camera_test.cc image_compare_test.cc canvas_test.cc
               LIBS cairn_render LABELS render)
cairn_add_test(render_gl_test
               SOURCES golden_test.cc renderer_test.cc render_test_support.cc
               LIBS cairn_render LABELS render)
# Its own process: it sets EGL_PLATFORM, which must not leak into other tests.
cairn_add_test(render_backend_test SOURCES backend_test.cc LIBS cairn_render LABELS render)

# ---- `cairn render` as a user runs it ----
add_executable(render_plan_fixture render_plan_fixture.cc)
target_link_libraries(render_plan_fixture PRIVATE cairn_engine cairn_warnings)
set(RENDER_CLI_DIR ${CMAKE_BINARY_DIR}/test-output/render-cli)
add_test(NAME cli.render_fixture COMMAND render_plan_fixture ${RENDER_CLI_DIR})
set_tests_properties(cli.render_fixture PROPERTIES FIXTURES_SETUP render_cli LABELS render)

# Runs `cairn ARGS…` and prints its exit status after its output, so a test
# can check both the message and the status.
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/run_with_status.sh
     "\"$@\" 2>&1\necho \"exit=$?\"\n")
set(RUN_CAIRN sh ${CMAKE_CURRENT_BINARY_DIR}/run_with_status.sh $<TARGET_FILE:cairn>)
function(render_cli_test name regex)
  add_test(NAME cli.render_${name} COMMAND ${RUN_CAIRN} ${ARGN})
  set_tests_properties(cli.render_${name} PROPERTIES PASS_REGULAR_EXPRESSION "${regex}"
                       FIXTURES_REQUIRED render_cli LABELS render ENVIRONMENT "DISPLAY=")
endfunction()

render_cli_test(plan "wrote .*plan_iso.png \\(640x360, 4 stones, iso view.*exit=0"
                render ${RENDER_CLI_DIR}/plan.json -o ${RENDER_CLI_DIR}/plan_iso.png --size 640x360)
render_cli_test(plan_top_all "wrote .*4 stones, top view.*exit=0"
                render ${RENDER_CLI_DIR}/plan.json -o ${RENDER_CLI_DIR}/plan_top.png --view top
                --size 320x240 --overlay all)
render_cli_test(sheet "wrote .*sheet.png .*4 stones.*exit=0"
                render --library ${RENDER_CLI_DIR}/library --sheet -o ${RENDER_CLI_DIR}/sheet.png)
render_cli_test(missing_plan "^cairn: [^\n]*no-such-plan.json[^\n]*\nexit=1"
                render ${RENDER_CLI_DIR}/no-such-plan.json -o ${RENDER_CLI_DIR}/x.png)
render_cli_test(bad_size "^cairn: --size '12xbig' is not WIDTHxHEIGHT[^\n]*\nexit=1"
                render ${RENDER_CLI_DIR}/plan.json -o ${RENDER_CLI_DIR}/x.png --size 12xbig)
render_cli_test(bad_view "^cairn: view 'oblique' is not one of iso, front, side, top\nexit=1"
                render ${RENDER_CLI_DIR}/plan.json -o ${RENDER_CLI_DIR}/x.png --view oblique)
render_cli_test(bad_overlay "^cairn: overlay 'forces' is not one of[^\n]*\nexit=1"
                render ${RENDER_CLI_DIR}/plan.json -o ${RENDER_CLI_DIR}/x.png --overlay com,forces)
render_cli_test(sheet_needs_library "^cairn: --sheet needs --library DIR\nexit=1"
                render --sheet -o ${RENDER_CLI_DIR}/x.png)
render_cli_test(output_folder_missing "^cairn: [^\n]*does not exist\nexit=1"
                render ${RENDER_CLI_DIR}/plan.json -o ${RENDER_CLI_DIR}/no/such/dir/x.png)

# No EGL and no display: one clear line, exit 1, no crash.
add_test(NAME cli.render_without_egl COMMAND ${RUN_CAIRN}
         render ${RENDER_CLI_DIR}/plan.json -o ${RENDER_CLI_DIR}/x.png)
set_tests_properties(cli.render_without_egl PROPERTIES
  ENVIRONMENT "EGL_PLATFORM=bogus;DISPLAY=;WAYLAND_DISPLAY="
  PASS_REGULAR_EXPRESSION "^cairn: no OpenGL 3.3 backend could start: EGL headless: EGL: EGL_PLATFORM=bogus is not a headless platform[^\n]*GLFW window: [^\n]*\nexit=1\n$"
  FIXTURES_REQUIRED render_cli LABELS render)

# The benchmark runs and reports a median (3 small frames keep it quick).
add_test(NAME cli.render_bench COMMAND ${RUN_CAIRN} bench render --frames 3 --stones 4 --size 320x180)
set_tests_properties(cli.render_bench PROPERTIES
  PASS_REGULAR_EXPRESSION "frame \\(render \\+ glFinish\\): median [0-9.]+ ms.*exit=0" LABELS render)

# The GLFW window backend, under a virtual X server where one is installed.
find_program(XVFB_RUN xvfb-run)
if(XVFB_RUN)
  add_test(NAME cli.render_window_backend COMMAND ${XVFB_RUN} -a ${RUN_CAIRN}
           render ${RENDER_CLI_DIR}/plan.json -o ${RENDER_CLI_DIR}/window.png --backend window
           --size 320x200)
  set_tests_properties(cli.render_window_backend PROPERTIES
    PASS_REGULAR_EXPRESSION "wrote .*window.png \\(320x200, 4 stones.*exit=0"
    FIXTURES_REQUIRED render_cli LABELS render)
endif()
