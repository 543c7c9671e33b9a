cairn_add_test(engine_smoke_test SOURCES engine_smoke_test.cc LIBS cairn_engine LABELS smoke)
cairn_add_test(render_smoke_test SOURCES render_smoke_test.cc LIBS cairn_render LABELS smoke)
cairn_add_test(web_smoke_test SOURCES web_smoke_test.cc LIBS cairn_web LABELS smoke)

# The executables themselves, as a user runs them.
add_test(NAME cli.version COMMAND cairn --version)
set_tests_properties(cli.version PROPERTIES PASS_REGULAR_EXPRESSION "^cairn [0-9]+\\.[0-9]+\\.[0-9]+" LABELS smoke)
add_test(NAME cli.help COMMAND cairn --help)
set_tests_properties(cli.help PROPERTIES PASS_REGULAR_EXPRESSION "Usage:.*cairn" LABELS smoke)
add_test(NAME cli.unknown_command_fails COMMAND cairn no-such-command)
set_tests_properties(cli.unknown_command_fails PROPERTIES WILL_FAIL TRUE LABELS smoke)
add_test(NAME cli.studio_version COMMAND cairn-studio --version)
set_tests_properties(cli.studio_version PROPERTIES PASS_REGULAR_EXPRESSION "^cairn-studio [0-9]" LABELS smoke)
