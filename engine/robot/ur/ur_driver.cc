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
#include "engine/robot/ur/urscript.h"

namespace cairn::robot::ur {
namespace {

using execution::DriverResult;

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
    : options_(std::move(options)),
      twin_(twin),
      stones_(std::move(stones)),
      placement_(options_.cell, stones_, options_.placement) {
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
    {
      std::lock_guard<std::mutex> lock(script_mutex_);
      script_ = std::make_unique<ScriptClient>(address.host, address.script_port,
                                               options_.connect_timeout);
    }
    ControllerState state;
    if (!rtde_->WaitNewer(0, options_.silence_timeout, state)) {
      return DriverResult::Fault("RTDE: no data from the controller within " +
                                 std::to_string(options_.silence_timeout.count()) + " ms");
    }
    // A program sent before a lost connection runs on: stop it and wait for
    // the arm to rest, so that nothing moves that this driver did not send.
    if (state.runtime_state != rtde::kRuntimeStopped || Moving(state.qd)) {
      dashboard_->Ask("stop");
      for (int i = 0;
           i < 2000 && (state.runtime_state != rtde::kRuntimeStopped || Moving(state.qd)); ++i) {
        if (!rtde_->WaitNewer(state.sequence, options_.silence_timeout, state)) break;
      }
      if (state.runtime_state != rtde::kRuntimeStopped || Moving(state.qd)) {
        return DriverResult::Fault(
            "a program is still running on the controller and does not stop");
      }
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
  SendStopj();
}

// A new program replaces the running one: stopj brakes the arm at 2 rad/s².
void UrDriver::SendStopj() {
  if (options_.dry_run) return;
  std::lock_guard<std::mutex> lock(script_mutex_);
  if (!script_) return;
  try {
    script_->Send("stopj(2.0)\n");
  } catch (const ConnectionError&) {
    // The motion call that is waiting reports the lost connection.
  }
}

// Reads RTDE until the arm rests (at most `packages` packages).
void UrDriver::WaitAtRest(ControllerState& state, int packages) const {
  for (int i = 0;
       i < packages && (Moving(state.qd) || state.runtime_state == rtde::kRuntimePlaying); ++i) {
    if (!rtde_->WaitNewer(state.sequence, options_.silence_timeout, state)) return;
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

std::string UrDriver::CanPlace(int stone, const Eigen::Isometry3d& target,
                               const std::vector<Eigen::Isometry3d>& measured,
                               const std::vector<bool>& on_stack) {
  return placement_.CanPlace(stone, target, measured, on_stack, twin_.ReadState().held_stone);
}

DriverResult UrDriver::PrepareScene(int stone, const Eigen::Isometry3d& target,
                                    const std::vector<Eigen::Isometry3d>& measured,
                                    const std::vector<bool>& on_stack) {
  if (stone < 0 || stone >= static_cast<int>(stones_.size())) {
    return DriverResult::Refused("no stone " + std::to_string(stone) + " in the cell");
  }
  if (twin_.ReadState().held_stone == stone) {
    // Interrupted after its pick: the grasp is the one saved then.
    const std::optional<GraspCandidate> held = LoadHeldGrasp(stone);
    if (!held) {
      return DriverResult::Refused(stones_[static_cast<size_t>(stone)]->id +
                                   " is in the gripper but its grasp was not saved (" +
                                   options_.state_file.string() + "); take it out by hand");
    }
    const std::string why = placement_.PrepareHeld(stone, *held, target, measured, CurrentJoints());
    return why.empty() ? DriverResult::Ok() : DriverResult::Refused(why);
  }
  // A gripper closed on nothing Cairn knows of (a pick cut short after it
  // closed): descending onto the next stone with it closed would crush it.
  if (!options_.dry_run && rtde_ && ((rtde_->Latest().digital_outputs >> 16) & 1u)) {
    return DriverResult::Refused(
        "the gripper is closed but holds no stone Cairn knows of: open it and check the cell by "
        "hand");
  }
  const std::string why = placement_.Prepare(stone, target, measured, on_stack);
  return why.empty() ? DriverResult::Ok() : DriverResult::Refused(why);
}

void UrDriver::SaveHeldGrasp() const {
  if (options_.state_file.empty()) return;
  nlohmann::json state{{"schema", "cairn.ur-driver/1"}};
  if (const auto& grasp = placement_.grasp(); grasp && placement_.stone() >= 0) {
    state["held"] = {{"stone", stones_[static_cast<size_t>(placement_.stone())]->id},
                     {"stone_to_tcp", planning::PoseToJson(grasp->stone_to_tcp)},
                     {"width", grasp->width}};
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
  // Every target's TCP must lie in the cell's workspace box.
  const Eigen::Vector3d& low = options_.cell.workspace_min;
  const Eigen::Vector3d& high = options_.cell.workspace_max;
  for (const Joints& q : joints) {
    const Eigen::Vector3d tcp = TcpPose(model, options_.cell.mount, q).translation();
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
      WaitAtRest(state, 2000);  // Stop() sent stopj
      return DriverResult::Stopped("stopped by the operator");
    }
    if (state.runtime_state == rtde::kRuntimePlaying) started = true;
    if (!started && elapsed > kProgramStartDeadline) {
      return DriverResult::Fault("the controller did not run the " + name +
                                 " program (refused or not understood; see its log)");
    }
    if (started && state.runtime_state == rtde::kRuntimeStopped) return DriverResult::Ok(elapsed);
    if (elapsed > deadline) {
      SendStopj();
      WaitAtRest(state, 2000);
      return DriverResult::Stopped("missed deadline: " + name + " took longer than " +
                                   std::to_string(deadline) + " s");
    }
  }
}

// ---- the placement's motions ----

// One program for one planned motion: movej through joint paths, movel for
// lines, the tool output and a wait for the gripper.
DriverResult UrDriver::RunMotion(const std::string& name, const ArmMotion& motion) {
  if (!motion.ok()) return DriverResult::Refused(motion.reason);
  const ArmModel& model = options_.cell.model;
  const double v = options_.speed * MinOf(model.velocity_limit);
  const double a = options_.speed * MinOf(model.acceleration_limit);
  std::vector<std::string> lines;
  for (const MotionSegment& segment : motion.segments) {
    switch (segment.kind) {
      case MotionSegment::Kind::kJointPath:
        for (size_t i = 1; i < segment.joints.size(); ++i) {
          lines.push_back(urscript::Movej(segment.joints[i], a, v));
        }
        break;
      case MotionSegment::Kind::kLine:
        lines.push_back(ToBase(segment.tcp_goal));
        break;
      case MotionSegment::Kind::kCloseGripper:
      case MotionSegment::Kind::kOpenGripper:
        lines.push_back(
            urscript::SetToolDigitalOut(0, segment.kind == MotionSegment::Kind::kCloseGripper));
        lines.push_back(urscript::Sleep(options_.gripper_time));
        break;
    }
  }
  const double seconds = motion.Seconds(model, options_.speed, options_.gripper_time);
  if (lines.empty()) lines.push_back(urscript::Sleep(0.008));  // already there: one cycle
  return Run(name, lines, motion.Targets(), seconds);
}

DriverResult UrDriver::Home() {
  const bool carrying = twin_.ReadState().held_stone >= 0;
  DriverResult moved = RunMotion("home", placement_.Home(CurrentJoints(), HomeJoints(), carrying));
  if (!moved.ok()) return moved;
  return twin_.Home();
}

DriverResult UrDriver::Pick(int stone, const Eigen::Isometry3d& measured_mesh_pose) {
  if (!placement_.grasp() || stone != placement_.stone()) {
    return DriverResult::Refused("Pick without PrepareScene");
  }
  DriverResult moved = RunMotion("pick", placement_.Pick(CurrentJoints(), measured_mesh_pose));
  if (!moved.ok()) return moved;
  dry_gripper_closed_ = true;
  DriverResult mirrored = twin_.Pick(stone, measured_mesh_pose);
  if (!mirrored.ok()) return mirrored;
  SaveHeldGrasp();
  moved.grasp = placement_.grasp()->stone_to_tcp;
  return moved;
}

DriverResult UrDriver::Carry(const Eigen::Isometry3d& target_mesh_pose) {
  DriverResult moved = RunMotion("carry", placement_.Carry(CurrentJoints()));
  if (!moved.ok()) return moved;
  DriverResult mirrored = twin_.Carry(target_mesh_pose);
  if (!mirrored.ok()) return mirrored;
  mirrored.robot_time = moved.robot_time;
  return mirrored;
}

DriverResult UrDriver::Place(const Eigen::Isometry3d& target_mesh_pose) {
  DriverResult moved = RunMotion("place", placement_.Place(CurrentJoints()));
  if (!moved.ok()) return moved;
  DriverResult mirrored = twin_.Place(target_mesh_pose);
  if (!mirrored.ok()) return mirrored;
  mirrored.robot_time = moved.robot_time;
  return mirrored;
}

DriverResult UrDriver::OpenGripper() {
  DriverResult moved = RunMotion("release", placement_.Release(CurrentJoints()));
  if (!moved.ok()) return moved;
  dry_gripper_closed_ = false;
  DriverResult mirrored = twin_.OpenGripper();
  if (!mirrored.ok()) return mirrored;
  placement_.Released();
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
