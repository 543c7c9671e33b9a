#include "engine/execution/sim_driver.h"

#include <nlohmann/json.hpp>

#include "engine/core/atomic_file.h"
#include "engine/core/error.h"
#include "engine/core/json_text.h"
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
  if (protective_stop_) state.faults.push_back("protective stop");
  return state;
}

DriverResult SimDriver::Pick(int stone, const Eigen::Isometry3d& measured_mesh_pose) {
  (void)measured_mesh_pose;  // the sim gripper finds the stone where it truly lies
  if (stop_.load()) return DriverResult::Stopped("stopped by the operator");
  if (!connected_) return DriverResult::Refused("the sim robot is not connected");
  if (protective_stop_) return DriverResult::Stopped("the robot is in a protective stop");
  if (stone < 0 || stone >= reality_->stone_count()) {
    return DriverResult::Refused("no stone " + std::to_string(stone) + " in the cell");
  }
  if (reality_->held_stone() >= 0) {
    return DriverResult::Refused("the gripper already holds " +
                                 reality_->stone(reality_->held_stone()).id);
  }
  if (DriverResult stopped = InjectedStop(0); !stopped.ok()) return stopped;
  if (DueFault(CellFault::kGraspFails, 0) != nullptr) {
    return DriverResult::Fault("the gripper closed empty on " + reality_->stone(stone).id +
                               ": no object detected");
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
  if (!connected_) return DriverResult::Refused("the sim robot is not connected");
  if (protective_stop_) return DriverResult::Stopped("the robot is in a protective stop");
  const int held = reality_->held_stone();
  if (held < 0) return DriverResult::Refused("the gripper holds no stone to carry");
  if (DriverResult stopped = InjectedStop(1); !stopped.ok()) return stopped;
  if (const FaultInjection* slip = DueFault(CellFault::kSlip, 1)) {
    planning::CandidateRandom where = planning::CandidateRandom::FromKeys({slip->seed, 0x5119ULL});
    const double robot_time =
        reality_->Slip(held, target_mesh_pose, where.Uniform(0.15, 0.35), settings_);
    Persist();
    DriverResult result = DriverResult::Fault(
        "the stone slipped out of the gripper during the carry: " + reality_->stone(held).id +
        " fell");
    result.robot_time = robot_time;
    return result;
  }
  placement_ = reality_->Carry(held, target_mesh_pose, settings_, error_, random_);
  Persist();
  return DriverResult::Ok(placement_.robot_time);
}

DriverResult SimDriver::Place(const Eigen::Isometry3d& target_mesh_pose) {
  (void)target_mesh_pose;  // Carry fixed the commanded pose (target + error)
  if (stop_.load()) return DriverResult::Stopped("stopped by the operator");
  if (!connected_) return DriverResult::Refused("the sim robot is not connected");
  if (protective_stop_) return DriverResult::Stopped("the robot is in a protective stop");
  const int held = reality_->held_stone();
  if (held < 0) return DriverResult::Refused("the gripper holds no stone to place");
  if (DriverResult stopped = InjectedStop(2); !stopped.ok()) return stopped;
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
  protective_stop_ = false;  // the operator's resume is the unlock
}

void SimDriver::BeginPlacement(int step, std::uint64_t error_seed) {
  step_ = step;
  random_ = planning::CandidateRandom(error_seed);
}

void SimDriver::InjectFaults(std::vector<FaultInjection> faults) {
  faults_.clear();
  for (const FaultInjection& f : faults) {
    if (!IsSensorFault(f.kind)) faults_.push_back(f);
  }
  fault_fired_.assign(faults_.size(), false);
}

// The injected fault of `kind` due now, at motion call `call` (0 pick, 1
// carry, 2 place) of the current placement, marked as happened; or null.
// Stops and drops hit the call drawn from their seed; the others hit their
// own call.
const FaultInjection* SimDriver::DueFault(CellFault kind, int call) {
  for (size_t i = 0; i < faults_.size(); ++i) {
    const FaultInjection& f = faults_[i];
    if (fault_fired_[i] || f.kind != kind || f.placement != step_) continue;
    if (kind == CellFault::kProtectiveStop || kind == CellFault::kConnectionDrop) {
      const int drawn =
          static_cast<int>(planning::CandidateRandom::FromKeys({f.seed, 0x570BULL}).NextBits() % 3);
      if (drawn != call) continue;
    }
    fault_fired_[i] = true;
    return &f;
  }
  return nullptr;
}

DriverResult SimDriver::InjectedStop(int call) {
  static const char* const kCalls[] = {"pick", "carry", "place"};
  if (DueFault(CellFault::kProtectiveStop, call) != nullptr) {
    protective_stop_ = true;
    return DriverResult::Stopped(std::string("protective stop before the ") + kCalls[call] +
                                 ": the robot's safety stopped it; inspect the cell, then resume");
  }
  if (DueFault(CellFault::kConnectionDrop, call) != nullptr) {
    connected_ = false;
    return DriverResult::Stopped(std::string("connection lost before the ") + kCalls[call] +
                                 ": the robot holds still; resume reconnects");
  }
  return DriverResult::Ok();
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
  const json document = ParseJson(ReadFile(state_file_), source);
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
    reality_->RestoreState(state, WholeNumber(document.at("held_stone")));
    pick_counts_.clear();
    for (const json& count : document.at("pick_counts")) pick_counts_.push_back(WholeNumber(count));
    if (!document.at("steps_at_pick").is_number_integer()) {
      throw InputError(source + ": malformed sim cell state: steps_at_pick is not a whole number");
    }
    steps_at_pick_ = document.at("steps_at_pick").get<long long>();
    picked_ = WholeNumber(document.at("picked"));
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
