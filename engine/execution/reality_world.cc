#include "engine/execution/reality_world.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>

#include "engine/core/error.h"
#include "engine/stones/stone.h"

namespace cairn::execution {

using physics::BodyId;

namespace {

std::string Trim(const std::string& text) {
  const auto first = text.find_first_not_of(" \t");
  if (first == std::string::npos) return "";
  return text.substr(first, text.find_last_not_of(" \t") - first + 1);
}

}  // namespace

ModelMismatch ParseModelMismatch(const std::string& text) {
  ModelMismatch mismatch;
  const std::string whole = Trim(text);
  if (whole.empty() || whole == "none" || whole == "0") return mismatch;
  std::stringstream stream(whole);
  std::string item;
  while (std::getline(stream, item, ',')) {
    item = Trim(item);
    const auto equals = item.find('=');
    const std::string key = Trim(item.substr(0, equals));
    if (equals == std::string::npos || (key != "friction" && key != "mass")) {
      throw InputError("--mismatch '" + whole + "': '" + item +
                       "' is not friction=SPREAD or mass=SPREAD");
    }
    const std::string value = Trim(item.substr(equals + 1));
    double spread = 0.0;
    size_t used = 0;
    try {
      spread = std::stod(value, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != value.size() || value.empty() || !(spread >= 0.0 && spread <= 0.9)) {
      throw InputError("--mismatch '" + whole + "': " + key + "=" + value +
                       " is not a relative spread in [0, 0.9]");
    }
    (key == "friction" ? mismatch.friction_spread : mismatch.mass_spread) = spread;
  }
  return mismatch;
}

struct RealityWorld::Impl {
  std::vector<const stones::Stone*> stones;
  std::vector<double> frictions;
  std::vector<double> masses;
  std::vector<Eigen::Vector2d> slots;
  std::vector<Eigen::Isometry3d> planner_frames;  // empty: every one the identity
  std::unique_ptr<physics::RigidWorld> world;
  double time_step = 1.0 / 240.0;
  int held = -1;                        // the stone in the gripper
  std::vector<std::string> part_names;  // the robot's parts: bodies stone_count() onwards

  int StoneCount() const { return static_cast<int>(stones.size()); }
  BodyId PartBody(int part) const {
    if (part < 0 || part >= static_cast<int>(part_names.size())) {
      throw std::out_of_range("RealityWorld: robot part " + std::to_string(part));
    }
    return StoneCount() + part;
  }
  void CheckPartPoses(const std::vector<Eigen::Isometry3d>& poses, const char* what) const {
    if (poses.size() != part_names.size()) {
      throw std::invalid_argument(std::string("RealityWorld::") + what + ": " +
                                  std::to_string(poses.size()) + " poses for " +
                                  std::to_string(part_names.size()) + " robot parts");
    }
  }
  // Highest collision point of the stones but `skip`, m (0 for none).
  double StonesTop(BodyId skip = -1) const {
    double top = 0.0;
    for (BodyId id = 0; id < StoneCount(); ++id) {
      if (id == skip) continue;
      for (const Eigen::Vector3d& p : world->WorldPoints(id)) top = std::max(top, p.z());
    }
    return top;
  }

  // The height the transfer of stone `index` runs at, m: `clearance` above
  // the other stones and the start of the descent (`approach_z`).
  double TransferHeight(BodyId index, double approach_z, double clearance) const {
    return std::max(StonesTop(index), approach_z) + clearance;
  }

  int Steps(double seconds) const {
    return std::max(0, static_cast<int>(std::ceil(seconds / time_step - 1e-9)));
  }
  void Check(int index) const {
    if (index < 0 || index >= static_cast<int>(stones.size())) {
      throw std::out_of_range("RealityWorld: stone index " + std::to_string(index));
    }
  }
  double LowestPoint(BodyId body) const {
    double lowest = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& p : world->WorldPoints(body)) lowest = std::min(lowest, p.z());
    return lowest;
  }
  // Contact force on `body` in the last step: the normal impulses over the step.
  double ContactForce(BodyId body) const {
    double impulse = 0.0;
    for (const physics::Contact& c : world->ContactsOf(body)) impulse += c.impulse;
    return impulse / time_step;
  }
};

int TableSlots(const RealityOptions& options) {
  return std::max(1, options.slot_columns) * 3;
}

Eigen::Matrix3d LyingRotation(const physics::StoneBodyModel& body, double yaw) {
  // Bullet's body frame has the principal axes as columns in ascending
  // moment order after FromStone; the largest is the body z axis.
  return Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
         body.mesh_from_body().linear().transpose();
}

RealityWorld::RealityWorld(const std::vector<const stones::Stone*>& stones,
                           const planning::PlannerParameters& model, const RealityOptions& options)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  const int columns = std::max(1, options.slot_columns);
  if (stones.size() > static_cast<size_t>(TableSlots(options))) {
    throw InputError("reality: " + std::to_string(stones.size()) +
                     " stones do not fit on the table (" + std::to_string(TableSlots(options)) +
                     " slots)");
  }
  planning::CandidateRandom random =
      planning::CandidateRandom::FromKeys({options.seed, 0x7AB1EULL});
  auto factor = [&random](double spread) {
    return spread > 0.0 ? 1.0 + random.Uniform(-spread, spread) : 1.0;
  };
  m.time_step = model.time_step;
  physics::WorldOptions world_options;
  world_options.time_step = model.time_step;
  world_options.collision_margin = model.collision_margin;
  world_options.ground.friction = model.friction * factor(options.mismatch.friction_spread);
  world_options.ground.restitution = model.restitution;
  m.world = physics::MakeWorld(options.engine, world_options);

  double largest = 0.0;
  for (const stones::Stone* stone : stones) {
    if (stone != nullptr) largest = std::max(largest, stone->mesh.Bounds().sizes().maxCoeff());
  }
  const double spacing = largest + options.slot_gap;
  Eigen::Vector2d first_row = options.site + Eigen::Vector2d(0.0, options.site_clearance + largest);
  if (options.tray) {
    const int rows = (static_cast<int>(stones.size()) + columns - 1) / columns;
    first_row = options.tray->min() + Eigen::Vector2d(spacing * 0.5 * columns, spacing * 0.5);
    const Eigen::Vector2d used(spacing * columns, spacing * rows);
    if ((options.tray->min() + used).x() > options.tray->max().x() + 1e-9 ||
        (options.tray->min() + used).y() > options.tray->max().y() + 1e-9) {
      throw InputError("reality: " + std::to_string(stones.size()) + " stones (" +
                       std::to_string(columns) + " per row, " +
                       std::to_string(static_cast<int>(std::lround(spacing * 1e3))) +
                       " mm apart) do not fit the cell's tray");
    }
  }
  for (size_t i = 0; i < stones.size(); ++i) {
    const stones::Stone* stone = stones[i];
    if (stone == nullptr || stone->collision_parts.empty() || !(stone->mass.mass > 0.0)) {
      throw InputError("reality: stone " + (stone ? "'" + stone->id + "'" : std::string("null")) +
                       " has no collision model or no mass");
    }
    // Reality's body: the same shape, its own mass and friction. Scaling the
    // density scales mass and inertia alike and leaves the CoM in place.
    stones::Stone real = *stone;
    const double mass_factor = factor(options.mismatch.mass_spread);
    real.mass.mass *= mass_factor;
    real.mass.density *= mass_factor;
    real.mass.inertia *= mass_factor;
    real.mass.principal_moments *= mass_factor;
    const double friction = model.friction * factor(options.mismatch.friction_spread);
    const auto body_model = physics::StoneBodyModel::FromStone(real, model.collision_margin);
    m.stones.push_back(stone);
    m.frictions.push_back(friction);
    m.masses.push_back(real.mass.mass);

    // Lying on its broad face: the principal axis of largest inertia (the
    // thinnest direction) vertical, a random yaw, dropped at its slot.
    const int column = static_cast<int>(i) % columns;
    const int row = static_cast<int>(i) / columns;
    const Eigen::Vector2d slot =
        first_row + spacing * Eigen::Vector2d(column - 0.5 * (columns - 1), row);
    m.slots.push_back(slot);
    Eigen::Isometry3d mesh_pose = Eigen::Isometry3d::Identity();
    mesh_pose.linear() = LyingRotation(*body_model, random.Uniform(-M_PI, M_PI));
    const BodyId id =
        m.world->AddStone(body_model, mesh_pose, physics::Material{friction, model.restitution});
    // Lift so that the lowest point is drop_height above the table.
    Eigen::Isometry3d placed = m.world->Pose(id);
    placed.translation() = Eigen::Vector3d(slot.x(), slot.y(), 0.0);
    m.world->SetPose(id, placed);
    placed.translation().z() += options.drop_height - m.LowestPoint(id);
    m.world->SetPose(id, placed);
  }
  m.world->Step(m.Steps(options.settle_time));
  for (BodyId id = 0; id < m.world->body_count(); ++id) {
    m.world->SetVelocity(id, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  }
}

RealityWorld::~RealityWorld() = default;

int RealityWorld::stone_count() const {
  return static_cast<int>(impl_->stones.size());
}

physics::Engine RealityWorld::engine() const {
  return impl_->world->engine();
}

const stones::Stone& RealityWorld::stone(int index) const {
  impl_->Check(index);
  return *impl_->stones[static_cast<size_t>(index)];
}

Eigen::Isometry3d RealityWorld::TrueMeshPose(int index) const {
  impl_->Check(index);
  return impl_->world->MeshPose(index);
}

void RealityWorld::SetPlannerFrame(int index, const Eigen::Isometry3d& mesh_in_planner_frame) {
  impl_->Check(index);
  impl_->planner_frames.resize(impl_->stones.size(), Eigen::Isometry3d::Identity());
  impl_->planner_frames[static_cast<size_t>(index)] = mesh_in_planner_frame;
}

Eigen::Isometry3d RealityWorld::PlannerFrame(int index) const {
  impl_->Check(index);
  return impl_->planner_frames.empty() ? Eigen::Isometry3d::Identity()
                                       : impl_->planner_frames[static_cast<size_t>(index)];
}

Eigen::Vector3d RealityWorld::TrueCenterOfMass(int index) const {
  impl_->Check(index);
  return impl_->world->CenterOfMass(index);
}

double RealityWorld::friction(int index) const {
  impl_->Check(index);
  return impl_->frictions[static_cast<size_t>(index)];
}

double RealityWorld::mass(int index) const {
  impl_->Check(index);
  return impl_->masses[static_cast<size_t>(index)];
}

Eigen::Vector2d RealityWorld::TableSlot(int index) const {
  impl_->Check(index);
  return impl_->slots[static_cast<size_t>(index)];
}

double RealityWorld::TopHeight() const {
  return impl_->StonesTop();
}

PlacementExecution RealityWorld::Place(int index, const Eigen::Isometry3d& target_mesh_pose,
                                       const PlacementSettings& settings, const PoseNoise& error,
                                       planning::CandidateRandom& random) {
  impl_->Check(index);
  const long long steps_before = impl_->world->steps_taken();
  Grasp(index);
  PlacementExecution result = Carry(index, target_mesh_pose, settings, error, random);
  Descend(index, settings, result);
  Release(index);
  Simulate(settings.settle_time);
  result.settled = TrueMeshPose(index);
  result.physics_steps = impl_->world->steps_taken() - steps_before;
  return result;
}

void RealityWorld::Grasp(int index) {
  impl_->Check(index);
  // The gripper holds the stone rigidly (immobile: moved by poses, not forces).
  impl_->world->SetMobile(index, false);
  impl_->held = index;
}

PlacementExecution RealityWorld::Carry(int index, const Eigen::Isometry3d& target_mesh_pose,
                                       const PlacementSettings& settings, const PoseNoise& error,
                                       planning::CandidateRandom& random) {
  Impl& m = *impl_;
  m.Check(index);
  physics::RigidWorld& world = *m.world;
  PlacementExecution result;
  result.target = target_mesh_pose * PlannerFrame(index);  // the mesh-file frame's target
  // The gripper's error turns the stone about its centre of mass (where it
  // is held), not about the mesh file's origin.
  result.commanded = PerturbPose(result.target, error, random,
                                 m.stones[static_cast<size_t>(index)]->mass.center_of_mass);
  // Transfer: lift, move over the target, lower to the approach height. Held
  // above everything else, the stone meets nothing, so only the timing is
  // simulated; the stone is put straight at the start of the descent.
  const Eigen::Isometry3d pick = world.MeshPose(index);
  Eigen::Isometry3d approach = result.commanded;
  approach.translation().z() += settings.approach_height;
  const double transfer_z =
      m.TransferHeight(index, approach.translation().z(), settings.transfer_clearance);
  const double lift = std::max(0.0, transfer_z - pick.translation().z());
  const double across = (approach.translation().head<2>() - pick.translation().head<2>()).norm();
  const double lower = std::max(0.0, transfer_z - approach.translation().z());
  result.robot_time = settings.grasp_time + (lift + across + lower) / settings.transfer_speed;
  world.SetMeshPose(index, approach);
  return result;
}

bool RealityWorld::Descend(int index, const PlacementSettings& settings, PlacementExecution& result,
                           const std::atomic<bool>* stop) {
  Impl& m = *impl_;
  m.Check(index);
  physics::RigidWorld& world = *m.world;
  // Descent along −z with the physics running: the stack is mobile and may
  // be pushed; the F/T sensor is the contact force on the carried stone.
  // The table is static like the held stone, so Bullet makes no contact
  // between them: the table is sensed geometrically instead.
  const double descent_length = settings.approach_height - settings.release_height;
  const int descent_steps =
      std::max(1, static_cast<int>(std::ceil(descent_length / settings.descent_step)));
  bool completed = true;
  for (int s = 1; s <= descent_steps; ++s) {
    if (stop != nullptr && stop->load()) {
      completed = false;
      break;
    }
    Eigen::Isometry3d held = result.commanded;
    held.translation().z() +=
        settings.approach_height - descent_length * static_cast<double>(s) / descent_steps;
    world.SetMeshPose(index, held);
    world.Step(1);
    const double force = m.ContactForce(index);
    result.peak_contact_force = std::max(result.peak_contact_force, force);
    if (force > settings.impact_force || m.LowestPoint(index) <= 0.0) {
      result.impact_detected = true;
      break;
    }
  }
  result.robot_time += descent_length * m.time_step / settings.descent_step;
  result.released = world.MeshPose(index);
  result.stopped_above_commanded =
      result.released.translation().z() - result.commanded.translation().z();
  return completed;
}

double RealityWorld::Slip(int index, const Eigen::Isometry3d& target_mesh_pose, double fraction,
                          const PlacementSettings& settings) {
  Impl& m = *impl_;
  m.Check(index);
  physics::RigidWorld& world = *m.world;
  // The transfer as Carry makes it (without the placement error, which does
  // not matter for where a stone falls): lift, then across at transfer_z.
  const Eigen::Isometry3d pick = world.MeshPose(index);
  const Eigen::Isometry3d target = target_mesh_pose * PlannerFrame(index);
  const double transfer_z = m.TransferHeight(
      index, target.translation().z() + settings.approach_height, settings.transfer_clearance);
  const double lift = std::max(0.0, transfer_z - pick.translation().z());
  const Eigen::Vector2d across = target.translation().head<2>() - pick.translation().head<2>();
  Eigen::Isometry3d slipped = pick;
  slipped.translation().head<2>() += fraction * across;
  slipped.translation().z() += lift;
  world.SetMeshPose(index, slipped);
  Release(index);
  Simulate(settings.settle_time);
  return settings.grasp_time + (lift + fraction * across.norm()) / settings.transfer_speed;
}

void RealityWorld::Release(int index) {
  impl_->Check(index);
  // The gripper opens; the stone falls free from rest.
  impl_->world->SetMobile(index, true);
  impl_->world->SetVelocity(index, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  if (impl_->held == index) impl_->held = -1;
}

int RealityWorld::held_stone() const {
  return impl_->held;
}

double RealityWorld::time_step() const {
  return impl_->time_step;
}

long long RealityWorld::steps_taken() const {
  return impl_->world->steps_taken();
}

physics::WorldState RealityWorld::SaveState() const {
  return impl_->world->SaveState();
}

void RealityWorld::RestoreState(const physics::WorldState& state, int held_stone) {
  if (held_stone >= 0) impl_->Check(held_stone);
  impl_->world->RestoreState(state);
  impl_->held = held_stone;
}

void RealityWorld::Simulate(double seconds) {
  impl_->world->Step(impl_->Steps(seconds));
}

std::vector<int> RealityWorld::Touching(int index) const {
  impl_->Check(index);
  std::set<int> touching;
  for (const physics::Contact& c : impl_->world->ContactsOf(index)) {
    const int other = c.body_a == index ? c.body_b : c.body_a;
    if (other >= impl_->StoneCount()) continue;  // a robot part
    touching.insert(other == physics::kPlinth ? physics::kGround : other);
  }
  return {touching.begin(), touching.end()};
}

double RealityWorld::KineticEnergy() const {
  return impl_->world->KineticEnergy();
}

void RealityWorld::AddRobotParts(const std::vector<RobotPart>& parts,
                                 const std::vector<Eigen::Isometry3d>& poses) {
  Impl& m = *impl_;
  if (!m.part_names.empty()) throw std::invalid_argument("RealityWorld: robot parts added twice");
  if (parts.size() != poses.size()) {
    throw std::invalid_argument("RealityWorld::AddRobotParts: " + std::to_string(poses.size()) +
                                " poses for " + std::to_string(parts.size()) + " parts");
  }
  for (size_t i = 0; i < parts.size(); ++i) {
    const RobotPart& part = parts[i];
    if (part.hull_points.size() < 4) {
      throw std::invalid_argument("RealityWorld::AddRobotParts: part '" + part.name +
                                  "' has fewer than 4 hull points");
    }
    // A body model needs a mass; an immobile body never uses it (nothing
    // can push it), so a nominal one about the hull's centroid will do.
    stones::Stone solid;
    solid.id = part.name;
    solid.collision_parts = {stones::ConvexPart{part.hull_points}};
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& p : part.hull_points) centroid += p;
    solid.mass.mass = 1.0;
    solid.mass.center_of_mass = centroid / static_cast<double>(part.hull_points.size());
    solid.mass.principal_moments = Eigen::Vector3d::Constant(0.01);
    solid.mass.principal_axes = Eigen::Matrix3d::Identity();
    const auto model =
        physics::StoneBodyModel::FromStone(solid, m.world->options().collision_margin);
    // Aluminium and steel on stone: no better known than the table's.
    const BodyId id =
        m.world->AddStone(model, poses[i], physics::Material{m.world->options().ground.friction});
    m.world->SetMobile(id, false);
    m.part_names.push_back(part.name);
  }
}

int RealityWorld::robot_part_count() const {
  return static_cast<int>(impl_->part_names.size());
}

void RealityWorld::PoseRobotParts(const std::vector<Eigen::Isometry3d>& poses) {
  Impl& m = *impl_;
  m.CheckPartPoses(poses, "PoseRobotParts");
  for (int part = 0; part < robot_part_count(); ++part) {
    m.world->SetMeshPose(m.PartBody(part), poses[static_cast<size_t>(part)]);
  }
}

Eigen::Isometry3d RealityWorld::RobotPartPose(int part) const {
  return impl_->world->MeshPose(impl_->PartBody(part));
}

RobotSweep RealityWorld::SweepRobot(const std::vector<RobotStep>& steps, double stop_force) {
  Impl& m = *impl_;
  physics::RigidWorld& world = *m.world;
  RobotSweep sweep;
  for (const RobotStep& step : steps) {
    m.CheckPartPoses(step.parts, "SweepRobot");
    if (step.held && m.held < 0) {
      throw std::invalid_argument("RealityWorld::SweepRobot: a held pose with no stone held");
    }
    for (int part = 0; part < robot_part_count(); ++part) {
      world.SetMeshPose(m.PartBody(part), step.parts[static_cast<size_t>(part)]);
    }
    if (step.held) world.SetMeshPose(m.held, *step.held);
    world.Step(1);
    ++sweep.steps;
    // The force on the robot: every contact of a part, or of the held stone,
    // with a stone (immobile bodies make no contacts with each other).
    double force = 0.0;
    double largest = 0.0;
    std::string part_name;
    int pressed = -1;
    auto feel = [&](BodyId body, const std::string& name) {
      for (const physics::Contact& c : world.ContactsOf(body)) {
        const BodyId other = c.body_a == body ? c.body_b : c.body_a;
        if (other < 0 || other >= m.StoneCount()) continue;
        const double f = c.impulse / m.time_step;
        force += f;
        if (f > largest) {
          largest = f;
          part_name = name;
          pressed = other;
        }
      }
    };
    for (int part = 0; part < robot_part_count(); ++part) {
      feel(m.PartBody(part), m.part_names[static_cast<size_t>(part)]);
    }
    if (m.held >= 0) feel(m.held, m.stones[static_cast<size_t>(m.held)]->id);
    if (force > sweep.peak_force) {
      sweep.peak_force = force;
      sweep.part = part_name;
      sweep.stone = pressed;
    }
    if (force > stop_force) {
      sweep.stopped = true;
      break;
    }
  }
  return sweep;
}

}  // namespace cairn::execution
