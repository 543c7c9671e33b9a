# The design session (engine/session): the one model of edits, undo/redo,
# background jobs and the operator console that the studio and the web
# console both drive.
cairn_add_test(session_test SOURCES session_test.cc LIBS cairn_engine LABELS session)
