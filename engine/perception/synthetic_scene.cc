#include "engine/perception/synthetic_scene.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <random>
#include <stdexcept>

#include "engine/perception/frames.h"
#include "engine/physics/world.h"

namespace cairn::perception {

namespace {

Eigen::Quaterniond RandomRotation(std::mt19937_64& rng) {
  // Shoemake's uniform quaternion.
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double u1 = u(rng), u2 = u(rng), u3 = u(rng);
  const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
  return Eigen::Quaterniond(a * std::sin(2 * M_PI * u2), a * std::cos(2 * M_PI * u2),
                            b * std::sin(2 * M_PI * u3), b * std::cos(2 * M_PI * u3))
      .normalized();
}

double LowestZ(const geometry::TriangleMesh& mesh, const Eigen::Isometry3d& pose) {
  double z = std::numeric_limits<double>::infinity();
  for (const auto& v : mesh.vertices) z = std::min(z, (pose * v).z());
  return z;
}

}  // namespace

Eigen::Isometry3d DefaultCameraPose(const SyntheticSceneOptions& options) {
  return LookAt({0.0, -options.camera_back, options.camera_height}, {0.0, 0.0, 0.0},
                Eigen::Vector3d::UnitZ());
}

SyntheticScene RenderScene(const std::vector<const stones::Stone*>& stones,
                           const std::vector<Eigen::Isometry3d>& world_poses,
                           const Eigen::Isometry3d& camera_pose,
                           const SyntheticSceneOptions& options) {
  if (stones.size() != world_poses.size())
    throw std::invalid_argument("RenderScene: one pose per stone");
  SyntheticScene scene;
  scene.camera_pose = camera_pose;
  scene.intrinsics = options.intrinsics;
  const VirtualCamera camera(options.intrinsics, camera_pose);
  geometry::TriangleMesh table =
      geometry::MakeBox({options.table_size.x(), options.table_size.y(), 0.02});
  Eigen::Isometry3d table_pose = Eigen::Isometry3d::Identity();
  table_pose.translation() = Eigen::Vector3d(0, 0, -0.01);  // top face at z = 0
  std::vector<PlacedMesh> placed{{&table, table_pose, -1}};
  for (std::size_t i = 0; i < stones.size(); ++i)
    placed.push_back({&stones[i]->mesh, world_poses[i], static_cast<int>(i) + 1});
  const DepthImage image = camera.Render(placed);
  scene.cloud = camera.ToCloud(image, options.noise, options.seed * 7919 + 17);
  for (std::size_t i = 0; i < stones.size(); ++i) {
    SceneStone stone;
    stone.id = stones[i]->id;
    stone.pose_world = world_poses[i];
    stone.pose_camera = camera_pose.inverse() * world_poses[i];
    stone.visible_pixels = static_cast<int>(
        std::count(image.label.begin(), image.label.end(), static_cast<int>(i) + 1));
    const DepthImage alone = camera.Render({{&stones[i]->mesh, world_poses[i], 1}});
    const auto alone_pixels = std::count(alone.label.begin(), alone.label.end(), 1);
    stone.visible_share =
        alone_pixels > 0 ? static_cast<double>(stone.visible_pixels) / alone_pixels : 0.0;
    scene.stones.push_back(stone);
  }
  return scene;
}

SyntheticScene SynthesizeScene(const std::vector<stones::Stone>& library,
                               const SyntheticSceneOptions& options) {
  if (options.stones < 0) throw std::invalid_argument("SynthesizeScene: negative stone count");
  std::vector<const stones::Stone*> usable;
  for (const auto& stone : library) {
    if (stone.status != stones::StoneStatus::kRefused && !stone.mesh.empty())
      usable.push_back(&stone);
  }
  if (static_cast<int>(usable.size()) < options.stones) {
    throw std::invalid_argument("SynthesizeScene: the library has " +
                                std::to_string(usable.size()) + " usable stones, fewer than the " +
                                std::to_string(options.stones) + " asked for");
  }
  std::mt19937_64 rng(options.seed);
  std::shuffle(usable.begin(), usable.end(), rng);
  usable.resize(options.stones);

  // Drop positions: rejection sampling with a minimum separation, relaxed
  // step by step when the stones do not fit.
  std::uniform_real_distribution<double> ux(-options.drop_area.x() / 2, options.drop_area.x() / 2);
  std::uniform_real_distribution<double> uy(-options.drop_area.y() / 2, options.drop_area.y() / 2);
  std::vector<Eigen::Vector2d> xy;
  double separation = options.min_separation;
  while (static_cast<int>(xy.size()) < options.stones) {
    bool placed = false;
    for (int attempt = 0; attempt < 200 && !placed; ++attempt) {
      const Eigen::Vector2d candidate(ux(rng), uy(rng));
      placed = std::all_of(xy.begin(), xy.end(), [&](const Eigen::Vector2d& o) {
        return (o - candidate).norm() >= separation;
      });
      if (placed) xy.push_back(candidate);
    }
    if (!placed) separation *= 0.9;
  }

  std::vector<Eigen::Isometry3d> poses;
  for (int i = 0; i < options.stones; ++i) {
    const stones::Stone& stone = *usable[i];
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = RandomRotation(rng).toRotationMatrix();
    // Put the stone's centroid over the drop point, its lowest point at drop height.
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (const auto& v : stone.mesh.vertices) centroid += v;
    centroid /= static_cast<double>(stone.mesh.vertices.size());
    pose.translation() = Eigen::Vector3d(xy[i].x(), xy[i].y(), 0.0) - pose.linear() * centroid;
    pose.translation().z() +=
        (options.settle ? options.drop_height : 0.0) - LowestZ(stone.mesh, pose);
    poses.push_back(pose);
  }

  if (options.settle) {
    physics::World world;
    std::vector<physics::BodyId> bodies;
    for (int i = 0; i < options.stones; ++i) {
      physics::Material material;
      material.friction = usable[i]->friction;
      material.restitution = usable[i]->restitution;
      bodies.push_back(world.AddStone(*usable[i], poses[i], material));
    }
    const int max_steps = static_cast<int>(options.settle_seconds / world.options().time_step);
    int calm = 0;
    for (int step = 0; step < max_steps; ++step) {
      world.Step(1);
      // At rest: under 0.1 mJ in total for a quarter second.
      calm = world.KineticEnergy() < 1e-4 ? calm + 1 : 0;
      if (step > 30 && calm * world.options().time_step > 0.25) break;
    }
    for (int i = 0; i < options.stones; ++i) poses[i] = world.MeshPose(bodies[i]);
  }
  return RenderScene(usable, poses, DefaultCameraPose(options), options);
}

std::string SceneTruthToJson(const SyntheticScene& scene) {
  nlohmann::json stones = nlohmann::json::array();
  for (const auto& s : scene.stones) {
    stones.push_back({{"id", s.id},
                      {"pose_world", PoseToJson(s.pose_world)},
                      {"pose_camera", PoseToJson(s.pose_camera)},
                      {"visible_pixels", s.visible_pixels},
                      {"visible_share", s.visible_share}});
  }
  const auto& k = scene.intrinsics;
  const nlohmann::json json = {{"schema", "cairn.scene_truth/1"},
                               {"frame",
                                "poses of each stone's mesh-file frame, metres; camera: optical "
                                "frame (x right, y down, z forward)"},
                               {"camera_pose", PoseToJson(scene.camera_pose)},
                               {"intrinsics",
                                {{"width", k.width},
                                 {"height", k.height},
                                 {"fx", k.fx},
                                 {"fy", k.fy},
                                 {"cx", k.cx},
                                 {"cy", k.cy}}},
                               {"stones", stones}};
  return json.dump(2) + "\n";
}

}  // namespace cairn::perception
