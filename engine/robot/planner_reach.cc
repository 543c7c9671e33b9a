#include "engine/robot/planner_reach.h"

#include <limits>
#include <map>
#include <memory>

#include "engine/execution/reality_world.h"
#include "engine/physics/world.h"
#include "engine/planning/parameters.h"

namespace cairn::robot {

Eigen::Isometry3d AssumedTrayPose(const Cell& cell, const stones::Stone& stone) {
  const auto body = physics::StoneBodyModel::FromStone(
      stone, planning::PlannerParameters::Default().collision_margin);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = execution::LyingRotation(*body, 0.0);
  double lowest = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3d& v : stone.mesh.vertices) lowest = std::min(lowest, (pose * v).z());
  const Eigen::Vector3d com = pose * stone.mass.center_of_mass;
  const Eigen::Vector2d centre = cell.tray_area.Centre();
  pose.translation() =
      Eigen::Vector3d(centre.x() - com.x(), centre.y() - com.y(), cell.stacking_site_z - lowest);
  return pose;
}

planning::PlaceableQuery PlannerReachQuery(const Cell& cell, std::vector<const stones::Stone*> pool,
                                           const ReachOptions& options) {
  struct Cache {
    std::map<int, GraspSet> grasps;
    std::map<int, Eigen::Isometry3d> tray;
  };
  auto cache = std::make_shared<Cache>();
  return [cell, pool = std::move(pool), options, cache](const planning::CandidateOutcome& candidate,
                                                        const planning::StackState& stack) {
    const int index = candidate.stone_index;
    if (index < 0 || index >= static_cast<int>(pool.size())) {
      return std::string("no stone ") + std::to_string(index) + " in the pool";
    }
    const stones::Stone& stone = *pool[static_cast<size_t>(index)];
    auto grasps = cache->grasps.find(index);
    if (grasps == cache->grasps.end()) {
      grasps = cache->grasps.emplace(index, ComputeGraspCandidates(stone, cell.gripper)).first;
      cache->tray.emplace(index, AssumedTrayPose(cell, stone));
    }
    std::vector<PlacedStone> below;
    for (const planning::StackStone& s : stack.stones) {
      below.push_back({pool[static_cast<size_t>(s.pool_index)], s.mesh_pose});
    }
    const GraspAnswer answer =
        GraspableAndReachable(cell, stone, grasps->second, cache->tray.at(index), {},
                              candidate.mesh_pose, below, options);
    return answer.grasp ? std::string() : "no grasp of " + stone.id + ": " + answer.reason;
  };
}

}  // namespace cairn::robot
