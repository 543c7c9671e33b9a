#pragma once

// The web console's one design session (engine/session) on its own thread,
// the session loop: the server's request threads post commands to it and
// never touch the session themselves. The loop runs the commands, calls the
// session's Sync at 30 Hz (the studio's frame), saves the project atomically
// after every change, and publishes what changed: a snapshot of the whole
// state that GET /api/state reads without waiting for the loop, and typed
// messages for the WebSocket viewers. As in the studio, long work (planning,
// the drop test, the robot) runs in the session's own jobs, so no command
// blocks the loop for long.

#include <atomic>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "engine/session/session.h"

namespace cairn::web {

struct SessionHostOptions {
  /// Recent files and untitled autosaves (tests pass their own).
  std::filesystem::path state_folder = project::UserStateFolder();
  /// The project file: opened when it exists, else created (with `library`)
  /// at the first change. Empty: an untitled session, autosaved.
  std::filesystem::path project;
  /// A stone library to load (over the project's); empty: the project's.
  std::filesystem::path library;
  std::string library_unit = "cm";
  /// The robot cell for the sim robot's arm (empty: the sim robot has none).
  std::filesystem::path cell;
  /// Executions drive this robot instead of the sim (a UR, which cairn_web
  /// cannot link: cairn serve hands it in); needs `cell`.
  session::RobotFactory robot;
  std::string robot_name;
  double frames_per_second = 30.0;  ///< the sync point's rate (the preview's frames)
  int planner_threads = 0;          ///< 0: the session's default
};

class SessionHost {
 public:
  /// Opens the project and library on the loop thread and starts it.
  /// @throws InputError naming the file when the project or library cannot
  ///   be read (the server does not start on a session it cannot open).
  explicit SessionHost(SessionHostOptions options);
  /// Cancels the jobs, stops the robot, saves, and joins the loop.
  ~SessionHost();
  SessionHost(const SessionHost&) = delete;
  SessionHost& operator=(const SessionHost&) = delete;

  /// Runs `command` on the loop between two syncs and returns its result;
  /// an exception it throws is rethrown here. Thread safe; blocks the caller
  /// (a request thread) only for the command itself.
  template <typename Command>
  auto Call(Command command) -> decltype(command(std::declval<session::Session&>()));

  /// The whole state as of the last sync (the WebSocket's "state" message).
  /// Thread safe, never waits for the loop.
  std::shared_ptr<const std::string> StateText() const;
  /// The id of the job running now ("" when none): a second job is refused
  /// with it.
  std::string RunningJob() const;

  /// Receives every typed message the loop publishes ("plan", "job",
  /// "frame", "execution", "log"), on the loop thread. Set before traffic.
  void SetPublisher(std::function<void(const std::string& message)> publisher);

  /// Called by a command that started a job on the session: names it.
  std::string BeginJob(const std::string& kind);

 private:
  void Loop();
  void RunCommands();
  void Publish();
  void SaveIfChanged();
  /// A command runs on the session and returns what delivers its result;
  /// the loop delivers only after it published the state the command made,
  /// so a caller that reads /api/state next sees its own change.
  using Task = std::function<std::function<void()>(session::Session&)>;
  void Post(Task task);

  SessionHostOptions options_;
  std::unique_ptr<session::Session> session_;
  std::thread loop_;
  std::atomic<bool> stopping_{false};
  mutable std::mutex queue_mutex_;
  std::condition_variable wake_;
  std::deque<Task> queue_;
  std::vector<std::function<void()>> deliveries_;  // loop thread only

  mutable std::mutex state_mutex_;
  std::shared_ptr<const std::string> state_text_;
  std::string running_job_;
  std::function<void(const std::string&)> publisher_;

  // What was last published, to send only what changed (loop thread only).
  long long published_revision_ = -1;
  long long published_drop_revision_ = -2;
  nlohmann::json published_plan_, published_job_, published_execution_, published_simulation_;
  size_t published_log_ = 0;
  std::string published_log_last_;
  double last_frame_time_ = -1.0;
  int job_counter_ = 0;
  std::string job_id_;
};

template <typename Command>
auto SessionHost::Call(Command command) -> decltype(command(std::declval<session::Session&>())) {
  using Result = decltype(command(std::declval<session::Session&>()));
  auto promise = std::make_shared<std::promise<Result>>();
  std::future<Result> future = promise->get_future();
  Post([promise,
        command = std::move(command)](session::Session& session) mutable -> std::function<void()> {
    try {
      if constexpr (std::is_void_v<Result>) {
        command(session);
        return [promise] { promise->set_value(); };
      } else {
        auto result = std::make_shared<Result>(command(session));
        return [promise, result] { promise->set_value(std::move(*result)); };
      }
    } catch (...) {
      return [promise, error = std::current_exception()] { promise->set_exception(error); };
    }
  });
  return future.get();
}

/// The JSON views of the session the web API and the WebSocket send. Each is
/// documented with an example in docs/web-api.md.
nlohmann::json PlanStateJson(const session::Session& session);
nlohmann::json JobStateJson(const session::Session& session, const std::string& job_id);
nlohmann::json ExecutionStateJson(const session::Session& session);
nlohmann::json SimulationStateJson(const session::Session& session);
nlohmann::json LibraryJson(const session::Session& session);
nlohmann::json StoneJson(const stones::Stone& stone);

}  // namespace cairn::web
