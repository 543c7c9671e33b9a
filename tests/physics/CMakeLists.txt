cairn_add_test(physics_world_test SOURCES world_test.cc LIBS cairn_engine LABELS physics)
# Textbook cases for every engine (issue 16) and MuJoCo's own checks.
cairn_add_test(physics_engines_test SOURCES engines_test.cc LIBS cairn_engine LABELS physics)
cairn_add_test(physics_mujoco_world_test SOURCES mujoco_world_test.cc LIBS cairn_engine LABELS physics)
