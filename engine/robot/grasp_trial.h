#pragma once

// The grasp acceptance scenario of issue 17, shared by the test, `cairn bench
// grasps` and `cairn robot grasps`: each stone settled on the table on its
// broad face at the tray centre between two other stones of the set, and set
// on top of a stand-in 3-stone tower at the stacking site.

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "engine/robot/cell.h"
#include "engine/robot/grasp.h"
#include "engine/stones/stone.h"

namespace cairn::robot {

/// Drops `stone` on a table (a Bullet ground plane, engine/physics/world.h)
/// on its broad face, as engine/execution/reality_world.cc lays out the
/// tray: the principal axis of largest inertia vertical, zero yaw, its lowest
/// point 1 cm up, 3 s to settle. Returns the settled mesh pose moved so that
/// the centre of mass lies over (0, 0) and the lowest hull point at z = 0.
/// @throws std::invalid_argument as physics::StoneBodyModel::FromStone.
Eigen::Isometry3d SettleOnTable(const stones::Stone& stone);

/// `rest` (a pose from SettleOnTable) moved so that the centre of mass lies
/// over `xy` and the lowest hull point at height `z`.
Eigen::Isometry3d RestAt(const stones::Stone& stone, const Eigen::Isometry3d& rest,
                         const Eigen::Vector2d& xy, double z);

/// One stone's trial.
struct GraspTrial {
  std::string id;
  GraspAnswer answer;
  int candidates = 0;    ///< in its GraspSet
  double seconds = 0;    ///< the reach check (and the candidates, when computed here)
  double tower_top = 0;  ///< m: the stand-in tower's height
};

/// For stone i of `stones` (each with its `rests[i]` from SettleOnTable and
/// its candidates `grasps[i]`): the stone at the tray centre, stones i-1 and
/// i+1 (cyclically) lying `slot_gap` beyond its sides along x (the tray
/// slots of RealityOptions are 4 cm wider than the stones); the tower:
/// stones i+1, i+2, i+3 stacked at the site in their rest orientation, each
/// centre of mass over the site and each lowest point on the highest point
/// of the one below (a stand-in for a planned tower), stone i on top the
/// same way. Obstacles: the table, the two tray neighbours; the table and
/// the three tower stones. Precondition: at least 4 stones, equal sizes.
/// @throws std::invalid_argument otherwise.
GraspTrial RunGraspTrial(const Cell& cell, const std::vector<const stones::Stone*>& stones,
                         const std::vector<Eigen::Isometry3d>& rests,
                         const std::vector<const GraspSet*>& grasps, int i, double slot_gap = 0.04,
                         const ReachOptions& options = {});

}  // namespace cairn::robot
