#include "engine/physics/world.h"

#include <LinearMath/btConvexHullComputer.h>
#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/stones/stone.h"

namespace cairn::physics {

namespace {
btVector3 ToBt(const Eigen::Vector3d& v) {
  return btVector3(v.x(), v.y(), v.z());
}
Eigen::Vector3d FromBt(const btVector3& v) {
  return {v.x(), v.y(), v.z()};
}

btTransform ToBt(const Eigen::Isometry3d& pose) {
  const Eigen::Matrix3d r = pose.rotation();
  btMatrix3x3 basis(r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), r(2, 0), r(2, 1),
                    r(2, 2));
  return btTransform(basis, ToBt(pose.translation()));
}

Eigen::Isometry3d FromBt(const btTransform& t) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  const btMatrix3x3& b = t.getBasis();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) pose.linear()(i, j) = b[i][j];
  }
  pose.translation() = FromBt(t.getOrigin());
  return pose;
}

// Farthest-point sampling: a deterministic subset of at most `limit` points
// that spans the hull (first the point farthest from the centroid, then each
// time the point farthest from those chosen).
std::vector<Eigen::Vector3d> SampleHullPoints(const std::vector<Eigen::Vector3d>& points,
                                              size_t limit) {
  if (points.size() <= limit) return points;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : points) centroid += p;
  centroid /= static_cast<double>(points.size());
  std::vector<double> distance(points.size(), std::numeric_limits<double>::infinity());
  size_t next = 0;
  double best = -1.0;
  for (size_t i = 0; i < points.size(); ++i) {
    const double d = (points[i] - centroid).squaredNorm();
    if (d > best) {
      best = d;
      next = i;
    }
  }
  std::vector<Eigen::Vector3d> chosen;
  chosen.reserve(limit);
  while (chosen.size() < limit) {
    chosen.push_back(points[next]);
    best = -1.0;
    size_t farthest = 0;
    for (size_t i = 0; i < points.size(); ++i) {
      distance[i] = std::min(distance[i], (points[i] - points[next]).squaredNorm());
      if (distance[i] > best) {
        best = distance[i];
        farthest = i;
      }
    }
    if (best <= 0.0) break;
    next = farthest;
  }
  return chosen;
}

// Outward face planes (n, d: n·x <= d inside) of the convex hull of `points`.
std::vector<Eigen::Vector4d> HullPlanes(const std::vector<Eigen::Vector3d>& points) {
  std::vector<Eigen::Vector4d> planes;
  if (points.size() < 4) return planes;
  std::vector<double> coords;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : points) {
    coords.insert(coords.end(), {p.x(), p.y(), p.z()});
    centroid += p;
  }
  centroid /= static_cast<double>(points.size());
  btConvexHullComputer hull;
  hull.compute(coords.data(), static_cast<int>(3 * sizeof(double)), static_cast<int>(points.size()),
               0.0, 0.0);
  auto vertex = [&](int i) { return FromBt(hull.vertices[i]); };
  for (int f = 0; f < hull.faces.size(); ++f) {
    const btConvexHullComputer::Edge* e = &hull.edges[hull.faces[f]];
    const Eigen::Vector3d a = vertex(e->getSourceVertex());
    const btConvexHullComputer::Edge* next = e->getNextEdgeOfFace();
    const Eigen::Vector3d b = vertex(next->getSourceVertex());
    const Eigen::Vector3d c = vertex(next->getNextEdgeOfFace()->getSourceVertex());
    Eigen::Vector3d n = (b - a).cross(c - a);
    if (n.norm() < 1e-14) continue;
    n.normalize();
    if (n.dot(centroid - a) > 0.0) n = -n;
    planes.emplace_back(n.x(), n.y(), n.z(), n.dot(a));
  }
  return planes;
}
}  // namespace

// ---------------------------------------------------------------- model ----

struct StoneBodyModel::Impl {
  double mass = 0.0;
  Eigen::Vector3d moments = Eigen::Vector3d::Zero();
  Eigen::Isometry3d mesh_from_body = Eigen::Isometry3d::Identity();
  std::vector<Eigen::Vector3d> body_points;
  std::vector<std::vector<Eigen::Vector3d>> part_points;  // body_points split by part
  std::vector<Eigen::Vector4d> body_planes;               // of the first part's hull, body frame
  std::vector<std::vector<Eigen::Vector4d>> part_planes;  // of each part's hull
  // Bullet shapes are read-only while simulating, so worlds on different
  // threads may share them.
  std::vector<std::unique_ptr<btConvexHullShape>> hulls;
  std::unique_ptr<btCompoundShape> compound;  // only for several parts
  btCollisionShape* shape = nullptr;
};

StoneBodyModel::StoneBodyModel() : impl_(std::make_unique<Impl>()) {}
StoneBodyModel::~StoneBodyModel() = default;

std::shared_ptr<const StoneBodyModel> StoneBodyModel::FromStone(const stones::Stone& stone,
                                                                double collision_margin,
                                                                int max_hull_points) {
  if (stone.collision_parts.empty()) {
    throw std::invalid_argument("stone '" + stone.id + "' has no collision shape");
  }
  if (!(stone.mass.mass > 0.0)) {
    throw std::invalid_argument("stone '" + stone.id + "' has no positive mass");
  }
  std::shared_ptr<StoneBodyModel> model(new StoneBodyModel());
  Impl& m = *model->impl_;
  m.mass = stone.mass.mass;
  m.moments = stone.mass.principal_moments;
  m.mesh_from_body.linear() = stone.mass.principal_axes;
  m.mesh_from_body.translation() = stone.mass.center_of_mass;
  const Eigen::Isometry3d body_from_mesh = m.mesh_from_body.inverse();
  for (const stones::ConvexPart& part : stone.collision_parts) {
    auto hull = std::make_unique<btConvexHullShape>();
    for (const Eigen::Vector3d& p :
         SampleHullPoints(part.points, static_cast<size_t>(std::max(4, max_hull_points)))) {
      const Eigen::Vector3d b = body_from_mesh * p;
      m.body_points.push_back(b);
      hull->addPoint(ToBt(b), false);
    }
    m.part_points.emplace_back(m.body_points.end() - hull->getNumPoints(), m.body_points.end());
    const auto part_planes = HullPlanes(m.part_points.back());
    if (m.hulls.empty())
      m.body_planes = part_planes;  // the first part's planes (see ContactRegion)
    m.part_planes.push_back(part_planes);
    hull->recalcLocalAabb();
    hull->setMargin(collision_margin);
    // No initializePolyhedralFeatures(): Bullet 3.24 then skips its contact
    // perturbation and, with SAT off (too slow for ~100-point hulls), adds
    // one point per step. Perturbation (see World) finds a face's corners.
    m.hulls.push_back(std::move(hull));
  }
  if (m.hulls.size() == 1) {
    m.shape = m.hulls.front().get();
  } else {
    m.compound = std::make_unique<btCompoundShape>();
    for (auto& hull : m.hulls) m.compound->addChildShape(btTransform::getIdentity(), hull.get());
    m.compound->setMargin(collision_margin);
    m.shape = m.compound.get();
  }
  return model;
}

double StoneBodyModel::mass() const {
  return impl_->mass;
}
Eigen::Vector3d StoneBodyModel::principal_moments() const {
  return impl_->moments;
}
const Eigen::Isometry3d& StoneBodyModel::mesh_from_body() const {
  return impl_->mesh_from_body;
}
const std::vector<Eigen::Vector3d>& StoneBodyModel::body_points() const {
  return impl_->body_points;
}
const std::vector<std::vector<Eigen::Vector3d>>& StoneBodyModel::part_points() const {
  return impl_->part_points;
}
const std::vector<Eigen::Vector4d>& StoneBodyModel::body_planes() const {
  return impl_->body_planes;
}
const std::vector<std::vector<Eigen::Vector4d>>& StoneBodyModel::part_planes() const {
  return impl_->part_planes;
}

// ---------------------------------------------------------------- world ----

bool BodyState::operator==(const BodyState& o) const {
  // Bit-identical, not merely equal (distinguishes -0.0 and NaN payloads).
  return std::memcmp(transform.data(), o.transform.data(), sizeof(transform)) == 0 &&
         std::memcmp(linear_velocity.data(), o.linear_velocity.data(), sizeof(linear_velocity)) ==
             0 &&
         std::memcmp(angular_velocity.data(), o.angular_velocity.data(),
                     sizeof(angular_velocity)) == 0 &&
         std::memcmp(applied_force.data(), o.applied_force.data(), sizeof(applied_force)) == 0 &&
         mobile == o.mobile && std::memcmp(&friction, &o.friction, sizeof(double)) == 0 &&
         std::memcmp(&restitution, &o.restitution, sizeof(double)) == 0;
}

namespace {
struct BodyRecord {
  std::unique_ptr<btRigidBody> body;
  std::unique_ptr<btCollisionShape> owned_shape;  // boxes
  std::shared_ptr<const StoneBodyModel> model;    // stones
  double mass = 0.0;
  btVector3 inertia{0, 0, 0};
  Eigen::Isometry3d mesh_from_body = Eigen::Isometry3d::Identity();
  std::vector<Eigen::Vector3d> body_points;
  std::vector<Eigen::Vector4d> body_planes;
  btVector3 applied_force{0, 0, 0};
  bool mobile = true;
};
}  // namespace

struct World::Impl {
  WorldOptions options;
  btDefaultCollisionConfiguration configuration;
  btCollisionDispatcher dispatcher{&configuration};
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btDiscreteDynamicsWorld world{&dispatcher, &broadphase, &solver, &configuration};
  std::unique_ptr<btStaticPlaneShape> plane;
  std::unique_ptr<btRigidBody> ground;
  std::unique_ptr<btBoxShape> plinth_shape;
  std::unique_ptr<btRigidBody> plinth;
  std::vector<BodyRecord> bodies;  // index = BodyId
  bool needs_rebuild = false;
  long long steps = 0;

  BodyRecord& Record(BodyId id) {
    if (id < 0 || id >= static_cast<int>(bodies.size())) {
      throw std::out_of_range("physics::World: unknown body id " + std::to_string(id));
    }
    return bodies[static_cast<size_t>(id)];
  }
  const BodyRecord& Record(BodyId id) const { return const_cast<Impl*>(this)->Record(id); }

  BodyId IdOf(const btCollisionObject* object) const {
    if (object == ground.get()) return kGround;
    if (object == plinth.get()) return kPlinth;
    return object->getUserIndex();
  }

  void ApplyMobility(BodyRecord& r) {
    btRigidBody& b = *r.body;
    if (r.mobile) {
      b.setMassProps(r.mass, r.inertia);
    } else {
      b.setMassProps(0.0, btVector3(0, 0, 0));
      b.setLinearVelocity(btVector3(0, 0, 0));
      b.setAngularVelocity(btVector3(0, 0, 0));
    }
    b.updateInertiaTensor();
    b.clearForces();
  }

  // Removes every object and adds it back in id order after emptying the
  // broadphase and resetting the solver: no manifold, cached pair or warm
  // start survives, and the broadphase is in the state of a new world.
  void Rebuild() {
    for (int i = static_cast<int>(bodies.size()) - 1; i >= 0; --i) {
      world.removeRigidBody(bodies[static_cast<size_t>(i)].body.get());
    }
    if (plinth) world.removeRigidBody(plinth.get());
    world.removeRigidBody(ground.get());
    broadphase.resetPool(&dispatcher);
    solver.reset();
    world.addRigidBody(ground.get());
    if (plinth) world.addRigidBody(plinth.get());
    for (auto& r : bodies) {
      ApplyMobility(r);
      world.addRigidBody(r.body.get());
    }
    needs_rebuild = false;
  }

  BodyId Add(BodyRecord record, const btTransform& body_pose, btCollisionShape* shape,
             const Material& material) {
    btRigidBody::btRigidBodyConstructionInfo info(record.mass, nullptr, shape, record.inertia);
    info.m_startWorldTransform = body_pose;
    info.m_friction = material.friction;
    info.m_restitution = material.restitution;
    record.body = std::make_unique<btRigidBody>(info);
    record.body->setActivationState(DISABLE_DEACTIVATION);
    const BodyId id = static_cast<BodyId>(bodies.size());
    record.body->setUserIndex(id);
    world.addRigidBody(record.body.get());
    bodies.push_back(std::move(record));
    return id;
  }
};

World::World(const WorldOptions& options) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.options = options;
  // Several GJK queries with slightly rotated shapes per pair and step, until
  // the manifold holds 4 points: a stone lying on a face gets that face's
  // corners at once, not one point per step (the support polygon needs them).
  m.configuration.setConvexConvexMultipointIterations(5, 4);
  m.configuration.setPlaneConvexMultipointIterations(5, 4);
  m.world.setGravity(ToBt(options.gravity));
  btContactSolverInfo& solver_info = m.world.getSolverInfo();
  solver_info.m_numIterations = options.solver_iterations;
  // Fixed solver order (no SOLVER_RANDMIZE_ORDER) keeps runs reproducible.
  // Two fixed friction directions per contact, cached between steps: with
  // Bullet's default single friction direction along the sliding velocity a
  // stone resting on a 7° facet crept 5 mm/s sideways, unrestrained across
  // that direction.
  solver_info.m_solverMode = SOLVER_USE_WARMSTARTING | SOLVER_SIMD |
                             SOLVER_USE_2_FRICTION_DIRECTIONS |
                             SOLVER_ENABLE_FRICTION_DIRECTION_CACHING |
                             SOLVER_DISABLE_VELOCITY_DEPENDENT_FRICTION_DIRECTION;
  // Bullet's default only uses split impulses beyond 4 cm of penetration; at
  // stone scale every penetration is small, and resolving it by split
  // impulse keeps position correction from adding kinetic energy, which the
  // planner measures.
  solver_info.m_splitImpulse = 1;
  solver_info.m_splitImpulsePenetrationThreshold = -0.0002;
  // Sorted pair processing: results do not depend on hash-table layout.
  m.world.getDispatchInfo().m_deterministicOverlappingPairs = true;

  m.plane = std::make_unique<btStaticPlaneShape>(btVector3(0, 0, 1), 0.0);
  m.plane->setMargin(options.collision_margin);
  btRigidBody::btRigidBodyConstructionInfo info(0.0, nullptr, m.plane.get());
  info.m_friction = options.ground.friction;
  info.m_restitution = options.ground.restitution;
  m.ground = std::make_unique<btRigidBody>(info);
  m.ground->setUserIndex(kGround);
  m.world.addRigidBody(m.ground.get());
  if (options.plinth) {
    if (!(options.plinth_half_extents.minCoeff() > 0.0)) {
      throw std::invalid_argument("physics::World: plinth half extents must be positive");
    }
    m.plinth_shape = std::make_unique<btBoxShape>(ToBt(options.plinth_half_extents));
    m.plinth_shape->setMargin(options.collision_margin);
    btRigidBody::btRigidBodyConstructionInfo plinth_info(0.0, nullptr, m.plinth_shape.get());
    plinth_info.m_startWorldTransform.setIdentity();
    plinth_info.m_startWorldTransform.setOrigin(btVector3(0, 0, options.plinth_half_extents.z()));
    plinth_info.m_friction = options.ground.friction;
    plinth_info.m_restitution = options.ground.restitution;
    m.plinth = std::make_unique<btRigidBody>(plinth_info);
    m.plinth->setUserIndex(kPlinth);
    m.world.addRigidBody(m.plinth.get());
  }
}

World::~World() {
  for (auto& r : impl_->bodies) impl_->world.removeRigidBody(r.body.get());
  if (impl_->plinth) impl_->world.removeRigidBody(impl_->plinth.get());
  impl_->world.removeRigidBody(impl_->ground.get());
}

BodyId World::AddBox(const Eigen::Vector3d& half_extents, double mass,
                     const Eigen::Isometry3d& pose, const Material& material) {
  if (!(half_extents.minCoeff() > 0.0)) {
    throw std::invalid_argument("physics::World::AddBox: half extents must be positive");
  }
  if (!(mass > 0.0)) throw std::invalid_argument("physics::World::AddBox: mass must be positive");
  BodyRecord record;
  auto shape = std::make_unique<btBoxShape>(ToBt(half_extents));
  // btBoxShape keeps its margin inside the extents: the box stays exact.
  shape->setMargin(std::min(impl_->options.collision_margin, half_extents.minCoeff() * 0.5));
  record.mass = mass;
  shape->calculateLocalInertia(mass, record.inertia);
  for (int i = 0; i < 8; ++i) {
    record.body_points.emplace_back((i & 1 ? 1 : -1) * half_extents.x(),
                                    (i & 2 ? 1 : -1) * half_extents.y(),
                                    (i & 4 ? 1 : -1) * half_extents.z());
  }
  for (int axis = 0; axis < 3; ++axis) {
    for (int sign : {-1, 1}) {
      Eigen::Vector4d plane = Eigen::Vector4d::Zero();
      plane[axis] = sign;
      plane[3] = half_extents[axis];
      record.body_planes.push_back(plane);
    }
  }
  btCollisionShape* raw = shape.get();
  record.owned_shape = std::move(shape);
  if (impl_->needs_rebuild) impl_->Rebuild();
  return impl_->Add(std::move(record), ToBt(pose), raw, material);
}

BodyId World::AddStone(const stones::Stone& stone, const Eigen::Isometry3d& mesh_pose,
                       const Material& material) {
  return AddStone(StoneBodyModel::FromStone(stone, impl_->options.collision_margin), mesh_pose,
                  material);
}

BodyId World::AddStone(std::shared_ptr<const StoneBodyModel> model,
                       const Eigen::Isometry3d& mesh_pose, const Material& material) {
  if (!model) throw std::invalid_argument("physics::World::AddStone: null model");
  BodyRecord record;
  record.mass = model->mass();
  record.inertia = ToBt(model->principal_moments());
  record.mesh_from_body = model->mesh_from_body();
  record.body_points = model->body_points();
  record.body_planes = model->body_planes();
  btCollisionShape* shape = model->impl().shape;
  record.model = std::move(model);
  const Eigen::Isometry3d body_pose = mesh_pose * record.mesh_from_body;
  if (impl_->needs_rebuild) impl_->Rebuild();
  return impl_->Add(std::move(record), ToBt(body_pose), shape, material);
}

int World::body_count() const {
  return static_cast<int>(impl_->bodies.size());
}

Eigen::Isometry3d World::Pose(BodyId body) const {
  return FromBt(impl_->Record(body).body->getWorldTransform());
}

void World::SetPose(BodyId body, const Eigen::Isometry3d& pose) {
  btRigidBody& b = *impl_->Record(body).body;
  const btTransform t = ToBt(pose);
  b.setWorldTransform(t);
  b.setInterpolationWorldTransform(t);
}

Eigen::Isometry3d World::MeshPose(BodyId body) const {
  return Pose(body) * impl_->Record(body).mesh_from_body.inverse();
}

void World::SetMeshPose(BodyId body, const Eigen::Isometry3d& mesh_pose) {
  SetPose(body, mesh_pose * impl_->Record(body).mesh_from_body);
}

Eigen::Isometry3d World::MeshFromBody(BodyId body) const {
  return impl_->Record(body).mesh_from_body;
}

Eigen::Vector3d World::CenterOfMass(BodyId body) const {
  return FromBt(impl_->Record(body).body->getWorldTransform().getOrigin());
}

double World::Mass(BodyId body) const {
  return impl_->Record(body).mass;
}

std::vector<Eigen::Vector3d> World::WorldPoints(BodyId body) const {
  const BodyRecord& r = impl_->Record(body);
  const Eigen::Isometry3d pose = FromBt(r.body->getWorldTransform());
  std::vector<Eigen::Vector3d> out;
  out.reserve(r.body_points.size());
  for (const auto& p : r.body_points) out.push_back(pose * p);
  return out;
}

Eigen::Vector3d World::LinearVelocity(BodyId body) const {
  return FromBt(impl_->Record(body).body->getLinearVelocity());
}

Eigen::Vector3d World::AngularVelocity(BodyId body) const {
  return FromBt(impl_->Record(body).body->getAngularVelocity());
}

void World::SetVelocity(BodyId body, const Eigen::Vector3d& linear,
                        const Eigen::Vector3d& angular) {
  BodyRecord& r = impl_->Record(body);
  if (!r.mobile) return;  // an immobile body does not move
  r.body->setLinearVelocity(ToBt(linear));
  r.body->setAngularVelocity(ToBt(angular));
  r.body->setInterpolationLinearVelocity(ToBt(linear));
  r.body->setInterpolationAngularVelocity(ToBt(angular));
}

void World::SetMobile(BodyId body, bool mobile) {
  BodyRecord& r = impl_->Record(body);
  if (r.mobile == mobile) return;
  r.mobile = mobile;
  impl_->needs_rebuild = true;
}

bool World::IsMobile(BodyId body) const {
  return impl_->Record(body).mobile;
}

void World::SetAllMobile(bool mobile) {
  for (BodyId id = 0; id < body_count(); ++id) SetMobile(id, mobile);
}

void World::SetMaterial(BodyId body, const Material& material) {
  btRigidBody& b = *impl_->Record(body).body;
  b.setFriction(material.friction);
  b.setRestitution(material.restitution);
}

void World::SetDamping(BodyId body, double linear, double angular) {
  impl_->Record(body).body->setDamping(linear, angular);
}

void World::SetAppliedForce(BodyId body, const Eigen::Vector3d& force) {
  impl_->Record(body).applied_force = ToBt(force);
}

void World::ClearAppliedForces() {
  for (auto& r : impl_->bodies) r.applied_force.setZero();
}

void World::Step(int steps) {
  Impl& m = *impl_;
  if (m.needs_rebuild) m.Rebuild();
  // One fixed step per call, no interpolation substeps: results then depend
  // only on the number of steps, never on wall-clock time.
  for (int i = 0; i < steps; ++i) {
    for (auto& r : m.bodies) {
      if (r.mobile && !r.applied_force.isZero()) r.body->applyCentralForce(r.applied_force);
    }
    m.world.stepSimulation(m.options.time_step, 0, m.options.time_step);
    ++m.steps;
  }
}

long long World::steps_taken() const {
  return impl_->steps;
}

std::vector<Contact> World::Contacts() const {
  const Impl& m = *impl_;
  std::vector<Contact> contacts;
  if (m.needs_rebuild) return contacts;  // caches are cleared at the next step
  btDispatcher& dispatcher = const_cast<btCollisionDispatcher&>(m.dispatcher);
  const int manifolds = dispatcher.getNumManifolds();
  for (int i = 0; i < manifolds; ++i) {
    const btPersistentManifold* manifold = dispatcher.getManifoldByIndexInternal(i);
    BodyId a = m.IdOf(manifold->getBody0());
    BodyId b = m.IdOf(manifold->getBody1());
    const bool swap = a < 0;  // keep the ground or plinth as body b
    for (int k = 0; k < manifold->getNumContacts(); ++k) {
      const btManifoldPoint& point = manifold->getContactPoint(k);
      if (point.getDistance() > m.options.contact_distance) continue;
      Contact c;
      Eigen::Vector3d on_0 = FromBt(point.getPositionWorldOnA());
      Eigen::Vector3d on_1 = FromBt(point.getPositionWorldOnB());
      Eigen::Vector3d normal_on_1 = FromBt(point.m_normalWorldOnB);  // from body1 towards body0
      c.body_a = swap ? b : a;
      c.body_b = swap ? a : b;
      c.point_on_a = swap ? on_1 : on_0;
      c.point_on_b = swap ? on_0 : on_1;
      c.normal_on_b = swap ? Eigen::Vector3d(-normal_on_1) : normal_on_1;
      c.position = 0.5 * (on_0 + on_1);
      c.distance = point.getDistance();
      c.impulse = point.getAppliedImpulse();
      contacts.push_back(c);
    }
  }
  return contacts;
}

std::vector<Contact> World::ContactsOf(BodyId body) const {
  std::vector<Contact> out;
  for (const Contact& c : Contacts()) {
    if (c.body_a == body || c.body_b == body) out.push_back(c);
  }
  return out;
}

double World::SignedDistance(BodyId body, const Eigen::Vector3d& point) const {
  if (body == kGround) return point.z();
  if (body == kPlinth) {
    if (!impl_->plinth) return std::numeric_limits<double>::infinity();
    const Eigen::Vector3d& h = impl_->options.plinth_half_extents;
    const Eigen::Vector3d local = point - Eigen::Vector3d(0, 0, h.z());
    return (local.cwiseAbs() - h).maxCoeff();
  }
  const BodyRecord& r = impl_->Record(body);
  if (r.body_planes.empty()) return std::numeric_limits<double>::infinity();
  const Eigen::Isometry3d pose = FromBt(r.body->getWorldTransform());
  const Eigen::Vector3d local = pose.inverse() * point;
  double distance = -std::numeric_limits<double>::infinity();
  for (const Eigen::Vector4d& plane : r.body_planes) {
    distance = std::max(distance, plane.head<3>().dot(local) - plane[3]);
  }
  return distance;
}

std::vector<Eigen::Vector3d> World::ContactRegion(BodyId a, BodyId b, double band) const {
  std::vector<Eigen::Vector3d> region;
  bool touching = false;
  for (const Contact& c : ContactsOf(a)) {
    if (c.body_b == b || c.body_a == b) {
      touching = true;
      region.push_back(c.position);
    }
  }
  if (!touching) return region;
  for (const Eigen::Vector3d& p : WorldPoints(a)) {
    if (SignedDistance(b, p) <= band) region.push_back(p);
  }
  if (b >= 0) {
    for (const Eigen::Vector3d& p : WorldPoints(b)) {
      if (SignedDistance(a, p) <= band) region.push_back(p);
    }
  }
  return region;
}

double World::KineticEnergy(BodyId body) const {
  const BodyRecord& r = impl_->Record(body);
  if (!r.mobile) return 0.0;
  const btRigidBody& b = *r.body;
  const btVector3 v = b.getLinearVelocity();
  const btVector3 w_local = b.getWorldTransform().getBasis().transpose() * b.getAngularVelocity();
  double rotational = 0.0;
  for (int k = 0; k < 3; ++k) rotational += w_local[k] * w_local[k] * r.inertia[k];
  return 0.5 * r.mass * v.length2() + 0.5 * rotational;
}

double World::KineticEnergy() const {
  double energy = 0.0;
  for (BodyId id = 0; id < body_count(); ++id) energy += KineticEnergy(id);
  return energy;
}

WorldState World::SaveState() const {
  WorldState state;
  state.bodies.reserve(impl_->bodies.size());
  for (const BodyRecord& r : impl_->bodies) {
    BodyState s;
    const btTransform& t = r.body->getWorldTransform();
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) s.transform[3 * i + j] = t.getBasis()[i][j];
      s.transform[9 + i] = t.getOrigin()[i];
      s.linear_velocity[i] = r.body->getLinearVelocity()[i];
      s.angular_velocity[i] = r.body->getAngularVelocity()[i];
      s.applied_force[i] = r.applied_force[i];
    }
    s.mobile = r.mobile;
    s.friction = r.body->getFriction();
    s.restitution = r.body->getRestitution();
    state.bodies.push_back(s);
  }
  return state;
}

void World::RestoreState(const WorldState& state) {
  Impl& m = *impl_;
  if (state.bodies.size() != m.bodies.size()) {
    throw std::invalid_argument("physics::World::RestoreState: state has " +
                                std::to_string(state.bodies.size()) + " bodies, world has " +
                                std::to_string(m.bodies.size()));
  }
  for (size_t n = 0; n < m.bodies.size(); ++n) {
    BodyRecord& r = m.bodies[n];
    const BodyState& s = state.bodies[n];
    const auto& x = s.transform;
    btTransform t(btMatrix3x3(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8]),
                  btVector3(x[9], x[10], x[11]));
    r.mobile = s.mobile;
    r.applied_force = btVector3(s.applied_force[0], s.applied_force[1], s.applied_force[2]);
    btRigidBody& b = *r.body;
    b.setWorldTransform(t);
    b.setInterpolationWorldTransform(t);
    const btVector3 v(s.linear_velocity[0], s.linear_velocity[1], s.linear_velocity[2]);
    const btVector3 w(s.angular_velocity[0], s.angular_velocity[1], s.angular_velocity[2]);
    b.setFriction(s.friction);
    b.setRestitution(s.restitution);
    m.ApplyMobility(r);  // zeroes the velocity of an immobile body, as saved
    b.setLinearVelocity(v);
    b.setAngularVelocity(w);
    b.setInterpolationLinearVelocity(v);
    b.setInterpolationAngularVelocity(w);
  }
  m.Rebuild();
}

const WorldOptions& World::options() const {
  return impl_->options;
}

}  // namespace cairn::physics
