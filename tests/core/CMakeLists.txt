cairn_add_test(core_test SOURCES atomic_file_test.cc json_text_test.cc LIBS cairn_engine LABELS core)
