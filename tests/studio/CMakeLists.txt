# Cairn Studio (issue 8): the project document and the studio's AppState.
cairn_add_test(studio_project_test SOURCES project_test.cc LIBS cairn_engine LABELS studio)
cairn_add_test(studio_app_state_test SOURCES app_state_test.cc LIBS cairn_studio LABELS studio)
