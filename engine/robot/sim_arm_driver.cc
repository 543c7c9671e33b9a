#include "engine/robot/sim_arm_driver.h"

#include <algorithm>
#include <nlohmann/json.hpp>

#include "engine/core/atomic_file.h"
#include "engine/planning/plan.h"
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
      motion_(options_.cell, stones_, options_.placement) {}

DriverResult SimArmDriver::Connect() {
  if (!options_.state_file.empty() && std::filesystem::exists(options_.state_file)) {
    if (const std::string why = Load(); !why.empty()) return DriverResult::Refused(why);
  }
  return cell_.Connect();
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
  return motion_.CanPlace(stone, target, measured, on_stack, joints_, cell_.ReadState().held_stone);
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
  const std::string why = motion_.Prepare(stone, target, measured, on_stack, joints_);
  return why.empty() ? DriverResult::Ok() : DriverResult::Refused(why);
}

DriverResult SimArmDriver::RunMotion(const std::string& name, const ArmMotion& motion) {
  if (stopped_) return DriverResult::Stopped("stopped by the operator");
  if (!motion.ok()) return DriverResult::Refused(motion.reason);
  last_motion_ = motion;
  // The truth: where every stone of the sim cell really lies now.
  std::vector<Eigen::Isometry3d> truth;
  for (int i = 0; i < cell_.reality().stone_count(); ++i) {
    truth.push_back(cell_.reality().TrueMeshPose(i));
  }
  const PathValidation check = motion_.CheckMotion(motion, truth, options_.truth_clearance);
  if (check.nearest.distance < placement_record_.nearest.distance) {
    placement_record_.nearest = check.nearest;
  }
  if (!check.valid) {
    // Only the scene differs from the planned one (limits and self-clearance
    // held when planned): the motion came within truth_clearance of it.
    ++truth_hits_;
    if (options_.truth_clearance < placement_record_.nearest.distance) {
      placement_record_.nearest = {name, check.reason, options_.truth_clearance};
    }
    return DriverResult::Fault("the arm's " + name + " would hit the real cell (" + check.reason +
                               "): the motion was planned in the measured cell; a real arm "
                               "would protective-stop");
  }
  for (const MotionSegment& segment : motion.segments) {
    if (!segment.joints.empty()) joints_ = segment.joints.back();
  }
  const double seconds = motion.Seconds(options_.cell.model, options_.speed, options_.gripper_time);
  placement_record_.robot_time += seconds;
  return DriverResult::Ok(seconds);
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
  // a little above the release pose, where the arm is taken to have stopped.
  DriverResult placed = cell_.Place(target_mesh_pose);
  Persist();
  placed.robot_time = moved.robot_time;
  return placed;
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
