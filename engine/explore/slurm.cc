#include "engine/explore/slurm.h"

#include <sstream>

namespace cairn::explore {
namespace {

// The #SBATCH lines both jobs share.
void CommonLines(std::ostringstream& script, const SlurmOptions& options) {
  if (!options.partition.empty()) script << "#SBATCH --partition=" << options.partition << "\n";
  if (!options.time_limit.empty()) script << "#SBATCH --time=" << options.time_limit << "\n";
}

}  // namespace

std::string ShellQuote(const std::string& text) {
  std::string quoted = "'";
  for (char c : text) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return quoted + "'";
}

std::string ArrayRange(const SlurmOptions& options) {
  std::string range;
  if (options.only.empty()) {
    range = options.shards == 1 ? "0" : "0-" + std::to_string(options.shards - 1);
  } else {
    for (size_t i = 0; i < options.only.size(); ++i)
      range += (i > 0 ? "," : "") + std::to_string(options.only[i]);
  }
  if (options.max_parallel > 0) range += "%" + std::to_string(options.max_parallel);
  return range;
}

std::string ArrayScript(const SlurmOptions& options) {
  std::ostringstream script;
  script << "#!/bin/bash\n"
         << "# A Cairn sweep's shards, one per array task (cairn explore --slurm).\n"
         << "#SBATCH --job-name=cairn-explore\n"
         << "#SBATCH --array=" << ArrayRange(options) << "\n"
         << "#SBATCH --cpus-per-task=" << options.cpus_per_task << "\n"
         << "#SBATCH --output=" << options.out << "/slurm/shard-%a.out\n";
  CommonLines(script, options);
  script << "set -eu\n"
         << "exec " << ShellQuote(options.cairn) << " explore " << ShellQuote(options.spec)
         << " -o " << ShellQuote(options.out) << " --shard \"$SLURM_ARRAY_TASK_ID/"
         << options.shards << "\" --threads " << options.cpus_per_task << "\n";
  return script.str();
}

std::string MergeScript(const SlurmOptions& options) {
  std::ostringstream script;
  script << "#!/bin/bash\n"
         << "# Collects a Cairn sweep's task folders into results.json, results.csv and the\n"
         << "# gallery; submitted with --dependency=afterok on the array job.\n"
         << "#SBATCH --job-name=cairn-explore-merge\n"
         << "#SBATCH --cpus-per-task=1\n"
         << "#SBATCH --output=" << options.out << "/slurm/merge.out\n";
  CommonLines(script, options);
  script << "set -eu\n"
         << "exec " << ShellQuote(options.cairn) << " explore merge " << ShellQuote(options.out)
         << "\n";
  return script.str();
}

}  // namespace cairn::explore
