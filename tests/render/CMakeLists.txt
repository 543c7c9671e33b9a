# The renderer: camera and image maths without OpenGL, then real frames
# through EGL headless (Mesa's surfaceless llvmpipe on CPU machines; no
# DISPLAY needed), compared with the references in tests/golden/.
cairn_add_test(render_unit_test SOURCES camera_test.cc image_compare_test.cc
               LIBS cairn_render LABELS render)
cairn_add_test(render_gl_test
               SOURCES golden_test.cc renderer_test.cc render_test_support.cc
               LIBS cairn_render LABELS render)
# Its own process: it sets EGL_PLATFORM, which must not leak into other tests.
cairn_add_test(render_backend_test SOURCES backend_test.cc LIBS cairn_render LABELS render)
