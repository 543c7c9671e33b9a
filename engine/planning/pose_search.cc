#include "engine/planning/pose_search.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <set>
#include <stdexcept>

#include "engine/analysis/verdict.h"
#include "engine/core/error.h"
#include "engine/planning/parallel.h"
#include "engine/planning/random.h"
#include "engine/planning/seating.h"
#include "engine/stones/stone.h"

namespace cairn::planning {

using physics::BodyId;
using physics::World;

namespace {

// How far (in multiples of the verdict's limits) a stone may seat itself
// while the stack settles after a placement.
constexpr double kSettleTolerance = 3.0;

// The thrust line: gravity's direction. `kUp` is against it.
const Eigen::Vector3d kThrust(0.0, 0.0, -1.0);
const Eigen::Vector3d kUp(0.0, 0.0, 1.0);

physics::BodyState StateAt(const physics::BodyState& base, const Eigen::Isometry3d& body_pose) {
  physics::BodyState s = base;
  const Eigen::Matrix3d r = body_pose.rotation();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) s.transform[3 * i + j] = r(i, j);
    s.transform[9 + i] = body_pose.translation()[i];
    s.linear_velocity[i] = 0.0;
    s.angular_velocity[i] = 0.0;
  }
  return s;
}

double Tilt(const Eigen::Vector3d& normal) {
  return std::acos(std::clamp(std::abs(normal.dot(kUp)), 0.0, 1.0));
}

Eigen::Vector3d Horizontal(const Eigen::Vector3d& v) {
  return v - v.dot(kUp) * kUp;
}

// Angle from x (rad, modulo π) of the direction in which `points` spread most
// horizontally.
double MajorHorizontalAxis(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& q : points) mean += q.head<2>();
  mean /= std::max<double>(1.0, static_cast<double>(points.size()));
  double xx = 0.0, yy = 0.0, xy = 0.0;
  for (const auto& q : points) {
    const Eigen::Vector2d d = q.head<2>() - mean;
    xx += d.x() * d.x();
    yy += d.y() * d.y();
    xy += d.x() * d.y();
  }
  return 0.5 * std::atan2(2.0 * xy, xx - yy);
}

Eigen::Isometry3d RotateAboutPoint(const Eigen::Isometry3d& pose, const Eigen::Vector3d& axis,
                                   double angle, const Eigen::Vector3d& point) {
  if (angle == 0.0 || axis.squaredNorm() == 0.0) return pose;
  Eigen::Isometry3d rotation = Eigen::Isometry3d::Identity();
  rotation.linear() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  Eigen::Isometry3d about = Eigen::Isometry3d::Identity();
  about.translation() = point;
  Eigen::Isometry3d result = about * rotation * about.inverse() * pose;
  // Keep the rotation orthonormal after many compositions.
  result.linear() = Eigen::Quaterniond(result.rotation()).normalized().toRotationMatrix();
  return result;
}

}  // namespace

const char* ToString(Rejection rejection) {
  switch (rejection) {
    case Rejection::kNone:
      return "none";
    case Rejection::kComOutsideSupportBelow:
      return "com_outside_support_below";
    case Rejection::kComOutsideOwnSupport:
      return "com_outside_own_support";
    case Rejection::kNoContact:
      return "no_contact";
    case Rejection::kKineticEnergy:
      return "kinetic_energy";
    case Rejection::kSmallSupport:
      return "small_support";
    case Rejection::kTouchesOther:
      return "touches_other";
    case Rejection::kFallsOff:
      return "falls_off";
    case Rejection::kTooFewSupports:
      return "too_few_supports";
    case Rejection::kOutsideStructure:
      return "outside_structure";
    case Rejection::kNotInEquilibrium:
      return "not_in_equilibrium";
  }
  return "none";
}

std::vector<int> SupportsOf(const StackState& stack, size_t index) {
  const StackStone& stone = stack.stones.at(index);
  if (!stone.rests_on.empty()) return stone.rests_on;
  return {index == 0 ? physics::kGround : static_cast<int>(index) - 1};
}

bool IsSingleFile(const StackState& stack) {
  for (size_t i = 0; i < stack.stones.size(); ++i) {
    const std::vector<int> supports = SupportsOf(stack, i);
    if (supports.size() != 1 || supports.front() != (i == 0 ? physics::kGround : int(i) - 1))
      return false;
  }
  return true;
}

// -------------------------------------------------------------- context ----

PlanningContext::PlanningContext(std::vector<const stones::Stone*> pool,
                                 const PlannerParameters& parameters)
    : pool_(std::move(pool)), parameters_(parameters) {
  parameters_.Validate();
  for (const stones::Stone* stone : pool_) {
    if (stone == nullptr) throw InputError("planning: null stone in the pool");
    if (stone->status == stones::StoneStatus::kRefused) {
      throw InputError("stone '" + stone->id + "': refused by the library (" + stone->refusal +
                       ")");
    }
    try {
      models_.push_back(physics::StoneBodyModel::FromStone(*stone, parameters_.collision_margin));
    } catch (const std::invalid_argument& error) {
      throw InputError(std::string(error.what()));
    }
  }
  // The "detected" orientations of each stone: how it can lie at rest on
  // flat ground (the paper starts from the orientation the camera saw the
  // stone lying in). Dropped onto each of its six principal directions and
  // settled; distinct rests kept, lowest centre of mass (most stable) first.
  // Stones are independent, so they settle in parallel, each in its own world.
  resting_.resize(models_.size());
  tbb::parallel_for(size_t{0}, models_.size(), [&](size_t i) {
    struct Rest {
      Eigen::Matrix3d rotation;
      Eigen::Vector3d down_in_body;
      double height;
    };
    std::vector<Rest> rests;
    for (int face = 0; face < 6; ++face) {
      // Body frame turned so that body axis face/2 points down (sign by parity).
      Eigen::Matrix3d start = Eigen::Matrix3d::Identity();
      if (face / 2 == 0)
        start = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
      if (face / 2 == 1)
        start = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
      if (face % 2 == 1)
        start = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix() * start;
      World world(world_options());
      double lowest = 0.0;
      for (const auto& b : models_[i]->body_points()) lowest = std::min(lowest, (start * b).z());
      Eigen::Isometry3d body = Eigen::Isometry3d::Identity();
      body.linear() = start;
      body.translation() = Eigen::Vector3d(0, 0, -lowest + 0.002);
      const BodyId id =
          world.AddStone(models_[i], body * models_[i]->mesh_from_body().inverse(), material());
      int calm = 0;
      for (int step = 0; step < 720 && calm < 24; ++step) {
        world.Step(1);
        calm = world.KineticEnergy(id) < 1e-6 ? calm + 1 : 0;
      }
      const Eigen::Isometry3d rest_pose = world.Pose(id);
      // Keep the tilt, drop the yaw the settling happened to add.
      const Eigen::Matrix3d rest = rest_pose.rotation();
      const double yaw = std::atan2(rest(1, 0), rest(0, 0));
      const Eigen::Matrix3d rotation =
          Eigen::AngleAxisd(-yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * rest;
      const Eigen::Vector3d down = rotation.transpose() * Eigen::Vector3d(0, 0, -1);
      bool known = false;
      for (const Rest& r : rests) known = known || r.down_in_body.dot(down) > std::cos(0.35);
      if (!known) rests.push_back(Rest{rotation, down, rest_pose.translation().z()});
    }
    std::stable_sort(rests.begin(), rests.end(),
                     [](const Rest& a, const Rest& b) { return a.height < b.height; });
    const size_t keep = std::min(rests.size(), static_cast<size_t>(parameters_.rest_orientations));
    for (size_t k = 0; k < keep; ++k) resting_[i].push_back(rests[k].rotation);
  });
}

physics::WorldOptions PlanningContext::world_options() const {
  physics::WorldOptions options;
  options.time_step = parameters_.time_step;
  options.collision_margin = parameters_.collision_margin;
  options.ground.friction = parameters_.friction;
  options.ground.restitution = parameters_.restitution;
  return options;
}

physics::Material PlanningContext::material() const {
  return physics::Material{parameters_.friction, parameters_.restitution};
}

namespace {

// Adds the stack's stones to `world` (ids 0..n-1, in stack order).
void AddStack(physics::RigidWorld& world, const PlanningContext& context, const StackState& stack) {
  for (const StackStone& s : stack.stones) {
    world.AddStone(context.model(s.pool_index), s.mesh_pose, context.material());
  }
}

}  // namespace

// ------------------------------------------------------------ evaluator ----

struct PoseEvaluator::Impl {
  const PlanningContext& context;
  const PlannerParameters& p;
  const StackState& stack;
  int stone_index;
  const StepTarget* target;  // null or inactive: a tower's step
  World world;
  BodyId candidate = 0;
  BodyId below = physics::kGround;
  // A structure's step: every stack stone may carry the candidate, and the
  // ground when the target allows it (a first course). A tower's: `below`.
  std::set<BodyId> supports;
  physics::WorldState base;  // stack immobile, candidate mobile (pose overwritten per search)
  geometry::SupportPolygon support_below;  // S_j (area 0 for the ground: no check)
  bool check_support_below = false;
  Eigen::Vector3d base_point = Eigen::Vector3d::Zero();  // C_j
  Eigen::Vector3d base_normal = kUp;                     // n_j
  Eigen::Vector3d below_com = Eigen::Vector3d::Zero();
  Eigen::Vector3d drop_point = Eigen::Vector3d::Zero();  // where new stones are dropped over
  bool has_plateau_axis = false;         // the top below has a long horizontal axis …
  double plateau_axis = 0.0;             // … at this angle from x (rad)
  Eigen::Vector3d plateau_normal = kUp;  // and this normal
  double stack_top = 0.0;                // highest stack point above C_j along n_j
  double radius = 0.0;                   // largest distance of a collision point from the CoM
  int evaluations = 0;

  Impl(const PlanningContext& c, const StackState& s, int index, const StepTarget* t)
      : context(c),
        p(c.parameters()),
        stack(s),
        stone_index(index),
        target(t != nullptr && t->active ? t : nullptr),
        world(c.world_options()) {
    if (index < 0 || index >= c.pool_size()) {
      throw std::out_of_range("PoseEvaluator: stone index " + std::to_string(index));
    }
    AddStack(world, context, stack);
    for (BodyId id = 0; id < world.body_count(); ++id) world.SetMobile(id, false);
    candidate =
        world.AddStone(context.model(index), Eigen::Isometry3d::Identity(), context.material());
    base = world.SaveState();
    for (const auto& point : context.model(index)->body_points()) {
      radius = std::max(radius, point.norm());
    }
    if (target != nullptr) {
      AimAtTarget();
    } else if (!stack.stones.empty()) {
      const StackStone& top = stack.stones.back();
      below = static_cast<BodyId>(stack.stones.size() - 1);
      support_below = top.support;
      check_support_below = support_below.area > 0.0;
      base_point = top.support.centroid;
      base_normal = top.support.normal;
      below_com = world.CenterOfMass(below);
      // Dropped over the centre of mass of the stone below, on the thrust
      // line through the stack, rather than over C_j, the centroid of its
      // support: a leaning stone's top is not above its bottom, and a load
      // off its centre of mass tips it.
      const geometry::SupportPolygon plateau = TopPlateau(world.WorldPoints(below));
      drop_point = below_com - (below_com - base_point).dot(base_normal) * base_normal;
      if (plateau.area > 0.0) {
        plateau_axis = MajorHorizontalAxis(plateau.points);
        if (p.align_to_top != 0) plateau_normal = plateau.normal;
        has_plateau_axis = true;
      }
    }
    if (target == nullptr) supports.insert(below);
    // A structure's stone drops from above what is under it, not from above
    // the structure's highest point elsewhere.
    const double reach = target == nullptr ? std::numeric_limits<double>::infinity()
                                           : radius + 2.0 * p.placement_spread + 0.02;
    stack_top = 0.0;
    for (BodyId id = 0; id < candidate; ++id) {
      for (const auto& q : world.WorldPoints(id)) {
        if (Horizontal(q - drop_point).norm() > reach) continue;
        stack_top = std::max(stack_top, (q - base_point).dot(base_normal));
      }
    }
  }

  // A structure's step: dropped over the target, its long axis along the
  // structure's, onto whatever is below there (flat ground's normal: the
  // structure's stones are not tipped to a top that is not there).
  void AimAtTarget() {
    for (BodyId id = 0; id < static_cast<BodyId>(stack.stones.size()); ++id) supports.insert(id);
    if (target->on_ground) supports.insert(physics::kGround);
    const Eigen::Vector3d along(std::cos(target->axis), std::sin(target->axis), 0.0);
    Eigen::Vector3d centre(target->point.x(), target->point.y(), 0.0);
    if (target->anchor == StepTarget::Anchor::kTrailingEnd) {
      // Lying along the axis in its first rest, the stone's CoM is this far
      // ahead of its trailing end.
      std::vector<Eigen::Vector3d> points;
      const Eigen::Matrix3d& rest = context.resting_rotation(stone_index);
      for (const auto& b : context.model(stone_index)->body_points()) points.push_back(rest * b);
      const double turn = target->axis - MajorHorizontalAxis(points);
      double trailing = 0.0;
      for (const auto& q : points) {
        trailing = std::min(trailing, (Eigen::AngleAxisd(turn, kUp) * q).dot(along));
      }
      centre -= trailing * along;
    }
    base_point = centre;
    drop_point = centre;
    below_com = centre;  // the distance term: how far from where the structure wants it
    has_plateau_axis = true;
    plateau_axis = target->axis;
  }

  // What the candidate may touch: its supports (counted), nothing else. A
  // structure's stone that touches the ground where it may not has fallen
  // off it.
  Rejection CountContacts(std::set<BodyId>& touched) const {
    for (const physics::Contact& c : world.ContactsOf(candidate)) {
      const BodyId other = c.body_a == candidate ? c.body_b : c.body_a;
      if (supports.count(other) != 0) {
        touched.insert(other);
      } else {
        return other < 0 ? Rejection::kFallsOff : Rejection::kTouchesOther;
      }
    }
    return Rejection::kNone;
  }

  // The candidate's collision hull, at its current pose, inside the
  // target's envelope (none: anywhere).
  bool InsideEnvelope() const {
    if (target == nullptr || target->envelope.isEmpty()) return true;
    for (const auto& q : world.WorldPoints(candidate)) {
      if (!target->envelope.contains(q)) return false;
    }
    return true;
  }

  geometry::SupportPolygon TopPlateau(const std::vector<Eigen::Vector3d>& points) const {
    return geometry::ComputeTopPlateau(points, p.top_band, p.top_max_tilt,
                                       p.contact_merge_distance);
  }

  // Alg. 1's check, made exact for a stack: for every support polygon S_k in
  // the stack (stone k on what is below it), the combined centre of mass of
  // stone k, everything above it and the candidate must project inside S_k.
  // For the top stone alone this is the paper's "P_i' inside S_j", with
  // stone j's own weight included.
  bool LoadsStayOnSupports() const {
    Eigen::Vector3d moment = world.Mass(candidate) * world.CenterOfMass(candidate);
    double mass = world.Mass(candidate);
    for (BodyId k = candidate - 1; k >= 0; --k) {
      moment += world.Mass(k) * world.CenterOfMass(k);
      mass += world.Mass(k);
      const geometry::SupportPolygon& support = stack.stones[static_cast<size_t>(k)].support;
      if (support.area > 0.0 && !support.ContainsProjection(moment / mass, kThrust)) return false;
    }
    return true;
  }

  // At rest on the immobile stack: would the stack hold it? A tower checks
  // the chain of supports (Alg. 1); a structure's stone must stay inside
  // the envelope and bear on enough of it — whether the structure carries
  // it is the equilibrium's question once it is verified (no chain to
  // follow when stones bear on several).
  Rejection AtRestCheck() const {
    if (target == nullptr)
      return LoadsStayOnSupports() ? Rejection::kNone : Rejection::kComOutsideSupportBelow;
    if (!InsideEnvelope()) return Rejection::kOutsideStructure;
    std::set<BodyId> touched;
    const Rejection touches = CountContacts(touched);
    if (touches != Rejection::kNone) return touches;
    return CountedSupports(touched) < target->min_supports ? Rejection::kTooFewSupports
                                                           : Rejection::kNone;
  }

  // How many of `touched` count towards the target's min_supports.
  int CountedSupports(const std::set<BodyId>& touched) const {
    if (target->counted_supports.empty()) return static_cast<int>(touched.size());
    int counted = 0;
    for (const int body : target->counted_supports) counted += touched.count(body) != 0;
    return counted;
  }

  // The CoM position that puts the candidate, in orientation `rotation`,
  // `clearance` above the stack along n_j over `point`.
  Eigen::Isometry3d DropPose(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& point) const {
    double lowest = 0.0;
    for (const auto& b : context.model(stone_index)->body_points()) {
      lowest = std::min(lowest, (rotation * b).dot(base_normal));
    }
    Eigen::Isometry3d body = Eigen::Isometry3d::Identity();
    body.linear() = rotation;
    const double above = stack_top - (point - base_point).dot(base_normal);
    body.translation() = point + base_normal * (above - lowest + p.clearance);
    return body;
  }

  CandidateOutcome Evaluate(const Eigen::Isometry3d& initial_body_pose) {
    ++evaluations;
    CandidateOutcome out;
    out.stone_index = stone_index;
    const long long steps_before = world.steps_taken();

    // ---- Alg. 1: valid pose search, stack immobile ----
    physics::WorldState start = base;
    start.bodies[static_cast<size_t>(candidate)] =
        StateAt(base.bodies[static_cast<size_t>(candidate)], initial_body_pose);
    world.RestoreState(start);
    const double weight_free_force = p.attraction_force;
    world.SetAppliedForce(candidate, weight_free_force * kThrust);
    world.SetDamping(candidate, p.search_damping, p.search_damping);
    Rejection rejection = Rejection::kNoContact;
    int contacts_below = 0;
    int calm_steps = 0;
    for (int step = 0; step < p.max_search_steps; ++step) {
      world.Step(1);
      contacts_below = 0;
      Rejection touches = Rejection::kNone;
      for (const physics::Contact& c : world.ContactsOf(candidate)) {
        const BodyId other = c.body_a == candidate ? c.body_b : c.body_a;
        if (supports.count(other) != 0) {
          ++contacts_below;
        } else if (touches == Rejection::kNone) {
          touches = other < 0 ? Rejection::kFallsOff : Rejection::kTouchesOther;
        }
      }
      if (touches != Rejection::kNone) {
        rejection = touches;
        break;
      }
      // Valid once it bears on the stone below with min_contacts points and
      // has (nearly) stopped: a stone still tipping over when its third
      // contact appears gets the chance to come to rest, or to fail.
      // A stone rocking passes through zero speed at each turn, so it must
      // stay calm for stable_steps consecutive steps.
      if (contacts_below >= p.min_contacts) {
        if (world.KineticEnergy(candidate) < p.stable_kinetic_energy) {
          if (++calm_steps >= p.stable_steps) {
            rejection = AtRestCheck();
            break;
          }
        } else {
          calm_steps = 0;
        }
        rejection = Rejection::kKineticEnergy;  // unless it settles in time
      } else {
        calm_steps = 0;
      }
    }
    out.mesh_pose = world.MeshPose(candidate);
    out.center_of_mass = world.CenterOfMass(candidate);
    double top_error = 0.0;  // a structure's course: the stone's top from its line
    if (target != nullptr && std::isfinite(target->top)) {
      double highest = -std::numeric_limits<double>::infinity();
      for (const auto& q : world.WorldPoints(candidate)) highest = std::max(highest, q.z());
      top_error = highest - target->top;
    }
    out.contact_count = contacts_below;
    if (rejection != Rejection::kNone) {
      out.rejection = rejection;
      out.simulation_steps = world.steps_taken() - steps_before;
      return out;
    }

    // ---- Alg. 2: cost, stack mobile, contacts over cost_steps ----
    const physics::WorldState valid = world.SaveState();
    world.SetAllMobile(true);
    world.ClearAppliedForces();  // the real stone feels gravity only
    world.SetDamping(candidate, 0.0, 0.0);
    std::vector<Eigen::Vector3d> points;
    Rejection touches = Rejection::kNone;
    std::set<BodyId> bearing;  // what it bore on over the cost steps
    for (int step = 0; step < p.cost_steps; ++step) {
      world.Step(1);
      if (touches == Rejection::kNone) touches = CountContacts(bearing);
      for (BodyId support : supports) {
        const std::vector<Eigen::Vector3d> region =
            world.ContactRegion(candidate, support, p.contact_band);
        points.insert(points.end(), region.begin(), region.end());
      }
    }
    if (target != nullptr) out.rests_on.assign(bearing.begin(), bearing.end());
    const double energy = world.KineticEnergy();
    const Eigen::Vector3d com_after = world.CenterOfMass(candidate);
    world.RestoreState(valid);  // every pose back, caches cleared
    out.simulation_steps = world.steps_taken() - steps_before;

    out.support = geometry::ComputeSupportPolygon(points, p.contact_merge_distance);
    CostBreakdown& cost = out.cost;
    cost.support_area = out.support.area;
    cost.kinetic_energy = energy;
    cost.com_distance = std::hypot(Horizontal(out.center_of_mass - below_com).norm(), top_error);
    cost.normal_tilt = Tilt(out.support.normal);
    if (touches != Rejection::kNone) {
      out.rejection = touches;
      return out;
    }
    if (!(out.support.area >= p.min_support_area) || out.support.area <= 0.0) {
      out.rejection = Rejection::kSmallSupport;
      return out;
    }
    if (!out.support.ContainsProjection(out.center_of_mass, kThrust) ||
        !out.support.ContainsProjection(com_after, kThrust)) {
      out.rejection = Rejection::kComOutsideOwnSupport;
      return out;
    }
    if (target != nullptr && CountedSupports(bearing) < target->min_supports) {
      out.rejection = Rejection::kTooFewSupports;
      return out;
    }
    cost.area_term = p.area_scale / cost.support_area;
    cost.energy_term = cost.kinetic_energy / p.energy_scale;
    cost.distance_term = cost.com_distance / p.distance_scale;
    cost.normal_term = cost.normal_tilt / p.angle_scale;
    cost.total = WeightedTotal(cost, p);  // mass and top terms still 0: added below
    out.valid = true;
    return out;
  }

  // Perturbs a valid body pose in the thrust-line frame at C_j (x, y
  // horizontal, z along the normal) and lifts it clear of its contacts.
  Eigen::Isometry3d Perturb(const Eigen::Isometry3d& body, const Eigen::Vector2d& shift,
                            const Eigen::Vector3d& rotation_vector) const {
    const double angle = rotation_vector.norm();
    Eigen::Isometry3d moved = RotateAboutPoint(body, rotation_vector, angle, body.translation());
    const Eigen::Vector3d x = Horizontal(Eigen::Vector3d::UnitX()).normalized();
    const Eigen::Vector3d y = kUp.cross(x);
    const double lift = p.descent_z_const + radius * std::sin(std::min(angle, M_PI / 2));
    moved.translation() += shift.x() * x + shift.y() * y + lift * base_normal;
    return moved;
  }

  Eigen::Isometry3d BodyPose(const CandidateOutcome& o) const {
    return o.mesh_pose * context.model(stone_index)->mesh_from_body();
  }

  // Eq. 4–7: finite-difference gradient of the cost over (r_x, r_y, q_x,
  // q_y, q_z), a step of ε_r and ε_q against it, a new valid pose search from
  // the stepped pose; repeat while the cost improves by at least γ.
  CandidateOutcome Descend(CandidateOutcome current) {
    const double dr = p.gradient_position_delta;
    const double dq = p.gradient_rotation_delta;
    long long steps = current.simulation_steps;
    for (int iteration = 0; iteration < p.descent_max_iterations; ++iteration) {
      const Eigen::Isometry3d body = BodyPose(current);
      const double f = current.cost.total;
      double gradient[5];
      for (int k = 0; k < 5; ++k) {
        Eigen::Vector2d shift = Eigen::Vector2d::Zero();
        Eigen::Vector3d rotation = Eigen::Vector3d::Zero();
        double delta = dr;
        if (k < 2) {
          shift[k] = dr;
        } else {
          rotation[k - 2] = dq;
          delta = dq;
        }
        const CandidateOutcome probe = Evaluate(Perturb(body, shift, rotation));
        steps += probe.simulation_steps;
        // An infeasible neighbour counts as a cost one unit higher: the
        // descent moves away from it.
        const double fk = probe.valid ? probe.cost.total : f + 1.0;
        gradient[k] = (fk - f) / delta;
      }
      Eigen::Vector2d g_r(gradient[0], gradient[1]);
      Eigen::Vector3d g_q(gradient[2], gradient[3], gradient[4]);
      if (g_r.norm() == 0.0 && g_q.norm() == 0.0) break;
      const Eigen::Vector2d step_r =
          g_r.norm() > 0.0 ? Eigen::Vector2d(-p.descent_position_step * g_r.normalized())
                           : Eigen::Vector2d::Zero();
      const Eigen::Vector3d step_q =
          g_q.norm() > 0.0 ? Eigen::Vector3d(-p.descent_rotation_step * g_q.normalized())
                           : Eigen::Vector3d::Zero();
      CandidateOutcome next = Evaluate(Perturb(body, step_r, step_q));
      steps += next.simulation_steps;
      if (!next.valid || !(next.cost.total < f - p.descent_min_improvement)) break;
      next.descent_iterations = iteration + 1;
      current = next;
    }
    current.simulation_steps = steps;
    return current;
  }
};

PoseEvaluator::PoseEvaluator(const PlanningContext& context, const StackState& stack,
                             int stone_index, const StepTarget* target)
    : impl_(std::make_unique<Impl>(context, stack, stone_index, target)) {}
PoseEvaluator::~PoseEvaluator() = default;

Eigen::Isometry3d PoseEvaluator::InitialMeshPose(unsigned long long random_seed,
                                                 int restart) const {
  const Impl& m = *impl_;
  const std::vector<Eigen::Matrix3d>& rests = m.context.resting_rotations(m.stone_index);
  CandidateRandom random(random_seed);
  const Eigen::Vector3d axis = random.UnitVector();
  const double angle = random.Uniform(-m.p.initial_angle, m.p.initial_angle);
  double yaw = random.Uniform(-M_PI / 2, M_PI / 2);
  Eigen::Vector2d offset(random.Uniform(-1.0, 1.0), random.Uniform(-1.0, 1.0));
  const int rest_count = static_cast<int>(rests.size());
  const Eigen::Matrix3d& rest = rests[static_cast<size_t>(restart % rest_count)];
  if (m.has_plateau_axis) {
    // On a top that is longer than wide, the stone lies along it (its own
    // long horizontal axis along the plateau's): across a ridge it tips off.
    // The first pass over the rests aligned exactly, later ones within ±23°.
    std::vector<Eigen::Vector3d> points;
    for (const auto& b : m.context.model(m.stone_index)->body_points()) points.push_back(rest * b);
    const double align = m.plateau_axis - MajorHorizontalAxis(points);
    yaw = restart < rest_count ? align : align + 0.25 * yaw;
  }
  if (restart == 0) {  // restart 0: centred (and, on the ground, unturned)
    if (!m.has_plateau_axis) yaw = 0.0;
    offset.setZero();
  }
  // From a "detected" orientation (how the stone can lie at rest on flat
  // ground; restart k takes rest k mod their count), turned by the yaw and
  // the random tilt.
  // On a tilted top, the stone's resting face is tilted with it, so that it
  // lands flat on the top instead of on an edge.
  const Eigen::Matrix3d to_plateau =
      Eigen::Quaterniond::FromTwoVectors(kUp, m.plateau_normal).toRotationMatrix();
  const Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(angle, axis).toRotationMatrix() * to_plateau *
      Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * rest;
  const Eigen::Vector3d point =
      m.drop_point + m.p.placement_spread * Eigen::Vector3d(offset.x(), offset.y(), 0.0);
  const Eigen::Isometry3d body = m.DropPose(rotation, point);
  return body * m.context.model(m.stone_index)->mesh_from_body().inverse();
}

CandidateOutcome PoseEvaluator::Evaluate(const Eigen::Isometry3d& initial_mesh_pose) {
  return impl_->Evaluate(initial_mesh_pose *
                         impl_->context.model(impl_->stone_index)->mesh_from_body());
}

CandidateOutcome PoseEvaluator::Search(unsigned long long random_seed, int restart) {
  return SearchFrom(InitialMeshPose(random_seed, restart), restart);
}

CandidateOutcome PoseEvaluator::SearchFrom(const Eigen::Isometry3d& initial_mesh_pose,
                                           int restart) {
  Impl& m = *impl_;
  m.evaluations = 0;
  CandidateOutcome first = Evaluate(initial_mesh_pose);
  CandidateOutcome result = first.valid ? m.Descend(first) : first;
  result.restart = restart;
  result.stone_index = m.stone_index;
  result.evaluations = m.evaluations;
  return result;
}

World& PoseEvaluator::world() {
  return impl_->world;
}
BodyId PoseEvaluator::candidate_body() const {
  return impl_->candidate;
}
BodyId PoseEvaluator::support_body() const {
  return impl_->below;
}

// ---------------------------------------------------------- next stone ----

double LateralLoadFactor(const PlanningContext& context, const StackState& stack) {
  analysis::EquilibriumOptions options;
  options.level_load_factors = false;  // the structure's alone decides
  try {
    return analysis::AnalyzeEquilibrium(analysis::StructureFromStack(context, stack), options)
        .min_load_factor;
  } catch (const InputError&) {
    return 0.0;  // stones interpenetrating beyond a scan's noise: no margin to speak of
  }
}

PlacementSearchResult SearchNextPlacement(const PlanningContext& context, const StackState& stack,
                                          const std::vector<int>& available,
                                          const StepSearchOptions& options) {
  const auto started = std::chrono::steady_clock::now();
  const int step = options.step;
  const unsigned long long seed = options.seed;
  const int threads = options.threads;
  const bool final_stone = options.final_stone;
  const std::atomic<bool>* cancel = options.cancel;
  const PlannerParameters& p = context.parameters();
  const int stones_available = static_cast<int>(available.size());
  const int restarts =
      stones_available == 0
          ? p.restarts
          : std::max(p.restarts, (p.min_candidates + stones_available - 1) / stones_available);
  const int count = stones_available * restarts;
  PlacementSearchResult result;
  result.candidates.resize(static_cast<size_t>(count));
  auto run = [&](int n, const auto& body) { RunParallel(n, threads, body); };
  // Cairn's seats (planning/seating.h): the first seat_restarts restarts of
  // each stone start where its underside fits the top, drawn from the best
  // seats with weights falling with rank, so a fresh seed draws others.
  // A structure's step has no top stone to seat on.
  const int seat_restarts =
      stack.stones.empty() || options.target.active ? 0 : std::min(p.seat_restarts, restarts);
  std::vector<std::vector<Eigen::Isometry3d>> seat_poses(available.size());
  if (seat_restarts > 0) {
    const StackStone& top = stack.stones.back();
    const Eigen::Vector2d around =
        (top.mesh_pose * context.stone(top.pool_index).mass.center_of_mass).head<2>();
    run(static_cast<int>(available.size()), [&](int k) {
      const int stone_index = available[static_cast<size_t>(k)];
      const std::vector<SeatingPose> seats = FindSeatingPoses(context, stack, stone_index, around);
      CandidateRandom random = CandidateRandom::FromKeys(
          {seed, static_cast<uint64_t>(step), static_cast<uint64_t>(stone_index), 0x5EA7ULL});
      std::vector<std::pair<double, size_t>> race;  // exponential race: weight e^(−rank/3)
      for (size_t r = 0; r < seats.size(); ++r) {
        race.push_back({-std::log(1.0 - random.Uniform()) * std::exp(r / 3.0), r});
      }
      std::sort(race.begin(), race.end());
      const Eigen::Isometry3d from_body = context.model(stone_index)->mesh_from_body().inverse();
      for (size_t r = 0; r < race.size() && static_cast<int>(r) < seat_restarts; ++r) {
        const SeatingPose& seat = seats[race[r].second];
        Eigen::Isometry3d body = Eigen::Isometry3d::Identity();
        body.linear() = seat.rotation;
        body.translation() = seat.center_of_mass + p.clearance * kUp;
        seat_poses[static_cast<size_t>(k)].push_back(body * from_body);
      }
    });
  }
  auto stopped = [cancel] { return cancel != nullptr && cancel->load(); };
  auto task = [&](int i) {
    if (stopped()) return;
    const int k = i / restarts;
    const int stone_index = available[static_cast<size_t>(k)];
    const int restart = i % restarts;
    PoseEvaluator evaluator(context, stack, stone_index, &options.target);  // one world per task
    const auto& seats = seat_poses[static_cast<size_t>(k)];
    if (restart < static_cast<int>(seats.size())) {
      result.candidates[static_cast<size_t>(i)] =
          evaluator.SearchFrom(seats[static_cast<size_t>(restart)], restart);
      return;
    }
    const uint64_t key = CandidateRandom::FromKeys({seed, static_cast<uint64_t>(step),
                                                    static_cast<uint64_t>(stone_index),
                                                    static_cast<uint64_t>(restart)})
                             .NextBits();
    result.candidates[static_cast<size_t>(i)] = evaluator.Search(key, restart);
  };
  run(count, task);
  if (stopped()) {
    result.cancelled = true;
    result.time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    return result;
  }
  // Cairn's mass-order term (0 in the paper preset): a stone lighter than
  // the heaviest still available costs more, so big stones go low and light
  // ones do not end up carrying heavy ones. Constant per stone, so it does
  // not change the descent, only the choice between stones.
  double heaviest = 0.0;
  for (int index : available) heaviest = std::max(heaviest, context.stone(index).mass.mass);
  for (CandidateOutcome& c : result.candidates) {
    if (!c.valid || heaviest <= 0.0) continue;
    c.cost.mass_term = 1.0 - context.stone(c.stone_index).mass.mass / heaviest;
    c.cost.total = WeightedTotal(c.cost, context.parameters());
  }
  // Cairn's top term (0 in the paper preset): what the stone leaves for the
  // next one. Like the mass term it only ranks candidates.
  for (CandidateOutcome& c : result.candidates) {
    if (!c.valid) continue;
    // The top the stone offers the next one, at its valid pose.
    const Eigen::Isometry3d body = c.mesh_pose * context.model(c.stone_index)->mesh_from_body();
    std::vector<Eigen::Vector3d> points;
    for (const auto& b : context.model(c.stone_index)->body_points()) points.push_back(body * b);
    const geometry::SupportPolygon top =
        geometry::ComputeTopPlateau(points, p.top_band, p.top_max_tilt, p.contact_merge_distance);
    c.cost.top_area = top.area;
    c.cost.top_tilt = Tilt(top.normal);
    c.cost.top_offset = top.area > 0.0 ? Horizontal(top.centroid - c.center_of_mass).norm() : 0.0;
    if (final_stone || p.w_top <= 0.0) continue;
    const double tilt = c.cost.top_tilt / p.top_tilt_scale;
    c.cost.top_term = p.area_scale / std::max(c.cost.top_area, p.area_scale / 5.0) + tilt * tilt;
    c.cost.total = WeightedTotal(c.cost, p);
  }
  // Combine in index order: candidates sorted by cost, ties to the lower
  // index; the first that passes verification wins.
  std::vector<int> order;
  for (int i = 0; i < count; ++i) {
    const CandidateOutcome& c = result.candidates[static_cast<size_t>(i)];
    result.simulation_steps += c.simulation_steps;
    ++result.summary.tried;
    if (c.valid) {
      order.push_back(i);
    } else {
      ++result.summary.rejections[ToString(c.rejection)];
    }
  }
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return result.candidates[static_cast<size_t>(a)].cost.total <
           result.candidates[static_cast<size_t>(b)].cost.total;
  });
  // Robustness (robust_trials > 0): the verified candidates are compared by
  // their cost plus w_robust × the share of placements with the robot's
  // error they did not survive; the comparison ends at robust_candidates
  // verified ones or one that survives them all.
  const int trials = p.robust_trials;
  int compared = 0;
  bool deciding = true;
  for (int i : order) {
    CandidateOutcome& c = result.candidates[static_cast<size_t>(i)];
    if (!deciding) {
      ++result.summary.valid;
      continue;
    }
    if (stopped()) {
      result.cancelled = true;
      result.found = false;
      break;
    }
    if (p.max_tray_tilt > 0.0) {
      // The stone's broad-face normal (body z: the largest principal axis)
      // in the candidate pose; the sign is the tray's, body z up.
      const Eigen::Vector3d up =
          c.mesh_pose.rotation() * context.model(c.stone_index)->mesh_from_body().rotation().col(2);
      if (std::acos(std::clamp(up.z(), -1.0, 1.0)) > p.max_tray_tilt) {
        ++result.summary.rejections["tilted_from_tray"];
        continue;
      }
    }
    if (context.placeable() && !context.placeable()(c, stack).empty()) {
      ++result.summary.rejections["unplaceable"];
      continue;
    }
    long long steps = 0;
    StackState settled;
    if (!VerifyPlacement(context, stack, c, &settled, &steps)) {
      ++result.summary.rejections["unstable"];
      result.simulation_steps += steps;
      continue;
    }
    result.simulation_steps += steps;
    // A structure's stone may bear on several: whether the structure
    // carries it is the rigid-block equilibrium's question (its stand-in
    // for the tower's chain of supports, Alg. 1).
    if (options.target.active || p.min_load_factor > 0.0) {
      const double load_factor = LateralLoadFactor(context, settled);
      if (options.target.active && !(load_factor > 0.0)) {
        ++result.summary.rejections[ToString(Rejection::kNotInEquilibrium)];
        continue;
      }
      if (load_factor < p.min_load_factor) {
        ++result.summary.rejections["low_load_factor"];
        continue;
      }
    }
    ++result.summary.valid;
    if (trials > 0) {
      c.robust_trials = trials;
      c.robust_passed = CountSurvivals(context, stack, c, step, seed, threads);
    }
    // Cost plus w_robust for each failed trial's share: a sturdier pose may
    // cost a little more, but a flat top for the next stone still counts.
    auto score = [&](const CandidateOutcome& o) {
      return o.cost.total +
             (trials > 0 ? p.w_robust * (1.0 - static_cast<double>(o.robust_passed) / trials)
                         : 0.0);
    };
    if (!result.found || score(c) < score(result.best)) {
      result.found = true;
      result.best = c;
      result.settled = settled;
    }
    ++compared;
    // Later candidates cost more: once the best survived every trial, none can beat it.
    deciding = trials > 0 && compared < p.robust_candidates && result.best.robust_passed < trials;
  }
  result.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return result;
}

namespace {
// Steps `world` (all mobile) `steps` times; false as soon as a body moves
// farther than `displacement` or turns more than `rotation` from `start`.
bool StaysPut(World& world, const std::vector<Eigen::Isometry3d>& start, int steps,
              double displacement, double rotation) {
  for (int s = 0; s < steps; ++s) {
    world.Step(1);
    for (BodyId id = 0; id < world.body_count(); ++id) {
      const Eigen::Isometry3d now = world.Pose(id);
      const size_t k = static_cast<size_t>(id);
      const Eigen::AngleAxisd turn(start[k].rotation().transpose() * now.rotation());
      if ((now.translation() - start[k].translation()).norm() >= displacement ||
          std::abs(turn.angle()) >= rotation) {
        return false;
      }
    }
  }
  return true;
}

// Each stack stone's contact points on what it bears on (SupportsOf: the
// one below, the ground for the first), gathered over steps.
using SupportRegions = std::vector<std::vector<Eigen::Vector3d>>;
void GatherSupportRegions(const World& world, const StackState& stack, double band,
                          SupportRegions& regions) {
  for (size_t i = 0; i < regions.size(); ++i) {
    for (const BodyId below : SupportsOf(stack, i)) {
      const auto region = world.ContactRegion(static_cast<BodyId>(i), below, band);
      regions[i].insert(regions[i].end(), region.begin(), region.end());
    }
  }
}
// A stone keeps its support polygon where it touches nothing below.
void ApplySupportRegions(const SupportRegions& regions, double merge, StackState& stack) {
  for (size_t i = 0; i < regions.size(); ++i) {
    const geometry::SupportPolygon measured = geometry::ComputeSupportPolygon(regions[i], merge);
    if (measured.area > 0.0) stack.stones[i].support = measured;
  }
}

std::vector<Eigen::Isometry3d> BodyPoses(const World& world) {
  std::vector<Eigen::Isometry3d> poses;
  for (BodyId id = 0; id < world.body_count(); ++id) poses.push_back(world.Pose(id));
  return poses;
}
}  // namespace

bool VerifyPlacement(const PlanningContext& context, const StackState& stack,
                     const CandidateOutcome& candidate, StackState* settled, long long* steps) {
  const PlannerParameters& p = context.parameters();
  StackState placed = stack;
  placed.stones.push_back(StackStone{candidate.stone_index, candidate.mesh_pose, candidate.support,
                                     candidate.rests_on});
  // 1. Settle from the planned pose: the stone may still seat itself, but
  //    within a few times the verdict's limits (a stone that slides off or
  //    tips over does not).
  World world(context.world_options());
  AddStack(world, context, placed);
  bool stands = StaysPut(world, BodyPoses(world), p.settle_steps,
                         kSettleTolerance * p.verdict_max_displacement,
                         kSettleTolerance * p.verdict_max_rotation);
  StackState result = placed;
  for (size_t i = 0; i < placed.stones.size(); ++i) {
    result.stones[i].mesh_pose = world.MeshPose(static_cast<BodyId>(i));
  }
  long long taken = world.steps_taken();
  // 2. From the settled poses at rest (as a re-measurement gives them), the
  //    stability verdict's test: nothing moves past the limits.
  //    Its first cost_steps also re-measure every stone's support polygon on
  //    the stone below at the settled poses (what the next step checks).
  if (stands) {
    World still(context.world_options());
    AddStack(still, context, result);
    const std::vector<Eigen::Isometry3d> start = BodyPoses(still);
    SupportRegions regions(result.stones.size());
    for (int s = 0; s < p.cost_steps && stands; ++s) {
      stands = StaysPut(still, start, 1, p.verdict_max_displacement, p.verdict_max_rotation);
      GatherSupportRegions(still, result, p.contact_band, regions);
    }
    ApplySupportRegions(regions, p.contact_merge_distance, result);
    const int remaining =
        static_cast<int>(std::ceil(p.verify_duration / p.time_step)) - p.cost_steps;
    if (stands && remaining > 0) {
      stands =
          StaysPut(still, start, remaining, p.verdict_max_displacement, p.verdict_max_rotation);
    }
    taken += still.steps_taken();
  }
  if (settled != nullptr) *settled = result;
  if (steps != nullptr) *steps = taken;
  return stands;
}

StackState RemeasureSupports(const PlanningContext& context, const StackState& stack) {
  const PlannerParameters& p = context.parameters();
  StackState result = stack;
  World world(context.world_options());
  AddStack(world, context, stack);
  SupportRegions regions(stack.stones.size());
  for (int s = 0; s < p.cost_steps; ++s) {
    world.Step(1);
    GatherSupportRegions(world, stack, p.contact_band, regions);
  }
  ApplySupportRegions(regions, p.contact_merge_distance, result);
  return result;
}

int CountSurvivals(const PlanningContext& context, const StackState& stack,
                   const CandidateOutcome& candidate, int step, unsigned long long seed,
                   int threads) {
  const int trials = context.parameters().robust_trials;
  std::vector<char> survived(static_cast<size_t>(std::max(trials, 0)), 0);
  RunParallel(trials, threads, [&](int t) {
    CandidateRandom random = CandidateRandom::FromKeys(
        {seed, static_cast<uint64_t>(step), static_cast<uint64_t>(candidate.stone_index),
         static_cast<uint64_t>(candidate.restart), static_cast<uint64_t>(t), 0x70B057ULL});
    survived[static_cast<size_t>(t)] =
        PlaceWithError(context, stack, candidate.stone_index, candidate.mesh_pose,
                       candidate.support, random)
            .survived;
  });
  return static_cast<int>(std::count(survived.begin(), survived.end(), 1));
}

PlacementTrial PlaceWithError(const PlanningContext& context, const StackState& stack,
                              int stone_index, const Eigen::Isometry3d& target_mesh_pose,
                              const geometry::SupportPolygon& support, CandidateRandom& random) {
  const PlannerParameters& p = context.parameters();
  // The model starts the descent 6 mm above the target, not at the robot's
  // approach height: above the stack the path is clear, and the last
  // millimetres are what the impact check and the release decide.
  constexpr double kStartAbove = 0.006, kDescentStep = kRobotDescentStep;
  constexpr double kReleaseAbove = kRobotReleaseHeight, kImpactForce = kRobotImpactForce;
  constexpr double kDisplacement = 0.005, kRotation = 3.0 * M_PI / 180.0;
  constexpr double kStackDisplacement = 0.003;
  const stones::Stone& stone = context.stone(stone_index);
  const double scale = stone.estimate ? p.estimated_error_scale : 1.0;  // the wider margin
  const Eigen::Isometry3d commanded =
      PerturbedPose(target_mesh_pose, scale * p.robust_position_sigma,
                    scale * p.robust_rotation_sigma, random, stone.mass.center_of_mass);
  World world(context.world_options());
  AddStack(world, context, stack);
  const BodyId id = world.AddStone(context.model(stone_index), commanded, context.material());
  world.SetMobile(id, false);
  const int descent = static_cast<int>(std::ceil((kStartAbove - kReleaseAbove) / kDescentStep));
  for (int s = 0; s <= descent; ++s) {
    Eigen::Isometry3d held = commanded;
    held.translation().z() += kStartAbove - (kStartAbove - kReleaseAbove) * s / descent;
    world.SetMeshPose(id, held);
    world.Step(1);
    double impulse = 0.0;
    for (const physics::Contact& contact : world.ContactsOf(id)) impulse += contact.impulse;
    double lowest = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& point : world.WorldPoints(id)) lowest = std::min(lowest, point.z());
    if (impulse / p.time_step > kImpactForce || lowest <= 0.0) break;
  }
  world.SetMobile(id, true);
  world.SetVelocity(id, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  world.Step(p.settle_steps);
  PlacementTrial trial;
  trial.after = stack;
  trial.after.stones.push_back(StackStone{stone_index, target_mesh_pose, support, {}});
  for (size_t k = 0; k < trial.after.stones.size(); ++k) {
    const Eigen::Isometry3d now = world.MeshPose(static_cast<BodyId>(k));
    StackStone& moved = trial.after.stones[k];
    moved.support = moved.support.Moved(now * moved.mesh_pose.inverse());
    moved.mesh_pose = now;
  }
  // Judged against the target, not where the robot let it go: a seat that
  // centres the stone again despite the error is worth more than one where
  // it stays wherever it landed (on the scanned protocol, 9 of 11 towers
  // against 7 when judged from the release pose).
  const Eigen::Isometry3d after = world.MeshPose(id);
  trial.survived =
      (after * stone.mass.center_of_mass - target_mesh_pose * stone.mass.center_of_mass).norm() <
          kDisplacement &&
      std::abs(Eigen::AngleAxisd(after.linear().transpose() * target_mesh_pose.linear()).angle()) <
          kRotation;
  // The stones below must not move or tip: a thin stone rocking under the
  // new load turns by degrees while its CoM moves a millimetre.
  for (size_t k = 0; trial.survived && k < stack.stones.size(); ++k) {
    const Eigen::Vector3d com = context.stone(stack.stones[k].pool_index).mass.center_of_mass;
    const Eigen::Isometry3d& now = trial.after.stones[k].mesh_pose;
    const Eigen::Isometry3d& before = stack.stones[k].mesh_pose;
    trial.survived =
        (now * com - before * com).norm() < kStackDisplacement &&
        std::abs(Eigen::AngleAxisd(now.linear().transpose() * before.linear()).angle()) <
            p.verdict_max_rotation;
  }
  if (trial.survived) {
    trial.survived = StaysPut(world, BodyPoses(world),
                              static_cast<int>(std::ceil(p.robust_hold_time / p.time_step - 1e-9)),
                              p.robust_creep, p.verdict_max_rotation);
  }
  return trial;
}

// ------------------------------------------------------- stack physics ----

StackState SettleStack(const PlanningContext& context, const StackState& stack, int next,
                       const Eigen::Isometry3d& next_mesh_pose,
                       const geometry::SupportPolygon& next_support) {
  StackState settled = stack;
  if (next >= 0) settled.stones.push_back(StackStone{next, next_mesh_pose, next_support, {}});
  World world(context.world_options());
  AddStack(world, context, settled);
  world.Step(context.parameters().settle_steps);
  for (size_t i = 0; i < settled.stones.size(); ++i) {
    settled.stones[i].mesh_pose = world.MeshPose(static_cast<BodyId>(i));
  }
  return settled;
}

StabilityVerdict EvaluateStability(const PlanningContext& context, const StackState& stack,
                                   physics::Engine engine) {
  const PlannerParameters& p = context.parameters();
  StabilityVerdict verdict;
  verdict.evaluated = true;
  verdict.duration = p.verdict_duration;
  verdict.max_displacement = p.verdict_max_displacement;
  verdict.max_rotation = p.verdict_max_rotation;
  const std::unique_ptr<physics::RigidWorld> made =
      physics::MakeWorld(engine, context.world_options());
  physics::RigidWorld& world = *made;
  AddStack(world, context, stack);
  const int n = world.body_count();
  std::vector<Eigen::Isometry3d> start(static_cast<size_t>(n));
  for (BodyId id = 0; id < n; ++id) start[static_cast<size_t>(id)] = world.Pose(id);
  std::vector<double> displacement(static_cast<size_t>(n), 0.0);
  std::vector<double> rotation(static_cast<size_t>(n), 0.0);
  const int steps = static_cast<int>(std::ceil(p.verdict_duration / p.time_step));
  for (int s = 0; s < steps; ++s) {
    world.Step(1);
    for (BodyId id = 0; id < n; ++id) {
      const Eigen::Isometry3d now = world.Pose(id);
      const size_t k = static_cast<size_t>(id);
      displacement[k] =
          std::max(displacement[k], (now.translation() - start[k].translation()).norm());
      const Eigen::AngleAxisd turn(start[k].rotation().transpose() * now.rotation());
      rotation[k] = std::max(rotation[k], std::abs(turn.angle()));
    }
  }
  verdict.stands = true;
  for (BodyId id = 0; id < n; ++id) {
    const size_t k = static_cast<size_t>(id);
    StoneStability s;
    s.stone_id = context.stone(stack.stones[k].pool_index).id;
    s.max_displacement = displacement[k];
    s.max_rotation = rotation[k];
    s.stands = displacement[k] < p.verdict_max_displacement && rotation[k] < p.verdict_max_rotation;
    verdict.stands = verdict.stands && s.stands;
    verdict.stones.push_back(s);
  }
  return verdict;
}

std::vector<std::vector<int>> StackContacts(const PlanningContext& context,
                                            const StackState& stack) {
  World world(context.world_options());
  AddStack(world, context, stack);
  world.Step(2);
  std::vector<std::set<int>> touching(stack.stones.size());
  for (const physics::Contact& c : world.Contacts()) {
    if (c.body_a >= 0) touching[static_cast<size_t>(c.body_a)].insert(c.body_b);
    if (c.body_b >= 0) touching[static_cast<size_t>(c.body_b)].insert(c.body_a);
  }
  std::vector<std::vector<int>> out;
  for (const auto& s : touching) out.emplace_back(s.begin(), s.end());
  return out;
}

}  // namespace cairn::planning
