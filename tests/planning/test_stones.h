// Analytic stones for tests: boxes and ellipsoids with exact mass properties.
#pragma once

#include <string>
#include <vector>

#include "engine/core/error.h"
#include "engine/geometry/mass_properties.h"
#include "engine/geometry/support_polygon.h"
#include "engine/geometry/triangle_mesh.h"
#include "engine/planning/plan.h"
#include "engine/planning/pose_search.h"
#include "engine/stones/stone.h"

namespace cairn::testing {

inline stones::Stone MakeAnalyticStone(const std::string& id, geometry::TriangleMesh mesh,
                                       double density = 2600.0) {
  stones::Stone stone;
  stone.id = id;
  stone.mesh_file = id + ".obj";
  stone.unit_scale = 1.0;
  stone.mass = geometry::ComputeMassProperties(mesh, density);
  stone.collision_parts.push_back(stones::ConvexPart{mesh.vertices});
  stone.simulation_mesh = mesh;
  stone.mesh = std::move(mesh);
  return stone;
}

/// SearchNextPlacement's options for `step`, drawn from `seed`, on `threads`.
inline planning::StepSearchOptions Step(int step, unsigned long long seed, int threads) {
  planning::StepSearchOptions options;
  options.step = step;
  options.seed = seed;
  options.threads = threads;
  return options;
}

/// A translation-only pose.
inline Eigen::Isometry3d At(double x, double y, double z) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(x, y, z);
  return pose;
}

/// A box of `size` (m), centred on its mesh frame.
inline stones::Stone MakeBoxStone(const std::string& id, const Eigen::Vector3d& size) {
  return MakeAnalyticStone(id, geometry::MakeBox(size));
}

/// A stack of one 12 x 12 x 5 cm box (pool index 0, MakeBoxStone of that
/// size) resting on the ground at the origin, its support polygon its bottom
/// face.
inline planning::StackState GroundBoxStack(double collision_margin) {
  planning::StackState stack;
  stack.stones.push_back(planning::StackStone{
      0,
      At(0, 0, 0.025 + collision_margin),
      geometry::ComputeSupportPolygon(
          {{-0.06, -0.06, 0}, {0.06, -0.06, 0}, {0.06, 0.06, 0}, {-0.06, 0.06, 0}}, 0.002),
      {}});
  return stack;
}

/// The message reading `plan` (as JSON) throws, or "" when it is read.
inline std::string PlanReadError(const nlohmann::json& plan) {
  try {
    planning::PlanFromJson(plan, "plan");
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

/// The message PlannerParameters::Validate() throws for `key`=`value` set on
/// the defaults, or "" when it passes.
inline std::string ValidationError(const std::string& key, const std::string& value) {
  planning::PlannerParameters p;
  p.Set(key, value);
  try {
    p.Validate();
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

/// An ellipsoid of `radii` (m), centred on its mesh frame.
inline stones::Stone MakeEllipsoidStone(const std::string& id, const Eigen::Vector3d& radii) {
  return MakeAnalyticStone(id, geometry::MakeEllipsoid(radii, 12, 16));
}

/// Pointers to `stones`, in order: the pool a planner takes.
inline std::vector<const stones::Stone*> PoolOf(const std::vector<stones::Stone>& stones) {
  std::vector<const stones::Stone*> out;
  for (const auto& s : stones) out.push_back(&s);
  return out;
}

/// Five analytic stones (four boxes and a pebble) the tower tests plan from.
struct BoxPool {
  std::vector<stones::Stone> stones{
      MakeBoxStone("slab_a", {0.16, 0.12, 0.05}),
      MakeBoxStone("slab_b", {0.14, 0.11, 0.045}),
      MakeBoxStone("block_c", {0.1, 0.09, 0.06}),
      MakeEllipsoidStone("pebble_d", {0.05, 0.04, 0.03}),
      MakeBoxStone("slab_e", {0.12, 0.1, 0.04}),
  };
  std::vector<const stones::Stone*> pool() const { return PoolOf(stones); }
};

}  // namespace cairn::testing
