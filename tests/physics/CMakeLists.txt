cairn_add_test(physics_world_test SOURCES world_test.cc LIBS cairn_engine LABELS physics)
