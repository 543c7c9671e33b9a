#include "engine/robot/grasp_trial.h"

#include <chrono>
#include <stdexcept>

#include "engine/physics/world.h"

namespace cairn::robot {
namespace {

Eigen::AlignedBox3d HullBounds(const stones::Stone& stone, const Eigen::Isometry3d& pose) {
  Eigen::AlignedBox3d box;
  for (const stones::ConvexPart& part : stone.collision_parts) {
    for (const Eigen::Vector3d& p : part.points) box.extend(pose * p);
  }
  return box;
}

}  // namespace

Eigen::Isometry3d SettleOnTable(const stones::Stone& stone) {
  physics::World world;
  const auto model = physics::StoneBodyModel::FromStone(stone, world.options().collision_margin);
  // The body frame's z is the principal axis of largest inertia (FromStone
  // orders them ascending): the identity body pose lies it on its broad face.
  const physics::BodyId id = world.AddStone(model, model->mesh_from_body().inverse(),
                                            physics::Material{stone.friction, 0});
  Eigen::Isometry3d body = world.Pose(id);
  double lowest = 1e300;
  for (const Eigen::Vector3d& p : world.WorldPoints(id)) lowest = std::min(lowest, p.z());
  body.translation().z() += 0.01 - lowest;
  world.SetPose(id, body);
  world.Step(3 * 240);  // 3 s at the world's 1/240 s step
  return RestAt(stone, world.MeshPose(id), Eigen::Vector2d::Zero(), 0.0);
}

Eigen::Isometry3d RestAt(const stones::Stone& stone, const Eigen::Isometry3d& rest,
                         const Eigen::Vector2d& xy, double z) {
  const Eigen::Vector3d com = rest * stone.mass.center_of_mass;
  const double lowest = HullBounds(stone, rest).min().z();
  Eigen::Isometry3d pose = rest;
  pose.pretranslate(Eigen::Vector3d(xy.x() - com.x(), xy.y() - com.y(), z - lowest));
  return pose;
}

GraspTrial RunGraspTrial(const Cell& cell, const std::vector<const stones::Stone*>& stones,
                         const std::vector<Eigen::Isometry3d>& rests,
                         const std::vector<const GraspSet*>& grasps, int i, double slot_gap,
                         const ReachOptions& options) {
  const int n = static_cast<int>(stones.size());
  if (n < 4 || rests.size() != stones.size() || grasps.size() != stones.size() || i < 0 || i >= n) {
    throw std::invalid_argument("RunGraspTrial: needs at least 4 stones, a rest and grasps each");
  }
  const auto start = std::chrono::steady_clock::now();
  auto at = [&](int k) { return static_cast<size_t>(((k % n) + n) % n); };
  const stones::Stone& stone = *stones[at(i)];
  const Eigen::Vector2d tray = cell.tray_area.Centre();
  const Eigen::Isometry3d table_pose = RestAt(stone, rests[at(i)], tray, cell.stacking_site_z);
  const Eigen::AlignedBox3d here = HullBounds(stone, table_pose);
  std::vector<PlacedStone> tray_stones;
  for (int side : {-1, 1}) {
    const stones::Stone& other = *stones[at(i + side)];
    Eigen::Isometry3d pose = RestAt(other, rests[at(i + side)], tray, cell.stacking_site_z);
    const Eigen::AlignedBox3d box = HullBounds(other, pose);
    const double shift = side > 0 ? here.max().x() + slot_gap - box.min().x()
                                  : here.min().x() - slot_gap - box.max().x();
    pose.pretranslate(Eigen::Vector3d(shift, 0, 0));
    tray_stones.push_back({&other, pose});
  }
  std::vector<PlacedStone> stack;
  double top = cell.stacking_site_z;
  for (int k = 1; k <= 3; ++k) {
    const stones::Stone& below = *stones[at(i + k)];
    const Eigen::Isometry3d pose = RestAt(below, rests[at(i + k)], cell.stacking_site_xy, top);
    top = HullBounds(below, pose).max().z();
    stack.push_back({&below, pose});
  }
  const Eigen::Isometry3d tower_pose = RestAt(stone, rests[at(i)], cell.stacking_site_xy, top);
  GraspTrial trial;
  trial.id = stone.id;
  trial.tower_top = top;
  trial.candidates = static_cast<int>(grasps[at(i)]->candidates.size());
  trial.answer = GraspableAndReachable(cell, stone, *grasps[at(i)], table_pose, tray_stones,
                                       tower_pose, stack, options);
  trial.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return trial;
}

}  // namespace cairn::robot
