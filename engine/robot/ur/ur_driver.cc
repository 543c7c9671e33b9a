#include "engine/robot/ur/ur_driver.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <thread>

#include "engine/core/atomic_file.h"
#include "engine/planning/plan.h"
#include "engine/robot/gripper.h"
#include "engine/robot/ur/urscript.h"

namespace cairn::robot::ur {
namespace {

using execution::DriverResult;

// UR's safety presets limit the tool to 1.5 m/s (the least restricted CB3
// preset); Cairn scales from 1 m/s so that even --speed 1 stays below it.
constexpr double kToolSpeedLimit = 1.0;  // m/s
// Cairn's choice: 1 m/s reached in 0.4 s, gentler than UR's movel default
// of 1.2 m/s² at full speed only because it scales with --speed.
constexpr double kToolAccelerationLimit = 2.5;  // m/s²
// A program the controller accepted shows PLAYING on RTDE within a few
// cycles; 1 s of controller time without it means it refused the program.
constexpr double kProgramStartDeadline = 1.0;  // s
// The arm must end within this of the program's last target, every joint:
// the controller's own repeatability is ±0.1 mm, 1e-3 rad is ~1 mm at reach.
constexpr double kArrivalTolerance = 1e-3;  // rad

double MinOf(const Joints& values) {
  return *std::min_element(values.begin(), values.end());
}

std::string Millimetres(const Eigen::Vector3d& p) {
  char text[96];
  std::snprintf(text, sizeof text, "(%.0f, %.0f, %.0f) mm", p.x() * 1e3, p.y() * 1e3, p.z() * 1e3);
  return text;
}

bool Moving(const Joints& qd) {
  return std::any_of(qd.begin(), qd.end(), [](double v) { return std::abs(v) > 1e-4; });
}

}  // namespace

UrDriver::UrDriver(UrDriverOptions options, execution::SimDriver& twin,
                   std::vector<const stones::Stone*> stones)
    : options_(std::move(options)), twin_(twin), stones_(std::move(stones)) {
  if (options_.dry_run_output == nullptr) options_.dry_run_output = &std::cout;
  dry_joints_ = HomeJoints();
}

UrDriver::~UrDriver() = default;

// ---- connection and safety ----

DriverResult UrDriver::Connect() {
  if (options_.dry_run) {
    connected_ = true;
    *options_.dry_run_output << "dry run: nothing is sent to " << options_.url << "\n";
    return twin_.Connect();
  }
  const UrAddress address = ParseUrAddress(options_.url);
  try {
    dashboard_ = std::make_unique<DashboardClient>(address.host, address.dashboard_port,
                                                   options_.connect_timeout);
    const std::string mode = dashboard_->Ask("robotmode");
    if (mode != "Robotmode: RUNNING") {
      return DriverResult::Fault("the robot is not running ('" + mode +
                                 "'): power it on and release the brakes first");
    }
    std::string safety = dashboard_->Ask("safetystatus");  // e-Series; a CB3 says safetymode
    if (safety.rfind("Safetystatus: ", 0) != 0) safety = dashboard_->Ask("safetymode");
    safety = safety.substr(safety.find(": ") == std::string::npos ? 0 : safety.find(": ") + 2);
    if (safety == "PROTECTIVE_STOP") {
      if (DriverResult unlocked = Unlock(safety); !unlocked.ok()) return unlocked;
    } else if (safety != "NORMAL" && safety != "REDUCED") {
      return DriverResult::Fault("the robot's safety status is " + safety +
                                 ": clear it on the teach pendant first");
    }
    rtde_ = std::make_unique<RtdeClient>(address.host, address.rtde_port, options_.rtde_frequency,
                                         options_.connect_timeout);
    controller_version_ = rtde_->controller_version();
    script_ =
        std::make_unique<ScriptClient>(address.host, address.script_port, options_.connect_timeout);
    ControllerState first;
    if (!rtde_->WaitNewer(0, options_.silence_timeout, first)) {
      return DriverResult::Fault("RTDE: no data from the controller within " +
                                 std::to_string(options_.silence_timeout.count()) + " ms");
    }
  } catch (const ConnectionError& error) {
    return DriverResult::Fault(error.what());
  }
  connected_ = true;
  stop_ = false;
  return twin_.Connect();
}

// A protective stop is unlocked only with the operator's approval, and the
// controller itself refuses for 5 s after the stop: ask again until then.
DriverResult UrDriver::Unlock(const std::string& safety) {
  if (!options_.confirm_unlock ||
      !options_.confirm_unlock("the robot is in a protective stop (" + safety +
                               "): inspect the cell; unlock it and go on?")) {
    return DriverResult::Refused(
        "the robot is in a protective stop: unlock it (with the operator's approval) to go on");
  }
  std::string answer;
  for (int attempt = 0; attempt < 60; ++attempt) {
    answer = dashboard_->Ask("unlock protective stop");
    if (answer.rfind("Protective stop releasing", 0) == 0) {
      dashboard_->Ask("close safety popup");
      return DriverResult::Ok();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
  return DriverResult::Fault("the controller does not unlock the protective stop: '" + answer +
                             "'");
}

void UrDriver::Stop() {
  stop_ = true;
  if (options_.dry_run || !script_) return;
  try {
    std::lock_guard<std::mutex> lock(script_mutex_);
    script_->Send("stopj(2.0)\n");
  } catch (const ConnectionError&) {
    // The motion call that is waiting reports the lost connection.
  }
}

void UrDriver::ClearStop() {
  stop_ = false;
}

void UrDriver::BeginPlacement(int step, std::uint64_t error_seed) {
  twin_.BeginPlacement(step, error_seed);
}

// ---- state ----

Joints UrDriver::CurrentJoints() const {
  if (options_.dry_run || !rtde_) return dry_joints_;
  return rtde_->Latest().q;
}

execution::RobotState UrDriver::ReadState() const {
  execution::RobotState state;
  state.connected = connected_;
  const Joints q = CurrentJoints();
  state.joints.assign(q.begin(), q.end());
  state.tool_pose = TcpPose(options_.cell.model, options_.cell.mount, q);
  state.held_stone = twin_.ReadState().held_stone;
  state.stopped = stop_;
  if (options_.dry_run || !rtde_) {
    state.gripper_closed = dry_gripper_closed_;
    return state;
  }
  const ControllerState latest = rtde_->Latest();
  state.gripper_closed = (latest.digital_outputs >> 16) & 1u;
  state.moving = Moving(latest.qd);
  if (latest.safety_mode != rtde::kSafetyNormal && latest.safety_mode != rtde::kSafetyReduced) {
    state.faults.push_back(std::string("safety: ") + rtde::SafetyModeName(latest.safety_mode));
  }
  if (const std::string failure = rtde_->failure(); !failure.empty()) {
    state.faults.push_back("connection lost: " + failure);
  }
  return state;
}

// ---- planning in the measured scene ----

CollisionScene UrDriver::SceneWithout(int skip, bool include_target) const {
  std::vector<PlacedStone> obstacles;
  for (size_t i = 0; i < measured_.size() && i < stones_.size(); ++i) {
    if (static_cast<int>(i) == skip || static_cast<int>(i) == stone_) continue;
    obstacles.push_back({stones_[i], measured_[i]});
  }
  if (include_target && stone_ >= 0)
    obstacles.push_back({stones_[static_cast<size_t>(stone_)], target_});
  return CellScene(options_.cell, obstacles);
}

ArmSetup UrDriver::Arm(double opening, bool carrying) const {
  ArmSetup arm;
  arm.model = options_.cell.model;
  arm.mount = options_.cell.mount;
  arm.tool.tool =
      GripperSolids(options_.cell.gripper, std::clamp(opening, 0.0, options_.cell.gripper.stroke));
  if (carrying && grasp_ && stone_ >= 0) {
    ToolGeometry::Carried carried;
    carried.name = stones_[static_cast<size_t>(stone_)]->id;
    for (const stones::ConvexPart& part : stones_[static_cast<size_t>(stone_)]->collision_parts) {
      carried.hull_points.insert(carried.hull_points.end(), part.points.begin(), part.points.end());
    }
    carried.tcp_to_stone = grasp_->stone_to_tcp.inverse();
    arm.tool.stone = carried;
  }
  return arm;
}

DriverResult UrDriver::PrepareScene(int stone, const Eigen::Isometry3d& target,
                                    const std::vector<Eigen::Isometry3d>& measured,
                                    const std::vector<bool>& on_stack) {
  if (stone < 0 || stone >= static_cast<int>(stones_.size())) {
    return DriverResult::Refused("no stone " + std::to_string(stone) + " in the cell");
  }
  stone_ = stone;
  target_ = target;
  measured_ = measured;
  on_stack_ = on_stack;
  grasp_.reset();
  const stones::Stone& s = *stones_[static_cast<size_t>(stone)];
  if (twin_.ReadState().held_stone == stone) return ResumeHeld(s);
  auto found = grasp_sets_.find(stone);
  if (found == grasp_sets_.end()) {
    found = grasp_sets_.emplace(stone, ComputeGraspCandidates(s, options_.cell.gripper)).first;
  }
  std::vector<PlacedStone> table, stack;
  for (size_t i = 0; i < measured.size() && i < stones_.size(); ++i) {
    if (static_cast<int>(i) == stone) continue;
    const bool stacked = i < on_stack.size() && on_stack[i];
    (stacked ? stack : table).push_back({stones_[i], measured[i]});
  }
  const CollisionScene tray_scene = CellScene(options_.cell, table);
  const CollisionScene tower_scene = CellScene(options_.cell, stack);
  const GraspSite tray{"tray", measured.at(static_cast<size_t>(stone)), &tray_scene};
  const GraspSite tower{"tower", target, &tower_scene};
  const std::vector<std::pair<int, GraspReach>> reachable =
      ReachableGrasps(options_.cell, s, found->second, tray, tower, 40, options_.reach);
  if (reachable.empty()) {
    const GraspAnswer answer =
        BestReachableGrasp(options_.cell, s, found->second, tray, tower, options_.reach);
    return DriverResult::Refused("no grasp of " + s.id + ": " + answer.reason);
  }
  // The grasp check clears the gripper only: the arm's links must clear the
  // cell too, in some IK branch at each end. The first grasp (best score)
  // that has such branches is taken.
  std::string first_miss;
  for (const auto& [index, reach] : reachable) {
    grasp_ = found->second.candidates[static_cast<size_t>(index)];
    const std::string miss = ChooseBranches(measured.at(static_cast<size_t>(stone)));
    if (miss.empty()) return DriverResult::Ok();
    if (first_miss.empty()) first_miss = miss;
  }
  grasp_.reset();
  return DriverResult::Refused("no grasp of " + s.id + " leaves the arm clear: " + first_miss);
}

// Joints for the four poses of the placement — above the stone, at the
// grasp, above the target, at the release — each an IK branch whose links,
// gripper and (when carrying) stone clear the cell. Empty when found (in
// reach_); else the first reason.
std::string UrDriver::ChooseBranches(const Eigen::Isometry3d& pose) {
  const double back = options_.reach.approach_distance;
  const double open =
      std::min(options_.cell.gripper.stroke, grasp_->width + options_.opening_margin);
  const CollisionScene everything = SceneWithout(-1, false);
  const CollisionScene around = SceneWithout(stone_, false);
  const Eigen::Isometry3d tcp_grasp = pose * grasp_->stone_to_tcp;
  Eigen::Isometry3d release = target_;
  release.translation().z() += options_.release_height;
  const Eigen::Isometry3d tcp_release = release * grasp_->stone_to_tcp;
  // A branch at `tcp`, nearest `near` first, whose arm clears `scene`.
  std::string why;
  const auto branch = [&](const Eigen::Isometry3d& tcp, const Joints& near, const ArmSetup& arm,
                          const CollisionScene& scene, const char* where) {
    const IkResult ik = JointsForTcp(options_.cell.model, options_.cell.mount, tcp, near);
    std::string first;
    for (const Joints& q : ik.solutions) {
      const PathValidation check = ValidateJointPath(arm, scene, {q}, options_.motion.clearance,
                                                     options_.motion.validation_step);
      if (check.valid) return std::optional<Joints>(q);
      if (first.empty()) first = check.reason;
    }
    why = std::string(where) + ": " + (ik.solutions.empty() ? ik.reason : first);
    return std::optional<Joints>();
  };
  const auto above = branch(tcp_grasp * Eigen::Translation3d(0, 0, -back), CurrentJoints(),
                            Arm(open, false), everything, "above the stone");
  if (!above) return why;
  const auto at_grasp = branch(tcp_grasp, *above, Arm(open, false), around, "at the grasp");
  if (!at_grasp) return why;
  const auto above_target = branch(tcp_release * Eigen::Translation3d(0, 0, -back), *above,
                                   Arm(grasp_->width, true), around, "above the target");
  if (!above_target) return why;
  const auto at_release =
      branch(tcp_release, *above_target, Arm(grasp_->width, false), around, "at the release");
  if (!at_release) return why;
  reach_.tray_approach = *above;
  reach_.tray = *at_grasp;
  reach_.tower_approach = *above_target;
  reach_.tower = *at_release;
  return "";
}

// The stone is already in the gripper (a placement interrupted after its
// pick): its grasp is the one saved when it was picked, and only the tower
// end needs joints.
DriverResult UrDriver::ResumeHeld(const stones::Stone& stone) {
  const std::optional<GraspCandidate> held = LoadHeldGrasp(stone_);
  if (!held) {
    return DriverResult::Refused(stone.id + " is in the gripper but its grasp was not saved (" +
                                 options_.state_file.string() + "); take it out by hand");
  }
  grasp_ = held;
  const Eigen::Isometry3d tcp_tower = target_ * held->stone_to_tcp;
  const Eigen::Isometry3d tcp_approach =
      tcp_tower * Eigen::Translation3d(0, 0, -options_.reach.approach_distance);
  const IkResult ik =
      JointsForTcp(options_.cell.model, options_.cell.mount, tcp_approach, CurrentJoints());
  if (ik.solutions.empty()) {
    return DriverResult::Refused("the approach above the target is " + ik.reason);
  }
  reach_.tower_approach = ik.solutions.front();
  return DriverResult::Ok();
}

void UrDriver::SaveHeldGrasp() const {
  if (options_.state_file.empty()) return;
  nlohmann::json state{{"schema", "cairn.ur-driver/1"}};
  if (grasp_ && stone_ >= 0) {
    state["held"] = {{"stone", stones_[static_cast<size_t>(stone_)]->id},
                     {"stone_to_tcp", planning::PoseToJson(grasp_->stone_to_tcp)},
                     {"width", grasp_->width}};
  }
  WriteFileAtomically(options_.state_file, state.dump(2) + "\n");
}

std::optional<GraspCandidate> UrDriver::LoadHeldGrasp(int stone) const {
  if (options_.state_file.empty() || !std::filesystem::exists(options_.state_file))
    return std::nullopt;
  try {
    const nlohmann::json state = nlohmann::json::parse(ReadFile(options_.state_file));
    if (!state.contains("held") ||
        state["held"].at("stone").get<std::string>() != stones_[static_cast<size_t>(stone)]->id) {
      return std::nullopt;
    }
    GraspCandidate grasp;
    grasp.stone_to_tcp =
        planning::PoseFromJson(state["held"].at("stone_to_tcp"), options_.state_file.string());
    grasp.width = state["held"].at("width").get<double>();
    return grasp;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

DriverResult UrDriver::CheckTargets(const std::vector<Joints>& joints, const char* what) const {
  const ArmModel& model = options_.cell.model;
  for (const Joints& q : joints) {
    for (int i = 0; i < 6; ++i) {
      if (!std::isfinite(q[i]) || q[i] < model.position_min[i] || q[i] > model.position_max[i]) {
        return DriverResult::Refused(std::string(what) + ": joint " + std::to_string(i + 1) +
                                     " at " + std::to_string(q[i]) + " rad is outside its limits");
      }
    }
  }
  // The program's end: the TCP must stay in the cell's workspace box.
  if (!joints.empty()) {
    const Eigen::Vector3d tcp = TcpPose(model, options_.cell.mount, joints.back()).translation();
    const Eigen::Vector3d& low = options_.cell.workspace_min;
    const Eigen::Vector3d& high = options_.cell.workspace_max;
    if ((tcp.array() < low.array() - 1e-9).any() || (tcp.array() > high.array() + 1e-9).any()) {
      return DriverResult::Refused(std::string(what) + ": the TCP target " + Millimetres(tcp) +
                                   " lies outside the cell's workspace box " + Millimetres(low) +
                                   " to " + Millimetres(high));
    }
  }
  return DriverResult::Ok();
}

std::string UrDriver::ToBase(const Eigen::Isometry3d& tcp_in_cell) const {
  // URScript poses are in the base frame, TCP included (set_tcp).
  const Eigen::Isometry3d in_base = options_.cell.mount.base_in_cell.inverse() * tcp_in_cell;
  return urscript::Movel(UrFromPose(in_base), options_.speed * kToolAccelerationLimit,
                         options_.speed * kToolSpeedLimit);
}

// ---- running a program ----

DriverResult UrDriver::Run(const std::string& name, const std::vector<std::string>& lines,
                           const std::vector<Joints>& targets, double expected_seconds) {
  if (stop_) return DriverResult::Stopped("stopped by the operator");
  if (DriverResult refused = CheckTargets(targets, name.c_str()); !refused.ok()) return refused;
  std::vector<std::string> program{urscript::SetTcp(UrFromPose(options_.cell.mount.flange_to_tcp))};
  program.insert(program.end(), lines.begin(), lines.end());
  const std::string text = urscript::Wrap("cairn_" + name, program);
  if (options_.dry_run) {
    *options_.dry_run_output << text;
    if (!targets.empty()) dry_joints_ = targets.back();
    return DriverResult::Ok(expected_seconds);
  }
  if (!connected_ || !rtde_ || !script_) return DriverResult::Refused("not connected");
  const ControllerState before = rtde_->Latest();
  if (before.safety_mode != rtde::kSafetyNormal && before.safety_mode != rtde::kSafetyReduced) {
    return DriverResult::Stopped(std::string("the robot is in ") +
                                 rtde::SafetyModeName(before.safety_mode));
  }
  try {
    std::lock_guard<std::mutex> lock(script_mutex_);
    script_->Send(text);
  } catch (const ConnectionError& error) {
    return DriverResult::Stopped(std::string("connection lost: ") + error.what());
  }
  DriverResult done = WaitForProgram(name, 2.0 * expected_seconds + 3.0);
  if (!done.ok() || targets.empty()) return done;
  const Joints q = rtde_->Latest().q;
  for (int i = 0; i < 6; ++i) {
    if (std::abs(q[i] - targets.back()[i]) > kArrivalTolerance) {
      return DriverResult::Fault(name + ": the arm ended " +
                                 std::to_string(std::abs(q[i] - targets.back()[i])) +
                                 " rad from its target in joint " + std::to_string(i + 1));
    }
  }
  return done;
}

DriverResult UrDriver::WaitForProgram(const std::string& name, double deadline) {
  ControllerState state = rtde_->Latest();
  const double started_at = state.timestamp;
  bool started = false;
  while (true) {
    if (!rtde_->WaitNewer(state.sequence, options_.silence_timeout, state)) {
      const std::string failure = rtde_->failure();
      return DriverResult::Stopped(
          "connection lost: " +
          (failure.empty()
               ? "no RTDE data for " + std::to_string(options_.silence_timeout.count()) + " ms"
               : failure));
    }
    const double elapsed = state.timestamp - started_at;
    if (state.safety_mode != rtde::kSafetyNormal && state.safety_mode != rtde::kSafetyReduced) {
      return DriverResult::Stopped(std::string(rtde::SafetyModeName(state.safety_mode)) +
                                   " during " + name +
                                   " (the controller's safety system stopped the arm)");
    }
    if (stop_) {
      // Stop() sent stopj; wait for the arm to come to rest.
      for (int i = 0; i < 200 && Moving(state.qd); ++i) {
        rtde_->WaitNewer(state.sequence, options_.silence_timeout, state);
      }
      return DriverResult::Stopped("stopped by the operator");
    }
    if (state.runtime_state == rtde::kRuntimePlaying) started = true;
    if (!started && elapsed > kProgramStartDeadline) {
      return DriverResult::Fault("the controller did not run the " + name +
                                 " program (refused or not understood; see its log)");
    }
    if (started && state.runtime_state == rtde::kRuntimeStopped) return DriverResult::Ok(elapsed);
    if (elapsed > deadline) {
      Stop();
      stop_ = false;
      return DriverResult::Stopped("missed deadline: " + name + " took longer than " +
                                   std::to_string(deadline) + " s");
    }
  }
}

// ---- the placement's motions ----

namespace {

double LinearSeconds(double length, double speed) {
  const double v = speed * kToolSpeedLimit, a = speed * kToolAccelerationLimit;
  return length / v + v / a;
}

}  // namespace

DriverResult UrDriver::Home() {
  const bool carrying = grasp_ && twin_.ReadState().held_stone >= 0;
  const JointPathResult path =
      PlanJointPath(Arm(carrying ? grasp_->width : options_.cell.gripper.stroke, carrying),
                    SceneWithout(-1, false), CurrentJoints(), HomeJoints(), options_.motion);
  if (!path.ok) return DriverResult::Refused("no collision-free path home: " + path.reason);
  const ArmModel& model = options_.cell.model;
  std::vector<std::string> lines;
  for (size_t i = 1; i < path.waypoints.size(); ++i) {
    lines.push_back(urscript::Movej(path.waypoints[i],
                                    options_.speed * MinOf(model.acceleration_limit),
                                    options_.speed * MinOf(model.velocity_limit)));
  }
  if (lines.empty()) return twin_.Home();
  Trajectory estimate;
  estimate.AppendJointPath(model, path.waypoints, options_.speed);
  DriverResult moved = Run("home", lines, path.waypoints, estimate.duration());
  if (!moved.ok()) return moved;
  return twin_.Home();
}

DriverResult UrDriver::Pick(int stone, const Eigen::Isometry3d& measured_mesh_pose) {
  if (!grasp_ || stone != stone_) return DriverResult::Refused("Pick without PrepareScene");
  const ArmModel& model = options_.cell.model;
  const double open =
      std::min(options_.cell.gripper.stroke, grasp_->width + options_.opening_margin);
  const Eigen::Isometry3d tcp_grasp = measured_mesh_pose * grasp_->stone_to_tcp;
  const Eigen::Isometry3d tcp_above = TcpPose(model, options_.cell.mount, reach_.tray_approach);
  // Transit to the approach pose among every stone; the descent and the lift
  // only near the stone itself (the grasp check cleared the open gripper).
  const JointPathResult transit =
      PlanJointPath(Arm(open, false), SceneWithout(-1, false), CurrentJoints(),
                    reach_.tray_approach, options_.motion);
  if (!transit.ok)
    return DriverResult::Refused("no collision-free path to " +
                                 stones_[static_cast<size_t>(stone)]->id + ": " + transit.reason);
  CartesianOptions line;
  line.clearance.clearance = 0.0;
  const CollisionScene around = SceneWithout(stone, false);
  const CartesianPathResult down =
      PlanCartesianLine(Arm(open, false), around, reach_.tray_approach, tcp_grasp, line);
  if (!down.ok) return DriverResult::Refused("approach to the grasp: " + down.reason);
  const CartesianPathResult up =
      PlanCartesianLine(Arm(grasp_->width, true), around, down.waypoints.back(), tcp_above, line);
  if (!up.ok) return DriverResult::Refused("lift after the grasp: " + up.reason);

  std::vector<std::string> lines;
  const double v = options_.speed * MinOf(model.velocity_limit);
  const double a = options_.speed * MinOf(model.acceleration_limit);
  for (size_t i = 1; i < transit.waypoints.size(); ++i)
    lines.push_back(urscript::Movej(transit.waypoints[i], a, v));
  lines.push_back(ToBase(tcp_grasp));
  lines.push_back(urscript::SetToolDigitalOut(0, true));
  lines.push_back(urscript::Sleep(options_.gripper_time));
  lines.push_back(ToBase(tcp_above));
  Trajectory estimate;
  estimate.AppendJointPath(model, transit.waypoints, options_.speed);
  const double seconds = estimate.duration() + LinearSeconds(down.length, options_.speed) +
                         LinearSeconds(up.length, options_.speed) + options_.gripper_time;
  std::vector<Joints> targets = transit.waypoints;
  targets.push_back(down.waypoints.back());
  targets.push_back(up.waypoints.back());
  DriverResult moved = Run("pick", lines, targets, seconds);
  if (!moved.ok()) return moved;
  dry_gripper_closed_ = true;
  DriverResult mirrored = twin_.Pick(stone, measured_mesh_pose);
  if (!mirrored.ok()) return mirrored;
  SaveHeldGrasp();
  moved.grasp = grasp_->stone_to_tcp;
  return moved;
}

DriverResult UrDriver::Carry(const Eigen::Isometry3d& target_mesh_pose) {
  if (!grasp_) return DriverResult::Refused("Carry without a grasp");
  const ArmModel& model = options_.cell.model;
  const JointPathResult transfer =
      PlanJointPath(Arm(grasp_->width, true), SceneWithout(-1, false), CurrentJoints(),
                    reach_.tower_approach, options_.motion);
  if (!transfer.ok)
    return DriverResult::Refused("no collision-free transfer to the stack: " + transfer.reason);
  std::vector<std::string> lines;
  const double v = options_.speed * MinOf(model.velocity_limit);
  const double a = options_.speed * MinOf(model.acceleration_limit);
  for (size_t i = 1; i < transfer.waypoints.size(); ++i)
    lines.push_back(urscript::Movej(transfer.waypoints[i], a, v));
  if (lines.empty()) lines.push_back(urscript::Sleep(0.01));
  Trajectory estimate;
  estimate.AppendJointPath(model, transfer.waypoints, options_.speed);
  DriverResult moved = Run("carry", lines, transfer.waypoints, estimate.duration());
  if (!moved.ok()) return moved;
  DriverResult mirrored = twin_.Carry(target_mesh_pose);
  if (!mirrored.ok()) return mirrored;
  mirrored.robot_time = moved.robot_time;
  return mirrored;
}

DriverResult UrDriver::Place(const Eigen::Isometry3d& target_mesh_pose) {
  if (!grasp_) return DriverResult::Refused("Place without a grasp");
  Eigen::Isometry3d release = target_mesh_pose;
  release.translation().z() += options_.release_height;
  const Eigen::Isometry3d tcp_release = release * grasp_->stone_to_tcp;
  // The descent checks the arm and the gripper; the carried stone comes down
  // onto its support by design, within the planner's verified pose.
  CartesianOptions line;
  line.clearance.clearance = 0.0;
  const CartesianPathResult down = PlanCartesianLine(
      Arm(grasp_->width, false), SceneWithout(-1, false), CurrentJoints(), tcp_release, line);
  if (!down.ok) return DriverResult::Refused("descent to the target: " + down.reason);
  DriverResult moved = Run("place", {ToBase(tcp_release)}, {down.waypoints.back()},
                           LinearSeconds(down.length, options_.speed));
  if (!moved.ok()) return moved;
  DriverResult mirrored = twin_.Place(target_mesh_pose);
  if (!mirrored.ok()) return mirrored;
  mirrored.robot_time = moved.robot_time;
  return mirrored;
}

DriverResult UrDriver::OpenGripper() {
  if (!grasp_) return DriverResult::Refused("nothing to release");
  const ArmModel& model = options_.cell.model;
  const Eigen::Isometry3d tcp_now = TcpPose(model, options_.cell.mount, CurrentJoints());
  // Back out along the approach (the TCP's -z: out of the fingers).
  const Eigen::Isometry3d retreat =
      tcp_now * Eigen::Translation3d(0, 0, -options_.reach.approach_distance);
  const double open =
      std::min(options_.cell.gripper.stroke, grasp_->width + options_.opening_margin);
  CartesianOptions line;
  line.clearance.clearance = 0.0;
  const CartesianPathResult up =
      PlanCartesianLine(Arm(open, false), SceneWithout(-1, true), CurrentJoints(), retreat, line);
  if (!up.ok) return DriverResult::Refused("retreat after the release: " + up.reason);
  DriverResult moved =
      Run("release",
          {urscript::SetToolDigitalOut(0, false), urscript::Sleep(options_.gripper_time),
           ToBase(retreat)},
          {up.waypoints.back()}, options_.gripper_time + LinearSeconds(up.length, options_.speed));
  if (!moved.ok()) return moved;
  dry_gripper_closed_ = false;
  DriverResult mirrored = twin_.OpenGripper();
  if (!mirrored.ok()) return mirrored;
  grasp_.reset();
  SaveHeldGrasp();
  mirrored.robot_time = moved.robot_time;
  return mirrored;
}

DriverResult UrDriver::CloseGripper() {
  DriverResult moved =
      Run("close", {urscript::SetToolDigitalOut(0, true), urscript::Sleep(options_.gripper_time)},
          {}, options_.gripper_time);
  if (!moved.ok()) return moved;
  dry_gripper_closed_ = true;
  return twin_.CloseGripper();
}

DriverResult UrDriver::WaitForCompletion(double settle_seconds) {
  // The arm holds still; the cell settles in its own time (the twin's).
  return twin_.WaitForCompletion(settle_seconds);
}

}  // namespace cairn::robot::ur
