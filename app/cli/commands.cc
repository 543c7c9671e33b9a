#include "app/cli/commands.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <thread>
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

namespace {
std::atomic<bool> stop_requested{false};
void OnStopSignal(int) {
  stop_requested = true;
}
}  // namespace

void CatchStopSignals() {
  std::signal(SIGINT, OnStopSignal);
  std::signal(SIGTERM, OnStopSignal);
}

void WaitForStop(double duration_seconds) {
  const auto started = std::chrono::steady_clock::now();
  while (!stop_requested) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (duration_seconds > 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count() >
            duration_seconds) {
      return;
    }
  }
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
