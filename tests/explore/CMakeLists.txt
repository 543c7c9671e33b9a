# Design exploration (issue 22): the sweep's shape, its tasks, results and
# Slurm scripts, on the built-in stones.
cairn_add_test(explore_sweep_test SOURCES sweep_test.cc LIBS cairn_engine LABELS explore)

# `cairn explore` as a process: killed half-way and resumed, shards, merge,
# bad specs, --print-sbatch.
cairn_add_test(explore_cli_test SOURCES explore_cli_test.cc LIBS cairn_engine LABELS explore)
add_dependencies(explore_cli_test cairn)

# A real single-node Slurm (slurm-wlm + munge, configured in a temporary
# folder, stopped at the end) runs a 12-task sweep through sbatch; its
# merged results equal the local --jobs 2 run's; a lost task is resubmitted
# alone. Skipped (exit 77) only when the packages are missing.
add_test(NAME explore_slurm_sweep
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/slurm_sweep.sh $<TARGET_FILE:cairn>
                 ${CMAKE_SOURCE_DIR}/assets/stones/default
                 ${CMAKE_BINARY_DIR}/test-output/explore/slurm)
set_tests_properties(explore_slurm_sweep PROPERTIES LABELS "explore;slurm" TIMEOUT 900
                     SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)

# The gallery (OUT/index.html) in headless Chromium from the file system: no
# console errors, every task's thumbnail, the contact sheet, sorting.
add_test(NAME explore_gallery_in_chromium
         COMMAND ${CAIRN_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/gallery.mjs
                 --cairn $<TARGET_FILE:cairn>
                 --library ${CMAKE_SOURCE_DIR}/assets/stones/default
                 --client-packages ${CMAKE_SOURCE_DIR}/web/client
                 --out ${CMAKE_BINARY_DIR}/test-output/explore/gallery)
set_tests_properties(explore_gallery_in_chromium PROPERTIES LABELS "explore;e2e" TIMEOUT 300)
