#pragma once

#include <Eigen/Geometry>
#include <array>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "engine/geometry/support_polygon.h"
#include "engine/planning/parameters.h"

namespace cairn::planning {

/// The schema tag every plan document carries.
inline constexpr const char* kPlanSchema = "cairn.plan/1";

/// A stone the plan uses, as the library described it when the plan was made.
struct PlanStone {
  std::string id;
  std::string mesh_file;    ///< relative to the plan's library folder
  double unit_scale = 1.0;  ///< mesh-file units to metres
  double mass = 0.0;        ///< kg
  double friction = 0.0;    ///< the Coulomb coefficient the planner simulated with
};

/// Where a placement is in its life: the planner proposes; the studio or the
/// operator accepts or locks it; the executor marks it executed (or failed).
enum class PlacementStatus { kProposed, kAccepted, kLocked, kExecuted, kFailed };

/// "proposed", "accepted", "locked", "executed", "failed".
const char* ToString(PlacementStatus status);
/// @throws InputError for any other text.
PlacementStatus PlacementStatusFromString(const std::string& text);

/// The cost of a pose, Eq. 3: `total` = Σ w_k · term_k. Terms are the
/// normalised, unweighted values; the raw values are in SI.
struct CostBreakdown {
  double total = 0.0;
  double area_term = 0.0;       ///< area_scale / A
  double energy_term = 0.0;     ///< E_kin / energy_scale
  double distance_term = 0.0;   ///< |r_PjPi| / distance_scale
  double normal_term = 0.0;     ///< tilt / angle_scale
  double mass_term = 0.0;       ///< 1 - mass / heaviest available mass (Cairn's addition)
  double top_term = 0.0;        ///< flatness of the stone's top (Cairn's addition; 0 when unused)
  double support_area = 0.0;    ///< A, m²
  double kinetic_energy = 0.0;  ///< J, whole stack after the cost steps
  /// m, between this stone's CoM and the CoM below; a structure's stone:
  /// from where its target wants it, its top's distance from the course's
  /// line included (StepTarget::top).
  double com_distance = 0.0;
  double normal_tilt = 0.0;  ///< rad, between the support normal and the thrust line
  double top_area = 0.0;     ///< A_top, m², the placed stone's top plateau
  double top_tilt = 0.0;     ///< rad, the top plateau's normal from the vertical
  double top_offset = 0.0;   ///< m, horizontal distance of the top plateau's centroid from the CoM
};

/// One term of the cost as it counts in the total: its name ("area",
/// "energy", "distance", "normal", "mass", "top"), the normalised term, the
/// weight and their product.
struct WeightedTerm {
  const char* name = "";
  double term = 0.0;
  double weight = 0.0;
  double weighted = 0.0;  ///< weight · term
};
constexpr int kCostTerms = 6;
/// The six terms of `cost` weighted by `parameters`, in Eq. 3's order and
/// then Cairn's two (mass, top). The one home of the weighting: the planner
/// sums these into `total`, and every face that shows the terms reads them
/// here, so what a face shows adds up to the total.
std::array<WeightedTerm, kCostTerms> WeightedTerms(const CostBreakdown& cost,
                                                   const PlannerParameters& parameters);
/// Σ weighted, summed in the order above (the planner's `total`).
double WeightedTotal(const CostBreakdown& cost, const PlannerParameters& parameters);

/// How many candidate poses a placement step tried and why the rejected ones
/// failed (reason → count; reasons listed in docs/plan-format.md).
struct CandidateSummary {
  int tried = 0;  ///< candidates (stones × restarts) searched
  int valid = 0;  ///< of them, ending in a feasible pose
  std::map<std::string, int> rejections;
};

/// One stone placed on the stack.
struct Placement {
  int step = 0;  ///< 0 for the first stone (on the ground)
  std::string stone_id;
  /// Pose of the stone's mesh-file frame in the world, metres: load the mesh
  /// file, scale it by unit_scale, apply this pose.
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  /// Pose of the mesh-file frame once the stack settled under gravity (what
  /// the next step was planned on and the tower's final state).
  Eigen::Isometry3d settled_pose = Eigen::Isometry3d::Identity();
  PlacementStatus status = PlacementStatus::kProposed;
  std::string supported_by;  ///< stone id below, or "ground"; a structure's: rests_on joined by "+"
  /// A structure's stone (Plan::structure not a tower): every stone id it
  /// bears on, and "ground", in stack order. Empty: a tower's stone, on the
  /// one below it.
  std::vector<std::string> rests_on;
  /// A structure's course (0: on the ground); -1 for a tower's stone.
  int course = -1;
  int restart = 0;  ///< which random restart won
  CostBreakdown cost;
  geometry::SupportPolygon support;
  Eigen::Vector3d center_of_mass = Eigen::Vector3d::Zero();  ///< world, m
  int contact_count = 0;  ///< contact points with the stone below (before simplification)
  /// Of `robust_trials` placements in the model with the robot's error
  /// (PlannerParameters::robust_trials), how many stayed where planned: an
  /// estimate of how likely the real placement is to succeed. 0 trials: not
  /// estimated.
  int robust_trials = 0;
  int robust_passed = 0;
  /// The penultimate placement of a tower only (last_fit_trials): of
  /// `last_fit_trials` placements of it with the robot's error, on how many
  /// stacks it left the last stone still found a sturdy pose. 0 trials: not
  /// checked.
  int last_fit_trials = 0;
  int last_fit_passed = 0;
  CandidateSummary candidates;
  double time_s = 0.0;  ///< wall time of the step's search (not written when timing is off)
  long long simulation_steps = 0;  ///< physics steps the search took, all candidates
};

/// One stone's motion in the stability verdict.
struct StoneStability {
  std::string stone_id;
  double max_displacement = 0.0;  ///< m, of the CoM
  double max_rotation = 0.0;      ///< rad
  bool stands = false;
};

/// Whether the tower stands on its own: the whole stack mobile, simulated for
/// `duration` s; it stands when every stone stays under both thresholds.
struct StabilityVerdict {
  bool evaluated = false;
  bool stands = false;
  double duration = 0.0;          ///< s
  double max_displacement = 0.0;  ///< m, threshold
  double max_rotation = 0.0;      ///< rad, threshold
  std::vector<StoneStability> stones;
};

/// Where one stone bears on what is below it, by rigid-block equilibrium
/// (engine/analysis/equilibrium.h, docs/stability.md).
struct InterfaceMargin {
  std::string lower;  ///< stone id, or "ground"
  std::string upper;  ///< stone id
  double area = 0.0;  ///< m², of the contact polygon (0 for a point or line)
  /// m, from where the vertical through the centre of mass of `upper` and
  /// all it carries meets the interface to the polygon's nearest edge:
  /// positive inside. NaN for a near-vertical or degenerate interface.
  double com_margin = 0.0;
};

/// One level of the tower (one placement) by rigid-block equilibrium.
struct LevelMargin {
  std::string stone_id;
  /// The smallest com_margin of the level's supports, m (NaN: none).
  double min_com_margin = 0.0;
  /// The lateral load, as a fraction of g, the stone and all it carries take
  /// with the stones below held (NaN: not computed).
  double level_load_factor = 0.0;
  bool holds = false;  ///< in equilibrium with the stones below held
};

/// The rigid-block equilibrium verdict of a tower with its margins.
struct EquilibriumVerdict {
  bool evaluated = false;
  bool feasible = false;  ///< compression and friction alone carry every stone
  /// The smallest lateral load factor over 16 horizontal directions (the
  /// structure's tilt margin), its direction (rad from +x) and the tilt-table
  /// angle atan(load_factor), rad.
  double load_factor = 0.0;
  double load_azimuth = 0.0;
  double tilt_angle = 0.0;
  double median_load_factor = 0.0;
  std::string failure;  ///< when not feasible: which stone and why
  std::vector<InterfaceMargin> interfaces;
  std::vector<LevelMargin> levels;  ///< one per placement, in order
  /// The level with the smallest min_com_margin (-1: none): the weakest one.
  int weakest_level = -1;
};

/// What the plan builds (cairn plan --structure; planning/structure_planner.h).
struct StructureSpec {
  std::string kind = "tower";  ///< "tower", "wall" or "cairn"
  double length = 0.0;         ///< wall: m, along +x from the origin
  double thickness = 0.0;      ///< wall: m, centred on y = 0
  int courses = 0;             ///< wall: courses of stones; cairn: courses laid
  int base = 0;                ///< cairn: stones in its ring on the ground
};
/// "tower", "wall" or "cairn", else InputError naming `where`.
void CheckStructureKind(const std::string& kind, const std::string& where);

/// A plan document (schema "cairn.plan/1"; docs/plan-format.md).
struct Plan {
  std::string library;  ///< library folder the stones came from, as given
  unsigned long long seed = 0;
  PlannerParameters parameters;
  std::vector<PlanStone> stones;  ///< the pool the planner could choose from
  std::vector<Placement> placements;
  /// The verdict of the planner's own engine (Bullet).
  StabilityVerdict stability;
  /// The same test in MuJoCo, an engine the planner did not search in, and
  /// the rigid-block equilibrium with its margins (issue 16): judges that
  /// share only the stones' shapes and settled poses with the search.
  /// evaluated = false when not run (and in plans made before them).
  StabilityVerdict mujoco_stability;
  EquilibriumVerdict equilibrium;
  /// "complete" when every requested stone was placed, otherwise why the
  /// planner stopped (e.g. "no feasible pose at step 3").
  std::string outcome = "complete";
  int requested_count = 0;
  /// Times the tower search gave up a placed stone and searched its level
  /// again (0: the greedy paper loop's result).
  int backtracks = 0;
  /// Times the tower search started over from the base with a fresh seed
  /// (PlannerParameters::tower_restarts).
  int tower_restarts = 0;
  /// Open-loop rollouts of the whole plan with the robot's error
  /// (PlannerParameters::tower_candidates) and how many placed every stone;
  /// 0 rollouts: not compared.
  int rollouts = 0;
  int rollouts_survived = 0;
  /// Write time_s fields. Off, the document depends only on inputs and seed.
  bool record_timing = true;
  /// Written only when not a tower (plans before it are towers).
  StructureSpec structure;
};

/// Every judge that evaluated the plan says it stands: Bullet's verdict,
/// MuJoCo's and the equilibrium when evaluated. False when Bullet's was not.
bool StandsByEveryJudge(const Plan& plan);

nlohmann::json PlanToJson(const Plan& plan);
/// @throws InputError (message starts with `source`) on a wrong schema or field.
Plan PlanFromJson(const nlohmann::json& json, const std::string& source);

/// Reads a plan file. @throws InputError naming the file when it cannot be
/// read, is not JSON, or does not follow cairn.plan/1.
Plan ReadPlan(const std::filesystem::path& path);

/// Writes `plan` atomically (a temporary file beside `path`, then rename), the
/// same plan always to the same bytes (2-space indent, sorted keys, newline).
/// @throws InputError naming the file when it cannot be written.
void WritePlan(const Plan& plan, const std::filesystem::path& path);

/// A placement's cost and support polygon as the plan document writes them
/// (the journal of an execution reuses them). The readers @throw InputError
/// prefixed by `where` when malformed.
nlohmann::json CostToJson(const CostBreakdown& cost);
CostBreakdown CostFromJson(const nlohmann::json& json, const std::string& where);
nlohmann::json SupportToJson(const geometry::SupportPolygon& support);
geometry::SupportPolygon SupportFromJson(const nlohmann::json& json, const std::string& where);

/// Pose ↔ {"position":[x,y,z],"quaternion":[w,x,y,z]} (quaternion with w >= 0).
nlohmann::json PoseToJson(const Eigen::Isometry3d& pose);
/// @throws InputError (prefixed by `source`) when malformed.
Eigen::Isometry3d PoseFromJson(const nlohmann::json& json, const std::string& source);

}  // namespace cairn::planning
