# Stone library: mesh import/export, validation, repair, simplification, hulls,
# mass properties, StoneLibrary, the procedural generator and the CLI.
cairn_add_test(stones_geometry_test SOURCES mesh_io_test.cc mesh_geometry_test.cc scene_export_test.cc
               LIBS cairn_engine LABELS stones)
cairn_add_test(stones_library_test SOURCES stone_library_test.cc scanned_stones_test.cc
               LIBS cairn_engine LABELS stones)
cairn_add_test(stones_generator_test SOURCES stone_generator_test.cc LIBS cairn_engine LABELS stones)
cairn_add_test(stones_cli_test SOURCES stones_cli_test.cc LIBS cairn_engine LABELS stones)
add_dependencies(stones_cli_test cairn)
