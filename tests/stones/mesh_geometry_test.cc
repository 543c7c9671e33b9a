// Validation, mass properties (exact on analytic solids), repair,
// simplification, convex hull and decomposition.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "engine/geometry/convex_hull.h"
#include "engine/geometry/mass_properties.h"
#include "engine/geometry/mesh_repair.h"
#include "engine/geometry/mesh_simplify.h"
#include "engine/geometry/mesh_validation.h"

namespace cairn::geometry {
namespace {

// Volume, centroid and second moments ∫ x xᵀ dV of a polyhedron from
// tetrahedra (p, a, b, c) about its vertex centroid p, using the closed form
// ∫_T x_i x_j dV = V/20 (Σ_k v_ki v_kj + (Σ_k v_ki)(Σ_k v_kj)) over the four
// corners (Tonon 2004) — a different formula from the engine's covariance one.
struct ReferenceMoments {
  double volume = 0.0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inertia_about_centroid = Eigen::Matrix3d::Zero();  // unit density
};

ReferenceMoments Reference(const TriangleMesh& mesh) {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (const auto& v : mesh.vertices) p += v;
  p /= static_cast<double>(mesh.vertices.size());
  double volume = 0.0;
  Eigen::Vector3d first = Eigen::Vector3d::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
  for (const auto& f : mesh.faces) {
    const Eigen::Vector3d corners[4] = {p, mesh.vertices[f[0]], mesh.vertices[f[1]],
                                        mesh.vertices[f[2]]};
    const double v = (corners[1] - p).dot((corners[2] - p).cross(corners[3] - p)) / 6.0;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Matrix3d products = Eigen::Matrix3d::Zero();
    for (const auto& c : corners) {
      sum += c;
      products += c * c.transpose();
    }
    volume += v;
    first += v * sum / 4.0;
    second += v / 20.0 * (products + sum * sum.transpose());
  }
  ReferenceMoments out;
  out.volume = volume;
  out.centroid = first / volume;
  const Eigen::Matrix3d central = second - volume * out.centroid * out.centroid.transpose();
  out.inertia_about_centroid = central.trace() * Eigen::Matrix3d::Identity() - central;
  return out;
}

TEST(StoneGeometry, ValidationNamesEachDefect) {
  TriangleMesh box = MakeBox({1, 2, 3});
  EXPECT_TRUE(ValidateMesh(box).IsValidSolid());
  EXPECT_TRUE(ValidateMesh(box).Describe().empty());
  EXPECT_NEAR(ValidateMesh(box).signed_volume, 6.0, 1e-12);

  TriangleMesh holed = box;
  holed.faces.pop_back();
  EXPECT_EQ(ValidateMesh(holed).boundary_edges, 3);
  EXPECT_EQ(ValidateMesh(holed).Describe(), std::vector<std::string>{"3 boundary edges (holes)"});

  TriangleMesh flipped = box;
  std::swap(flipped.faces[0][1], flipped.faces[0][2]);
  EXPECT_EQ(ValidateMesh(flipped).inconsistent_edges, 3);
  EXPECT_EQ(ValidateMesh(flipped).Describe(),
            std::vector<std::string>{"3 edges with inconsistent orientation"});

  TriangleMesh doubled = box;
  doubled.faces.push_back(box.faces[0]);
  EXPECT_EQ(ValidateMesh(doubled).non_manifold_edges, 3);

  TriangleMesh inside_out = box;
  for (auto& f : inside_out.faces) std::swap(f[1], f[2]);
  EXPECT_TRUE(ValidateMesh(inside_out).IsClosedManifold());
  EXPECT_FALSE(ValidateMesh(inside_out).IsValidSolid());
  EXPECT_EQ(ValidateMesh(inside_out).Describe(),
            std::vector<std::string>{"non-positive volume (-6 m^3)"});

  TriangleMesh degenerate = box;
  degenerate.faces.emplace_back(0, 0, 1);
  EXPECT_EQ(ValidateMesh(degenerate).degenerate_faces, 1);

  TriangleMesh non_finite = box;
  non_finite.vertices[3].x() = std::nan("");
  EXPECT_EQ(ValidateMesh(non_finite).Describe().front(), "1 vertex with non-finite coordinates");

  TriangleMesh two = box;
  TriangleMesh other = MakeBox({1, 1, 1});
  for (auto& f : other.faces) two.faces.emplace_back(f + Eigen::Vector3i::Constant(8));
  for (auto v : other.vertices) two.vertices.push_back(v + Eigen::Vector3d(5, 0, 0));
  EXPECT_EQ(ValidateMesh(two).connected_components, 2);
  EXPECT_EQ(ValidateMesh(two).Describe(), std::vector<std::string>{"2 disconnected pieces"});
}

TEST(StoneGeometry, MassPropertiesAreExactForABox) {
  const Eigen::Vector3d size(0.1, 0.2, 0.3);
  TriangleMesh box = MakeBox(size);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translate(Eigen::Vector3d(0.7, -0.2, 0.3));
  box.Transform(pose);
  const MassProperties m = ComputeMassProperties(box, 2600.0);
  const double volume = 0.006, mass = 2600.0 * volume;
  EXPECT_NEAR(m.volume, volume, 1e-15);
  EXPECT_NEAR(m.mass, mass, 1e-12);
  EXPECT_LT((m.center_of_mass - Eigen::Vector3d(0.7, -0.2, 0.3)).norm(), 1e-14);
  const Eigen::Vector3d expected(mass / 12 * (0.04 + 0.09), mass / 12 * (0.01 + 0.09),
                                 mass / 12 * (0.01 + 0.04));
  EXPECT_LT((m.inertia.diagonal() - expected).norm(), 1e-13);
  EXPECT_LT(std::abs(m.inertia(0, 1)) + std::abs(m.inertia(0, 2)) + std::abs(m.inertia(1, 2)),
            1e-13);
  EXPECT_NEAR(m.principal_moments[0], expected[2], 1e-13);  // ascending
  EXPECT_NEAR(m.principal_axes.determinant(), 1.0, 1e-12);

  const MassProperties weighed = ComputeMassPropertiesForMass(box, 12.0);
  EXPECT_NEAR(weighed.mass, 12.0, 1e-12);
  EXPECT_NEAR(weighed.density, 2000.0, 1e-9);
}

TEST(StoneGeometry, MassPropertiesAreExactForAnEllipsoidMesh) {
  TriangleMesh ellipsoid = MakeEllipsoid({0.09, 0.06, 0.04}, 24, 48);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translate(Eigen::Vector3d(0.3, 0.1, -0.2));
  pose.rotate(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  ellipsoid.Transform(pose);
  const MassProperties m = ComputeMassProperties(ellipsoid, 2600.0);
  const ReferenceMoments reference = Reference(ellipsoid);
  EXPECT_NEAR(m.volume / reference.volume, 1.0, 1e-12);
  EXPECT_LT((m.center_of_mass - reference.centroid).norm(), 1e-14);
  EXPECT_LT((m.inertia - 2600.0 * reference.inertia_about_centroid).norm() / m.inertia.norm(),
            1e-11);
  // And the polyhedron is close to the smooth ellipsoid it samples.
  const double smooth = 4.0 / 3.0 * M_PI * 0.09 * 0.06 * 0.04;
  EXPECT_NEAR(m.volume / smooth, 1.0, 0.01);
  const Eigen::Matrix3d body = pose.rotation().transpose() * m.inertia * pose.rotation();
  EXPECT_NEAR(body(0, 0) / (m.mass / 5 * (0.06 * 0.06 + 0.04 * 0.04)), 1.0, 0.02);
}

TEST(StoneGeometry, RepairFillsHolesAndKeepsTheVolume) {
  const TriangleMesh ellipsoid = MakeEllipsoid({0.09, 0.06, 0.04}, 24, 48);
  TriangleMesh holed = ellipsoid;
  // Two holes: a patch of the ring band, and a pole cap.
  holed.faces.erase(holed.faces.begin() + 300, holed.faces.begin() + 306);
  holed.faces.erase(holed.faces.begin(), holed.faces.begin() + 48);
  ASSERT_GT(ValidateMesh(holed).boundary_edges, 0);
  MeshRepairReport report;
  const TriangleMesh repaired = RepairMesh(holed, &report);
  ASSERT_TRUE(report.success) << report.failure;
  EXPECT_EQ(report.holes_filled, 2);
  const MeshDefects after = ValidateMesh(repaired);
  EXPECT_TRUE(after.IsClosedManifold());
  EXPECT_EQ(after.connected_components, 1);
  EXPECT_NEAR(after.signed_volume / ellipsoid.SignedVolume(), 1.0, 0.01);
  ASSERT_FALSE(report.actions.empty());
  EXPECT_NE(report.actions.back().find("filled 2 holes"), std::string::npos)
      << report.actions.back();
  EXPECT_FALSE(HasSelfIntersections(repaired));

  // Inside out and with a hole: filled and turned outward.
  TriangleMesh inverted = holed;
  for (auto& f : inverted.faces) std::swap(f[1], f[2]);
  const TriangleMesh reoriented = RepairMesh(inverted, &report);
  ASSERT_TRUE(report.success) << report.failure;
  EXPECT_GT(ValidateMesh(reoriented).signed_volume, 0.0);
}

TEST(StoneGeometry, RepairRefusesWhatIsNoSolid) {
  TriangleMesh sheet;
  sheet.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  sheet.faces = {{0, 1, 2}};
  MeshRepairReport report;
  RepairMesh(sheet, &report);
  EXPECT_FALSE(report.success);
  EXPECT_FALSE(report.failure.empty());

  TriangleMesh nan = MakeBox({1, 1, 1});
  nan.vertices[0].y() = std::nan("");
  RepairMesh(nan, &report);
  EXPECT_FALSE(report.success);
  EXPECT_EQ(report.failure, "1 vertex with non-finite coordinates");
}

TEST(StoneGeometry, SimplificationKeepsClosedAndVolume) {
  const TriangleMesh ellipsoid = MakeEllipsoid({0.09, 0.06, 0.04}, 32, 64);
  ASSERT_GT(ellipsoid.faces.size(), 3000u);
  for (int budget : {500, 200, 60}) {
    const TriangleMesh simple = SimplifyMesh(ellipsoid, budget);
    EXPECT_LE(static_cast<int>(simple.faces.size()), budget);
    EXPECT_GE(static_cast<int>(simple.faces.size()), budget - 4);
    const MeshDefects defects = ValidateMesh(simple);
    EXPECT_TRUE(defects.IsClosedManifold());
    EXPECT_NEAR(defects.signed_volume / ellipsoid.SignedVolume(), 1.0, 0.02) << budget;
  }
  const TriangleMesh box = MakeBox({1, 1, 1});
  EXPECT_EQ(SimplifyMesh(box, 500).faces, box.faces);  // under budget: unchanged
  EXPECT_THROW(SimplifyMesh(box, 3), std::invalid_argument);
  TriangleMesh open = ellipsoid;
  open.faces.pop_back();
  EXPECT_THROW(SimplifyMesh(open, 500), std::invalid_argument);
}

TEST(StoneGeometry, ConvexHullIsExact) {
  std::vector<Eigen::Vector3d> points = MakeBox({0.2, 0.1, 0.05}).vertices;
  points.emplace_back(0.01, 0.02, 0.0);  // inside
  points.emplace_back(-0.05, 0.0, 0.01);
  const TriangleMesh hull = ComputeConvexHull(points);
  EXPECT_EQ(hull.vertices.size(), 8u);
  EXPECT_NEAR(hull.SignedVolume(), 0.2 * 0.1 * 0.05, 1e-15);
  EXPECT_TRUE(ValidateMesh(hull).IsClosedManifold());
  EXPECT_TRUE(ComputeConvexHull({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}}).empty());  // flat
  EXPECT_TRUE(ComputeConvexHull({{0, 0, 0}, {1, 0, 0}}).empty());
}

// An L-shaped prism: concave, so one hull is a poor fit and HACD should split it.
TriangleMesh LPrism() {
  const std::vector<Eigen::Vector2d> outline = {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};
  TriangleMesh mesh;
  for (double z : {0.0, 0.5}) {
    for (const auto& p : outline) mesh.vertices.emplace_back(p.x() * 0.1, p.y() * 0.1, z * 0.1);
  }
  const int n = 6;
  // Caps fanned from the reflex corner (index 3), which sees the whole L.
  for (int k : {4, 5, 0, 1}) {
    const int next = (k + 1) % n;
    mesh.faces.emplace_back(3, next, k);              // bottom, facing -z
    mesh.faces.emplace_back(3 + n, k + n, next + n);  // top, facing +z
  }
  for (int k = 0; k < n; ++k) {
    const int next = (k + 1) % n;
    mesh.faces.emplace_back(k, next, next + n);
    mesh.faces.emplace_back(k, next + n, k + n);
  }
  return mesh;
}

TEST(StoneGeometry, DecompositionSplitsAConcaveStone) {
  const TriangleMesh prism = LPrism();
  ASSERT_TRUE(ValidateMesh(prism).IsValidSolid()) << ValidateMesh(prism).Describe().front();
  ASSERT_NEAR(prism.SignedVolume(), 3 * 0.01 * 0.05, 1e-12);
  const TriangleMesh hull = ComputeConvexHull(prism.vertices);
  EXPECT_NEAR(hull.SignedVolume() / prism.SignedVolume(), 3.5 / 3.0, 1e-9);
  const auto parts = DecomposeConvex(prism, {});
  ASSERT_GE(parts.size(), 2u);
  double parts_volume = 0.0;
  for (const auto& part : parts) {
    EXPECT_GE(part.size(), 4u);
    for (const auto& p : part) EXPECT_TRUE(hull.Bounds().exteriorDistance(p) < 1e-12);
    parts_volume += ComputeConvexHull(part).SignedVolume();
  }
  // The parts fit the L better than its one hull does.
  EXPECT_LT(parts_volume, hull.SignedVolume() * 0.95);
  EXPECT_GT(parts_volume, prism.SignedVolume() * 0.9);
}

}  // namespace
}  // namespace cairn::geometry
