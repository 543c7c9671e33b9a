// Rigid-block static equilibrium of a dry-stacked structure and its lateral
// load factor (issue 16): does a set of stones at given poses stand by
// compression and friction alone, and how much sideways acceleration does it
// take before it cannot? Independent of the physics engine the planner
// searched in: the contact interfaces come from the blocks' geometry and the
// forces from a linear programme (GLPK's simplex). The model, its
// assumptions and measured numbers are in docs/stability.md.
#pragma once

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "engine/geometry/triangle_mesh.h"

namespace cairn::planning {
struct Plan;
}
namespace cairn::stones {
class StoneLibrary;
struct Stone;
}  // namespace cairn::stones

namespace cairn::analysis {

/// The ground plane z = 0 as the other side of an interface.
inline constexpr int kGroundBlock = -1;

/// One rigid block: a convex collision shape (one or several convex parts),
/// its pose, mass and centre of mass. Geometry is in the block's own frame,
/// metres; the pose maps it to the world (z up, gravity −z).
struct RigidBlock {
  std::string name;  ///< shown in messages and reports ("stone_012")
  /// Convex parts, each as points whose convex hull is the part (at least 4
  /// points spanning a volume), block frame.
  std::vector<std::vector<Eigen::Vector3d>> convex_parts;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();    ///< world from block
  double mass = 0.0;                                         ///< kg, > 0 unless fixed
  Eigen::Vector3d center_of_mass = Eigen::Vector3d::Zero();  ///< m, block frame
  double friction = 0.6;                                     ///< Coulomb μ of its surface
  /// A support that carries any load (a plinth, an inclined slab): it has no
  /// equilibrium equations of its own, like the ground.
  bool fixed = false;
};

/// The blocks of a structure and the ground they stand on.
struct BlockStructure {
  std::vector<RigidBlock> blocks;
  bool ground = true;            ///< the plane z = 0 supports the blocks
  double ground_friction = 0.6;  ///< Coulomb μ of the ground's surface
};

/// Settings of the analysis. Each default carries its physical reason.
struct EquilibriumOptions {
  /// Two surfaces closer than this (m) touch, and a surface point within
  /// this distance of the other block's supporting plane belongs to their
  /// contact polygon. 1.5 mm: Bullet rests hulls inflated by their 0.5 mm
  /// collision margin, so settled stones' raw hulls stand ~1 mm apart
  /// (twice the margin), plus 0.5 mm for the scan's noise. The same as the
  /// planner's contact_band. A larger value grows contact polygons on
  /// curved stones (optimistic); a smaller one misses settled contacts.
  double gap_tolerance = 0.0015;
  /// Blocks whose hulls overlap deeper than this (m) are refused: a pose
  /// that no scan noise nor Bullet's resting penetration (well under 1 mm)
  /// explains. Measured as the deepest hull vertex of one block inside the
  /// other's hull (a lower bound of the penetration: two edges crossing
  /// inside each other are not caught).
  double max_penetration = 0.002;
  /// Facets of the linearised friction cone at each contact vertex: its
  /// edges are inscribed in Coulomb's cone, so friction is under-estimated
  /// by at most 1 − cos(π/facets) (7.6 % for 8) between edges.
  int friction_facets = 8;
  /// Horizontal directions of the lateral load, evenly spaced from +x.
  int load_directions = 16;
  /// The load factor is searched up to this value (a block wedged between
  /// others could hold an unbounded lateral load); reported as reached.
  double max_load_factor = 10.0;
  /// Also compute each block's level load factor (BlockEquilibrium); 16
  /// small LPs per block.
  bool level_load_factors = true;
};

/// Where two blocks (or a block and the ground) bear on each other, found
/// from the geometry.
struct ContactInterface {
  int lower = kGroundBlock;  ///< block index, or kGroundBlock
  int upper = 0;             ///< block index; `normal` points from lower to upper
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< unit, world; n_z >= 0 unless vertical
  /// The contact polygon on the interface plane, world, counter-clockwise
  /// seen from `normal`; its vertices carry the contact forces. 1 or 2
  /// points for a point or line contact.
  std::vector<Eigen::Vector3d> polygon;
  double area = 0.0;                                   ///< m², 0 for a point or line contact
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  ///< area centroid (mean if degenerate)
  double gap = 0.0;       ///< m, between the surfaces along the normal; < 0 overlapping
  double friction = 0.0;  ///< μ used: the smaller of the two surfaces'
  /// Distance (m) from where the vertical line through the centre of mass
  /// of `upper` and everything resting on it meets the interface plane to
  /// the polygon's nearest edge: positive inside, negative outside. NaN for
  /// a near-vertical interface (within 5°) or a degenerate polygon.
  double com_margin = 0.0;
};

/// The largest lateral load in one horizontal direction.
struct DirectionalLoadFactor {
  Eigen::Vector3d direction = Eigen::Vector3d::UnitX();  ///< unit, horizontal
  double azimuth = 0.0;                                  ///< rad, from +x towards +y
  /// Largest λ such that every block's weight m·g plus λ·m·g along
  /// `direction` is carried; 0 when the structure is not in equilibrium.
  double load_factor = 0.0;
  std::string lp_status;  ///< GLPK's verdict: "optimal", "infeasible", …
};

/// One block's share of the result.
struct BlockEquilibrium {
  int block = 0;
  /// Interfaces through which the block rests on what is below it (indices
  /// into EquilibriumResult::interfaces), and the smallest com_margin of
  /// them (NaN when there are none with a margin). On two or more (a stone
  /// bridging a joint), the margin inside the horizontal hull of all of
  /// them instead: each alone need not hold the stone.
  std::vector<int> supports;
  double min_com_margin = 0.0;
  /// The block and everything resting on it are in equilibrium with every
  /// other block held fixed.
  bool holds = false;
  /// The same sub-structure's load factor (min over directions; NaN when
  /// not computed): the lateral load its level takes. The structure's
  /// load factor is at most the smallest of these.
  double level_load_factor = 0.0;
};

/// The verdict of the equilibrium analysis with its quality measures.
struct EquilibriumResult {
  /// Compressive contact forces within the friction cones balance every
  /// mobile block's weight.
  bool feasible = false;
  std::string lp_status;  ///< of the feasibility LP
  std::vector<ContactInterface> interfaces;
  std::vector<BlockEquilibrium> blocks;             ///< one per block of the structure, in order
  std::vector<DirectionalLoadFactor> load_factors;  ///< one per direction
  double min_load_factor = 0.0;  ///< over directions: the structure's tilt margin
  double median_load_factor = 0.0;
  Eigen::Vector3d min_load_direction = Eigen::Vector3d::UnitX();
  double min_load_azimuth = 0.0;  ///< rad
  /// The tilt-table angle that gives the same ratio of lateral to vertical
  /// load: atan(min_load_factor), rad.
  double tilt_angle = 0.0;
  /// When infeasible: the highest block that, with what rests on it, cannot
  /// be held even with every other block fixed (or, when no such
  /// sub-structure exists, the block with the largest force residual), and
  /// its support interface with the smallest com_margin (-1 when none).
  int failing_block = -1;
  int failing_interface = -1;
  std::string failure;  ///< one line naming the block and why; empty when feasible
  int lp_rows = 0;      ///< of the structure's LP
  int lp_columns = 0;
  double solve_time_s = 0.0;  ///< wall time of the whole analysis
};

/// A block whose one convex part is the convex hull of `mesh`'s vertices.
/// Concave meshes are judged by their hull, as Bullet's stones are.
/// @throws InputError when the mesh has fewer than 4 vertices.
RigidBlock RigidBlockFromMesh(const std::string& name, const geometry::TriangleMesh& mesh,
                              const Eigen::Isometry3d& pose, double mass,
                              const Eigen::Vector3d& center_of_mass, double friction);

/// A stone as a rigid block at `mesh_pose` (its mesh-file frame in the
/// world): the convex hull of each collision part reduced to at most 96
/// points, exactly as physics::StoneBodyModel::FromStone builds Bullet's
/// (called per part); mass and centre of mass from the stone.
/// @throws InputError "no collision shape", or the part's problem.
RigidBlock RigidBlockFromStone(const stones::Stone& stone, const Eigen::Isometry3d& mesh_pose,
                               double friction, double collision_margin);

/// The structure a plan describes: each placement's stone at its settled
/// pose, shaped by the same convex hulls the planner's Bullet worlds used
/// (each collision part reduced to at most 96 points, as
/// physics::StoneBodyModel::FromStone does), so settled contacts are found
/// where Bullet held them; mass and centre of mass from the library,
/// friction from the plan's stone record (the Coulomb coefficient the plan
/// was made for). The ground is z = 0 with the plan's friction.
/// @throws InputError "SOURCE: no placements", "SOURCE: placement N (stone
///   'x') has no settled pose" (an identity settled pose where the target
///   pose is not), or a stone the library does not hold or refused.
/// Messages start with `source` (the plan's file name).
BlockStructure StructureFromPlan(const planning::Plan& plan, const stones::StoneLibrary& library,
                                 const std::string& source = "plan");

/// Finds the contact interfaces of `structure` (pairs of convex parts of
/// different blocks, and each part with the ground, closer than
/// gap_tolerance), then solves the equilibrium LP and, when feasible, the
/// load factor LP in each direction.
/// Preconditions: options.friction_facets >= 3, load_directions >= 1,
/// gap_tolerance > 0, max_penetration >= 0.
/// @throws InputError naming the input and the problem for: a structure
///   with no mobile block; a mobile block without a positive mass or with
///   a part whose points span no volume; a non-finite pose; a block below
///   the ground by more than max_penetration; two blocks whose hulls
///   overlap deeper than max_penetration ("blocks 'a' and 'b' interpenetrate
///   by 3.1 mm (more than 2.0 mm)").
/// @throws std::invalid_argument when an option breaks a precondition.
EquilibriumResult AnalyzeEquilibrium(const BlockStructure& structure,
                                     const EquilibriumOptions& options = {});

/// The contact interfaces alone (the first stage of AnalyzeEquilibrium),
/// com_margin filled in. Same preconditions and errors.
std::vector<ContactInterface> FindContactInterfaces(const BlockStructure& structure,
                                                    const EquilibriumOptions& options = {});

/// The result as JSON (SI units; block names from `structure`; NaN as
/// null): what `cairn verify --json` prints and a server would send.
nlohmann::json EquilibriumToJson(const EquilibriumResult& result, const BlockStructure& structure);

}  // namespace cairn::analysis
