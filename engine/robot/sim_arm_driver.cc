#include "engine/robot/sim_arm_driver.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "engine/core/atomic_file.h"
#include "engine/planning/plan.h"
#include "engine/robot/arm_geometry.h"
#include "engine/robot/camera_view.h"
#include "engine/robot/gripper.h"
#include "engine/stones/stone.h"

namespace cairn::robot {
using execution::DriverResult;

void LayStonesInTray(const Cell& cell, execution::RealityOptions& reality) {
  reality.tray = Eigen::AlignedBox2d(cell.tray_area.min, cell.tray_area.max);
  reality.slot_columns = 2;
}

SimArmDriver::SimArmDriver(SimArmOptions options, execution::SimDriver& cell,
                           std::vector<const stones::Stone*> stones)
    : options_(std::move(options)),
      cell_(cell),
      stones_(std::move(stones)),
      motion_(options_.cell, stones_, options_.placement),
      opening_(options_.cell.gripper.stroke) {
  const std::vector<execution::RobotPart> parts = ArmParts(options_.cell);
  execution::RealityWorld& reality = cell_.reality();
  if (reality.robot_part_count() == 0) {
    reality.AddRobotParts(parts, PartPoses(joints_, opening_));
  } else if (reality.robot_part_count() != static_cast<int>(parts.size())) {
    parts_refusal_ = "the sim cell has " + std::to_string(reality.robot_part_count()) +
                     " robot parts, the arm " + std::to_string(parts.size());
  } else {
    PoseArm();
  }
}

std::vector<execution::RobotPart> ArmParts(const Cell& cell) {
  std::vector<execution::RobotPart> parts;
  for (const PlacedSolid& solid :
       ArmSolids(cell.model, cell.mount, SimArmDriver::HomeJoints(),
                 ToolGeometry{GripperSolids(cell.gripper, cell.gripper.stroke), std::nullopt})) {
    parts.push_back({solid.name, HullPoints(solid.solid)});
  }
  return parts;
}

std::vector<Eigen::Isometry3d> SimArmDriver::PartPoses(const Joints& q, double opening) const {
  std::vector<Eigen::Isometry3d> poses;
  for (const PlacedSolid& solid :
       ArmSolids(options_.cell.model, options_.cell.mount, q,
                 ToolGeometry{GripperSolids(options_.cell.gripper,
                                            std::clamp(opening, 0.0, options_.cell.gripper.stroke)),
                              std::nullopt})) {
    poses.push_back(solid.pose);
  }
  return poses;
}

void SimArmDriver::PoseArm() {
  cell_.reality().PoseRobotParts(PartPoses(joints_, opening_));
}

std::vector<Eigen::Isometry3d> SimArmDriver::TruthPoses() const {
  std::vector<Eigen::Isometry3d> truth;
  for (int i = 0; i < cell_.reality().stone_count(); ++i) {
    truth.push_back(cell_.reality().TrueMeshPose(i));
  }
  return truth;
}

DriverResult SimArmDriver::Connect() {
  if (!parts_refusal_.empty()) return DriverResult::Refused(parts_refusal_);
  if (!options_.state_file.empty() && std::filesystem::exists(options_.state_file)) {
    if (const std::string why = Load(); !why.empty()) return DriverResult::Refused(why);
  }
  DriverResult connected = cell_.Connect();
  // The cell's saved state has the parts where the arm was when it was
  // written; the arm's own file, written after it, is the one to trust.
  opening_ = opening();
  PoseArm();
  return connected;
}

execution::RobotState SimArmDriver::ReadState() const {
  execution::RobotState state = cell_.ReadState();
  state.joints.assign(joints_.begin(), joints_.end());
  state.tool_pose = TcpPose(options_.cell.model, options_.cell.mount, joints_);
  state.stopped = stopped_.load();
  return state;
}

void SimArmDriver::BeginPlacement(int step, std::uint64_t error_seed) {
  placement_record_ = SimArmPlacement{};
  cell_.BeginPlacement(step, error_seed);
}

std::string SimArmDriver::CanPlace(int stone, const Eigen::Isometry3d& target,
                                   const std::vector<Eigen::Isometry3d>& measured,
                                   const std::vector<bool>& on_stack) {
  return motion_.CanPlace(stone, target, measured, on_stack, cell_.ReadState().held_stone);
}

DriverResult SimArmDriver::PrepareScene(int stone, const Eigen::Isometry3d& target,
                                        const std::vector<Eigen::Isometry3d>& measured,
                                        const std::vector<bool>& on_stack) {
  if (stone < 0 || stone >= static_cast<int>(stones_.size())) {
    return DriverResult::Refused("no stone " + std::to_string(stone) + " in the cell");
  }
  if (cell_.ReadState().held_stone == stone) {
    // Interrupted after its pick: the grasp is the one it was picked with.
    if (!held_grasp_ || held_stone_ != stone) {
      return DriverResult::Refused(stones_[static_cast<size_t>(stone)]->id +
                                   " is in the sim gripper but its grasp was not kept (" +
                                   (options_.state_file.empty() ? std::string("no state file")
                                                                : options_.state_file.string()) +
                                   ")");
    }
    const std::string why = motion_.PrepareHeld(stone, *held_grasp_, target, measured, joints_);
    return why.empty() ? DriverResult::Ok() : DriverResult::Refused(why);
  }
  const std::string why = motion_.Prepare(stone, target, measured, on_stack);
  return why.empty() ? DriverResult::Ok() : DriverResult::Refused(why);
}

DriverResult SimArmDriver::RunMotion(const std::string& name, const ArmMotion& motion) {
  if (stopped_) return DriverResult::Stopped("stopped by the operator");
  if (!motion.ok()) return DriverResult::Refused(motion.reason);
  last_motion_ = motion;
  double elapsed = 0.0;  // s of the motion run so far
  for (int k = 0; k < static_cast<int>(motion.segments.size()); ++k) {
    const MotionSegment& segment = motion.segments[static_cast<size_t>(k)];
    ArmMotion one;
    one.segments = {segment};
    const double seconds = one.Seconds(options_.cell.model, options_.speed, options_.gripper_time);
    if (segment.joints.empty()) {  // the gripper: the next segment has its opening
      elapsed += seconds;
      continue;
    }
    const PathValidation check =
        motion_.CheckSegment(segment, TruthPoses(), options_.truth_clearance);
    if (check.nearest.distance < placement_record_.nearest.distance) {
      placement_record_.nearest = check.nearest;
    }
    opening_ = segment.opening;
    if (check.valid) {
      joints_ = segment.joints.back();
      PoseArm();
      elapsed += seconds;
      continue;
    }
    // Only the scene differs from the planned one (limits and self-clearance
    // held when planned): the motion came within truth_clearance of it.
    const std::string where = SegmentLabel(motion, k) + ": " + check.reason;
    ++truth_hits_;
    if (options_.truth_clearance < placement_record_.nearest.distance) {
      placement_record_.nearest = {name, where, options_.truth_clearance};
    }
    double swept = 0.0;
    const execution::RobotSweep sweep = SweepSegment(segment, check.failed_sample, seconds, swept);
    elapsed += swept;
    if (sweep.stopped) {
      placement_record_.robot_time += elapsed;
      char force[32];
      std::snprintf(force, sizeof force, "%.0f N", sweep.peak_force);
      DriverResult stopped = DriverResult::Fault(
          "the arm's " + name + " hit the real cell (" + where + ") and protective-stopped at " +
          force + " (the " + sweep.part + " against " +
          (sweep.stone >= 0 ? stones_[static_cast<size_t>(sweep.stone)]->id : std::string("?")) +
          "): the motion was planned in the measured cell");
      stopped.robot_time = elapsed;
      return stopped;
    }
    // Pushed through below the stop force: a real arm goes on too.
  }
  placement_record_.robot_time += elapsed;
  return DriverResult::Ok(elapsed);
}

execution::RobotSweep SimArmDriver::SweepSegment(const MotionSegment& segment, int failed_sample,
                                                 double duration, double& seconds) {
  const std::vector<Joints> samples =
      DenseJointSamples(segment.joints, options_.placement.motion.validation_step);
  // The samples are taken as equally spaced in time over the segment's
  // duration: its profile's ramps are short next to a joint move.
  const int last = static_cast<int>(samples.size()) - 1;
  const int first = std::clamp(failed_sample - 1, 0, last);
  const double dt = cell_.reality().time_step();
  const double per_sample = last > 0 ? duration / last : 0.0;
  const int steps = std::max(1, static_cast<int>(std::ceil((last - first) * per_sample / dt)));
  const int held = cell_.reality().held_stone();
  const bool carrying = segment.carrying && held >= 0 && held_grasp_;
  std::vector<execution::RobotStep> path;
  std::vector<Joints> at;
  for (int s = 1; s <= steps; ++s) {
    const double position = first + (last - first) * static_cast<double>(s) / steps;
    const int below = std::min(static_cast<int>(std::floor(position)), std::max(0, last - 1));
    const int above = std::min(below + 1, last);
    Joints q;
    for (size_t j = 0; j < q.size(); ++j) {
      q[j] = samples[static_cast<size_t>(below)][j] +
             (position - below) *
                 (samples[static_cast<size_t>(above)][j] - samples[static_cast<size_t>(below)][j]);
    }
    execution::RobotStep step;
    step.parts = PartPoses(q, opening_);
    if (carrying) {
      step.held = TcpPose(options_.cell.model, options_.cell.mount, q) *
                  held_grasp_->stone_to_tcp.inverse();
    }
    path.push_back(std::move(step));
    at.push_back(q);
  }
  joints_ = samples[static_cast<size_t>(first)];
  PoseArm();
  const execution::RobotSweep sweep =
      cell_.reality().SweepRobot(path, options_.protective_stop_force);
  if (sweep.steps > 0) joints_ = at[static_cast<size_t>(sweep.steps - 1)];
  seconds = first * per_sample + sweep.steps * dt;
  return sweep;
}

execution::SensorView SimArmDriver::LookFrom(const Eigen::Isometry3d& wanted,
                                             const std::vector<Eigen::Isometry3d>& priors) {
  execution::SensorView view;
  view.camera = wanted;
  if (stopped_) {
    view.refused = "the wrist camera's view: the arm is stopped";
    return view;
  }
  if (cell_.ReadState().held_stone >= 0) {
    view.refused = "the wrist camera's view: the arm holds a stone";
    return view;
  }
  std::vector<PlacedStone> placed;
  for (size_t i = 0; i < stones_.size() && i < priors.size(); ++i) {
    placed.push_back({stones_[i], priors[i]});
  }
  // The arm leaves the view by a motion planned in the cell as measured from
  // it: a centimetre beyond the planner's clearance keeps that start valid
  // when the stones' measured poses shift by a few millimetres (a view 9.5
  // mm from a tray stone left the next pick without a valid start). The
  // arm's own geometry does not shift: its self-clearance stays.
  constexpr double kViewMargin = 0.01;  // m
  CameraViewOptions reach;
  reach.home = joints_;
  reach.clearance = options_.placement.motion.clearance;
  reach.clearance.clearance += kViewMargin;
  const CameraView there =
      ReachCameraView(options_.cell, wanted, CellScene(options_.cell, placed), reach);
  if (!there.reached) {
    view.refused = "the wrist camera's view: " + there.reason;
    return view;
  }
  const DriverResult moved =
      RunMotion("move to the camera's view", motion_.MoveTo(joints_, there.joints, priors));
  if (!moved.ok()) {
    view.refused = "the wrist camera's view: " + moved.reason;
    return view;
  }
  Persist();
  view.camera = there.camera;
  view.joints.assign(there.joints.begin(), there.joints.end());
  return view;
}

double SimArmDriver::opening() const {
  return held_grasp_ && cell_.ReadState().held_stone >= 0 ? held_grasp_->width
                                                          : options_.cell.gripper.stroke;
}

DriverResult SimArmDriver::Home() {
  const bool carrying = cell_.ReadState().held_stone >= 0;
  DriverResult moved = RunMotion("way home", motion_.Home(joints_, HomeJoints(), carrying));
  if (!moved.ok()) return moved;
  Persist();
  DriverResult homed = cell_.Home();
  homed.robot_time = moved.robot_time;
  return homed;
}

DriverResult SimArmDriver::Pick(int stone, const Eigen::Isometry3d& measured_mesh_pose) {
  if (!motion_.grasp() || stone != motion_.stone()) {
    return DriverResult::Refused("Pick without PrepareScene");
  }
  DriverResult moved = RunMotion("pick", motion_.Pick(joints_, measured_mesh_pose));
  if (!moved.ok()) return moved;
  DriverResult picked = cell_.Pick(stone, measured_mesh_pose);
  if (!picked.ok()) return picked;
  held_grasp_ = motion_.grasp();
  held_stone_ = stone;
  Persist();
  picked.robot_time = moved.robot_time;
  picked.grasp = motion_.grasp()->stone_to_tcp;
  return picked;
}

DriverResult SimArmDriver::Carry(const Eigen::Isometry3d& target_mesh_pose) {
  DriverResult moved = RunMotion("carry", motion_.Carry(joints_));
  if (!moved.ok()) return moved;
  DriverResult carried = cell_.Carry(target_mesh_pose);
  if (!carried.ok()) return carried;
  Persist();
  carried.robot_time = moved.robot_time;
  return carried;
}

DriverResult SimArmDriver::Place(const Eigen::Isometry3d& target_mesh_pose) {
  DriverResult moved = RunMotion("descent", motion_.Place(joints_));
  if (!moved.ok()) return moved;
  // The cell's descent runs the physics: the force–torque check may end it
  // above the release pose, and the arm stops there with it.
  const ArmMotion descent = last_motion_;
  DriverResult placed = cell_.Place(target_mesh_pose);
  StopDescentWhereTheStoneStopped(descent);
  Persist();
  placed.robot_time = moved.robot_time;
  return placed;
}

void SimArmDriver::StopDescentWhereTheStoneStopped(const ArmMotion& descent) {
  if (descent.segments.empty() || descent.segments.back().joints.empty()) return;
  // How far short of the release the stone stopped, m of TCP travel.
  const execution::PlacementExecution& placed = cell_.placement();
  const double short_by = placed.stopped_above_commanded - cell_.settings().release_height;
  const std::vector<Joints> line =
      DenseJointSamples(descent.segments.back().joints, options_.placement.motion.validation_step);
  const double end_z =
      TcpPose(options_.cell.model, options_.cell.mount, line.back()).translation().z();
  for (const Joints& q : line) {  // from the top down: the first sample at or below the stop
    if (TcpPose(options_.cell.model, options_.cell.mount, q).translation().z() <=
        end_z + short_by + 1e-9) {
      joints_ = q;
      break;
    }
  }
  PoseArm();
}

DriverResult SimArmDriver::OpenGripper() {
  if (cell_.ReadState().held_stone < 0) return DriverResult::Ok();  // nothing to let go
  DriverResult moved = RunMotion("release", motion_.Release(joints_));
  if (!moved.ok()) return moved;
  DriverResult opened = cell_.OpenGripper();
  if (!opened.ok()) return opened;
  motion_.Released();
  held_grasp_.reset();
  held_stone_ = -1;
  Persist();
  opened.robot_time = moved.robot_time;
  return opened;
}

DriverResult SimArmDriver::CloseGripper() {
  return DriverResult::Refused("the sim gripper closes only on a stone (Pick)");
}

DriverResult SimArmDriver::WaitForCompletion(double settle_seconds) {
  return cell_.WaitForCompletion(settle_seconds);  // the arm holds still
}

void SimArmDriver::Stop() {
  stopped_.store(true);
  cell_.Stop();
}

void SimArmDriver::ClearStop() {
  stopped_.store(false);
  cell_.ClearStop();
}

void SimArmDriver::Persist() const {
  if (options_.state_file.empty()) return;
  nlohmann::json ids = nlohmann::json::array();
  for (const stones::Stone* stone : stones_) ids.push_back(stone->id);
  nlohmann::json state{{"schema", kSimArmSchema},
                       {"stones", ids},
                       {"joints", std::vector<double>(joints_.begin(), joints_.end())}};
  if (held_grasp_) {
    state["held"] = {{"stone", stones_[static_cast<size_t>(held_stone_)]->id},
                     {"stone_to_tcp", planning::PoseToJson(held_grasp_->stone_to_tcp)},
                     {"width", held_grasp_->width}};
  }
  WriteFileAtomically(options_.state_file, state.dump() + "\n");
}

std::string SimArmDriver::Load() {
  const std::string source = options_.state_file.string();
  try {
    const nlohmann::json state = nlohmann::json::parse(ReadFile(options_.state_file));
    if (state.value("schema", "") != kSimArmSchema) {
      return source + ": not a sim arm state (schema " + kSimArmSchema + ")";
    }
    std::vector<std::string> ids;
    for (const stones::Stone* stone : stones_) ids.push_back(stone->id);
    if (state.at("stones").get<std::vector<std::string>>() != ids) {
      return source + ": the sim arm worked with other stones than this execution";
    }
    const std::vector<double> joints = state.at("joints").get<std::vector<double>>();
    if (joints.size() != 6) return source + ": 'joints' must be 6 numbers";
    std::copy(joints.begin(), joints.end(), joints_.begin());
    if (state.contains("held")) {
      const std::string id = state["held"].at("stone").get<std::string>();
      const auto found = std::find(ids.begin(), ids.end(), id);
      if (found == ids.end())
        return source + ": 'held.stone' " + id + " is not a stone of the cell";
      GraspCandidate grasp;
      grasp.stone_to_tcp = planning::PoseFromJson(state["held"].at("stone_to_tcp"), source);
      grasp.width = state["held"].at("width").get<double>();
      held_grasp_ = grasp;
      held_stone_ = static_cast<int>(found - ids.begin());
    }
  } catch (const nlohmann::json::exception& error) {
    return source + ": malformed sim arm state: " + error.what();
  } catch (const std::exception& error) {
    return source + ": " + error.what();
  }
  return "";
}

}  // namespace cairn::robot
