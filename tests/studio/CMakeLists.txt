# Cairn Studio (issue 8): the project document and the studio executable.
cairn_add_test(studio_project_test SOURCES project_test.cc LIBS cairn_engine LABELS studio)

# Scripted runs of the real executable: headless (EGL) against reference
# screenshots, and in a real window under Xvfb.
foreach(studio_test headless_golden window)
  cairn_add_test(studio_${studio_test}_test SOURCES ${studio_test}_test.cc
                 LIBS cairn_render LABELS studio)
  target_compile_definitions(studio_${studio_test}_test PRIVATE
                             CAIRN_STUDIO_EXE="$<TARGET_FILE:cairn-studio>")
  add_dependencies(studio_${studio_test}_test cairn-studio)
endforeach()
