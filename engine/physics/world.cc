#include "engine/physics/world.h"

#include <btBulletDynamicsCommon.h>

#include <stdexcept>
#include <string>
#include <vector>

namespace cairn::physics {

namespace {
btVector3 ToBt(const Eigen::Vector3d& v) { return btVector3(v.x(), v.y(), v.z()); }
Eigen::Vector3d FromBt(const btVector3& v) { return {v.x(), v.y(), v.z()}; }

btTransform ToBt(const Eigen::Isometry3d& pose) {
  const Eigen::Quaterniond q(pose.rotation());
  return btTransform(btQuaternion(q.x(), q.y(), q.z(), q.w()), ToBt(pose.translation()));
}

Eigen::Isometry3d FromBt(const btTransform& t) {
  const btQuaternion q = t.getRotation();
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()).normalized().toRotationMatrix();
  pose.translation() = FromBt(t.getOrigin());
  return pose;
}
}  // namespace

struct World::Impl {
  WorldOptions options;
  btDefaultCollisionConfiguration configuration;
  btCollisionDispatcher dispatcher{&configuration};
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btDiscreteDynamicsWorld world{&dispatcher, &broadphase, &solver, &configuration};
  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  std::vector<std::unique_ptr<btDefaultMotionState>> motion_states;
  std::vector<std::unique_ptr<btRigidBody>> bodies;  // index = BodyId
  std::unique_ptr<btRigidBody> ground;

  btRigidBody& Body(BodyId id) const {
    if (id < 0 || id >= static_cast<int>(bodies.size())) {
      throw std::out_of_range("physics::World: unknown body id " + std::to_string(id));
    }
    return *bodies[static_cast<size_t>(id)];
  }
};

World::World(const WorldOptions& options) : impl_(std::make_unique<Impl>()) {
  impl_->options = options;
  impl_->world.setGravity(ToBt(options.gravity));
  auto plane = std::make_unique<btStaticPlaneShape>(btVector3(0, 0, 1), 0.0);
  plane->setMargin(options.collision_margin);
  btRigidBody::btRigidBodyConstructionInfo info(0.0, nullptr, plane.get());
  impl_->ground = std::make_unique<btRigidBody>(info);
  impl_->world.addRigidBody(impl_->ground.get());
  impl_->shapes.push_back(std::move(plane));
}

World::~World() {
  for (auto& body : impl_->bodies) impl_->world.removeRigidBody(body.get());
  impl_->world.removeRigidBody(impl_->ground.get());
}

BodyId World::AddBox(const Eigen::Vector3d& half_extents, double mass,
                     const Eigen::Isometry3d& pose) {
  if (!(half_extents.minCoeff() > 0.0)) {
    throw std::invalid_argument("physics::World::AddBox: half extents must be positive");
  }
  if (!(mass > 0.0)) throw std::invalid_argument("physics::World::AddBox: mass must be positive");
  auto shape = std::make_unique<btBoxShape>(ToBt(half_extents));
  shape->setMargin(impl_->options.collision_margin);
  btVector3 inertia;
  shape->calculateLocalInertia(mass, inertia);
  auto motion = std::make_unique<btDefaultMotionState>(ToBt(pose));
  btRigidBody::btRigidBodyConstructionInfo info(mass, motion.get(), shape.get(), inertia);
  auto body = std::make_unique<btRigidBody>(info);
  impl_->world.addRigidBody(body.get());
  impl_->shapes.push_back(std::move(shape));
  impl_->motion_states.push_back(std::move(motion));
  impl_->bodies.push_back(std::move(body));
  return static_cast<BodyId>(impl_->bodies.size() - 1);
}

void World::Step(int steps) {
  // One fixed step per call, no interpolation substeps: results then depend
  // only on the number of steps, never on wall-clock time.
  for (int i = 0; i < steps; ++i) {
    impl_->world.stepSimulation(impl_->options.time_step, 0, impl_->options.time_step);
  }
}

Eigen::Isometry3d World::Pose(BodyId body) const {
  return FromBt(impl_->Body(body).getCenterOfMassTransform());
}

Eigen::Vector3d World::LinearVelocity(BodyId body) const {
  return FromBt(impl_->Body(body).getLinearVelocity());
}

double World::KineticEnergy() const {
  double energy = 0.0;
  for (const auto& body : impl_->bodies) {
    if (body->getInvMass() == 0.0) continue;
    const double mass = 1.0 / body->getInvMass();
    const btVector3 v = body->getLinearVelocity();
    const btVector3 w = body->getAngularVelocity();
    const btVector3 inv_inertia = body->getInvInertiaDiagLocal();
    const btVector3 w_local = body->getWorldTransform().getBasis().transpose() * w;
    double rotational = 0.0;
    for (int k = 0; k < 3; ++k) {
      if (inv_inertia[k] > 0.0) rotational += w_local[k] * w_local[k] / inv_inertia[k];
    }
    energy += 0.5 * mass * v.length2() + 0.5 * rotational;
  }
  return energy;
}

const WorldOptions& World::options() const { return impl_->options; }

}  // namespace cairn::physics
