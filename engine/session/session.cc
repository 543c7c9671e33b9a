#include "engine/session/session.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <tbb/task_arena.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <sstream>

#include "engine/analysis/verdict.h"
#include "engine/core/error.h"
#include "engine/geometry/mesh_io.h"
#include "engine/planning/pose_search.h"
#include "engine/planning/tower_planner.h"

namespace cairn::session {

namespace fs = std::filesystem;
using planning::Placement;
using planning::PlacementStatus;

// ---------------------------------------------------------------- BackgroundJob

BackgroundJob::~BackgroundJob() {
  if (current_) current_->control.cancel = true;
  if (thread_.joinable()) thread_.join();
  for (std::thread& thread : abandoned_) thread.join();
}

void BackgroundJob::Start(const std::string& label, Work work) {
  if (thread_.joinable()) thread_.join();  // a finished, taken job
  label_ = label;
  auto shared = std::make_shared<Shared>();
  current_ = shared;
  thread_ = std::thread([shared, work = std::move(work)]() {
    // Background work yields to the UI thread: on Linux a thread's nice value
    // is its own (and passes to the threads it starts), so frames keep coming
    // while the planner uses every core it is given.
    setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 10);
    try {
      shared->result = work(shared->control);
    } catch (const std::exception& error) {
      shared->error = error.what();
    }
    shared->done = true;
  });
}

float BackgroundJob::progress() const {
  return current_ ? current_->control.progress.load() : 0;
}

std::string BackgroundJob::stage() const {
  if (!current_) return "";
  std::lock_guard<std::mutex> lock(current_->control.mutex);
  return current_->control.stage;
}

void BackgroundJob::Cancel() {
  if (!current_) return;
  current_->control.cancel = true;
  if (thread_.joinable()) abandoned_.push_back(std::move(thread_));
  current_.reset();
}

bool BackgroundJob::Finished() const {
  return current_ && current_->done;
}

std::optional<BackgroundJob::Apply> BackgroundJob::TakeResult(std::string* error) {
  if (!Finished()) return std::nullopt;
  if (thread_.joinable()) thread_.join();
  std::shared_ptr<Shared> shared = std::move(current_);
  current_.reset();
  if (error) *error = shared->error;
  return std::move(shared->result);
}

void BackgroundJob::Wait() const {
  if (thread_.joinable() && current_) {
    while (!current_->done) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

// ---------------------------------------------------------------- helpers

namespace {

std::string Format(const char* format, double value) {
  char text[64];
  std::snprintf(text, sizeof(text), format, value);
  return text;
}

// The planner's view of a design: stones (pointers into `stones`) and the
// stack of `placements` at their settled poses. Placements whose stone is
// missing or refused are skipped and reported in `skipped`.
struct PlanningInput {
  std::vector<const stones::Stone*> pool;
  planning::StackState stack;
  std::vector<int> available;
  std::vector<std::string> skipped;
};

PlanningInput MakePlanningInput(const std::vector<stones::Stone>& stones,
                                const std::vector<Placement>& placements) {
  PlanningInput input;
  for (const stones::Stone& stone : stones) {
    if (stone.status == stones::StoneStatus::kRefused || stone.collision_parts.empty()) continue;
    input.pool.push_back(&stone);
  }
  input.stack = planning::StackOfPlacements(placements, input.pool, &input.skipped);
  std::vector<bool> used(input.pool.size(), false);
  for (const planning::StackStone& stone : input.stack.stones) {
    used[static_cast<size_t>(stone.pool_index)] = true;
  }
  for (size_t i = 0; i < used.size(); ++i) {
    if (!used[i]) input.available.push_back(static_cast<int>(i));
  }
  return input;
}

}  // namespace

// ---------------------------------------------------------------- Session

Session::Session(fs::path state_folder)
    : effective_stones_(std::make_shared<std::vector<stones::Stone>>()),
      state_folder_(std::move(state_folder)),
      recent_(state_folder_ / "recent.json") {
  project_.plan.seed = 1;
  project_.plan.parameters = planning::PlannerParameters::Default();
  project_.plan.record_timing = false;
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  planner_threads = static_cast<int>(std::max(1u, cores - 1));
  if (std::string problem = recent_.Load(); !problem.empty()) Warn(problem);
}

Session::~Session() = default;

void Session::Log(LogEntry::Level level, const std::string& text) {
  log_.push_back({level, text});
  if (log_.size() > 500) log_.erase(log_.begin(), log_.begin() + 100);
}

const stones::Stone* Session::FindStone(const std::string& id) const {
  for (const stones::Stone& stone : *effective_stones_) {
    if (stone.id == id) return &stone;
  }
  return nullptr;
}

void Session::RebuildEffectiveStones() {
  auto stones = std::make_shared<std::vector<stones::Stone>>();
  if (library_) {
    for (const stones::Stone& stone : library_->stones()) {
      auto it = project_.overrides.find(stone.id);
      stones->push_back(it == project_.overrides.end() ? stone
                                                       : project::ApplyOverride(stone, it->second));
    }
  }
  effective_stones_ = std::move(stones);
  // The plan's stone list records the pool as the planner sees it.
  project_.plan.stones.clear();
  for (const stones::Stone& stone : *effective_stones_) {
    if (stone.status == stones::StoneStatus::kRefused) continue;
    project_.plan.stones.push_back(planning::PlanStone{stone.id, stone.mesh_file, stone.unit_scale,
                                                       stone.mass.mass, stone.friction});
  }
}

std::vector<geometry::ScenePart> Session::StackScene() const {
  std::vector<geometry::ScenePart> parts;
  std::map<std::string, int> uses;
  for (const Placement& placement : placements()) {
    const stones::Stone* stone = FindStone(placement.stone_id);
    if (stone == nullptr || stone->mesh.empty()) continue;
    const int use = ++uses[stone->id];
    parts.push_back({use == 1 ? stone->id : stone->id + "_" + std::to_string(use), &stone->mesh,
                     placement.settled_pose});
  }
  return parts;
}

bool Session::ExportStack(const fs::path& path) {
  try {
    const std::vector<geometry::ScenePart> parts = StackScene();
    if (parts.empty()) throw InputError("the design has no stones with a mesh to export");
    if (geometry::IsSceneFormat(path.extension().string())) {
      geometry::ExportScene(parts, path);
    } else {
      geometry::TriangleMesh merged;
      for (const geometry::ScenePart& part : parts) {
        const int offset = static_cast<int>(merged.vertices.size());
        for (const Eigen::Vector3d& v : part.mesh->vertices)
          merged.vertices.push_back(part.pose * v);
        for (const Eigen::Vector3i& f : part.mesh->faces) {
          merged.faces.push_back(f + Eigen::Vector3i::Constant(offset));
        }
      }
      geometry::ExportMesh(merged, path);
    }
    Info("Exported " + std::to_string(parts.size()) + " stones to " + path.string());
    return true;
  } catch (const std::exception& error) {
    Error(std::string("Export failed: ") + error.what());
    return false;
  }
}

bool Session::LoadLibrary(const fs::path& folder, const std::string& unit) {
  try {
    library_ = std::make_shared<stones::StoneLibrary>(stones::StoneLibrary::Open(folder, unit));
    project_.library = folder.string();
    project_.plan.library = folder.string();
    RebuildEffectiveStones();
    int refused = 0, warned = 0;
    for (const stones::Stone& stone : library_->stones()) {
      refused += stone.status == stones::StoneStatus::kRefused;
      warned += !stone.warnings.empty();
    }
    std::ostringstream message;
    message << "Loaded " << library_->stones().size() << " stones from " << folder.string();
    if (refused) message << " (" << refused << " refused)";
    if (warned) message << " (" << warned << " with warnings)";
    Info(message.str());
    for (const Placement& placement : placements()) {
      if (!FindStone(placement.stone_id)) {
        Warn("stone '" + placement.stone_id + "' of the design is not in this library");
      }
    }
    dirty_ = true;
    autosaved_ = false;
    DesignChanged();
    return true;
  } catch (const std::exception& error) {
    Error(std::string("Cannot load library: ") + error.what());
    return false;
  }
}

int Session::ImportFiles(const std::vector<fs::path>& files, const std::string& unit) {
  if (files.empty()) return 0;
  try {
    stones::ImportOptions options;
    options.unit = unit;
    stones::ValidateImportOptions(options);
    std::vector<stones::Stone> all = library_ ? library_->stones() : std::vector<stones::Stone>{};
    int added = 0;
    for (const fs::path& file : files) {
      stones::Stone stone = stones::ImportStone(file, options);
      const bool taken = std::any_of(all.begin(), all.end(),
                                     [&](const stones::Stone& s) { return s.id == stone.id; });
      if (taken) {
        Error("Import " + file.string() + ": a stone '" + stone.id + "' is already in the library");
        continue;
      }
      if (stone.status == stones::StoneStatus::kRefused) {
        Warn("Import: " + stone.refusal);
      } else {
        ++added;
      }
      all.push_back(std::move(stone));
    }
    const fs::path root = library_ ? library_->root() : fs::path();
    library_ =
        std::make_shared<stones::StoneLibrary>(stones::StoneLibrary::FromStones(std::move(all)));
    RebuildEffectiveStones();
    Info("Imported " + std::to_string(added) + " of " + std::to_string(files.size()) +
         " file(s) into the library, in memory only: to keep them with the project, add them to "
         "the library folder (cairn stones import)" +
         (root.empty() ? std::string() : " " + root.string()));
    DesignChanged();
    return added;
  } catch (const std::exception& error) {
    Error(std::string("Import failed: ") + error.what());
    return 0;
  }
}

bool Session::Save(const fs::path& path) {
  const fs::path target = path.empty() ? project_path_ : path;
  if (target.empty()) {
    Error("Save: no file name given");
    return false;
  }
  try {
    project::WriteProject(project_, target);
    project_path_ = target;
    dirty_ = false;
    autosaved_ = true;
    recent_.Add(target);
    try {
      recent_.Save();
    } catch (const std::exception& error) {
      Warn(std::string("recent files not saved: ") + error.what());
    }
    Info("Saved " + target.string());
    return true;
  } catch (const std::exception& error) {
    Error(std::string("Save failed, nothing was overwritten: ") + error.what());
    return false;
  }
}

bool Session::Open(const fs::path& path) {
  try {
    project::Project loaded = project::ReadProject(path);
    std::shared_ptr<const stones::StoneLibrary> library;
    if (!loaded.library.empty()) {
      fs::path folder = loaded.library;
      std::error_code ignored;
      if (folder.is_relative() && !fs::exists(folder, ignored)) {
        folder = path.parent_path() / folder;
      }
      try {
        library = std::make_shared<stones::StoneLibrary>(stones::StoneLibrary::Open(folder));
      } catch (const std::exception& error) {
        throw InputError(path.string() + ": its library cannot be loaded: " + error.what());
      }
    }
    CancelJob();
    project_ = std::move(loaded);
    library_ = std::move(library);
    RebuildEffectiveStones();
    project_path_ = path;
    undo_.clear();
    redo_.clear();
    selected_ = -1;
    drop_test_.reset();
    DesignChanged();
    dirty_ = false;  // as saved
    autosaved_ = true;
    recent_.Add(path);
    try {
      recent_.Save();
    } catch (const std::exception& error) {
      Warn(std::string("recent files not saved: ") + error.what());
    }
    Info("Opened " + path.string() + " (" + std::to_string(placements().size()) + " placements)");
    return true;
  } catch (const std::exception& error) {
    Error(std::string("Cannot open project; the current work is unchanged: ") + error.what());
    return false;
  }
}

fs::path Session::autosave_path() const {
  return project::AutosavePath(project_path_, state_folder_ / "autosave");
}

void Session::Autosave() {
  if (!dirty_ || autosaved_) return;
  const fs::path target = autosave_path();
  try {
    std::error_code ignored;
    fs::create_directories(target.parent_path(), ignored);
    project::WriteProject(project_, target);
    autosaved_ = true;
  } catch (const std::exception& error) {
    Warn(std::string("Autosave failed: ") + error.what());
  }
}

void Session::Select(int placement_index) {
  selected_ = ValidIndex(placement_index) ? placement_index : -1;
}

// ---------------------------------------------------------------- edits

Session::Snapshot Session::Capture(const std::string& label) const {
  return Snapshot{label, project_.plan.placements, project_.overrides, project_.tower_count};
}

void Session::Restore(const Snapshot& snapshot) {
  const bool overrides_changed = snapshot.overrides.size() != project_.overrides.size() ||
                                 !std::equal(snapshot.overrides.begin(), snapshot.overrides.end(),
                                             project_.overrides.begin(), [](auto& a, auto& b) {
                                               return a.first == b.first &&
                                                      a.second.density == b.second.density &&
                                                      a.second.friction == b.second.friction;
                                             });
  project_.plan.placements = snapshot.placements;
  project_.overrides = snapshot.overrides;
  project_.tower_count = snapshot.tower_count;
  if (overrides_changed) RebuildEffectiveStones();
  if (!ValidIndex(selected_)) selected_ = -1;
}

void Session::Edit(const std::string& label, const std::function<void()>& edit) {
  undo_.push_back(Capture(label));
  if (undo_.size() > 200) undo_.erase(undo_.begin());
  redo_.clear();
  edit();
  DesignChanged();
}

void Session::DesignChanged() {
  ++revision_;
  dirty_ = true;
  autosaved_ = false;
  for (size_t i = 0; i < project_.plan.placements.size(); ++i) {
    project_.plan.placements[i].step = static_cast<int>(i);
  }
}

void Session::Undo() {
  if (undo_.empty()) return;
  Snapshot current = Capture(undo_.back().label);
  Restore(undo_.back());
  Info("Undo: " + undo_.back().label);
  redo_.push_back(std::move(current));
  undo_.pop_back();
  DesignChanged();
}

void Session::Redo() {
  if (redo_.empty()) return;
  Snapshot current = Capture(redo_.back().label);
  Restore(redo_.back());
  Info("Redo: " + redo_.back().label);
  undo_.push_back(std::move(current));
  redo_.pop_back();
  DesignChanged();
}

void Session::SetPose(int index, const Eigen::Isometry3d& pose, const std::string& label) {
  if (!ValidIndex(index)) return;
  Edit(label + " " + placements()[static_cast<size_t>(index)].stone_id, [&] {
    Placement& placement = project_.plan.placements[static_cast<size_t>(index)];
    placement.pose = pose;
    placement.settled_pose = pose;
  });
}

void Session::Translate(int index, const Eigen::Vector3d& delta) {
  if (!ValidIndex(index)) return;
  Eigen::Isometry3d pose = placements()[static_cast<size_t>(index)].settled_pose;
  pose.pretranslate(delta);
  SetPose(index, pose, "Move");
}

void Session::Rotate(int index, const Eigen::Vector3d& axis, double angle_rad) {
  if (!ValidIndex(index) || axis.norm() == 0) return;
  const Placement& placement = placements()[static_cast<size_t>(index)];
  Eigen::Isometry3d pose = placement.settled_pose;
  // Rotate about the stone's centre of mass in the world, so it turns in place.
  const stones::Stone* stone = FindStone(placement.stone_id);
  const Eigen::Vector3d pivot =
      stone ? Eigen::Vector3d(pose * stone->mass.center_of_mass) : pose.translation();
  const Eigen::Isometry3d turn = Eigen::Translation3d(pivot) *
                                 Eigen::AngleAxisd(angle_rad, axis.normalized()) *
                                 Eigen::Translation3d(-pivot);
  SetPose(index, turn * pose, "Rotate");
}

void Session::Remove(int index) {
  if (!ValidIndex(index)) return;
  Edit("Remove " + placements()[static_cast<size_t>(index)].stone_id,
       [&] { project_.plan.placements.erase(project_.plan.placements.begin() + index); });
  if (selected_ == index) selected_ = -1;
  if (selected_ > index) --selected_;
}

void Session::Place(const std::string& stone_id, const Eigen::Isometry3d& pose) {
  const stones::Stone* stone = FindStone(stone_id);
  if (!stone || stone->status == stones::StoneStatus::kRefused) {
    Error("Place: '" + stone_id + "' is not a usable stone of the library");
    return;
  }
  Edit("Place " + stone_id, [&] {
    Placement placement;
    placement.stone_id = stone_id;
    placement.pose = pose;
    placement.settled_pose = pose;
    placement.status = PlacementStatus::kAccepted;
    placement.supported_by = placements().empty() ? "ground" : placements().back().stone_id;
    placement.center_of_mass = pose * stone->mass.center_of_mass;
    project_.plan.placements.push_back(placement);
  });
  selected_ = static_cast<int>(placements().size()) - 1;
}

void Session::Reorder(int index, int direction) {
  const int other = index + (direction < 0 ? -1 : 1);
  if (!ValidIndex(index) || !ValidIndex(other)) return;
  Edit("Reorder " + placements()[static_cast<size_t>(index)].stone_id, [&] {
    std::swap(project_.plan.placements[static_cast<size_t>(index)],
              project_.plan.placements[static_cast<size_t>(other)]);
  });
  if (selected_ == index) selected_ = other;
}

void Session::SetLocked(int index, bool locked) {
  if (!ValidIndex(index)) return;
  Placement& placement = project_.plan.placements[static_cast<size_t>(index)];
  if ((placement.status == PlacementStatus::kLocked) == locked) return;
  Edit((locked ? "Lock " : "Unlock ") + placement.stone_id,
       [&] { placement.status = locked ? PlacementStatus::kLocked : PlacementStatus::kAccepted; });
}

void Session::Accept(int index) {
  if (!ValidIndex(index)) return;
  Placement& placement = project_.plan.placements[static_cast<size_t>(index)];
  if (placement.status != PlacementStatus::kProposed) return;
  Edit("Accept " + placement.stone_id, [&] { placement.status = PlacementStatus::kAccepted; });
}

void Session::Reject(int index) {
  if (!ValidIndex(index)) return;
  if (placements()[static_cast<size_t>(index)].status != PlacementStatus::kProposed) return;
  Edit("Reject " + placements()[static_cast<size_t>(index)].stone_id,
       [&] { project_.plan.placements.erase(project_.plan.placements.begin() + index); });
  if (!ValidIndex(selected_)) selected_ = -1;
}

void Session::AcceptAllProposals() {
  const bool any = std::any_of(placements().begin(), placements().end(), [](const Placement& p) {
    return p.status == PlacementStatus::kProposed;
  });
  if (!any) return;
  Edit("Accept all proposals", [&] {
    for (Placement& placement : project_.plan.placements) {
      if (placement.status == PlacementStatus::kProposed) {
        placement.status = PlacementStatus::kAccepted;
      }
    }
  });
}

void Session::RejectAllProposals() {
  const bool any = std::any_of(placements().begin(), placements().end(), [](const Placement& p) {
    return p.status == PlacementStatus::kProposed;
  });
  if (!any) return;
  Edit("Reject all proposals", [&] {
    auto& list = project_.plan.placements;
    list.erase(
        std::remove_if(list.begin(), list.end(),
                       [](const Placement& p) { return p.status == PlacementStatus::kProposed; }),
        list.end());
  });
  if (!ValidIndex(selected_)) selected_ = -1;
}

void Session::SetOverride(const std::string& stone_id, const project::StoneOverride& value) {
  if ((value.density && *value.density <= 0) || (value.friction && *value.friction < 0)) {
    Error("Override of " + stone_id + ": density must be positive and friction not negative");
    return;
  }
  Edit("Override " + stone_id, [&] {
    if (value.empty()) {
      project_.overrides.erase(stone_id);
    } else {
      project_.overrides[stone_id] = value;
    }
    RebuildEffectiveStones();
  });
}

void Session::SetToggles(const project::DisplayToggles& toggles) {
  project_.toggles = toggles;
}

void Session::SetTowerCount(int count) {
  count = std::clamp(count, 1, 100);
  if (count == project_.tower_count) return;
  Edit("Tower size " + std::to_string(count), [&] { project_.tower_count = count; });
}

void Session::SetCamera(const project::ProjectCamera& camera) {
  project_.camera = camera;
}

void Session::SetPlannerParameters(const planning::PlannerParameters& parameters,
                                   unsigned long long seed) {
  parameters.Validate();
  project_.plan.parameters = parameters;
  project_.plan.seed = seed;
}

// ---------------------------------------------------------------- background work

void Session::CancelJob() {
  if (!job_.running()) return;
  Warn(job_.label() + " cancelled");
  job_.Cancel();
}

void Session::WaitForJob() {
  job_.Wait();
  Sync(0.0);
}

void Session::ProposeNext() {
  StartPlanning("Propose next", 1);
}
void Session::PlanTower() {
  StartPlanning("Plan tower", project_.tower_count);
}

void Session::ReplanAbove(int index) {
  if (!ValidIndex(index)) return;
  if (placements()[static_cast<size_t>(index)].status != PlacementStatus::kLocked) {
    Error("Re-plan above: lock the placement first");
    return;
  }
  const int removed = static_cast<int>(placements().size()) - index - 1;
  if (removed > 0) {
    Edit("Clear above " + placements()[static_cast<size_t>(index)].stone_id,
         [&] { project_.plan.placements.resize(static_cast<size_t>(index) + 1); });
  }
  StartPlanning("Re-plan above " + placements()[static_cast<size_t>(index)].stone_id,
                std::max(1, removed));
}

void Session::StartPlanning(const std::string& label, int count) {
  if (job_.running()) {
    Error(label + ": wait for '" + job_.label() + "' to finish or cancel it");
    return;
  }
  if (!library_) {
    Error(label + ": load a stone library first");
    return;
  }
  std::vector<Placement> kept;
  for (const Placement& placement : placements()) {
    if (placement.status != PlacementStatus::kProposed) kept.push_back(placement);
  }
  auto stones = effective_stones_;
  const planning::PlannerParameters parameters = project_.plan.parameters;
  const unsigned long long seed = project_.plan.seed;
  const int threads = planner_threads;
  const long long revision = revision_;
  Info(label + ": searching " + std::to_string(count) + " placement(s)");
  job_.Start(label, [=](BackgroundJob::Control& control) -> BackgroundJob::Apply {
    // Everything the planner runs in parallel stays in an arena of
    // `threads` slots, so the job's own (niced) thread does the work and no
    // pool thread at the UI's priority competes with the frames.
    tbb::task_arena arena(std::max(1, threads));
    return arena.execute([&]() -> BackgroundJob::Apply {
      PlanningInput input = MakePlanningInput(*stones, kept);
      planning::PlanningContext context(input.pool, parameters);
      std::vector<Placement> proposals;
      std::string outcome = "complete";
      if (input.available.empty()) {
        outcome = "no stones left in the library";
      } else {
        // The tower search of `cairn plan` (with backtracking) on the kept
        // stack; its observer reports progress and is where a cancel lands.
        struct Cancelled {};
        planning::TowerRequest request;
        request.count = std::min(count, static_cast<int>(input.available.size()));
        request.seed = seed;
        request.threads = threads;
        request.parameters = parameters;
        request.evaluate_stability = false;
        request.cancel = &control.cancel;  // stops within one candidate evaluation
        const int first_step = static_cast<int>(input.stack.stones.size());
        std::string last_failure;
        try {
          const planning::Plan plan = planning::PlanTowerOn(
              context, input.pool, request, input.stack, input.available,
              [&](const planning::StepEvent& event) {
                if (control.cancel) throw Cancelled{};
                const int level = event.step - first_step;
                const bool placed = event.kind == planning::StepEvent::Kind::kPlaced;
                if (!placed) {
                  const planning::CandidateSummary& summary = event.search.summary;
                  last_failure = " (" + std::to_string(summary.tried) + " candidates:";
                  for (const auto& [reason, times] : summary.rejections) {
                    last_failure += " " + reason + " " + std::to_string(times);
                  }
                  last_failure += ")";
                  control.SetStage("step " + std::to_string(event.step) +
                                   ": no feasible pose, trying another stone below");
                } else {
                  control.SetStage("step " + std::to_string(event.step) + ": " +
                                   event.placement->stone_id + " (" + std::to_string(level + 1) +
                                   " of " + std::to_string(request.count) + ")");
                }
                control.progress = static_cast<float>(level + (placed ? 1 : 0)) /
                                   static_cast<float>(request.count);
              });
          proposals = plan.placements;
          if (plan.outcome != "complete") outcome = plan.outcome + last_failure;
        } catch (const Cancelled&) {
          return {};
        }
        if (request.count < count && outcome == "complete")
          outcome = "no stones left in the library";
      }
      if (control.cancel) return {};
      return [=](Session& state) {
        if (state.revision_ != revision) {
          state.Warn(label + ": the design changed while planning; its result was discarded");
          return;
        }
        if (proposals.empty()) {
          state.Warn(label + ": nothing proposed (" + outcome + ")");
          return;
        }
        state.Edit(label, [&] {
          state.project_.plan.placements = kept;
          for (const Placement& p : proposals) state.project_.plan.placements.push_back(p);
          state.project_.plan.outcome = outcome;
          state.project_.plan.requested_count = static_cast<int>(kept.size()) + count;
        });
        std::ostringstream message;
        message << label << ": proposed " << proposals.size() << " placement(s)";
        for (const Placement& p : proposals)
          message << " " << p.stone_id << Format(" (%.3f)", p.cost.total);
        if (outcome != "complete") message << "; stopped: " << outcome;
        state.Info(message.str());
        state.selected_ = static_cast<int>(state.placements().size()) - 1;
      };
    });
  });
}

void Session::Settle(int index) {
  if (!ValidIndex(index)) return;
  if (job_.running()) {
    Error("Settle: wait for '" + job_.label() + "' to finish or cancel it");
    return;
  }
  auto stones = effective_stones_;
  const std::vector<Placement> below(placements().begin(), placements().begin() + index);
  const Placement target = placements()[static_cast<size_t>(index)];
  const planning::PlannerParameters parameters = project_.plan.parameters;
  const long long revision = revision_;
  job_.Start("Settle " + target.stone_id, [=](BackgroundJob::Control&) -> BackgroundJob::Apply {
    PlanningInput input = MakePlanningInput(*stones, below);
    if (!input.skipped.empty())
      throw InputError("stone '" + input.skipped[0] + "' is not in the library");
    planning::PlanningContext context(input.pool, parameters);
    int next = -1;
    for (size_t i = 0; i < input.pool.size(); ++i) {
      if (input.pool[i]->id == target.stone_id) next = static_cast<int>(i);
    }
    if (next < 0) throw InputError("stone '" + target.stone_id + "' is not in the library");
    const planning::StackState settled =
        planning::SettleStack(context, input.stack, next, target.settled_pose, target.support);
    return [=](Session& state) {
      if (state.revision_ != revision) {
        state.Warn("Settle: the design changed meanwhile; result discarded");
        return;
      }
      state.Edit("Settle " + target.stone_id, [&] {
        for (size_t i = 0; i < settled.stones.size() && i <= static_cast<size_t>(index); ++i) {
          state.project_.plan.placements[i].settled_pose = settled.stones[i].mesh_pose;
        }
        state.project_.plan.placements[static_cast<size_t>(index)].pose =
            settled.stones.back().mesh_pose;
      });
      state.Info("Settled " + target.stone_id + " under gravity");
    };
  });
}

void Session::DropTest() {
  if (job_.running()) {
    Error("Drop test: wait for '" + job_.label() + "' to finish or cancel it");
    return;
  }
  if (placements().empty()) {
    Error("Drop test: the design has no stones");
    return;
  }
  auto stones = effective_stones_;
  const std::vector<Placement> design = placements();
  const planning::PlannerParameters parameters = project_.plan.parameters;
  const long long revision = revision_;
  drop_test_.reset();
  // Show the same test live: the preview from the design's poses, playing.
  RequestSimulation(SimulationRequest::kReset);
  RequestSimulation(SimulationRequest::kPlay);
  job_.Start("Drop test", [=](BackgroundJob::Control& control) -> BackgroundJob::Apply {
    control.SetStage("simulating " + Format("%.1f s", parameters.verdict_duration));
    PlanningInput input = MakePlanningInput(*stones, design);
    if (!input.skipped.empty())
      throw InputError("stone '" + input.skipped[0] + "' is not in the library");
    planning::PlanningContext context(input.pool, parameters);
    DropTestResult result;
    result.revision = revision;
    analysis::JudgeSelection engines;
    engines.equilibrium = false;
    const analysis::TowerVerdicts moved = analysis::JudgeTower(context, input.stack, engines);
    result.verdict = moved.bullet;
    result.mujoco = moved.mujoco;
    control.SetStage("equilibrium and load factor");
    const analysis::JudgeSelection equilibrium{false, false, true};
    result.equilibrium = analysis::JudgeTower(context, input.stack, equilibrium).equilibrium;
    return [=](Session& state) {
      state.drop_test_ = result;
      state.project_.plan.stability = result.verdict;
      state.project_.plan.mujoco_stability = result.mujoco;
      state.project_.plan.equilibrium = result.equilibrium;
      if (result.equilibrium.levels.size() != state.project_.plan.placements.size()) {
        state.project_.plan.equilibrium = {};  // refused: nothing per level to record
      }
      double worst = 0;
      for (const auto& s : result.verdict.stones) worst = std::max(worst, s.max_displacement);
      for (const auto& s : result.mujoco.stones) worst = std::max(worst, s.max_displacement);
      const planning::EquilibriumVerdict& e = result.equilibrium;
      std::string margin = ", not in equilibrium: " + e.failure;
      if (e.feasible) {
        margin = Format(", load factor %.3f", e.load_factor) +
                 Format(" (tilt %.1f deg)", e.tilt_angle * 180.0 / M_PI);
      }
      state.Log(result.stands() ? LogEntry::Level::kInfo : LogEntry::Level::kWarning,
                std::string("Drop test: ") + (result.stands() ? "it stands" : "it does NOT stand") +
                    " (Bullet " + (result.verdict.stands ? "stands" : "falls") + ", MuJoCo " +
                    (result.mujoco.stands ? "stands" : "falls") +
                    Format("; largest displacement %.1f mm", worst * 1000.0) + margin + ")");
    };
  });
}

// ---------------------------------------------------------------- simulation

Eigen::Isometry3d Session::DisplayPose(int index) const {
  if (!ValidIndex(index)) return Eigen::Isometry3d::Identity();
  if (SimulationActive() && simulation_.revision == revision_) {
    for (size_t body = 0; body < simulation_.placement_of_body.size(); ++body) {
      if (simulation_.placement_of_body[body] == index) {
        return simulation_.world->MeshPose(static_cast<physics::BodyId>(body));
      }
    }
  }
  return placements()[static_cast<size_t>(index)].settled_pose;
}

void Session::ResetSimulation() {
  const planning::PlannerParameters& parameters = project_.plan.parameters;
  physics::WorldOptions options;
  options.time_step = parameters.time_step;
  options.collision_margin = parameters.collision_margin;
  options.ground.friction = parameters.friction;
  simulation_.world = std::make_unique<physics::World>(options);
  simulation_.placement_of_body.clear();
  for (size_t i = 0; i < placements().size(); ++i) {
    const stones::Stone* stone = FindStone(placements()[i].stone_id);
    if (!stone || stone->collision_parts.empty() || stone->mass.mass <= 0) continue;
    simulation_.world->AddStone(*stone, placements()[i].settled_pose,
                                physics::Material{stone->friction, stone->restitution});
    simulation_.placement_of_body.push_back(static_cast<int>(i));
  }
  simulation_.time = 0.0;
  simulation_.debt = 0.0;
  simulation_.revision = revision_;
}

void Session::ApplySimulationRequests() {
  if (requested_speed_) {
    simulation_.speed = std::clamp(*requested_speed_, 0.05, 4.0);
    requested_speed_.reset();
  }
  for (SimulationRequest request : simulation_requests_) {
    switch (request) {
      case SimulationRequest::kPlay:
        if (!simulation_.world || simulation_.revision != revision_) ResetSimulation();
        simulation_.playing = true;
        break;
      case SimulationRequest::kPause:
        simulation_.playing = false;
        break;
      case SimulationRequest::kStep:
        if (!simulation_.world || simulation_.revision != revision_) ResetSimulation();
        simulation_.playing = false;
        simulation_.world->Step(1);
        simulation_.time += simulation_.world->options().time_step;
        break;
      case SimulationRequest::kReset:
        ResetSimulation();
        break;
    }
  }
  simulation_requests_.clear();
}

bool Session::StartExecution(const std::string& operator_name) {
  std::vector<const stones::Stone*> cell;
  for (const planning::Placement& p : placements()) {
    const stones::Stone* stone = FindStone(p.stone_id);
    if (stone == nullptr) {
      Error("Execute: stone '" + p.stone_id + "' of the design is not in the library");
      return false;
    }
    cell.push_back(stone);
  }
  for (const stones::Stone& stone : stones()) {  // spares for re-planning
    if (stone.status != stones::StoneStatus::kRefused &&
        std::find(cell.begin(), cell.end(), &stone) == cell.end()) {
      cell.push_back(&stone);
    }
  }
  try {
    ExecutionSetup setup;
    setup.threads = planner_threads;
    setup.operator_name = operator_name;
    setup.robot_cell = robot_cell_;
    setup.robot = robot_factory_;
    setup.robot_name = robot_name_;
    setup.journal = NewJournalPath();
    setup.plan_file = project_path_.string();
    execution_.Start(project_.plan, cell, effective_stones_, std::move(setup));
  } catch (const InputError& error) {
    Error(std::string("Execute: ") + error.what());
    return false;
  }
  Info("Executing " + std::to_string(placements().size()) + " placements with " +
       (robot_factory_ ? robot_name_
        : robot_cell_  ? "the sim robot and the cell's " + robot_cell_->model.name + " arm"
                       : std::string("the sim robot")) +
       "; approve each one in the operator console");
  return true;
}

fs::path Session::NewJournalPath() const {
  // Beside the project (tower.cairn → tower.journals/), else in the state folder.
  const fs::path folder = project_path_.empty() ? state_folder_ / "journals"
                                                : project_path_.parent_path() /
                                                      (project_path_.stem().string() + ".journals");
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y%m%dT%H%M%SZ", &utc);
  for (int n = 1;; ++n) {
    const fs::path path =
        folder / (std::string(stamp) + (n > 1 ? "-" + std::to_string(n) : "") + ".jsonl");
    if (!fs::exists(path)) return path;
  }
}

bool Session::LoadCell(const std::string& path) {
  try {
    robot_cell_ = robot::ReadCell(path);
  } catch (const InputError& error) {
    Error(std::string("Cell: ") + error.what());
    return false;
  }
  Info("Robot cell " + std::filesystem::path(path).filename().string() + ": the sim robot is its " +
       robot_cell_->model.name + " arm");
  return true;
}

bool Session::ApproveExecution(const ExecutionDecision& decision) {
  try {
    const std::optional<execution::ApprovalRequest> pending = execution_.view().pending;
    execution_.Approve(decision);
    if (pending) {
      Info("Approved step " + std::to_string(pending->step) + ": " + pending->stone_id + " (" +
           decision.face + ")");
    }
    return true;
  } catch (const InputError& error) {
    Error(std::string("Approve: ") + error.what());
    return false;
  }
}

bool Session::RejectExecution(execution::RejectChoice choice, const ExecutionDecision& decision) {
  try {
    const std::optional<execution::ApprovalRequest> pending = execution_.view().pending;
    execution_.Reject(choice, decision);
    if (pending) {
      Info("Rejected step " + std::to_string(pending->step) + ": " + pending->stone_id +
           (choice == execution::RejectChoice::kSkip            ? " (skipped for this step)"
            : choice == execution::RejectChoice::kReplanWithout ? " (left out of the rest)"
                                                                : " (stopped)"));
    }
    return true;
  } catch (const InputError& error) {
    Error(std::string("Reject: ") + error.what());
    return false;
  }
}

bool Session::ResumeExecution() {
  try {
    execution_.Resume();
    return true;
  } catch (const InputError& error) {
    Error(std::string("Resume: ") + error.what());
    return false;
  }
}

void Session::WaitForExecution() {
  execution_.Wait();
}

void Session::Sync(double frame_seconds) {
  execution_.Sync();
  // A finished background result first, so this frame's requests see it.
  if (job_.Finished()) {
    std::string error;
    std::optional<BackgroundJob::Apply> apply = job_.TakeResult(&error);
    if (!error.empty()) {
      Error(job_.label() + " failed: " + error);
    } else if (apply && *apply) {
      (*apply)(*this);
    }
  }
  // An edit while the preview runs restarts it from the new design.
  if (simulation_.world && simulation_.revision != revision_ && simulation_.playing) {
    ResetSimulation();
  }
  ApplySimulationRequests();
  if (simulation_.playing && simulation_.world) {
    const double step = simulation_.world->options().time_step;
    simulation_.debt += std::max(0.0, frame_seconds) * simulation_.speed;
    // At most 1/4 s of simulated time per frame, so a slow frame cannot snowball.
    const int steps = std::min(static_cast<int>(simulation_.debt / step), 60);
    if (steps > 0) {
      simulation_.world->Step(steps);
      simulation_.time += steps * step;
      simulation_.debt -= steps * step;
      simulation_.debt = std::min(simulation_.debt, step);
    }
  }
}

}  // namespace cairn::session
