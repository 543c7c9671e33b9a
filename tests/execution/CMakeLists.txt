cairn_add_test(execution_twin_test SOURCES twin_test.cc LIBS cairn_engine LABELS execution)

# The CLI end to end on scanned stones (truth sensor, no renders: no OpenGL
# needed): every output file is there and results.json says the run finished.
add_test(NAME execution_simulate_cli_writes_complete_folder
         COMMAND sh -c "rm -rf \"$1\" && \"$0\" simulate --library \"$2\" --pool 3 --stones 2 --runs 2 --seed 3 --measure truth --threads 2 --no-render -o \"$1\" >/dev/null && test -s \"$1/results.json\" && test -s \"$1/summary.txt\" && test -s \"$1/fig7-costs.png\" && test -s \"$1/run-01/tower.plan.json\" && test -s \"$1/run-02/tower.plan.json\" && grep -q '\"finished\": true' \"$1/results.json\""
                 $<TARGET_FILE:cairn> ${CMAKE_CURRENT_BINARY_DIR}/simulate-cli-out ${CAIRN_SHARED_DIR}/stones/scanned/clean)
set_tests_properties(execution_simulate_cli_writes_complete_folder PROPERTIES LABELS execution TIMEOUT 60)
