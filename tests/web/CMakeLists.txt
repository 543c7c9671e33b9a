# The web console (issue 18): the API against a real civetweb server on a
# free loopback port, over a real design session.
cairn_add_test(web_api_test SOURCES web_api_test.cc LIBS cairn_web LABELS web)

# End to end in headless Chromium (Debian's) driven by playwright-core (npm),
# against a real `cairn serve`; its screenshots are the user guide's.
add_test(NAME web_e2e_console
         COMMAND ${CAIRN_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/e2e.mjs
                 --cairn $<TARGET_FILE:cairn>
                 --library ${CMAKE_SOURCE_DIR}/assets/stones/default
                 --client-packages ${CMAKE_SOURCE_DIR}/web/client
                 --out ${CMAKE_BINARY_DIR}/test-output/web/e2e)
set_tests_properties(web_e2e_console PROPERTIES LABELS "web;e2e" TIMEOUT 600)

# cairn serve --robot ur:// against cairn robot emulate: two real processes.
cairn_add_test(web_serve_ur_test SOURCES serve_ur_test.cc LIBS cairn_web LABELS "web;robot")
add_dependencies(web_serve_ur_test cairn)

# `cairn bench resources` holds its limit: cairn serve under load for 2 s is
# within 1 GiB (exit 0), and the same run against a 1 MiB limit fails it
# (exit 2, "LIMIT MISSED"): the figure is enforced, not only printed.
add_test(NAME web_bench_resources_holds_the_limit
         COMMAND sh -c "\"$0\" bench resources --only serve --serve-seconds 2 | grep -q 'every job within its limit' && { \"$0\" bench resources --only serve --serve-seconds 2 --limit-mib 1 > \"$1\" 2>&1; test $? -eq 2; } && grep -q 'OVER THE LIMIT' \"$1\" && grep -q 'LIMIT MISSED' \"$1\""
                 $<TARGET_FILE:cairn> ${CMAKE_CURRENT_BINARY_DIR}/bench-resources-over.log)
set_tests_properties(web_bench_resources_holds_the_limit PROPERTIES LABELS web TIMEOUT 120)
add_test(NAME web_bench_resources_refuses_an_unknown_job
         COMMAND sh -c "out=$(\"$0\" bench resources --only servers 2>&1); test $? -ne 0 && test \"$out\" = 'cairn: --only servers: not one of detect, detect-cached, simulate, studio, serve'"
                 $<TARGET_FILE:cairn>)
set_tests_properties(web_bench_resources_refuses_an_unknown_job PROPERTIES LABELS web TIMEOUT 30)
