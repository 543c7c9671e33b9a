cairn_add_test(execution_twin_test SOURCES twin_test.cc LIBS cairn_engine LABELS execution)
