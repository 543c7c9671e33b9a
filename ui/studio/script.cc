#include "ui/studio/script.h"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <map>
#include <sstream>
#include <thread>

#include "engine/core/error.h"
#include "engine/session/session.h"
#include "ui/studio/studio_ui.h"

namespace cairn::studio {

namespace {

constexpr double kPi = 3.14159265358979323846;

// name -> number of arguments (-1: any).
const std::map<std::string, int>& Arity() {
  static const std::map<std::string, int> arity = {{"load_library", 1},   {"press", 1},
                                                   {"wait_planner", 0},   {"set_count", 1},
                                                   {"select", 1},         {"move", 4},
                                                   {"rotate", 5},         {"gizmo", 2},
                                                   {"toggle", 2},         {"run_sim", 1},
                                                   {"frames", 1},         {"camera", 3},
                                                   {"frame", 0},          {"screenshot", -1},
                                                   {"save", 1},           {"open", 1},
                                                   {"export", 1},         {"expect_placements", 1},
                                                   {"expect_stands", 1},  {"execute", -1},
                                                   {"approve", 0},        {"reject", 1},
                                                   {"stop", 0},           {"resume", 0},
                                                   {"wait_execution", 0}, {"expect_execution", 2},
                                                   {"load_cell", 1},      {"expect_arm", 0}};
  return arity;
}

std::vector<std::string> SplitWords(const std::string& line, const std::string& where) {
  std::vector<std::string> words;
  size_t i = 0;
  while (i < line.size()) {
    if (std::isspace(static_cast<unsigned char>(line[i]))) {
      ++i;
      continue;
    }
    if (line[i] == '#') break;
    std::string word;
    if (line[i] == '"') {
      const size_t end = line.find('"', i + 1);
      if (end == std::string::npos) throw InputError(where + ": unterminated \"quote\"");
      word = line.substr(i + 1, end - i - 1);
      i = end + 1;
    } else {
      while (i < line.size() && !std::isspace(static_cast<unsigned char>(line[i])))
        word += line[i++];
    }
    words.push_back(word);
  }
  return words;
}

double ParseNumber(const std::string& text, const std::string& where) {
  try {
    size_t used = 0;
    const double value = std::stod(text, &used);
    if (used != text.size() || !std::isfinite(value)) throw std::invalid_argument(text);
    return value;
  } catch (const std::exception&) {
    throw InputError(where + ": '" + text + "' is not a number");
  }
}

// A stone id, or "@N" for the N-th placement from the bottom (0-based).
int PlacementOf(const session::Session& state, const std::string& stone_id) {
  const int count = static_cast<int>(state.placements().size());
  if (stone_id.size() > 1 && stone_id[0] == '@') {
    char* end = nullptr;
    const long index = std::strtol(stone_id.c_str() + 1, &end, 10);
    return *end == '\0' && index >= 0 && index < count ? static_cast<int>(index) : -1;
  }
  for (size_t i = 0; i < state.placements().size(); ++i) {
    if (state.placements()[i].stone_id == stone_id) return static_cast<int>(i);
  }
  return -1;
}

}  // namespace

std::vector<ScriptCommand> ParseScript(const std::string& text, const std::string& source) {
  std::vector<ScriptCommand> commands;
  std::istringstream lines(text);
  std::string line;
  int number = 0;
  while (std::getline(lines, line)) {
    ++number;
    const std::string where = source + ":" + std::to_string(number);
    std::vector<std::string> words = SplitWords(line, where);
    if (words.empty()) continue;
    ScriptCommand command;
    command.name = words[0];
    command.args.assign(words.begin() + 1, words.end());
    command.line = number;
    auto arity = Arity().find(command.name);
    if (arity == Arity().end())
      throw InputError(where + ": unknown command '" + command.name + "'");
    if (arity->second >= 0 && static_cast<int>(command.args.size()) != arity->second) {
      throw InputError(where + ": '" + command.name + "' takes " + std::to_string(arity->second) +
                       " argument(s), got " + std::to_string(command.args.size()));
    }
    commands.push_back(command);
  }
  return commands;
}

ScriptPlayer::ScriptPlayer(std::vector<ScriptCommand> commands, std::filesystem::path out_dir,
                           std::string source)
    : commands_(std::move(commands)), out_dir_(std::move(out_dir)), source_(std::move(source)) {}

void ScriptPlayer::Fail(const std::string& message) const {
  const int line = next_ > 0 && next_ <= commands_.size() ? commands_[next_ - 1].line : 0;
  throw InputError(source_ + ":" + std::to_string(line) + ": " + message);
}

std::filesystem::path ScriptPlayer::Resolve(const std::string& path) const {
  const std::filesystem::path p(path);
  return p.is_absolute() ? p : out_dir_ / p;
}

void ScriptPlayer::CheckPress(StudioUi& ui) {
  if (ui.automation.pending_press.empty()) return;
  if (ui.automation.press_consumed) {
    ui.automation.pending_press.clear();
    ui.automation.press_consumed = false;
    in_progress_ = false;
  } else if (++press_frames_ > 10) {
    Fail("no enabled button labelled \"" + ui.automation.pending_press + "\" was shown");
  }
}

void ScriptPlayer::Posterize(render::Image& image) const {
  if (screenshot_bits_ >= 8) return;
  // Keep the top bits of each channel, rounded: smaller files for documents.
  const int step = 1 << (8 - screenshot_bits_);
  for (std::uint8_t& value : image.rgba) {
    const int rounded = ((value + step / 2) / step) * step;
    value = static_cast<std::uint8_t>(std::min(255, rounded));
  }
}

bool ScriptPlayer::BeforeFrame(session::Session& state, StudioUi& ui) {
  if (in_progress_) {
    const ScriptCommand& command = commands_[next_ - 1];
    if (command.name == "wait_planner") {
      if (state.job().running()) {
        // Leave the cores to the planner while waiting.
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        return true;
      }
      in_progress_ = false;
    } else if (command.name == "wait_execution") {
      if (state.execution().busy()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        return true;
      }
      in_progress_ = false;
    } else if (command.name == "run_sim") {
      if (state.simulation().time + 1e-9 < sim_until_) return true;
      state.RequestSimulation(session::SimulationRequest::kPause);
      in_progress_ = false;
    } else if (command.name == "frames") {
      if (--frames_left_ > 0) return true;
      in_progress_ = false;
    } else if (command.name == "gizmo") {
      // Hover, press, drag in four steps, release, then let go of the mouse.
      UiAutomation& mouse = ui.automation;
      ++gizmo_phase_;
      const float t = std::clamp((gizmo_phase_ - 1) / 4.0f, 0.0f, 1.0f);
      mouse.mouse_x = gizmo_from_x_ + t * (gizmo_to_x_ - gizmo_from_x_);
      mouse.mouse_y = gizmo_from_y_ + t * (gizmo_to_y_ - gizmo_from_y_);
      mouse.mouse_down = gizmo_phase_ >= 1 && gizmo_phase_ <= 5;
      if (gizmo_phase_ == 1 && ui.gizmo_hovered() != gizmo_handle_) {
        Fail("the gizmo's " + commands_[next_ - 1].args[0] + " handle is not under the mouse");
      }
      if (gizmo_phase_ == 7) {
        mouse.mouse_override = false;
        in_progress_ = false;
      }
      return true;
    } else {
      return true;  // press, screenshot: finished in AfterFrame
    }
  }
  if (next_ >= commands_.size()) return false;
  const ScriptCommand& command = commands_[next_++];
  const std::string& name = command.name;
  const auto& a = command.args;
  const std::string where = source_ + ":" + std::to_string(command.line);
  auto placement = [&](const std::string& id) {
    const int index = PlacementOf(state, id);
    if (index < 0) Fail("stone '" + id + "' is not in the design");
    return index;
  };
  if (name == "load_library") {
    ui.automation.pending_text["library path"] = a[0];
    ui.automation.pending_press = "Load library";
    ui.automation.press_consumed = false;
    press_frames_ = 0;
    in_progress_ = true;
  } else if (name == "press") {
    ui.automation.pending_press = a[0];
    ui.automation.press_consumed = false;
    press_frames_ = 0;
    in_progress_ = true;
  } else if (name == "wait_planner") {
    in_progress_ = true;
  } else if (name == "execute") {
    if (a.size() > 1) Fail("execute takes at most one argument (the operator's name)");
    ui.automation.operator_name = a.empty() ? "script" : a[0];
    if (!state.StartExecution(ui.automation.operator_name))
      Fail("execute was refused (see the log)");
  } else if (name == "approve" || name == "reject" || name == "resume") {
    if (state.execution().busy()) Fail(name + ": the execution is busy (wait_execution first)");
    bool done = false;
    if (name == "approve") {
      done = state.ApproveExecution();
    } else if (name == "resume") {
      done = state.ResumeExecution();
    } else {
      static const std::map<std::string, execution::RejectChoice> kChoices = {
          {"skip", execution::RejectChoice::kSkip},
          {"replan", execution::RejectChoice::kReplanWithout},
          {"stop", execution::RejectChoice::kStop}};
      const auto choice = kChoices.find(a[0]);
      if (choice == kChoices.end()) Fail("reject takes skip, replan or stop, not '" + a[0] + "'");
      done = state.RejectExecution(choice->second);
    }
    if (!done) Fail(name + " was refused: " + (state.log().empty() ? "" : state.log().back().text));
  } else if (name == "stop") {
    state.StopExecution();
  } else if (name == "wait_execution") {
    in_progress_ = true;
  } else if (name == "expect_execution") {
    // expect_execution PLACED STATUS: STATUS is awaiting, stopped, finished.
    const session::ExecutionView& view = state.execution().view();
    const int placed = static_cast<int>(ParseNumber(a[0], where));
    static const std::map<execution::ExecutorStatus, std::string> kStatus = {
        {execution::ExecutorStatus::kRunning, "running"},
        {execution::ExecutorStatus::kAwaitingApproval, "awaiting"},
        {execution::ExecutorStatus::kStopped, "stopped"},
        {execution::ExecutorStatus::kFinished, "finished"}};
    const std::string status = kStatus.at(view.status);
    if (view.placed != placed || status != a[1]) {
      Fail("expected " + a[0] + " placed and " + a[1] + ", the execution has " +
           std::to_string(view.placed) + " placed and is " + status + " (" + view.outcome + ")");
    }
  } else if (name == "load_cell") {
    if (!state.LoadCell(a[0])) Fail("load_cell: " + state.log().back().text);
  } else if (name == "expect_arm") {
    // The console's view has the arm away from home and the path it took.
    const session::ExecutionView& view = state.execution().view();
    if (!view.cell) Fail("expect_arm: the execution has no robot cell (load_cell first)");
    if (view.arm_path.size() < 2) {
      Fail("expect_arm: the arm has no path (" + std::to_string(view.arm_path.size()) + " points)");
    }
  } else if (name == "set_count") {
    state.SetTowerCount(static_cast<int>(ParseNumber(a[0], where)));
  } else if (name == "select") {
    state.Select(placement(a[0]));
  } else if (name == "move") {
    state.Translate(placement(a[0]),
                    Eigen::Vector3d(ParseNumber(a[1], where), ParseNumber(a[2], where),
                                    ParseNumber(a[3], where)));
  } else if (name == "gizmo") {
    static const std::map<std::string, StudioUi::GizmoHandle> kHandles = {
        {"x", StudioUi::GizmoHandle::kX},
        {"y", StudioUi::GizmoHandle::kY},
        {"z", StudioUi::GizmoHandle::kZ},
        {"yaw", StudioUi::GizmoHandle::kYaw}};
    const auto handle = kHandles.find(a[0]);
    if (handle == kHandles.end()) Fail("gizmo takes x, y, z or yaw, not '" + a[0] + "'");
    gizmo_handle_ = handle->second;
    if (!ui.GizmoDragPoints(gizmo_handle_, ParseNumber(a[1], where), &gizmo_from_x_, &gizmo_from_y_,
                            &gizmo_to_x_, &gizmo_to_y_)) {
      Fail("gizmo: no stone is selected (or the preview is running)");
    }
    ui.automation.mouse_override = true;
    ui.automation.mouse_x = gizmo_from_x_;
    ui.automation.mouse_y = gizmo_from_y_;
    ui.automation.mouse_down = false;
    gizmo_phase_ = 0;
    in_progress_ = true;
  } else if (name == "rotate") {
    state.Rotate(placement(a[0]),
                 Eigen::Vector3d(ParseNumber(a[1], where), ParseNumber(a[2], where),
                                 ParseNumber(a[3], where)),
                 ParseNumber(a[4], where) * kPi / 180.0);
  } else if (name == "toggle") {
    project::DisplayToggles toggles = state.project().toggles;
    const bool on = a[1] == "on";
    if (a[1] != "on" && a[1] != "off") Fail("toggle takes on or off");
    if (a[0] == "contacts") {
      toggles.contacts = on;
    } else if (a[0] == "support_polygons") {
      toggles.support_polygons = on;
    } else if (a[0] == "centers_of_mass") {
      toggles.centers_of_mass = on;
    } else if (a[0] == "collision_shapes") {
      toggles.collision_shapes = on;
    } else if (a[0] == "ghosts") {
      toggles.ghosts = on;
    } else {
      Fail("unknown toggle '" + a[0] + "'");
    }
    state.SetToggles(toggles);
  } else if (name == "run_sim") {
    sim_until_ = state.simulation().time + ParseNumber(a[0], where);
    state.RequestSimulation(session::SimulationRequest::kPlay);
    in_progress_ = true;
  } else if (name == "frames") {
    frames_left_ = std::max(1, static_cast<int>(ParseNumber(a[0], where)));
    in_progress_ = true;
  } else if (name == "camera") {
    ui.camera.yaw = ParseNumber(a[0], where) * kPi / 180.0;
    ui.camera.pitch = ParseNumber(a[1], where) * kPi / 180.0;
    ui.camera.distance = ParseNumber(a[2], where);
  } else if (name == "frame") {
    ui.FrameDesign();
  } else if (name == "screenshot") {
    if (a.empty() || a.size() > 2) Fail("screenshot takes NAME [BITS]");
    pending_screenshot_ = Resolve(a[0] + ".png").string();
    screenshot_bits_ = a.size() == 2 ? static_cast<int>(ParseNumber(a[1], where)) : 8;
    if (screenshot_bits_ < 2 || screenshot_bits_ > 8) Fail("screenshot BITS must be in 2..8");
    in_progress_ = true;
  } else if (name == "save") {
    if (!state.Save(Resolve(a[0]))) Fail(state.log().back().text);
  } else if (name == "export") {
    const std::filesystem::path target = Resolve(a[0]);
    const bool ok =
        target.extension() == ".png" ? ui.ExportPng(target, 1280, 720) : state.ExportStack(target);
    if (!ok) Fail(state.log().back().text);
  } else if (name == "open") {
    if (!state.Open(Resolve(a[0]))) Fail(state.log().back().text);
  } else if (name == "expect_placements") {
    const int expected = static_cast<int>(ParseNumber(a[0], where));
    if (static_cast<int>(state.placements().size()) != expected) {
      Fail("expected " + std::to_string(expected) + " placements, the design has " +
           std::to_string(state.placements().size()));
    }
  } else if (name == "expect_stands") {
    if (!state.drop_test()) Fail("no drop test has been run");
    const bool expected = a[0] == "true";
    if (state.drop_test()->stands() != expected) {
      Fail(std::string("the drop test says it ") +
           (state.drop_test()->stands() ? "stands" : "does not stand") + " by every judge");
    }
  }
  return true;
}

}  // namespace cairn::studio
