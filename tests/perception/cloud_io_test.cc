#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include "engine/core/error.h"
#include "engine/perception/point_cloud.h"

namespace cairn::perception {
namespace {

std::filesystem::path TempPath(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / "cairn_perception_io_test";
  std::filesystem::create_directories(dir);
  return dir / name;
}

PointCloud OrganizedCloud() {
  PointCloud cloud;
  cloud.width = 4;
  cloud.height = 3;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int v = 0; v < 3; ++v) {
    for (int u = 0; u < 4; ++u) {
      cloud.points.push_back((u + v) % 5 == 0
                                 ? Eigen::Vector3f(nan, nan, nan)
                                 : Eigen::Vector3f(0.01f * u, 0.02f * v, 0.7f + 0.001f * u));
    }
  }
  cloud.sensor_pose.translation() = Eigen::Vector3d(0.1, -0.2, 0.3);
  cloud.sensor_pose.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return cloud;
}

void ExpectSameCloud(const PointCloud& a, const PointCloud& b) {
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!std::isfinite(a.points[i].x())) {
      EXPECT_FALSE(std::isfinite(b.points[i].x())) << i;
      continue;
    }
    EXPECT_NEAR((a.points[i] - b.points[i]).norm(), 0.0f, 1e-6f) << i;
  }
}

TEST(CloudIo, OrganizedPcdBinaryRoundTripKeepsShapeNanAndViewpoint) {
  const PointCloud cloud = OrganizedCloud();
  const auto path = TempPath("organized.pcd");
  WritePointCloud(path, cloud);
  const PointCloud back = ReadPointCloud(path);
  ExpectSameCloud(cloud, back);
  EXPECT_TRUE(back.organized());
  EXPECT_TRUE(back.sensor_pose.isApprox(cloud.sensor_pose, 1e-6));
}

TEST(CloudIo, AsciiPcdAndPlyRoundTripWithNormals) {
  PointCloud cloud;
  for (int i = 0; i < 50; ++i)
    cloud.Add(Eigen::Vector3f(0.001f * i, -0.002f * i, 0.5f), Eigen::Vector3f(0, 0, 1));
  ASSERT_TRUE(cloud.has_normals());
  for (const char* name : {"ascii.pcd", "cloud.ply"}) {
    const auto path = TempPath(name);
    WritePointCloud(path, cloud,
                    std::string(name).find(".ply") != std::string::npos
                        ? CloudFileFormat::kPly
                        : CloudFileFormat::kPcdAscii);
    const PointCloud back = ReadPointCloud(path);
    ExpectSameCloud(cloud, back);
    ASSERT_TRUE(back.has_normals()) << name;
    EXPECT_NEAR(back.normals[7].z(), 1.0f, 1e-6f) << name;
  }
}

TEST(CloudIo, OrganizedPlyRoundTrip) {
  const PointCloud cloud = OrganizedCloud();
  const auto path = TempPath("organized.ply");
  WritePointCloud(path, cloud);
  const PointCloud back = ReadPointCloud(path);
  EXPECT_EQ(back.CountFinite(), cloud.CountFinite());
  EXPECT_EQ(back.size(), cloud.size());
}

void ExpectOneLineError(const std::filesystem::path& path, const std::string& needle) {
  try {
    ReadPointCloud(path);
    FAIL() << "no error for " << path;
  } catch (const InputError& error) {
    const std::string message = error.what();
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    EXPECT_NE(message.find(path.string()), std::string::npos) << message;
    EXPECT_NE(message.find(needle), std::string::npos) << message;
  }
}

TEST(CloudIo, BadFilesGiveOneLineErrorsNamingTheFile) {
  const auto empty = TempPath("empty.pcd");
  std::ofstream(empty).close();
  ExpectOneLineError(empty, "empty");

  const auto garbage = TempPath("garbage.pcd");
  std::ofstream(garbage) << "hello\x01\x02 world\n";
  ExpectOneLineError(garbage, "not a readable PCD");

  // A binary PCD cut in the middle of its data.
  const auto whole = TempPath("whole.pcd");
  PointCloud cloud;
  for (int i = 0; i < 1000; ++i) cloud.Add(Eigen::Vector3f(0.001f * i, 0, 1));
  WritePointCloud(whole, cloud);
  const auto size = std::filesystem::file_size(whole);
  const auto truncated = TempPath("truncated.pcd");
  std::filesystem::copy_file(whole, truncated, std::filesystem::copy_options::overwrite_existing);
  std::filesystem::resize_file(truncated, size - 4000);
  ExpectOneLineError(truncated, "");

  // An ASCII PCD whose header promises more points than it holds.
  const auto short_ascii = TempPath("short_ascii.pcd");
  std::ofstream(short_ascii)
      << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
         "WIDTH 10\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 10\nDATA ascii\n0 0 1\n0 0 2\n";
  ExpectOneLineError(short_ascii, "");

  // A PLY whose element count is negative or more than the file could hold
  // (PCL's parser looped on "-87" for as long as the fuzzer let it).
  const auto negative = TempPath("negative.ply");
  std::ofstream(negative) << "ply\nformat binary_little_endian 1.0\nelement vertex -87\n"
                             "property float z\nend_header\n0 0 0c";
  ExpectOneLineError(negative,
                     "not a readable PLY file (line 3: 'element vertex -87': an element is "
                     "'element NAME COUNT', the count a whole number >= 0)");
  const auto huge = TempPath("huge.ply");
  std::ofstream(huge) << "ply\nformat ascii 1.0\nelement vertex 1000000\nproperty float x\n"
                         "property float y\nproperty float z\nend_header\n0 0 0\n";
  ExpectOneLineError(huge, "truncated (vertex declares 1000000 instances in a file of ");

  // Binary data whose first bytes read as "COUNT …": PCL 1.13 goes on
  // parsing header lines after DATA and applied it (a crash found by fuzzing).
  const auto header_in_data = TempPath("header_in_data.pcd");
  {
    std::ofstream out(header_in_data, std::ios::binary);
    out << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\n"
           "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA binary\nCOUNT\xff\xff\xff\xff\xff\xff\xff"
           "\xff\xff\xff\xff\xff\xff\xff\xff\xff\xff\xff\xff";
  }
  ExpectOneLineError(header_in_data,
                     "the data after DATA begins a line PCL reads as a header line ('COUNT");

  ExpectOneLineError(TempPath("missing.pcd"), "no such file");
  const auto wrong_ext = TempPath("cloud.xyz");
  std::ofstream(wrong_ext) << "1 2 3\n";
  ExpectOneLineError(wrong_ext, "unknown point cloud format");
}

TEST(CloudFilters, VoxelDownsampleAveragesAndIsDeterministic) {
  PointCloud cloud;
  for (int i = 0; i < 10; ++i) cloud.Add(Eigen::Vector3f(0.0001f * i, 0.0005f, 0.0005f));
  cloud.Add(Eigen::Vector3f(0.0105f, 0.0005f, 0.0005f));
  const PointCloud down = VoxelDownsample(cloud, 0.001);
  ASSERT_EQ(down.size(), 2u);
  EXPECT_NEAR(down.points[0].x(), 0.00045f, 1e-6f);
  EXPECT_NEAR(down.points[1].x(), 0.0105f, 1e-6f);
  EXPECT_THROW(VoxelDownsample(cloud, 0.0), std::invalid_argument);
}

TEST(CloudFilters, CropBoxKeepsFinitePointsInside) {
  const PointCloud cloud = OrganizedCloud();
  const PointCloud crop = CropBox(
      cloud, Eigen::AlignedBox3f(Eigen::Vector3f(-1, -1, 0), Eigen::Vector3f(0.015f, 1, 1)));
  for (const auto& p : crop.points) EXPECT_LE(p.x(), 0.015f);
  EXPECT_GT(crop.size(), 0u);
  EXPECT_FALSE(crop.organized());
}

}  // namespace
}  // namespace cairn::perception
