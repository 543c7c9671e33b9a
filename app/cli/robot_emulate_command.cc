// `cairn robot emulate`: a Universal Robots controller on 127.0.0.1 (RTDE,
// the secondary interface's URScript, the dashboard server) for the UR
// driver's tests and for trying `cairn execute --robot ur://` without a
// robot (engine/robot/ur/emulator.h, docs/robot.md).
#include <CLI/CLI.hpp>
#include <chrono>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <thread>

#include "app/cli/commands.h"
#include "engine/core/atomic_file.h"
#include "engine/core/error.h"
#include "engine/robot/ur/emulator.h"
#include "engine/robot/ur/tcp_socket.h"

namespace cairn::cli {
namespace {

struct EmulateArgs {
  std::string model = "ur10";
  std::string host = "127.0.0.1";
  int rtde_port = 30004;
  int script_port = 30002;
  int dashboard_port = 29999;
  int rate = 125;
  double time_scale = 1.0;
  std::vector<std::string> inject;
  std::string record;
  std::string ports_file;
  double duration = 0.0;
};

void RunEmulate(const EmulateArgs& args) {
  robot::ur::EmulatorOptions options;
  options.model = robot::ArmModelByName(args.model);
  options.host = args.host;
  options.rtde_port = args.rtde_port;
  options.script_port = args.script_port;
  options.dashboard_port = args.dashboard_port;
  options.rate = args.rate;
  options.time_scale = args.time_scale;
  for (const std::string& fault : args.inject) {
    options.faults.push_back(robot::ur::ParseInjection(fault));
  }
  options.record = args.record;
  std::unique_ptr<robot::ur::UrEmulator> emulator;
  try {
    emulator = std::make_unique<robot::ur::UrEmulator>(options);
  } catch (const robot::ur::ConnectionError& error) {
    throw InputError(std::string("robot emulate: ") + error.what());
  }
  const nlohmann::json ports{
      {"host", args.host},
      {"rtde", emulator->rtde_port()},
      {"script", emulator->script_port()},
      {"dashboard", emulator->dashboard_port()},
      {"url", "ur://" + args.host + "?rtde=" + std::to_string(emulator->rtde_port()) +
                  "&script=" + std::to_string(emulator->script_port()) +
                  "&dashboard=" + std::to_string(emulator->dashboard_port())}};
  std::cout << "emulating a " << options.model.name << " controller at " << args.rate << " Hz (x"
            << args.time_scale << " real time): RTDE " << args.host << ":" << emulator->rtde_port()
            << ", URScript " << emulator->script_port() << ", dashboard "
            << emulator->dashboard_port() << "\n  drive it with --robot "
            << ports["url"].get<std::string>() << "\n"
            << std::flush;
  // Before the ports file tells anyone to connect: a SIGTERM then still
  // ends the emulator in order, its record complete.
  CatchStopSignals();
  if (!args.ports_file.empty()) WriteFileAtomically(args.ports_file, ports.dump(2) + "\n");
  WaitForStop(args.duration);
  const robot::ur::EmulatorSnapshot end = emulator->Snapshot();
  emulator->Shutdown();
  std::cout << "emulator stopped after " << end.robot_time << " s of robot time, "
            << end.programs_received << " programs received\n";
  for (const std::string& error : end.errors) std::cout << "  " << error << "\n";
}

// After `cairn robot` (order 57), so that its group exists.
const CommandRegistration kRobotEmulate(58, [](CLI::App& root) {
  CLI::App* robot = root.get_subcommand("robot");
  auto args = std::make_shared<EmulateArgs>();
  CLI::App* cmd = robot->add_subcommand(
      "emulate",
      "A UR controller emulator on this machine: RTDE, URScript and the dashboard server");
  cmd->add_option("--model", args->model, "ur10 or ur5e")->capture_default_str();
  cmd->add_option("--host", args->host, "address to listen on")->capture_default_str();
  cmd->add_option("--rtde-port", args->rtde_port, "RTDE port (0: any free port)")
      ->capture_default_str();
  cmd->add_option("--script-port", args->script_port,
                  "secondary interface (URScript) port (0: any free port)")
      ->capture_default_str();
  cmd->add_option("--dashboard-port", args->dashboard_port, "dashboard server port (0: any)")
      ->capture_default_str();
  cmd->add_option("--rate", args->rate, "control rate: 125 (CB3) or 500 (e-Series) Hz")
      ->capture_default_str();
  cmd->add_option("--time-scale", args->time_scale,
                  "robot seconds per wall second (1: real time; tests run faster)")
      ->capture_default_str();
  cmd->add_option("--inject", args->inject,
                  "a fault at T robot seconds of program execution: protective-stop@T or drop@T");
  cmd->add_option("--record", args->record, "JSON Lines of every program, motion sample and event");
  cmd->add_option("--ports-file", args->ports_file,
                  "write the ports (and the ur:// URL) as JSON here once listening");
  cmd->add_option("--duration", args->duration, "stop after this many wall seconds (0: on Ctrl-C)")
      ->capture_default_str();
  cmd->callback([args] { RunEmulate(*args); });
});

}  // namespace
}  // namespace cairn::cli
