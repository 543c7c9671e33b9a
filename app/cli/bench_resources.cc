// `cairn bench resources`: the peak memory of Cairn's heavy jobs, each run
// as its own process exactly as a user runs it (this binary and
// cairn-studio beside it), read from the kernel's accounting of the child
// (wait4's ru_maxrss, the resident set's high-water mark), against a
// stated limit; and `--soak S`, `cairn serve` under the web console's load
// for S seconds with its resident set sampled every second, the slope
// reported (issue 21).
//
// The limit is 1 GiB for each: what a designer's laptop gives one tool
// beside a browser and a CAD program. A job over it fails the command
// (exit 2), so the figure is held, not only printed.
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>
#include <vector>

#include "app/cli/child_process.h"
#include "app/cli/commands.h"
#include "engine/core/atomic_file.h"
#include "engine/core/error.h"
#include "engine/core/json_text.h"
#include "engine/core/text.h"
#include "web/server/http_client.h"

namespace cairn::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct BenchResourcesArgs {
  std::string library = CAIRN_SOURCE_DIR "/../shared/stones/scanned/clean";
  std::string serve_library = CAIRN_SOURCE_DIR "/assets/stones/default";
  double limit_mib = 1024.0;
  std::vector<std::string> only;  // job names; empty: all
  double serve_seconds = 60.0;
  double soak_seconds = 0.0;
  double plan_every = 5.0;        // s between tower jobs while serve is measured
  double soak_plan_every = 60.0;  // and while it soaks (an hour of planning is not the point)
  int clients = 4;
};

struct Ended {
  int code = 0;           // exit code, or 128 + signal
  double peak_mib = 0.0;  // ru_maxrss
  double seconds = 0.0;   // wall
};

Ended WaitFor(const Child& child, Clock::time_point started) {
  int status = 0;
  struct rusage usage {};
  if (wait4(child.pid, &status, 0, &usage) < 0) {
    throw EnvironmentError("bench resources: wait4 failed");
  }
  Ended ended;
  ended.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  ended.peak_mib = static_cast<double>(usage.ru_maxrss) / 1024.0;  // KiB on Linux
  ended.seconds = std::chrono::duration<double>(Clock::now() - started).count();
  return ended;
}

// The resident set of `pid` now, MiB (VmRSS of /proc/PID/status); nullopt
// once it is gone.
std::optional<double> ResidentMib(pid_t pid) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  }
  return std::nullopt;
}

// One row of the table.
struct Row {
  std::string job;
  std::string what;
  Ended ended;
};

bool Wanted(const BenchResourcesArgs& args, const std::string& job) {
  return args.only.empty() || std::find(args.only.begin(), args.only.end(), job) != args.only.end();
}

Row RunJob(const std::string& job, const std::string& what, const fs::path& program,
           const std::vector<std::string>& args, const fs::path& folder,
           const std::vector<std::pair<std::string, std::string>>& environment = {}) {
  std::cout << "  running " << job << " ..." << std::flush;
  const Clock::time_point started = Clock::now();
  const Child child = Spawn(program, args, folder / (job + ".log"), environment);
  Row row{job, what, WaitFor(child, started)};
  std::cout << " " << Fixed(row.ended.seconds, 1) << " s, peak " << Fixed(row.ended.peak_mib, 0)
            << " MiB\n";
  if (row.ended.code != 0) {
    throw EnvironmentError("bench resources: " + job + " exited " + std::to_string(row.ended.code) +
                           "; its log: " + (folder / (job + ".log")).string());
  }
  return row;
}

// The resident set over time of `cairn serve` while `clients` poll its state
// (one of them a WebSocket viewer) and a tower is planned whenever none is.
struct ServeRun {
  Row row;
  std::vector<std::pair<double, double>> samples;  // (s, MiB)
  long long requests = 0, failed = 0, plans = 0;
};

ServeRun RunServe(const BenchResourcesArgs& args, const fs::path& program, const fs::path& folder,
                  double seconds, double plan_every, const std::string& job) {
  const fs::path ready = folder / (job + ".ready.json");
  fs::remove(ready);
  const Clock::time_point started = Clock::now();
  const Child child = Spawn(program,
                            {"serve", "--bind", "127.0.0.1:0", "--library", args.serve_library,
                             "--state-folder", (folder / (job + "-state")).string(), "--project",
                             (folder / (job + ".cairn")).string(), "--ready-file", ready.string()},
                            folder / (job + ".log"));
  while (!fs::exists(ready)) {
    if (waitpid(child.pid, nullptr, WNOHANG) != 0) {
      throw EnvironmentError("bench resources: cairn serve ended before it was ready; its log: " +
                             child.log.string());
    }
    if (Clock::now() - started > std::chrono::seconds(60)) {
      kill(child.pid, SIGKILL);
      throw EnvironmentError("bench resources: cairn serve not ready within 60 s");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const int port = ParseJson(ReadFile(ready), ready.string()).at("port").get<int>();
  ServeRun run;
  std::atomic<bool> stop{false};
  std::atomic<long long> requests{0}, failed{0};
  std::vector<std::thread> clients;
  // One viewer listens on the WebSocket; the others poll as browsers do.
  auto viewer = std::make_unique<web::WebSocketViewer>(port);
  for (int c = 1; c < args.clients; ++c) {
    clients.emplace_back([&] {
      while (!stop.load()) {
        const web::HttpResult result = web::Fetch(port, "GET", "/api/state");
        ++requests;
        if (result.status != 200) ++failed;
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
    });
  }
  const Clock::time_point measuring = Clock::now();
  Clock::time_point next_plan = measuring;
  for (;;) {
    const double elapsed = std::chrono::duration<double>(Clock::now() - measuring).count();
    if (elapsed >= seconds) break;
    if (Clock::now() >= next_plan) {
      // 202: a tower job started; 409: the last one still runs.
      const web::HttpResult job_result =
          web::Fetch(port, "POST", "/api/jobs/plan-tower", nlohmann::json{{"count", 4}}.dump(),
                     {"Content-Type: application/json"});
      if (job_result.status == 202) ++run.plans;
      next_plan = Clock::now() + std::chrono::milliseconds(static_cast<long>(plan_every * 1e3));
    }
    if (const std::optional<double> rss = ResidentMib(child.pid))
      run.samples.emplace_back(elapsed, *rss);
    std::this_thread::sleep_for(std::chrono::seconds(1));
  }
  stop = true;
  for (std::thread& t : clients) t.join();
  viewer.reset();
  run.requests = requests.load();
  run.failed = failed.load();
  kill(child.pid, SIGTERM);
  run.row =
      Row{job,
          "cairn serve, " + std::to_string(args.clients) + " clients (1 WebSocket viewer), " +
              "a tower planned every " + Fixed(plan_every, 0) + " s, " + Fixed(seconds, 0) + " s",
          WaitFor(child, started)};
  return run;
}

// Least-squares slope of (s, MiB) after the first `skip` fraction, MiB/h,
// and the residuals' standard deviation, MiB.
std::pair<double, double> Slope(const std::vector<std::pair<double, double>>& samples,
                                double skip) {
  std::vector<std::pair<double, double>> kept(
      samples.begin() + static_cast<long>(skip * static_cast<double>(samples.size())),
      samples.end());
  if (kept.size() < 3) return {0.0, 0.0};
  double mt = 0, mr = 0;
  for (const auto& [t, r] : kept) {
    mt += t;
    mr += r;
  }
  mt /= static_cast<double>(kept.size());
  mr /= static_cast<double>(kept.size());
  double stt = 0, str = 0;
  for (const auto& [t, r] : kept) {
    stt += (t - mt) * (t - mt);
    str += (t - mt) * (r - mr);
  }
  const double slope = stt > 0 ? str / stt : 0.0;  // MiB/s
  double residual = 0;
  for (const auto& [t, r] : kept) {
    const double e = r - (mr + slope * (t - mt));
    residual += e * e;
  }
  return {slope * 3600.0, std::sqrt(residual / static_cast<double>(kept.size() - 2))};
}

void RunBenchResources(const BenchResourcesArgs& args) {
  for (const std::string& job : args.only) {
    if (job != "detect" && job != "detect-cached" && job != "simulate" && job != "studio" &&
        job != "serve") {
      throw InputError("--only " + job +
                       ": not one of detect, detect-cached, simulate, studio, serve");
    }
  }
  if (args.clients < 1 || !(args.limit_mib > 0) || !(args.serve_seconds > 0) ||
      args.soak_seconds < 0 || !(args.plan_every > 0) || !(args.soak_plan_every > 0)) {
    throw InputError(
        "--clients must be >= 1; --limit-mib, --serve-seconds and the plan intervals > 0; "
        "--soak >= 0");
  }
  const fs::path program = SelfExecutable();
  const fs::path studio = program.parent_path() / "cairn-studio";
  const fs::path folder =
      fs::temp_directory_path() / ("cairn-bench-resources-" + std::to_string(::getpid()));
  fs::remove_all(folder);
  fs::create_directories(folder);
  const std::string limit = Fixed(args.limit_mib, 0) + " MiB";
  std::cout << "cairn bench resources: peak resident memory of each job (its own process), limit "
            << limit << "\n";
  std::vector<Row> rows;
  // A fresh model cache, so that detect prepares the library's models (its
  // heaviest moment), then detects again from the cache as users do.
  const std::vector<std::pair<std::string, std::string>> cold_cache{
      {"XDG_CACHE_HOME", (folder / "cache").string()}};
  if (Wanted(args, "detect") || Wanted(args, "detect-cached")) {
    const fs::path scene = folder / "scene.pcd";
    RunJob("scene", "", program,
           {"scene", "synth", "--library", args.library, "--stones", "5", "--seed", "1", "-o",
            scene.string()},
           folder);
    const std::vector<std::string> detect = {"detect", "--scene", scene.string(), "--library",
                                             args.library};
    rows.push_back(RunJob("detect",
                          "cairn detect, one scene, the 66-stone library, preparing its models",
                          program, detect, folder, cold_cache));
    if (Wanted(args, "detect-cached")) {
      rows.push_back(RunJob("detect-cached", "the same, the models from the cache", program, detect,
                            folder, cold_cache));
    }
  }
  if (Wanted(args, "simulate")) {
    rows.push_back(RunJob("simulate", "cairn simulate, 1 run of the protocol, camera + detector",
                          program,
                          {"simulate", "--library", args.library, "--runs", "1", "--no-render",
                           "--threads", "2", "-o", (folder / "simulate").string()},
                          folder, cold_cache));
  }
  if (Wanted(args, "studio")) {
    if (!fs::exists(studio)) {
      throw EnvironmentError("bench resources: no " + studio.string() +
                             " (build cairn-studio, or leave out studio with --only)");
    }
    fs::create_directories(folder / "studio");  // its generated library goes there
    rows.push_back(RunJob("studio", "cairn-studio --headless --bench (20 stones, planning)", studio,
                          {"--headless", "--bench", "--out", (folder / "studio").string()},
                          folder));
  }
  std::optional<ServeRun> serve;
  if (Wanted(args, "serve")) {
    std::cout << "  running serve ..." << std::flush;
    serve = RunServe(args, program, folder, args.serve_seconds, args.plan_every, "serve");
    std::cout << " " << Fixed(serve->row.ended.seconds, 1) << " s, peak "
              << Fixed(serve->row.ended.peak_mib, 0) << " MiB\n";
    rows.push_back(serve->row);
  }
  bool over = false;
  std::printf("  %-14s %10s %8s  %s\n", "job", "peak MiB", "wall s", "what");
  for (const Row& row : rows) {
    const bool fits = row.ended.peak_mib <= args.limit_mib;
    over = over || !fits;
    std::printf("  %-14s %10.0f %8.1f  %s%s\n", row.job.c_str(), row.ended.peak_mib,
                row.ended.seconds, row.what.c_str(), fits ? "" : "  OVER THE LIMIT");
  }
  if (serve) {
    std::cout << "  serve: " << serve->requests << " requests, " << serve->failed << " failed, "
              << serve->plans << " towers planned\n";
  }
  if (args.soak_seconds > 0.0) {
    std::cout << "  soak: cairn serve for " << Fixed(args.soak_seconds, 0) << " s ..."
              << std::flush;
    const ServeRun soak =
        RunServe(args, program, folder, args.soak_seconds, args.soak_plan_every, "soak");
    const auto [slope, noise] = Slope(soak.samples, 0.1);
    double first = soak.samples.empty() ? 0.0 : soak.samples.front().second;
    double last = soak.samples.empty() ? 0.0 : soak.samples.back().second;
    // Flat: what the slope adds over the soak is within three standard
    // deviations of the samples about the line (planning jobs come and go).
    const double growth = slope * args.soak_seconds / 3600.0;
    const bool flat = std::abs(growth) <= 3.0 * noise + 1.0;
    std::cout << " done\n  soak: RSS " << Fixed(first, 0) << " MiB at the start, " << Fixed(last, 0)
              << " MiB at the end, peak " << Fixed(soak.row.ended.peak_mib, 0) << " MiB; slope "
              << Fixed(slope, 2) << " MiB/h after the first 10 % (" << Fixed(growth, 1)
              << " MiB over the soak), noise " << Fixed(noise, 1)
              << " MiB: " << (flat ? "flat within noise" : "GROWING") << "; " << soak.requests
              << " requests, " << soak.failed << " failed, " << soak.plans << " towers planned\n";
    over = over || !flat || soak.row.ended.peak_mib > args.limit_mib || soak.failed > 0;
    std::string csv = "seconds,rss_mib\n";
    for (const auto& [t, r] : soak.samples) csv += Fixed(t, 1) + "," + Fixed(r, 2) + "\n";
    WriteFileAtomically(folder / "soak-rss.csv", csv);
    std::cout << "  soak samples: " << (folder / "soak-rss.csv").string() << "\n";
  } else {
    std::error_code error;
    fs::remove_all(folder, error);
  }
  if (serve && serve->failed > 0) over = true;
  std::cout << (over ? "  LIMIT MISSED\n" : "  every job within its limit\n");
  if (over) throw CommandExit{2, ""};
}

const CommandRegistration kBenchResources(97, [](CLI::App& root) {
  auto args = std::make_shared<BenchResourcesArgs>();
  CLI::App* bench = BenchGroup(root).add_subcommand(
      "resources",
      "Peak memory of detect, simulate, the studio and serve, each its own process, against a "
      "limit; --soak S: serve under load for S seconds, its memory's slope");
  bench->add_option("--library", args->library, "the scanned library detect and simulate use")
      ->capture_default_str();
  bench->add_option("--serve-library", args->serve_library, "the library cairn serve loads")
      ->capture_default_str();
  bench->add_option("--limit-mib", args->limit_mib, "peak resident memory allowed per job, MiB")
      ->capture_default_str();
  bench->add_option("--only", args->only,
                    "only these jobs: detect, detect-cached, simulate, studio, serve");
  bench->add_option("--serve-seconds", args->serve_seconds, "how long serve is loaded")
      ->capture_default_str();
  bench
      ->add_option("--soak", args->soak_seconds,
                   "also soak cairn serve under load this many seconds (3600: the hour)")
      ->capture_default_str();
  bench
      ->add_option("--plan-every", args->plan_every,
                   "seconds between tower jobs while serve is measured")
      ->capture_default_str();
  bench
      ->add_option("--soak-plan-every", args->soak_plan_every,
                   "seconds between tower jobs while serve soaks")
      ->capture_default_str();
  bench->add_option("--clients", args->clients, "clients of serve (one is a WebSocket viewer)")
      ->capture_default_str();
  bench->callback([args] { RunBenchResources(*args); });
});

}  // namespace
}  // namespace cairn::cli
