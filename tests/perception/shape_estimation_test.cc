// Shape estimation of unscanned stones (issue 20): what the camera sees of an
// object on the table, completed to a closed convex shape with its volume.
#include "engine/perception/shape_estimation.h"

#include <gtest/gtest.h>

#include <cmath>

#include "engine/geometry/mass_properties.h"
#include "engine/perception/segmentation.h"
#include "engine/perception/synthetic_scene.h"
#include "engine/perception/virtual_camera.h"

namespace cairn::perception {
namespace {

struct Seen {
  std::vector<Eigen::Vector3f> points;  // camera frame
  Plane table;
  Eigen::Isometry3d camera = Eigen::Isometry3d::Identity();
};

// `mesh` at `pose` (world) on a table at z = 0, seen by the default camera;
// the object's points are the one segment above the table.
Seen SeeOnTable(const geometry::TriangleMesh& mesh, const Eigen::Isometry3d& pose) {
  static const geometry::TriangleMesh table = geometry::MakeBox({1.6, 1.2, 0.02});
  Eigen::Isometry3d table_pose = Eigen::Isometry3d::Identity();
  table_pose.translation() = Eigen::Vector3d(0, 0, -0.01);
  SyntheticSceneOptions options;
  Seen seen;
  seen.camera = DefaultCameraPose(options);
  const VirtualCamera camera(options.intrinsics, seen.camera);
  const PointCloud cloud =
      camera.Capture({{&table, table_pose, 1}, {&mesh, pose, 2}}, DepthNoiseModel{}, 3);
  const SceneSegments segments = SegmentScene(cloud, SegmentationOptions{});
  EXPECT_TRUE(segments.table.found);
  EXPECT_EQ(segments.clusters.size(), 1u);
  seen.table = segments.table.plane;
  if (!segments.clusters.empty())
    for (int i : segments.clusters.front()) seen.points.push_back(segments.objects.points[i]);
  return seen;
}

// A rounded stone (an ellipsoid) and a box: the volume within 30 % (the
// bench's scanned stones: 10-90 % of the estimates within 0.74-1.18 of the
// truth, the median within 10 %; the ellipsoid, rounder underneath than a
// stone, reads 0.74), bracketed, the frame on the object with z up.
TEST(ShapeEstimation, ObjectsOnTheTableGetTheirVolumeAndAFrameWithZUp) {
  struct Case {
    const char* name;
    geometry::TriangleMesh mesh;
    double lift;  // its lowest point's height of the mesh origin
  };
  const Case cases[] = {{"ellipsoid", geometry::MakeEllipsoid({0.06, 0.045, 0.03}), 0.03},
                        {"box", geometry::MakeBox({0.10, 0.07, 0.05}), 0.025}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.rotate(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()));
    pose.translation() = Eigen::Vector3d(0.05, 0.02, c.lift);
    const Seen seen = SeeOnTable(c.mesh, pose);
    const ShapeEstimate estimate = EstimateShape(seen.points, seen.table, Eigen::Vector3d::Zero());
    ASSERT_TRUE(estimate.valid) << estimate.refusal;
    const double truth = geometry::ComputeMassProperties(c.mesh, 1.0).volume;
    EXPECT_NEAR(estimate.volume / truth, 1.0, 0.3) << estimate.volume << " vs " << truth;
    EXPECT_LE(estimate.volume_low, estimate.volume);
    EXPECT_GE(estimate.volume_high, estimate.volume);
    EXPECT_NEAR(geometry::ComputeMassProperties(estimate.mesh, 1.0).volume, estimate.volume, 1e-9);
    // The frame: its origin within 1.5 cm of the true centroid, z up.
    const Eigen::Isometry3d in_world = seen.camera * estimate.pose;
    EXPECT_LT((in_world.translation() - pose.translation()).norm(), 0.015);
    EXPECT_GT(in_world.linear().col(2).dot(Eigen::Vector3d::UnitZ()), 0.999);
    // It rests on the table: its lowest point within 3 mm of z = 0.
    double lowest = 1.0;
    for (const Eigen::Vector3d& v : estimate.mesh.vertices)
      lowest = std::min(lowest, (in_world * v).z());
    EXPECT_NEAR(lowest, 0.0, 0.003);
  }
}

TEST(ShapeEstimation, TooFewPointsOrNoVolumeIsRefusedWithAReason) {
  Plane table;  // z = 0, normal +z
  std::vector<Eigen::Vector3f> few(12, Eigen::Vector3f(0.0f, 0.0f, 0.01f));
  const ShapeEstimate too_few = EstimateShape(few, table, Eigen::Vector3d(0, -0.4, 0.7));
  EXPECT_FALSE(too_few.valid);
  EXPECT_EQ(too_few.refusal, "12 points seen, at least 60 needed");

  std::vector<Eigen::Vector3f> flat;  // a sheet lying on the table
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) flat.emplace_back(0.005f * i, 0.005f * j, 0.0f);
  const ShapeEstimate sheet = EstimateShape(flat, table, Eigen::Vector3d(0, -0.4, 0.7));
  EXPECT_FALSE(sheet.valid);
  EXPECT_EQ(sheet.refusal, "what is seen of it spans no volume");
}

}  // namespace
}  // namespace cairn::perception
