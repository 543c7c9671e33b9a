#pragma once

#include <Eigen/Geometry>
#include <atomic>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "engine/geometry/support_polygon.h"
#include "engine/physics/world.h"
#include "engine/planning/parameters.h"
#include "engine/planning/plan.h"

namespace cairn::stones {
struct Stone;
}

namespace cairn::planning {

class CandidateRandom;
struct CandidateOutcome;
struct StackState;

/// The robot's answer for a candidate that passed the planner's own checks
/// (the reach query of issue 17, e.g. robot::PlannerReachQuery): "" when the
/// robot can place the stone there on `stack`, else why. Called from one
/// thread at a time, in the search's deterministic order.
using PlaceableQuery =
    std::function<std::string(const CandidateOutcome& candidate, const StackState& stack)>;

/// The stones the planner may use, prepared once (collision models built,
/// parameters validated) and shared read-only by every search task.
class PlanningContext {
 public:
  /// `pool` must outlive the context; every stone needs collision parts and
  /// a positive mass. @throws InputError naming the first unusable stone or
  /// parameter.
  PlanningContext(std::vector<const stones::Stone*> pool, const PlannerParameters& parameters);

  const PlannerParameters& parameters() const { return parameters_; }
  int pool_size() const { return static_cast<int>(pool_.size()); }
  const stones::Stone& stone(int index) const { return *pool_.at(static_cast<size_t>(index)); }
  const std::shared_ptr<const physics::StoneBodyModel>& model(int index) const {
    return models_.at(static_cast<size_t>(index));
  }
  /// Body-frame orientation in which the stone lies at rest on flat ground
  /// (its "detected" orientation), yaw removed.
  const Eigen::Matrix3d& resting_rotation(int index) const {
    return resting_.at(static_cast<size_t>(index)).front();
  }
  /// The stone's distinct resting orientations on flat ground (world from
  /// body, yaw removed), the lowest centre of mass first; at most
  /// `rest_orientations` of them, at least one.
  const std::vector<Eigen::Matrix3d>& resting_rotations(int index) const {
    return resting_.at(static_cast<size_t>(index));
  }
  physics::WorldOptions world_options() const;
  physics::Material material() const;
  /// When set, SearchNextPlacement takes only candidates the robot can
  /// place (rejection "unplaceable"), before simulating them.
  void set_placeable(PlaceableQuery query) { placeable_ = std::move(query); }
  const PlaceableQuery& placeable() const { return placeable_; }

 private:
  std::vector<const stones::Stone*> pool_;
  std::vector<std::shared_ptr<const physics::StoneBodyModel>> models_;
  std::vector<std::vector<Eigen::Matrix3d>> resting_;
  PlannerParameters parameters_;
  PlaceableQuery placeable_;
};

/// One stone of the current stack at its (settled, measured) pose.
struct StackStone {
  int pool_index = 0;
  Eigen::Isometry3d mesh_pose = Eigen::Isometry3d::Identity();
  /// Its support polygon on the stone below (or the ground); for a stone
  /// of a structure, on everything in `rests_on`.
  geometry::SupportPolygon support;
  /// What it bears on (stack indices, physics::kGround), ascending. Empty:
  /// a tower's stone, on the one below it (the ground for the first).
  std::vector<int> rests_on;
};

/// The stack a placement is planned on, bottom first. Empty: the next stone
/// goes on the ground.
struct StackState {
  std::vector<StackStone> stones;
};

/// What stack stone `index` bears on: its rests_on, or (a tower's stone)
/// the one below it, the ground for the first.
std::vector<int> SupportsOf(const StackState& stack, size_t index);
/// Every stone rests on the one below it alone: the paper's tower, whose
/// chain of supports LoadsStayOnSupports (Alg. 1, made exact) checks.
bool IsSingleFile(const StackState& stack);

/// Why a candidate pose is not feasible.
enum class Rejection {
  kNone,
  kComOutsideSupportBelow,  ///< CoM projection left the support polygon below (Alg. 1)
  kComOutsideOwnSupport,    ///< CoM projection outside the stone's own support polygon
  kNoContact,               ///< never reached min_contacts within max_search_steps
  kKineticEnergy,           ///< E_kin >= stable_kinetic_energy at contact
  kSmallSupport,            ///< support area below min_support_area
  kTouchesOther,            ///< touched a stack stone other than the one below
  kFallsOff,                ///< touched the ground (on a stack: it fell off)
  kTooFewSupports,          ///< a structure's stone bore on fewer than StepTarget::min_supports
  kOutsideStructure,        ///< a structure's stone left StepTarget::envelope
  kNotInEquilibrium,        ///< a structure with it cannot stand by compression and friction
};
/// "com_outside_support_below", … (the keys of Plan rejections).
const char* ToString(Rejection rejection);

/// The outcome of one candidate (a stone from one initial pose, descended).
struct CandidateOutcome {
  int stone_index = 0;
  int restart = 0;
  bool valid = false;
  Rejection rejection = Rejection::kNone;
  Eigen::Isometry3d mesh_pose = Eigen::Isometry3d::Identity();  ///< the valid contact pose p
  CostBreakdown cost;
  geometry::SupportPolygon support;
  Eigen::Vector3d center_of_mass = Eigen::Vector3d::Zero();
  int contact_count = 0;
  /// What it bore on during the cost steps (stack indices, physics::kGround),
  /// ascending: the one below for a tower's stone.
  std::vector<int> rests_on;
  int descent_iterations = 0;
  int evaluations = 0;  ///< valid-pose searches run (initial, gradients, steps)
  /// Placement robustness (PlannerParameters::robust_trials): of
  /// `robust_trials` placements with the robot's error, how many stayed put.
  int robust_trials = 0;
  int robust_passed = 0;
  long long simulation_steps = 0;
};

/// Where a structure wants its next stone (planning/structure_planner.h),
/// instead of on the top stone of a tower: dropped over `point`, its long
/// axis along `axis`, it may bear on any stones of the structure (and the
/// ground when `on_ground`), on at least `min_supports` of them, inside
/// `envelope`. Its distance term measures how far its centre of mass came
/// to rest from where the target wants it (and its top from the course's
/// `top`): how it fills the structure.
struct StepTarget {
  bool active = false;  ///< false: a tower's step, on the top stone
  /// Horizontal, m. kCentre: where the stone's centre of mass should be;
  /// kTrailingEnd: where its end against `axis` should be (a course laid
  /// stone against stone), the centre half its length further along.
  Eigen::Vector2d point = Eigen::Vector2d::Zero();
  enum class Anchor { kCentre, kTrailingEnd };
  Anchor anchor = Anchor::kCentre;
  double axis = 0.0;  ///< rad from +x: the structure's length, along which the stone lies
  bool on_ground = false;
  int min_supports = 1;  ///< bodies borne on (the ground counts as one) …
  /// … of these (stack indices; empty: of all it may touch): a stone that
  /// bridges a joint bears on two stones of the course below, not on one
  /// below and its neighbour in its own course.
  std::vector<int> counted_supports;
  /// m, when finite: the course's top line. The distance term then also
  /// counts how far the stone's highest point is from it, so that a course's
  /// stones are chosen of one height (a level bed for the next course).
  double top = std::numeric_limits<double>::quiet_NaN();
  /// The region the stone must stay in (its collision hull at the valid
  /// pose), in world coordinates; empty (the default): anywhere.
  Eigen::AlignedBox3d envelope;
};

/// The physics of one search task: the stack (immobile) and one candidate
/// stone in a single Bullet world built once and reused by save/restore, so
/// every evaluation starts from the same state and leaves no trace.
/// Not thread safe; one per task.
class PoseEvaluator {
 public:
  /// `target` (optional, must outlive the evaluator): a structure's step.
  /// @throws std::out_of_range for a bad stone index.
  PoseEvaluator(const PlanningContext& context, const StackState& stack, int stone_index,
                const StepTarget* target = nullptr);
  ~PoseEvaluator();

  /// The initial pose of Section IV for `restart`: above the centroid of the
  /// top stone's support polygon along its normal, clear of the stack by
  /// `clearance`, rotated by a random angle in [−θ_init, θ_init] about a
  /// random axis (and a random yaw, and a horizontal offset up to
  /// placement_spread, for restarts > 0). Deterministic in `random_seed`.
  Eigen::Isometry3d InitialMeshPose(unsigned long long random_seed, int restart) const;

  /// Alg. 1 then Alg. 2 from `initial_mesh_pose`: valid pose search (stack
  /// immobile, attraction force, CoM projection check, stop at min_contacts,
  /// E_kin check), then the cost with the stack mobile; every pose restored.
  CandidateOutcome Evaluate(const Eigen::Isometry3d& initial_mesh_pose);

  /// Evaluate from the initial pose, then the local descent of Eq. 4–7.
  CandidateOutcome Search(unsigned long long random_seed, int restart);
  /// The same from a given initial pose (a seat of the seating search).
  CandidateOutcome SearchFrom(const Eigen::Isometry3d& initial_mesh_pose, int restart);

  /// The world (for tests): the stack is bodies 0..n-1, the candidate body n.
  physics::World& world();
  physics::BodyId candidate_body() const;
  /// The body the candidate must rest on (kGround/kPlinth for the first stone).
  physics::BodyId support_body() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The result of one placement step: the best candidate over all available
/// stones × restarts (next best object), and what the others did.
struct PlacementSearchResult {
  bool found = false;
  CandidateOutcome best;
  CandidateSummary summary;
  std::vector<CandidateOutcome> candidates;  ///< stone-major, restart-minor
  /// The stack with the winner placed and settled (what the next step plans on).
  StackState settled;
  double time_s = 0.0;
  long long simulation_steps = 0;
  bool cancelled = false;  ///< stopped by the cancel flag: nothing found
  /// Set by the tower search: which of its fresh starts (0: the first) ran it.
  int tower_attempt = 0;
};

/// How one step is searched, besides the stack and the stones to try.
struct StepSearchOptions {
  int step = 0;  ///< the new stone's level (0: on the ground)
  /// The step's seed: each candidate draws from (seed, step, stone, restart).
  unsigned long long seed = 1;
  int threads = 0;  ///< 0: all cores
  /// The last stone of the tower: the top term (w_top) does not apply, since
  /// nothing will rest on it.
  bool final_stone = false;
  /// Optional, read from other threads: once true, no further candidate
  /// starts and the result has `cancelled` set and nothing found.
  const std::atomic<bool>* cancel = nullptr;
  /// A structure's step (StepTarget::active): where the stone goes and what
  /// it may bear on. Off: on the top stone, as the paper's tower.
  StepTarget target;
};

/// Searches every stone in `available` (pool indices) × restarts in parallel
/// (restarts raised so that at least min_candidates are searched) on
/// `options.threads` threads, one Bullet world per task, then
/// verifies the valid ones in cost order (VerifyPlacement) and takes the
/// first that stands ("unstable" counts the others) — or, with
/// robust_trials > 0, of the first robust_candidates that stand the one with
/// the lowest cost + w_robust × share of failed placements with the robot's
/// error (PlaceWithError; recorded in robust_trials/robust_passed). The random
/// stream of each candidate depends only on (seed, step, stone index,
/// restart) and results are combined in a fixed order (lowest cost, ties to
/// the lower candidate index), so any thread count gives the same result.
PlacementSearchResult SearchNextPlacement(const PlanningContext& context, const StackState& stack,
                                          const std::vector<int>& available,
                                          const StepSearchOptions& options);

/// Cairn's check before proposing a pose (not in the paper): the stack with
/// `candidate` placed, all mobile, for max(settle_steps, verify_duration);
/// passes when no stone moves `verdict_max_displacement` or turns
/// `verdict_max_rotation` from where it started. `settled` (optional) gets
/// the stack after settle_steps; `steps` the physics steps taken.
bool VerifyPlacement(const PlanningContext& context, const StackState& stack,
                     const CandidateOutcome& candidate, StackState* settled, long long* steps);

/// What one placement with the robot's error did (PlaceWithError).
struct PlacementTrial {
  bool survived = false;
  StackState after;  ///< the stack with the stone, where everything came to rest
};
/// One placement of stone `stone_index` at `target_mesh_pose` on `stack` the
/// way the robot makes it, in the model: the pose off by the robot's error
/// How the robot lets a stone go, as the planner's robustness trials and the
/// sim robot (execution::PlacementSettings) both model it: the final descent
/// moves kRobotDescentStep per 1/240 s step (0.1 m/s, a careful industrial
/// placing speed), the gripper opens kRobotReleaseHeight above the
/// (erroneous) target, and the force–torque sensor ends the descent early
/// above kRobotImpactForce (the paper detects the impact while placing). The
/// robot's error itself is PlannerParameters::robust_position_sigma and
/// robust_rotation_sigma.
inline constexpr double kRobotDescentStep = 0.0004;   // m
inline constexpr double kRobotReleaseHeight = 0.002;  // m
inline constexpr double kRobotImpactForce = 4.0;      // N

/// (robust_position_sigma, robust_rotation_sigma about the CoM, drawn from
/// `random`), lowered from 6 mm above at 0.4 mm per step until the contact
/// force exceeds 4 N or it is 2 mm above that pose (the twin's placement
/// defaults), let go, settled for settle_steps, then held robust_hold_time. Survived:
/// the stone ends within 5 mm and 3° of the target despite the error (a seat
/// that centres it again counts; 2 mm of error alone leaves a flat stone
/// more than 5 mm off in about 4 % of trials), no stack stone moved 3 mm or
/// turned by verdict_max_rotation, and nothing moves robust_creep or turns
/// verdict_max_rotation during the hold.
/// In `after` each stone's support polygon moved with it (`support` is the
/// new stone's at the target).
PlacementTrial PlaceWithError(const PlanningContext& context, const StackState& stack,
                              int stone_index, const Eigen::Isometry3d& target_mesh_pose,
                              const geometry::SupportPolygon& support, CandidateRandom& random);
/// `stack` with each stone's support polygon measured again in the model
/// from its contacts with the one below at these poses (the stack mobile for
/// cost_steps; the poses are not changed). A stone that touches nothing
/// below keeps its polygon. A polygon carried rigidly with a stone that came
/// to rest elsewhere on the one below no longer outlines where it bears.
StackState RemeasureSupports(const PlanningContext& context, const StackState& stack);
/// How many of robust_trials placements of `candidate` on `stack` with the
/// robot's error survive (PlaceWithError), its trials drawn from (seed,
/// step, stone, restart, trial) as SearchNextPlacement draws them; the same
/// for any thread count.
int CountSurvivals(const PlanningContext& context, const StackState& stack,
                   const CandidateOutcome& candidate, int step, unsigned long long seed,
                   int threads);
/// Settles the stack with `next` added at `next_mesh_pose` (all mobile,
/// settle_steps), returning every stone's settled pose (velocities dropped, as
/// a measurement would). `next` < 0 settles the stack alone.
StackState SettleStack(const PlanningContext& context, const StackState& stack, int next,
                       const Eigen::Isometry3d& next_mesh_pose,
                       const geometry::SupportPolygon& next_support);

/// The smallest lateral load factor of `stack` at its poses by rigid-block
/// equilibrium (analysis::AnalyzeEquilibrium over 16 directions; 0 when not
/// in equilibrium or when stones interpenetrate): the margin
/// PlannerParameters::min_load_factor asks of every verified candidate.
double LateralLoadFactor(const PlanningContext& context, const StackState& stack);

/// The stability verdict of `stack`: all mobile for verdict_duration, in a
/// fresh world of `engine` (the planner's own is Bullet; MuJoCo judges
/// independently, issue 16). @throws cairn::InputError when `engine` is not
/// built into this binary.
StabilityVerdict EvaluateStability(const PlanningContext& context, const StackState& stack,
                                   physics::Engine engine = physics::Engine::kBullet);

/// For each stack stone, the bodies it touches once the stack is mobile
/// (stack indices, kGround, kPlinth), sorted ascending.
std::vector<std::vector<int>> StackContacts(const PlanningContext& context,
                                            const StackState& stack);

}  // namespace cairn::planning
