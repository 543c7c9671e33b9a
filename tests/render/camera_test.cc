#include "ui/render/camera.h"

#include <gtest/gtest.h>

#include <cmath>

#include "engine/core/error.h"

namespace cairn::render {
namespace {

Eigen::Vector3d Ndc(const Camera& camera, double aspect, const Eigen::Vector3d& p) {
  const Eigen::Vector4d clip =
      camera.ProjectionMatrix(aspect, 0.01, 100.0) * camera.ViewMatrix() * p.homogeneous();
  return clip.head<3>() / clip.w();
}

TEST(Camera, PresetsLookFromTheNamedSide) {
  Camera camera;
  camera.SetPreset(ViewPreset::kFront);
  EXPECT_TRUE(camera.Direction().isApprox(Eigen::Vector3d(0, -1, 0), 1e-12));
  EXPECT_TRUE(camera.Right().isApprox(Eigen::Vector3d(1, 0, 0), 1e-12));
  EXPECT_TRUE(camera.Up().isApprox(Eigen::Vector3d(0, 0, 1), 1e-12));
  camera.SetPreset(ViewPreset::kSide);
  EXPECT_TRUE(camera.Direction().isApprox(Eigen::Vector3d(1, 0, 0), 1e-12));
  camera.SetPreset(ViewPreset::kTop);
  EXPECT_NEAR(camera.Direction().z(), 1.0, 1e-12);
  EXPECT_TRUE(camera.Up().isApprox(Eigen::Vector3d(0, 1, 0), 1e-9)) << camera.Up().transpose();
  camera.SetPreset(ViewPreset::kIso);
  const Eigen::Vector3d d = camera.Direction();
  EXPECT_NEAR(d.x(), 1 / std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(d.y(), -1 / std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(d.z(), 1 / std::sqrt(3.0), 1e-12);
}

TEST(Camera, ParsesViewNamesAndRejectsOthers) {
  EXPECT_EQ(ParseViewPreset("top"), ViewPreset::kTop);
  EXPECT_STREQ(ViewPresetName(ParseViewPreset("side")), "side");
  EXPECT_THROW(ParseViewPreset("diagonal"), InputError);
}

TEST(Camera, FitToBoundsFramesEveryCornerTightly) {
  const Eigen::AlignedBox3d box(Eigen::Vector3d(-0.1, 0.2, 0.0), Eigen::Vector3d(0.3, 0.5, 0.6));
  for (ViewPreset preset :
       {ViewPreset::kIso, ViewPreset::kFront, ViewPreset::kSide, ViewPreset::kTop}) {
    for (bool ortho : {false, true}) {
      Camera camera;
      camera.orthographic = ortho;
      camera.SetPreset(preset);
      const double aspect = 16.0 / 9.0;
      camera.FitToBounds(box, aspect, 1.1);
      double extent = 0.0;
      for (int i = 0; i < 8; ++i) {
        const Eigen::Vector3d ndc =
            Ndc(camera, aspect, box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(i)));
        EXPECT_LE(std::abs(ndc.x()), 1.0 / 1.1 + 1e-6) << ViewPresetName(preset);
        EXPECT_LE(std::abs(ndc.y()), 1.0 / 1.1 + 1e-6) << ViewPresetName(preset);
        EXPECT_GT(ndc.z(), -1.0);
        extent = std::max({extent, std::abs(ndc.x()), std::abs(ndc.y())});
      }
      EXPECT_GT(extent, 0.85 / 1.1) << "loose fit for " << ViewPresetName(preset);
    }
  }
}

TEST(Camera, FitToPointsKeepsEveryPointInView) {
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 200; ++i) {
    points.emplace_back(0.2 * std::sin(i * 1.7) + 0.1, 0.15 * std::cos(i * 2.3),
                        0.1 + 0.1 * std::sin(i * 0.37));
  }
  for (ViewPreset preset :
       {ViewPreset::kIso, ViewPreset::kFront, ViewPreset::kSide, ViewPreset::kTop}) {
    Camera camera;
    camera.SetPreset(preset);
    camera.FitToPoints(points, 4.0 / 3.0, 1.1);
    double extent = 0.0;
    for (const Eigen::Vector3d& p : points) {
      const Eigen::Vector3d ndc = Ndc(camera, 4.0 / 3.0, p);
      EXPECT_LE(std::abs(ndc.x()), 1.0 / 1.1 + 1e-3) << ViewPresetName(preset);
      EXPECT_LE(std::abs(ndc.y()), 1.0 / 1.1 + 1e-3) << ViewPresetName(preset);
      extent = std::max({extent, std::abs(ndc.x()), std::abs(ndc.y())});
    }
    EXPECT_GT(extent, 0.85 / 1.1) << ViewPresetName(preset);
  }
}

TEST(Camera, OrbitPanZoom) {
  Camera camera;
  camera.distance = 2.0;
  camera.Orbit(0.0, 10.0);
  EXPECT_LE(camera.pitch, 3.14159265358979 / 2 + 1e-12);
  camera.SetPreset(ViewPreset::kFront);
  const Eigen::Vector3d before = camera.target;
  camera.Pan(100, 0, 500);  // drag right: the scene follows, the target moves left
  const Eigen::Vector3d moved = camera.target - before;
  EXPECT_LT(moved.x(), 0.0);
  EXPECT_NEAR(moved.dot(camera.Direction()), 0.0, 1e-12);
  // A point at the target's depth moves with the cursor: 100 px of 500.
  EXPECT_NEAR(-moved.x(), 2.0 * 2.0 * std::tan(camera.vertical_fov / 2) * 100 / 500, 1e-9);
  camera.Zoom(0.5);
  EXPECT_DOUBLE_EQ(camera.distance, 1.0);
  camera.Zoom(-3.0);
  EXPECT_DOUBLE_EQ(camera.distance, 1.0);
}

}  // namespace
}  // namespace cairn::render
