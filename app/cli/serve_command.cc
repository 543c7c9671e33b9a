// `cairn serve`: the web console. One design session (the project) on the
// server's session loop, REST and a WebSocket on civetweb, the bundled
// browser client, and pictures from the project's renderer, headless
// (docs/web-api.md, the user guide's "Web console").
#include <CLI/CLI.hpp>
#include <chrono>
#include <iostream>
#include <memory>
#include <thread>

#include "app/cli/commands.h"
#include "engine/core/atomic_file.h"
#include "engine/core/error.h"
#include "engine/core/text.h"
#include "engine/robot/ur/ur_driver.h"
#include "ui/render/render_worker.h"
#include "web/server/api.h"
#include "web/server/http_server.h"
#include "web/server/session_host.h"

namespace cairn::cli {
namespace {

namespace fs = std::filesystem;

struct ServeArgs {
  std::string bind = "127.0.0.1:8080";
  std::string project;
  std::string library;
  std::string unit = "cm";
  std::string cell;
  std::string robot = "sim";
  double speed = 0.1;
  std::string token_file;
  std::string client = CAIRN_WEB_CLIENT_DIR;
  std::string state_folder;
  std::string ready_file;
  double duration = 0.0;
};

// "HOST:PORT" (or ":PORT", "PORT"). @throws InputError naming the text.
std::pair<std::string, int> ParseBind(const std::string& text) {
  const size_t colon = text.rfind(':');
  const std::string host = colon == std::string::npos ? "127.0.0.1" : text.substr(0, colon);
  const std::string port = colon == std::string::npos ? text : text.substr(colon + 1);
  const std::optional<long long> value = ParseInteger(port);
  if (!value || *value < 0 || *value > 65535) {
    throw InputError("--bind '" + text + "': expected HOST:PORT with a port in 0..65535");
  }
  return {host.empty() ? "127.0.0.1" : host, static_cast<int>(*value)};
}

bool IsLoopback(const std::string& host) {
  return host == "127.0.0.1" || host == "localhost" || host.rfind("127.", 0) == 0;
}

// The session's stones as the renderer draws them: the project's renderer,
// headless, on its own thread.
web::SceneRenderer MakeRenderer(std::shared_ptr<render::RenderWorker> worker) {
  return [worker](const std::vector<web::RenderPart>& parts, const web::ViewRequest& view) {
    render::Scene scene;
    for (const web::RenderPart& part : parts) {
      render::SceneMesh mesh;
      mesh.mesh = part.mesh;
      mesh.pose = part.pose;
      mesh.color = part.color;
      mesh.ghost = part.ghost;
      scene.meshes.push_back(mesh);
    }
    return worker->RenderPng(std::move(scene), render::ParseViewPreset(view.view), view.width,
                             view.height);
  };
}

// The UR controller at `url` as an execution's robot, mirrored by the sim
// cell. A protective stop is not unlocked from a browser: the driver stops
// and the operator unlocks at the teach pendant, then resumes.
session::RobotFactory UrFactory(const std::string& url, double speed, const fs::path& state_file) {
  return [=](execution::SimDriver& twin, std::vector<const stones::Stone*> stones,
             const robot::Cell& cell) -> std::unique_ptr<execution::RobotDriver> {
    robot::ur::UrDriverOptions options;
    options.url = url;
    options.cell = cell;
    options.speed = speed;
    options.state_file = state_file;
    std::error_code error;
    fs::remove(state_file, error);  // a new execution: no stone in the gripper
    options.confirm_unlock = [](const std::string&) { return false; };
    return std::make_unique<robot::ur::UrDriver>(options, twin, std::move(stones));
  };
}

void RunServe(const ServeArgs& args) {
  const bool ur = args.robot.rfind("ur://", 0) == 0;
  if (args.robot != "sim" && !ur) {
    throw InputError("--robot '" + args.robot + "': must be sim or ur://HOST");
  }
  if (ur && args.cell.empty()) throw InputError("--robot " + args.robot + " needs --cell CELL");
  if (!(args.speed > 0.0 && args.speed <= 1.0)) {
    throw InputError("--speed " + std::to_string(args.speed) + " is not in (0, 1]");
  }
  const auto [host, port] = ParseBind(args.bind);
  const fs::path state_folder =
      args.state_folder.empty() ? project::UserStateFolder() : fs::path(args.state_folder);
  bool token_created = false;
  const fs::path token_file =
      args.token_file.empty() ? state_folder / "serve-token" : fs::path(args.token_file);
  if (!args.token_file.empty() && !fs::exists(token_file)) {
    throw InputError("--token-file " + args.token_file + ": no such file");
  }
  const std::string token = web::LoadOrCreateToken(token_file, &token_created);

  web::SessionHostOptions session;
  session.state_folder = state_folder;
  session.project = args.project;
  session.library = args.library;
  session.library_unit = args.unit;
  session.cell = args.cell;
  if (ur) {
    session.robot = UrFactory(args.robot, args.speed, state_folder / "ur-driver.json");
    session.robot_name = args.robot;
  }
  web::SessionHost host_session(session);

  web::ApiOptions api_options;
  api_options.token = token;
  api_options.client_folder = args.client;
  api_options.bind_address = host;
  api_options.renderer = MakeRenderer(std::make_shared<render::RenderWorker>());
  web::Api api(host_session, api_options);

  web::ServerOptions server_options;
  server_options.bind_address = host;
  server_options.port = port;
  web::Server server(server_options, api.MakeHandlers());
  host_session.SetPublisher([&server](const std::string& message) { server.Broadcast(message); });

  std::cout << "cairn serve: " << server.url() << "/ (project "
            << (args.project.empty() ? std::string("untitled, autosaved") : args.project) << ")\n";
  if (!IsLoopback(host)) {
    std::cout << "warning: listening on " << host
              << ", beyond this machine: the designers' routes are open to that network; the "
                 "operator's need the token\n";
  }
  if (token_created) {
    std::cout << "operator token (shown once; kept in " << token_file.string()
              << ", readable by you only): " << token << "\n";
  } else {
    std::cout << "operator token: in " << token_file.string() << "\n";
  }
  if (!fs::exists(fs::path(args.client) / "index.html")) {
    std::cout << "note: the browser client is not built (" << args.client
              << "); the REST API and the WebSocket work without it\n";
  }
  std::cout << std::flush;
  CatchStopSignals();
  if (!args.ready_file.empty()) {
    WriteFileAtomically(
        args.ready_file,
        nlohmann::json{{"url", server.url()}, {"port", server.port()}}.dump() + "\n");
  }
  WaitForStop(args.duration);
  std::cout << "cairn serve: stopped\n";
}

const CommandRegistration kServe(70, [](CLI::App& root) {
  auto args = std::make_shared<ServeArgs>();
  CLI::App* cmd = root.add_subcommand(
      "serve", "The web console: the design session over HTTP and a WebSocket (civetweb)");
  cmd->add_option("--bind", args->bind, "HOST:PORT to listen on (port 0: any free port)")
      ->capture_default_str();
  cmd->add_option("--project", args->project,
                  "project file: opened, or created at the first change; saved atomically on "
                  "every change");
  cmd->add_option("--library", args->library, "stone library folder to load");
  cmd->add_option("--unit", args->unit, "unit of a folder of plain mesh files: mm, cm or m")
      ->capture_default_str();
  cmd->add_option("--cell", args->cell, "robot cell file: the sim robot is its arm");
  cmd->add_option("--robot", args->robot, "the robot executions drive (sim)")
      ->capture_default_str();
  cmd->add_option("--token-file", args->token_file,
                  "the operator token's file (default: generated at the first start)");
  cmd->add_option("--client", args->client, "folder of the bundled browser client")
      ->capture_default_str();
  cmd->add_option("--state-folder", args->state_folder,
                  "recent files, autosaves and the token (default: ~/.local/state/cairn)");
  cmd->add_option("--ready-file", args->ready_file,
                  "write {url, port} as JSON here once listening (for scripts and tests)");
  cmd->add_option("--duration", args->duration, "stop after this many seconds (0: on Ctrl-C)")
      ->capture_default_str();
  cmd->callback([args] { RunServe(*args); });
});

}  // namespace
}  // namespace cairn::cli
