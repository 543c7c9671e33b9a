#pragma once

// The planner's reach query (issue 17): "is this pose graspable and
// reachable?", asked by the pose search of every candidate that passed its
// own checks, so that `cairn plan --cell` never proposes a pose the cell's
// arm cannot place.
//
// At plan time the tray pose of a stone is not known yet, only how the tray
// lays it: on its broad face (execution::LyingRotation), at the tray's
// centre. The grasp's approach tilt at both ends does not depend on the
// stone's yaw in the tray, and the tower end — the pose itself, the stones
// below it — is exactly the one the candidate has; the tray end's IK and
// neighbours are the executor's to check again (RobotDriver::CanPlace) on
// the measured tray.

#include <vector>

#include "engine/planning/pose_search.h"
#include "engine/robot/cell.h"
#include "engine/robot/grasp.h"

namespace cairn::robot {

/// A PlaceableQuery for `cell` and `pool` (the planner's stones, its
/// indices): GraspableAndReachable at the tray pose above and at the
/// candidate's pose on the stack, the reason of the closest miss when no
/// grasp works. Grasp candidates are computed once per stone, on first use.
/// Not thread safe (the pose search calls it from one thread).
planning::PlaceableQuery PlannerReachQuery(const Cell& cell, std::vector<const stones::Stone*> pool,
                                           const ReachOptions& options = {});

/// Where the tray lays `stone` as the planner assumes it: its broad face
/// down (LyingRotation, yaw 0), its lowest point on the table, its centre of
/// mass over the tray's centre.
Eigen::Isometry3d AssumedTrayPose(const Cell& cell, const stones::Stone& stone);

}  // namespace cairn::robot
