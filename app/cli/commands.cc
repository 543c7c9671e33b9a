#include "app/cli/commands.h"

#include <algorithm>
#include <utility>
#include <vector>

namespace cairn::cli {

namespace {
std::vector<std::pair<int, CommandFactory>>& Registry() {
  static std::vector<std::pair<int, CommandFactory>> registry;  // built during static init
  return registry;
}
}  // namespace

CommandRegistration::CommandRegistration(int order, CommandFactory factory) {
  Registry().emplace_back(order, std::move(factory));
}

void AddRegisteredCommands(CLI::App& root) {
  auto& registry = Registry();
  std::stable_sort(registry.begin(), registry.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& entry : registry) entry.second(root);
}

CLI::App& BenchGroup(CLI::App& root) {
  for (CLI::App* existing :
       root.get_subcommands([](CLI::App* app) { return app->get_name() == "bench"; })) {
    return *existing;
  }
  CLI::App* bench = root.add_subcommand("bench", "Measure Cairn's speed and accuracy");
  bench->require_subcommand(1);
  return *bench;
}

}  // namespace cairn::cli
