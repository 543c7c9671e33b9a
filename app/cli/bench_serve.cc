// `cairn bench serve`: the web console under load. The server of `cairn
// serve`, in process on a free loopback port; C clients poll GET /api/state
// and V WebSocket viewers listen while a tower is planned. Prints the
// latency of the polls (median, p90, p99, max), failed requests and the
// messages each viewer got. Target (issue 18): no failure, p99 < 50 ms with
// 20 clients and 4 viewers.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include "app/cli/commands.h"
#include "engine/core/error.h"
#include "engine/core/text.h"
#include "web/server/api.h"
#include "web/server/http_client.h"
#include "web/server/http_server.h"
#include "web/server/session_host.h"

namespace cairn::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct BenchServeArgs {
  std::string library = "assets/stones/default";
  int clients = 20;
  int viewers = 4;
  int count = 4;
  double min_seconds = 5.0;
};

double Percentile(std::vector<double> values, double p) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const size_t index =
      std::min(values.size() - 1, static_cast<size_t>(p * (values.size() - 1) + 0.5));
  return values[index];
}

void RunBenchServe(const BenchServeArgs& args) {
  if (args.clients < 1 || args.viewers < 0 || args.count < 1) {
    throw InputError("--clients and --count must be >= 1, --viewers >= 0");
  }
  const fs::path folder =
      fs::temp_directory_path() / ("cairn-bench-serve-" + std::to_string(::getpid()));
  fs::remove_all(folder);
  fs::create_directories(folder);
  web::SessionHostOptions session;
  session.state_folder = folder / "state";
  session.project = folder / "bench.cairn";
  session.library = args.library;
  web::SessionHost host(session);
  web::ApiOptions api_options;
  api_options.token = web::GenerateToken();
  web::Api api(host, api_options);
  web::Server server({}, api.MakeHandlers());
  host.SetPublisher([&server](const std::string& message) { server.Broadcast(message); });
  const int port = server.port();

  std::vector<std::unique_ptr<web::WebSocketViewer>> viewers;
  for (int i = 0; i < args.viewers; ++i) {
    viewers.push_back(std::make_unique<web::WebSocketViewer>(port));
    if (!viewers.back()->connected()) {
      throw EnvironmentError("bench serve: viewer " + std::to_string(i) +
                             " could not connect: " + viewers.back()->error());
    }
  }
  std::atomic<bool> stop{false};
  std::vector<std::vector<double>> latencies(static_cast<size_t>(args.clients));
  std::vector<int> failures(static_cast<size_t>(args.clients), 0);
  std::vector<std::thread> clients;
  for (int c = 0; c < args.clients; ++c) {
    clients.emplace_back([&, c] {
      while (!stop.load()) {
        const Clock::time_point start = Clock::now();
        const web::HttpResult result = web::Fetch(port, "GET", "/api/state");
        const double ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
        if (result.status != 200) ++failures[static_cast<size_t>(c)];
        latencies[static_cast<size_t>(c)].push_back(ms);
      }
    });
  }

  const Clock::time_point started = Clock::now();
  const web::HttpResult job =
      web::Fetch(port, "POST", "/api/jobs/plan-tower", nlohmann::json{{"count", args.count}}.dump(),
                 {"Content-Type: application/json"});
  if (job.status != 202) {
    stop = true;
    for (std::thread& t : clients) t.join();
    throw EnvironmentError("bench serve: the tower job was refused: " + job.body + job.error);
  }
  double planning_seconds = 0.0;
  for (;;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    const double elapsed = std::chrono::duration<double>(Clock::now() - started).count();
    if (planning_seconds == 0.0 && host.RunningJob().empty()) planning_seconds = elapsed;
    if (planning_seconds > 0.0 && elapsed >= args.min_seconds) break;
  }
  stop = true;
  for (std::thread& t : clients) t.join();

  std::vector<double> all;
  int failed = 0;
  for (int c = 0; c < args.clients; ++c) {
    all.insert(all.end(), latencies[static_cast<size_t>(c)].begin(),
               latencies[static_cast<size_t>(c)].end());
    failed += failures[static_cast<size_t>(c)];
  }
  const nlohmann::json state = nlohmann::json::parse(*host.StateText());
  std::cout << "cairn bench serve: " << args.clients << " clients polling GET /api/state, "
            << args.viewers << " WebSocket viewers, while a " << args.count
            << "-stone tower was planned (" << Fixed(planning_seconds, 1) << " s; "
            << state["plan"]["plan"]["placements"].size() << " placed)\n";
  std::cout << "  requests " << all.size() << ", failed " << failed << "\n";
  std::cout << "  GET /api/state ms: median " << Fixed(Percentile(all, 0.5), 2) << ", p90 "
            << Fixed(Percentile(all, 0.9), 2) << ", p99 " << Fixed(Percentile(all, 0.99), 2)
            << ", max " << Fixed(Percentile(all, 1.0), 2) << "  (target p99 < 50 ms)\n";
  for (size_t i = 0; i < viewers.size(); ++i) {
    std::cout << "  viewer " << i << ": " << viewers[i]->messages().size() << " messages\n";
  }
  viewers.clear();
  host.SetPublisher(nullptr);
  const bool met = failed == 0 && Percentile(all, 0.99) < 50.0;
  std::cout << (met ? "  target met\n" : "  TARGET MISSED\n");
  std::error_code error;
  fs::remove_all(folder, error);
  if (!met) throw CommandExit{2, ""};
}

const CommandRegistration kBenchServe(96, [](CLI::App& root) {
  auto args = std::make_shared<BenchServeArgs>();
  CLI::App* bench = BenchGroup(root).add_subcommand(
      "serve", "The web console under load: clients polling the state while a tower is planned");
  bench->add_option("--library", args->library, "stone library folder")->capture_default_str();
  bench->add_option("--clients", args->clients, "clients polling GET /api/state")
      ->capture_default_str();
  bench->add_option("--viewers", args->viewers, "WebSocket viewers")->capture_default_str();
  bench->add_option("--count", args->count, "stones in the tower planned meanwhile")
      ->capture_default_str();
  bench->add_option("--min-seconds", args->min_seconds, "measure for at least this long")
      ->capture_default_str();
  bench->callback([args] { RunBenchServe(*args); });
});

}  // namespace
}  // namespace cairn::cli
