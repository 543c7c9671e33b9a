cairn_add_test(execution_twin_test SOURCES twin_test.cc LIBS cairn_engine LABELS execution)

# The CLI end to end on scanned stones (truth sensor, no renders: no OpenGL
# needed): every output file is there, results.json says the run finished,
# and the pool is the library's most stackable stones (stone_000 first).
add_test(NAME execution_simulate_cli_writes_complete_folder
         COMMAND sh -c "rm -rf \"$1\" && \"$0\" simulate --library \"$2\" --pool 3 --stones 2 --runs 2 --seed 3 --measure truth --threads 2 --no-render -o \"$1\" >/dev/null && test -s \"$1/results.json\" && test -s \"$1/summary.txt\" && test -s \"$1/fig7-costs.png\" && test -s \"$1/run-01/tower.plan.json\" && test -s \"$1/run-02/tower.plan.json\" && grep -q '\"finished\": true' \"$1/results.json\" && grep -q '\"pool_select\": \"stackable\"' \"$1/results.json\" && grep -q '\"stone_000\"' \"$1/results.json\""
                 $<TARGET_FILE:cairn> ${CMAKE_CURRENT_BINARY_DIR}/simulate-cli-out ${CAIRN_SHARED_DIR}/stones/scanned/clean)
set_tests_properties(execution_simulate_cli_writes_complete_folder PROPERTIES LABELS execution TIMEOUT 60)

# An unknown pool selection is refused by name, before anything runs.
add_test(NAME execution_simulate_cli_refuses_unknown_pool_select
         COMMAND sh -c "out=$(\"$0\" simulate --library \"$1\" --pool-select best -o /tmp/never 2>&1); test $? -ne 0 && echo \"$out\" | grep -q -- '--pool-select: best not in {stackable,random}'"
                 $<TARGET_FILE:cairn> ${CAIRN_SHARED_DIR}/stones/scanned/clean)
set_tests_properties(execution_simulate_cli_refuses_unknown_pool_select PROPERTIES LABELS execution TIMEOUT 30)

cairn_add_test(execution_executor_test SOURCES executor_test.cc LIBS cairn_engine LABELS execution)

# `cairn execute` as a process: SIGKILL at 30 moments and --resume; bad input.
cairn_add_test(execution_execute_cli_test SOURCES execute_cli_test.cc LIBS cairn_engine LABELS execution)
add_dependencies(execution_execute_cli_test cairn)

# Every injected cell fault at every placement of a 4-stone execution
# (docs/reliability.md): its documented end state, nothing lost or made twice.
cairn_add_test(execution_fault_matrix_test SOURCES fault_matrix_test.cc LIBS cairn_engine LABELS execution)
