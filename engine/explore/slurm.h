#pragma once

// A sweep on a Slurm cluster: a job array whose tasks each run one shard
// (`cairn explore SPEC -o OUT --shard $SLURM_ARRAY_TASK_ID/N`), then a merge
// job that waits for all of them (--dependency=afterok). Slurm schedules,
// retries and accounts; Cairn only writes the two batch scripts. The output
// folder is shared between the nodes, as on every cluster.

#include <string>
#include <vector>

namespace cairn::explore {

struct SlurmOptions {
  std::string cairn;  ///< absolute path of the cairn executable the nodes run
  std::string spec;   ///< absolute path of the spec file
  std::string out;    ///< absolute path of the shared output folder
  int shards = 1;     ///< array tasks; each runs the tasks of its shard
  /// Shards to (re)submit, ascending; empty: all of 0..shards-1.
  std::vector<int> only;
  int max_parallel = 0;    ///< array tasks running at once (%K); 0: Slurm's limit
  int cpus_per_task = 1;   ///< the planner's threads in each array task
  std::string partition;   ///< empty: the cluster's default
  std::string time_limit;  ///< --time, e.g. "01:00:00"; empty: the partition's
};

/// "0-11%4", "3,7" …: the --array value for `options`.
std::string ArrayRange(const SlurmOptions& options);

/// The array job's batch script (#SBATCH lines, then the shard's command);
/// its logs go to OUT/slurm/shard-<index>.out.
std::string ArrayScript(const SlurmOptions& options);

/// The merge job's batch script: `cairn explore merge OUT`, log OUT/slurm/merge.out.
std::string MergeScript(const SlurmOptions& options);

/// `text` quoted for a POSIX shell (single quotes).
std::string ShellQuote(const std::string& text);

}  // namespace cairn::explore
