#pragma once

#include <Eigen/Geometry>
#include <memory>

namespace cairn::physics {

/// Index of a body in a World, stable for the World's lifetime.
using BodyId = int;

/// Settings of a simulated world. Units are SI (metres, seconds, kg).
struct WorldOptions {
  /// Gravity in the world frame (z up).
  Eigen::Vector3d gravity{0.0, 0.0, -9.81};
  /// Fixed integration step. 1/240 s keeps a 10 cm stone falling at 1 m/s
  /// from moving more than ~4 mm per step, well under its size.
  double time_step = 1.0 / 240.0;
  /// Bullet's default collision margin (4 cm) is a third of a stone; 1 mm
  /// keeps contacts within the accuracy the planner judges poses at.
  double collision_margin = 0.001;
};

/// A Bullet rigid-body world in double precision with a static ground plane at
/// z = 0. Not thread safe: use one World per task.
class World {
 public:
  explicit World(const WorldOptions& options = {});
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  /// Adds a dynamic box. `half_extents` in metres, all > 0; `mass` > 0 kg.
  /// @throws std::invalid_argument when a precondition does not hold.
  BodyId AddBox(const Eigen::Vector3d& half_extents, double mass, const Eigen::Isometry3d& pose);

  /// Advances the simulation by `steps` fixed steps of options().time_step.
  void Step(int steps = 1);

  /// Pose of the body's centre-of-mass frame in the world.
  /// @throws std::out_of_range for an unknown id.
  Eigen::Isometry3d Pose(BodyId body) const;

  /// Linear velocity of the body's centre of mass, m/s.
  Eigen::Vector3d LinearVelocity(BodyId body) const;

  /// Total kinetic energy (translational + rotational) of all dynamic bodies, J.
  double KineticEnergy() const;

  const WorldOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cairn::physics
