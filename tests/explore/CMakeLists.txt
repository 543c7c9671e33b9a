# Design exploration (issue 22): the sweep's shape, its tasks, results and
# Slurm scripts, on the built-in stones.
cairn_add_test(explore_sweep_test SOURCES sweep_test.cc LIBS cairn_engine LABELS explore)

# `cairn explore` as a process: killed half-way and resumed, shards, merge,
# bad specs, --print-sbatch.
cairn_add_test(explore_cli_test SOURCES explore_cli_test.cc LIBS cairn_engine LABELS explore)
add_dependencies(explore_cli_test cairn)
