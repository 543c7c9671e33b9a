#pragma once

#include <Eigen/Geometry>
#include <atomic>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "engine/geometry/scene_export.h"
#include "engine/physics/world.h"
#include "engine/planning/plan.h"
#include "engine/project/project.h"
#include "engine/robot/cell.h"
#include "engine/session/execution_console.h"
#include "engine/stones/stone_library.h"

namespace cairn::session {

/// One line of the message log.
struct LogEntry {
  enum class Level { kInfo, kWarning, kError };
  Level level = Level::kInfo;
  std::string text;
};

class Session;

/// A long task (planner, settling, drop test) on its own thread. The work gets
/// a cancel flag and a progress value to write; it returns a function that
/// applies its result to the Session, which the owner calls at the frame's
/// sync point (never from the worker). Cancel returns at once: the worker is
/// told to stop at its next check (the planner checks before every
/// candidate evaluation) and whatever it still returns is discarded.
class BackgroundJob {
 public:
  struct Control {
    std::atomic<bool> cancel{false};
    std::atomic<float> progress{0.0f};  ///< 0..1
    std::mutex mutex;
    std::string stage;  ///< what the work is doing now, for the progress bar
    void SetStage(const std::string& text) {
      std::lock_guard<std::mutex> lock(mutex);
      stage = text;
    }
  };
  using Apply = std::function<void(Session&)>;
  using Work = std::function<Apply(Control&)>;

  BackgroundJob() = default;
  ~BackgroundJob();  ///< cancels and joins every thread still running
  BackgroundJob(const BackgroundJob&) = delete;
  BackgroundJob& operator=(const BackgroundJob&) = delete;

  /// Starts `work` on a new thread. Precondition: !running().
  void Start(const std::string& label, Work work);
  bool running() const { return static_cast<bool>(current_); }
  const std::string& label() const { return label_; }
  float progress() const;
  std::string stage() const;
  void Cancel();
  /// When the work has finished: its result (nullopt while running, or when
  /// it threw: then `error` holds the message).
  bool Finished() const;
  std::optional<Apply> TakeResult(std::string* error);
  /// Blocks until the current work finished (for scripts and tests).
  void Wait() const;

 private:
  struct Shared {
    Control control;
    std::atomic<bool> done{false};
    std::optional<Apply> result;
    std::string error;
  };
  std::shared_ptr<Shared> current_;
  std::thread thread_;
  std::vector<std::thread> abandoned_;  ///< cancelled threads finishing in the background
  std::string label_;
};

/// What the live simulation preview is asked to do. The UI only records these
/// (Session::RequestSimulation); Session::Sync applies them once per frame.
enum class SimulationRequest { kPlay, kPause, kStep, kReset };

/// The live preview: one Bullet world of the stones in the design, stepped by
/// the sync point while playing. Reset rebuilds it from the design's poses.
struct SimulationPreview {
  std::unique_ptr<physics::World> world;
  std::vector<int> placement_of_body;  ///< placement index per body
  bool playing = false;
  double speed = 1.0;       ///< simulated seconds per wall second
  double time = 0.0;        ///< simulated seconds since the last reset
  double debt = 0.0;        ///< simulated time owed to the world, < one step
  long long revision = -1;  ///< design revision the world was built from
};

/// The result of a drop test: the stack all mobile for the verdict duration
/// in Bullet (the planner's engine) and in MuJoCo (one it did not search
/// in), and its rigid-block equilibrium with the margin of each level.
struct DropTestResult {
  planning::StabilityVerdict verdict;  ///< Bullet's
  planning::StabilityVerdict mujoco;
  planning::EquilibriumVerdict equilibrium;
  long long revision = -1;  ///< design revision it was computed for
  /// Every judge says it stands.
  bool stands() const { return verdict.stands && mujoco.stands && equilibrium.feasible; }
};

/// One design session: everything a face (the studio, the web console) shows
/// and edits, with no window, GL or socket: the project, the loaded library,
/// the selection, the log, undo/redo, the background planner, the simulation
/// preview and the operator console. A face reads it and records requests;
/// edits go through the methods below, each one undoable. Not thread safe:
/// one thread owns it and calls Sync once per frame (the studio's frame, the
/// web server's session loop); background work hands its result to that
/// sync point, never to the face's other threads.
class Session {
 public:
  /// `state_folder` keeps the recent-files list and untitled autosaves
  /// (scripts and tests pass their own, so they never touch the user's).
  explicit Session(std::filesystem::path state_folder = project::UserStateFolder());
  ~Session();

  // ---- documents ----
  const project::Project& project() const { return project_; }
  const std::vector<planning::Placement>& placements() const { return project_.plan.placements; }
  const std::filesystem::path& project_path() const { return project_path_; }
  bool dirty() const { return dirty_; }
  /// Bumped by every change of the design (edits, undo, loads, results).
  long long revision() const { return revision_; }

  /// Loads a stone library folder (manifest.json) or, when it has no
  /// manifest, imports its mesh files (declared unit `unit`: "mm", "cm", "m").
  /// On failure logs the error and keeps the current library. Placements of
  /// stones the new library lacks are kept but cannot be simulated (logged).
  /// Returns whether it loaded.
  bool LoadLibrary(const std::filesystem::path& folder, const std::string& unit = "cm");
  /// Imports mesh files (declared unit `unit`) and adds them to the loaded
  /// library, in memory: the project records only the library folder, so the
  /// log says to save them into a library (cairn stones import) to keep them.
  /// Unreadable files become refused stones (with the reason); an id already
  /// in the library is refused with a message. Returns how many were added.
  int ImportFiles(const std::vector<std::filesystem::path>& files, const std::string& unit = "cm");
  const stones::StoneLibrary* library() const { return library_.get(); }
  /// The stones as the planner and the preview use them: the library's, with
  /// the project's density and friction overrides applied.
  const std::vector<stones::Stone>& stones() const { return *effective_stones_; }
  /// The same stones, shared: a face that works on another thread (the web
  /// server's renderer) keeps them alive while the session moves on.
  std::shared_ptr<const std::vector<stones::Stone>> shared_stones() const {
    return effective_stones_;
  }
  const stones::Stone* FindStone(const std::string& id) const;

  /// Writes the project atomically to `path` (or the current path when
  /// empty), remembers it in the recent files. On failure logs and returns false.
  bool Save(const std::filesystem::path& path = {});
  /// Reads a project; only when it is valid does it replace the current one
  /// (and load its library). On failure logs and returns false: the current
  /// work is untouched.
  bool Open(const std::filesystem::path& path);
  /// The design's stones as a scene: one part per placement that has its
  /// stone, named by the stone id (a second use of one stone gets "_2"), at
  /// its settled pose. Parts point into stones(): valid until the library or
  /// an override changes.
  std::vector<geometry::ScenePart> StackScene() const;
  /// Exports the design: .glb, .gltf or .obj with one named node (group) per
  /// stone (geometry::ExportScene); .ply or .stl as one merged mesh (those
  /// formats have no nodes). Logs what it wrote or why not; returns whether
  /// it wrote.
  bool ExportStack(const std::filesystem::path& path);
  /// Writes the autosave file when there are unsaved changes.
  void Autosave();
  std::filesystem::path autosave_path() const;
  project::RecentFiles& recent_files() { return recent_; }

  // ---- selection ----
  int selected() const { return selected_; }  ///< placement index or -1
  void Select(int placement_index);
  /// The library stone highlighted in the library panel ("" when none).
  std::string selected_stone;

  // ---- edits: each is one undo step; indices out of range are ignored ----
  void SetPose(int index, const Eigen::Isometry3d& pose, const std::string& label = "Move");
  void Translate(int index, const Eigen::Vector3d& delta);
  void Rotate(int index, const Eigen::Vector3d& axis, double angle_rad);
  void Remove(int index);
  /// Adds library stone `stone_id` to the top of the design at `pose`, as an
  /// accepted placement (a stone placed by hand). Logs and ignores unknown ids.
  void Place(const std::string& stone_id, const Eigen::Isometry3d& pose);
  /// Moves placement `index` one place down (-1) or up (+1) in the order.
  void Reorder(int index, int direction);
  void SetLocked(int index, bool locked);
  void Accept(int index);
  void Reject(int index);  ///< a rejected proposal is removed
  void AcceptAllProposals();
  void RejectAllProposals();
  void SetOverride(const std::string& stone_id, const project::StoneOverride& value);
  void SetToggles(const project::DisplayToggles& toggles);  ///< not an undo step
  void SetTowerCount(int count);
  void SetCamera(const project::ProjectCamera& camera);  ///< not an undo step, not dirty
  /// The planner's parameters and seed for later proposals (not an undo step).
  /// @throws InputError when `parameters` do not validate.
  void SetPlannerParameters(const planning::PlannerParameters& parameters, unsigned long long seed);

  bool CanUndo() const { return !undo_.empty(); }
  bool CanRedo() const { return !redo_.empty(); }
  std::string UndoLabel() const { return undo_.empty() ? "" : undo_.back().label; }
  std::string RedoLabel() const { return redo_.empty() ? "" : redo_.back().label; }
  void Undo();
  void Redo();

  // ---- background work ----
  /// Plans one more stone above the current stack (proposals excluded).
  void ProposeNext();
  /// Replaces the proposals by `tower_count` new ones above the kept stack.
  void PlanTower();
  /// Removes every placement above locked placement `index`, then plans as
  /// many new proposals as were removed.
  void ReplanAbove(int index);
  /// Settles the stack up to placement `index` under gravity; one undo step.
  void Settle(int index);
  /// Runs the stability verdict of the whole design in the background and
  /// plays the preview from the design's poses.
  void DropTest();
  const BackgroundJob& job() const { return job_; }
  void CancelJob();
  /// Blocks until the background job finished and applies its result.
  void WaitForJob();
  const std::optional<DropTestResult>& drop_test() const { return drop_test_; }

  // ---- execution (the operator console) ----
  /// Executes the design's placements with the sim robot (a cell of the
  /// placed stones, then spare library stones), asking `operator_name` for
  /// each placement, journaled (ExecutionView::journal). Each of these logs a
  /// refusal instead of throwing and returns whether it was done.
  bool StartExecution(const std::string& operator_name);
  /// Reads the robot cell the execution's sim robot works in (its arm, its
  /// tray; cairn-studio --cell, the script's load_cell). Logs the file's error
  /// and keeps the cell it had when it cannot be read; returns whether read.
  bool LoadCell(const std::string& path);
  /// The robot cell, when one was loaded (else the sim robot has no arm).
  const std::optional<robot::Cell>& robot_cell() const { return robot_cell_; }
  /// Executions drive the robot `factory` makes (named `name`, e.g.
  /// "ur://host") instead of the sim robot; it needs a loaded cell. An empty
  /// factory goes back to the sim robot.
  void SetRobot(RobotFactory factory, std::string name) {
    robot_factory_ = std::move(factory);
    robot_name_ = std::move(name);
  }
  bool ApproveExecution(const ExecutionDecision& decision = {});
  bool RejectExecution(execution::RejectChoice choice, const ExecutionDecision& decision = {});
  void StopExecution() { execution_.Stop(); }
  bool ResumeExecution();
  /// Blocks until the execution's worker is idle and applies what it found.
  void WaitForExecution();
  const ExecutionConsole& execution() const { return execution_; }

  // ---- simulation preview ----
  void RequestSimulation(SimulationRequest request) { simulation_requests_.push_back(request); }
  void SetSimulationSpeed(double speed) { requested_speed_ = speed; }
  const SimulationPreview& simulation() const { return simulation_; }
  /// Where placement `index` is drawn: the preview's pose while the preview
  /// has run since its last reset, else the design's (settled) pose.
  Eigen::Isometry3d DisplayPose(int index) const;
  /// True when the preview world shows something other than the design.
  bool SimulationActive() const { return simulation_.world && simulation_.time > 0.0; }

  /// The one sync point per frame: applies the recorded simulation requests,
  /// rebuilds the preview when the design changed, steps it by
  /// `frame_seconds` × speed while playing, and applies a finished
  /// background result.
  void Sync(double frame_seconds);

  // ---- log ----
  const std::vector<LogEntry>& log() const { return log_; }
  void Log(LogEntry::Level level, const std::string& text);
  void Info(const std::string& text) { Log(LogEntry::Level::kInfo, text); }
  void Warn(const std::string& text) { Log(LogEntry::Level::kWarning, text); }
  void Error(const std::string& text) { Log(LogEntry::Level::kError, text); }

  /// Worker threads the planner may use (default: all cores but one, so the
  /// UI keeps a core).
  int planner_threads = 0;

 private:
  struct Snapshot {
    std::string label;
    std::vector<planning::Placement> placements;
    std::map<std::string, project::StoneOverride> overrides;
    int tower_count = 3;
  };
  Snapshot Capture(const std::string& label) const;
  void Restore(const Snapshot& snapshot);
  /// Records the state before an edit, applies `edit`, marks the design changed.
  void Edit(const std::string& label, const std::function<void()>& edit);
  void DesignChanged();
  void RebuildEffectiveStones();
  void StartPlanning(const std::string& label, int count);
  /// A new journal file for an execution: beside the project, else in the
  /// state folder, named by the UTC time.
  std::filesystem::path NewJournalPath() const;
  void ResetSimulation();
  void ApplySimulationRequests();
  bool ValidIndex(int index) const {
    return index >= 0 && index < static_cast<int>(placements().size());
  }

  project::Project project_;
  std::filesystem::path project_path_;
  bool dirty_ = false;
  bool autosaved_ = true;
  long long revision_ = 0;
  std::shared_ptr<const stones::StoneLibrary> library_;
  std::shared_ptr<const std::vector<stones::Stone>> effective_stones_;
  int selected_ = -1;
  std::vector<Snapshot> undo_, redo_;
  std::vector<LogEntry> log_;
  std::filesystem::path state_folder_;
  project::RecentFiles recent_;
  BackgroundJob job_;
  std::optional<DropTestResult> drop_test_;
  SimulationPreview simulation_;
  std::vector<SimulationRequest> simulation_requests_;
  std::optional<double> requested_speed_;
  std::optional<robot::Cell> robot_cell_;
  RobotFactory robot_factory_;
  std::string robot_name_;
  ExecutionConsole execution_;  // last: stopped and joined before the stones it uses go
};

}  // namespace cairn::session
