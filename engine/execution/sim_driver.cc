#include "engine/execution/sim_driver.h"

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "engine/core/atomic_file.h"
#include "engine/core/error.h"
#include "engine/planning/plan.h"
#include "engine/stones/stone.h"

namespace cairn::execution {
namespace {

using nlohmann::json;

json BodyToJson(const physics::BodyState& b) {
  return json{{"transform", b.transform},
              {"linear_velocity", b.linear_velocity},
              {"angular_velocity", b.angular_velocity},
              {"applied_force", b.applied_force},
              {"mobile", b.mobile},
              {"friction", b.friction},
              {"restitution", b.restitution}};
}

physics::BodyState BodyFromJson(const json& j) {
  physics::BodyState b;
  b.transform = j.at("transform").get<std::array<double, 12>>();
  b.linear_velocity = j.at("linear_velocity").get<std::array<double, 3>>();
  b.angular_velocity = j.at("angular_velocity").get<std::array<double, 3>>();
  b.applied_force = j.at("applied_force").get<std::array<double, 3>>();
  b.mobile = j.at("mobile").get<bool>();
  b.friction = j.at("friction").get<double>();
  b.restitution = j.at("restitution").get<double>();
  return b;
}

}  // namespace

const char* ToString(DriverStatus status) {
  switch (status) {
    case DriverStatus::kOk:
      return "ok";
    case DriverStatus::kStopped:
      return "stopped";
    case DriverStatus::kFault:
      return "fault";
    case DriverStatus::kRefused:
      return "refused";
  }
  return "?";
}

SimDriver::SimDriver(const std::vector<const stones::Stone*>& stones,
                     const planning::PlannerParameters& model, const RealityOptions& reality,
                     const PlacementSettings& placement, std::filesystem::path state_file,
                     const std::vector<RobotPart>& robot_parts)
    : stones_(stones),
      settings_(placement),
      error_{model.robust_position_sigma, model.robust_rotation_sigma},
      reality_(std::make_unique<RealityWorld>(stones, model, reality)),
      state_file_(std::move(state_file)),
      random_(0),
      pick_counts_(stones.size(), 0) {
  if (!robot_parts.empty()) {
    reality_->AddRobotParts(robot_parts, std::vector<Eigen::Isometry3d>(
                                             robot_parts.size(), Eigen::Isometry3d::Identity()));
  }
  if (!state_file_.empty() && std::filesystem::exists(state_file_)) {
    Load();
    restored_ = true;
  }
}

SimDriver::~SimDriver() = default;

DriverResult SimDriver::Connect() {
  connected_ = true;
  return DriverResult::Ok();
}

DriverResult SimDriver::Home() {
  if (!connected_) return DriverResult::Refused("the sim robot is not connected");
  if (stop_.load()) return DriverResult::Stopped("stopped by the operator");
  return DriverResult::Ok();
}

RobotState SimDriver::ReadState() const {
  RobotState state;
  state.connected = connected_;
  state.held_stone = reality_->held_stone();
  state.gripper_closed = state.held_stone >= 0;
  if (state.held_stone >= 0) state.tool_pose = reality_->TrueMeshPose(state.held_stone);
  state.stopped = stop_.load();
  return state;
}

DriverResult SimDriver::Pick(int stone, const Eigen::Isometry3d& measured_mesh_pose) {
  (void)measured_mesh_pose;  // the sim gripper finds the stone where it truly lies
  if (!connected_) return DriverResult::Refused("the sim robot is not connected");
  if (stop_.load()) return DriverResult::Stopped("stopped by the operator");
  if (stone < 0 || stone >= reality_->stone_count()) {
    return DriverResult::Refused("no stone " + std::to_string(stone) + " in the cell");
  }
  if (reality_->held_stone() >= 0) {
    return DriverResult::Refused("the gripper already holds " +
                                 reality_->stone(reality_->held_stone()).id);
  }
  steps_at_pick_ = reality_->steps_taken();
  reality_->Grasp(stone);
  picked_ = stone;
  ++pick_counts_[static_cast<size_t>(stone)];
  placement_ = PlacementExecution{};
  Persist();
  // The grasp's time is counted with the transfer (RealityWorld::Carry).
  return DriverResult::Ok();
}

DriverResult SimDriver::Carry(const Eigen::Isometry3d& target_mesh_pose) {
  if (stop_.load()) return DriverResult::Stopped("stopped by the operator");
  const int held = reality_->held_stone();
  if (held < 0) return DriverResult::Refused("the gripper holds no stone to carry");
  placement_ = reality_->Carry(held, target_mesh_pose, settings_, error_, random_);
  Persist();
  return DriverResult::Ok(placement_.robot_time);
}

DriverResult SimDriver::Place(const Eigen::Isometry3d& target_mesh_pose) {
  (void)target_mesh_pose;  // Carry fixed the commanded pose (target + error)
  if (stop_.load()) return DriverResult::Stopped("stopped by the operator");
  const int held = reality_->held_stone();
  if (held < 0) return DriverResult::Refused("the gripper holds no stone to place");
  const double time_before = placement_.robot_time;
  const bool completed = reality_->Descend(held, settings_, placement_, &stop_);
  Persist();
  DriverResult result = completed ? DriverResult::Ok(placement_.robot_time - time_before)
                                  : DriverResult::Stopped("stopped by the operator while placing");
  result.impact_detected = placement_.impact_detected;
  result.peak_contact_force = placement_.peak_contact_force;
  return result;
}

DriverResult SimDriver::OpenGripper() {
  const int held = reality_->held_stone();
  if (held < 0) return DriverResult::Ok();  // nothing to let go
  reality_->Release(held);
  settling_ = true;
  Persist();
  return DriverResult::Ok();
}

DriverResult SimDriver::CloseGripper() {
  return DriverResult::Refused("the sim gripper closes only on a stone (Pick)");
}

DriverResult SimDriver::WaitForCompletion(double settle_seconds) {
  reality_->Simulate(settle_seconds);
  // The placement's record ends when the released stone settled (as
  // RealityWorld::Place reports it); later waits (the hold) are not its.
  if (settling_ && picked_ >= 0) {
    placement_.settled = reality_->TrueMeshPose(picked_);
    placement_.physics_steps = reality_->steps_taken() - steps_at_pick_;
    settling_ = false;
  }
  Persist();
  return DriverResult::Ok();
}

void SimDriver::Stop() {
  stop_.store(true);
}

void SimDriver::ClearStop() {
  stop_.store(false);
}

void SimDriver::BeginPlacement(int, std::uint64_t error_seed) {
  random_ = planning::CandidateRandom(error_seed);
}

void SimDriver::Persist() const {
  if (state_file_.empty()) return;
  json bodies = json::array();
  for (const physics::BodyState& b : reality_->SaveState().bodies) bodies.push_back(BodyToJson(b));
  json ids = json::array();
  for (const stones::Stone* stone : stones_) ids.push_back(stone->id);
  const json document{{"schema", kSimCellSchema},
                      {"engine", physics::EngineName(reality_->engine())},
                      {"stones", ids},
                      {"bodies", bodies},
                      {"held_stone", reality_->held_stone()},
                      {"pick_counts", pick_counts_},
                      {"steps_at_pick", steps_at_pick_},
                      {"picked", picked_},
                      {"placement_commanded", planning::PoseToJson(placement_.commanded)}};
  // dump() writes doubles with enough digits to read back bit for bit.
  WriteFileAtomically(state_file_, document.dump() + "\n");
}

void SimDriver::Load() {
  const std::string source = state_file_.string();
  std::ifstream in(state_file_);
  if (!in) throw InputError(source + ": cannot read the sim cell's state");
  json document;
  try {
    document = json::parse(in);
  } catch (const json::exception&) {
    throw InputError(source + ": the sim cell's state is not valid JSON");
  }
  try {
    if (document.value("schema", "") != kSimCellSchema) {
      throw InputError(source + ": not a sim cell state (schema " + kSimCellSchema + ")");
    }
    // Cells saved before the engine was recorded ran in Bullet.
    const std::string engine = document.value("engine", std::string("bullet"));
    if (engine != physics::EngineName(reality_->engine())) {
      throw InputError(source + ": the sim cell ran in " + engine + ", this execution in " +
                       physics::EngineName(reality_->engine()));
    }
    std::vector<std::string> ids;
    for (const stones::Stone* stone : stones_) ids.push_back(stone->id);
    if (document.at("stones").get<std::vector<std::string>>() != ids) {
      throw InputError(source + ": the sim cell holds other stones than this execution");
    }
    physics::WorldState state;
    for (const json& b : document.at("bodies")) state.bodies.push_back(BodyFromJson(b));
    reality_->RestoreState(state, document.at("held_stone").get<int>());
    pick_counts_ = document.at("pick_counts").get<std::vector<int>>();
    steps_at_pick_ = document.at("steps_at_pick").get<long long>();
    picked_ = document.at("picked").get<int>();
    placement_.commanded = planning::PoseFromJson(document.at("placement_commanded"), source);
    if (pick_counts_.size() != stones_.size()) {
      throw InputError(source + ": pick_counts has " + std::to_string(pick_counts_.size()) +
                       " entries for " + std::to_string(stones_.size()) + " stones");
    }
  } catch (const json::exception& error) {
    throw InputError(source + ": malformed sim cell state: " + error.what());
  } catch (const std::invalid_argument& error) {
    throw InputError(source + ": " + error.what());
  }
}

}  // namespace cairn::execution
