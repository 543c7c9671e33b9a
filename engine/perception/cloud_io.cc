// PCD and PLY reading and writing with PCL. The only translation unit that
// includes PCL's I/O headers.
#include <pcl/PCLPointCloud2.h>
#include <pcl/console/print.h>
#include <pcl/exceptions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <system_error>

#include "engine/core/error.h"
#include "engine/geometry/ply_header.h"
#include "engine/perception/point_cloud.h"

namespace cairn::perception {

namespace {

std::string LowerExtension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext;
}

const pcl::PCLPointField* FindField(const pcl::PCLPointCloud2& blob, const char* name) {
  for (const auto& field : blob.fields) {
    if (field.name == name) return &field;
  }
  return nullptr;
}

// Reads one scalar of any PCL datatype as float; false for an unknown type.
bool ReadScalar(const std::uint8_t* data, std::uint8_t datatype, float* value) {
  switch (datatype) {
    case pcl::PCLPointField::FLOAT32: {
      float v;
      std::memcpy(&v, data, 4);
      *value = v;
      return true;
    }
    case pcl::PCLPointField::FLOAT64: {
      double v;
      std::memcpy(&v, data, 8);
      *value = static_cast<float>(v);
      return true;
    }
    case pcl::PCLPointField::INT8: {
      std::int8_t v;
      std::memcpy(&v, data, 1);
      *value = v;
      return true;
    }
    case pcl::PCLPointField::UINT8: {
      std::uint8_t v;
      std::memcpy(&v, data, 1);
      *value = v;
      return true;
    }
    case pcl::PCLPointField::INT16: {
      std::int16_t v;
      std::memcpy(&v, data, 2);
      *value = v;
      return true;
    }
    case pcl::PCLPointField::UINT16: {
      std::uint16_t v;
      std::memcpy(&v, data, 2);
      *value = v;
      return true;
    }
    case pcl::PCLPointField::INT32: {
      std::int32_t v;
      std::memcpy(&v, data, 4);
      *value = static_cast<float>(v);
      return true;
    }
    case pcl::PCLPointField::UINT32: {
      std::uint32_t v;
      std::memcpy(&v, data, 4);
      *value = static_cast<float>(v);
      return true;
    }
    default:
      return false;
  }
}

std::size_t DatatypeSize(std::uint8_t datatype) {
  switch (datatype) {
    case pcl::PCLPointField::INT8:
    case pcl::PCLPointField::UINT8:
      return 1;
    case pcl::PCLPointField::INT16:
    case pcl::PCLPointField::UINT16:
      return 2;
    case pcl::PCLPointField::INT32:
    case pcl::PCLPointField::UINT32:
    case pcl::PCLPointField::FLOAT32:
      return 4;
    case pcl::PCLPointField::FLOAT64:
      return 8;
    default:
      return 0;
  }
}

template <typename PointT>
void WriteTyped(const std::string& file, pcl::PointCloud<PointT>& cloud, CloudFileFormat format) {
  int rc = 0;
  if (format == CloudFileFormat::kPly) {
    pcl::PLYWriter writer;
    rc = writer.write(file, cloud, /*binary=*/true, /*use_camera=*/false);
  } else {
    pcl::PCDWriter writer;
    rc = format == CloudFileFormat::kPcdAscii ? writer.writeASCII(file, cloud, 8)
                                              : writer.writeBinary(file, cloud);
  }
  if (rc < 0) throw InputError(file + ": cannot write the point cloud");
}

// PCL's readers crash on some malformed headers (a garbage .pcd segfaults
// PCDReader::read in PCL 1.13), so headers are checked here first.
void CheckPcdHeader(const std::filesystem::path& path, std::uintmax_t file_size) {
  const std::string name = path.string();
  auto bad = [&](const std::string& why) {
    return InputError(name + ": not a readable PCD file (" + why + ")");
  };
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(name + ": cannot be opened");
  std::map<std::string, std::vector<std::string>> header;
  std::string line;
  std::uintmax_t header_bytes = 0;
  bool data = false;
  for (int lines = 0; lines < 64 && std::getline(in, line); ++lines) {
    header_bytes += line.size() + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream words(line);
    std::string key;
    words >> key;
    std::vector<std::string> values;
    for (std::string w; words >> w;) values.push_back(w);
    static const std::set<std::string> kKeys = {"VERSION", "FIELDS", "SIZE",      "TYPE",   "COUNT",
                                                "WIDTH",   "HEIGHT", "VIEWPOINT", "POINTS", "DATA"};
    if (!kKeys.count(key)) throw bad("unexpected header line '" + line.substr(0, 40) + "'");
    header[key] = values;
    if (key == "DATA") {
      data = true;
      break;
    }
  }
  if (!data) throw bad("no DATA line in the header");
  // PCL 1.13's readHeader does not stop at DATA: it goes on reading lines
  // while they are empty, comments or start like a header keyword, and
  // applies the keywords (pcd_io.cpp, `continue` after DATA). Binary data whose
  // bytes begin a line with "COUNT" or "POINTS" then rewrote the header:
  // an allocation of terabytes, or every field dropped and a crash
  // (found by fuzzing). Such a file is refused here.
  const std::streampos data_start = in.tellg();
  for (std::string after; std::getline(in, after);) {
    if (after.empty()) continue;
    std::istringstream words(after);
    std::string first;
    words >> first;
    if (first.rfind('#', 0) == 0) continue;  // a "comment": PCL skips it too
    static const char* kPclKeys[] = {"VERSION", "FIELDS",    "COLUMNS", "SIZE",   "TYPE", "COUNT",
                                     "WIDTH",   "VIEWPOINT", "HEIGHT",  "POINTS", "DATA"};
    const bool header_like = std::any_of(std::begin(kPclKeys), std::end(kPclKeys),
                                         [&](const char* key) { return first.rfind(key, 0) == 0; });
    if (!header_like) break;
    std::string shown = first.substr(0, 20);
    for (char& c : shown) {
      if (c < 0x20 || c > 0x7e) c = '?';  // binary bytes, printed as one line
    }
    throw bad("the data after DATA begins a line PCL reads as a header line ('" + shown + "')");
  }
  in.clear();
  in.seekg(data_start);
  for (const char* key : {"FIELDS", "SIZE", "TYPE", "WIDTH", "HEIGHT", "DATA"}) {
    if (!header.count(key) || header[key].empty()) throw bad(std::string("header lacks ") + key);
  }
  const std::size_t fields = header["FIELDS"].size();
  if (header["SIZE"].size() != fields || header["TYPE"].size() != fields ||
      (header.count("COUNT") && header["COUNT"].size() != fields)) {
    throw bad("FIELDS, SIZE, TYPE and COUNT disagree");
  }
  auto number = [&](const std::string& text, const char* what) {
    try {
      std::size_t used = 0;
      const long long v = std::stoll(text, &used);
      if (used != text.size() || v < 0) throw std::invalid_argument(what);
      return static_cast<std::uintmax_t>(v);
    } catch (const std::exception&) {
      throw bad(std::string("bad ") + what + " '" + text + "'");
    }
  };
  std::uintmax_t point_bytes = 0;
  for (std::size_t f = 0; f < fields; ++f) {
    const std::uintmax_t size = number(header["SIZE"][f], "SIZE");
    const std::string& type = header["TYPE"][f];
    if ((size != 1 && size != 2 && size != 4 && size != 8) ||
        (type != "F" && type != "I" && type != "U")) {
      throw bad("bad SIZE/TYPE of field '" + header["FIELDS"][f] + "'");
    }
    const std::uintmax_t count = header.count("COUNT") ? number(header["COUNT"][f], "COUNT") : 1;
    point_bytes += size * count;
  }
  const std::uintmax_t points =
      number(header["WIDTH"][0], "WIDTH") * number(header["HEIGHT"][0], "HEIGHT");
  if (header.count("POINTS") && !header["POINTS"].empty() &&
      number(header["POINTS"][0], "POINTS") != points) {
    throw bad("POINTS disagrees with WIDTH x HEIGHT");
  }
  const std::string& kind = header["DATA"][0];
  if (kind == "binary") {
    if (file_size < header_bytes + points * point_bytes)
      throw InputError(name + ": truncated (fewer bytes than its header declares)");
  } else if (kind == "binary_compressed") {
    if (file_size < header_bytes + 8) throw InputError(name + ": truncated (no compressed data)");
  } else if (kind == "ascii") {
    std::uintmax_t rows = 0;
    while (std::getline(in, line)) {
      if (line.find_first_not_of(" \t\r") != std::string::npos) ++rows;
    }
    if (rows < points)
      throw InputError(name + ": truncated (" + std::to_string(rows) + " of " +
                       std::to_string(points) + " points)");
  } else {
    throw bad("unknown DATA kind '" + kind + "'");
  }
}

}  // namespace

PointCloud ReadPointCloud(const std::filesystem::path& path) {
  const std::string name = path.string();
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw InputError(name + ": no such file");
  if (std::filesystem::is_directory(path, ec))
    throw InputError(name + ": is a folder, not a point cloud file");
  if (std::filesystem::file_size(path, ec) == 0) throw InputError(name + ": empty file");
  const std::string ext = LowerExtension(path);
  if (ext != ".pcd" && ext != ".ply")
    throw InputError(name + ": unknown point cloud format '" + ext + "' (expected .pcd or .ply)");

  if (ext == ".pcd")
    CheckPcdHeader(path, std::filesystem::file_size(path, ec));
  else {
    std::ifstream in(path, std::ios::binary);
    std::string head(geometry::kPlyHeaderLimit + 16, '\0');
    in.read(head.data(), static_cast<std::streamsize>(head.size()));
    head.resize(static_cast<size_t>(in.gcount()));
    geometry::CheckPlyHeader(head, std::filesystem::file_size(path, ec), name);
  }
  // PCL prints its own diagnostics to the console; we report one line instead.
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  pcl::PCLPointCloud2 blob;
  Eigen::Vector4f origin = Eigen::Vector4f::Zero();
  Eigen::Quaternionf orientation = Eigen::Quaternionf::Identity();
  int rc = -1;
  const char* kind = ext == ".pcd" ? "PCD" : "PLY";
  try {
    int version = 0;
    if (ext == ".pcd") {
      pcl::PCDReader reader;
      rc = reader.read(name, blob, origin, orientation, version);
    } else {
      pcl::PLYReader reader;
      rc = reader.read(name, blob, origin, orientation, version);
    }
  } catch (const std::exception& error) {
    throw InputError(name + ": not a readable " + kind + " file (" + error.what() + ")");
  }
  if (rc < 0)
    throw InputError(name + ": not a readable " + kind +
                     " file (malformed header or truncated data)");

  const pcl::PCLPointField* fx = FindField(blob, "x");
  const pcl::PCLPointField* fy = FindField(blob, "y");
  const pcl::PCLPointField* fz = FindField(blob, "z");
  if (!fx || !fy || !fz) throw InputError(name + ": has no x, y, z fields");
  const std::size_t count = static_cast<std::size_t>(blob.width) * blob.height;
  if (count == 0) throw InputError(name + ": contains no points");
  if (blob.data.size() < count * blob.point_step)
    throw InputError(name + ": truncated (fewer bytes than its header declares)");
  const pcl::PCLPointField* fields[6] = {fx,
                                         fy,
                                         fz,
                                         FindField(blob, "normal_x"),
                                         FindField(blob, "normal_y"),
                                         FindField(blob, "normal_z")};
  const bool has_normals = fields[3] && fields[4] && fields[5];
  for (int k = 0; k < (has_normals ? 6 : 3); ++k) {
    const std::size_t size = DatatypeSize(fields[k]->datatype);
    if (size == 0 || fields[k]->offset + size > blob.point_step)
      throw InputError(name + ": field '" + fields[k]->name + "' has an unsupported layout");
  }

  PointCloud cloud;
  cloud.width = static_cast<int>(blob.width);
  cloud.height = static_cast<int>(blob.height);
  cloud.points.resize(count);
  if (has_normals) cloud.normals.resize(count);
  for (std::size_t i = 0; i < count; ++i) {
    const std::uint8_t* base = blob.data.data() + i * blob.point_step;
    float v[6] = {0, 0, 0, 0, 0, 0};
    for (int k = 0; k < (has_normals ? 6 : 3); ++k)
      ReadScalar(base + fields[k]->offset, fields[k]->datatype, &v[k]);
    cloud.points[i] = {v[0], v[1], v[2]};
    if (has_normals) cloud.normals[i] = {v[3], v[4], v[5]};
  }
  if (cloud.height <= 1) cloud.MarkUnorganized();
  cloud.sensor_pose = Eigen::Isometry3d::Identity();
  cloud.sensor_pose.linear() = orientation.normalized().toRotationMatrix().cast<double>();
  cloud.sensor_pose.translation() = origin.head<3>().cast<double>();
  if (cloud.CountFinite() == 0) throw InputError(name + ": contains no finite points");
  return cloud;
}

void WritePointCloud(const std::filesystem::path& path, const PointCloud& cloud,
                     CloudFileFormat format) {
  const std::string name = path.string();
  if (format == CloudFileFormat::kAuto) {
    const std::string ext = LowerExtension(path);
    if (ext == ".pcd")
      format = CloudFileFormat::kPcdBinary;
    else if (ext == ".ply")
      format = CloudFileFormat::kPly;
    else
      throw InputError(name + ": unknown point cloud format '" + ext + "' (expected .pcd or .ply)");
  }
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  // Write beside the target, then rename: a reader never sees half a file.
  const std::filesystem::path temp = path.string() + ".tmp" + std::to_string(::getpid());
  const bool organized =
      cloud.organized() && static_cast<std::size_t>(cloud.width) * cloud.height == cloud.size();
  auto shape = [&](auto& pcl_cloud) {
    pcl_cloud.width = organized ? cloud.width : static_cast<std::uint32_t>(cloud.size());
    pcl_cloud.height = organized ? cloud.height : 1;
    pcl_cloud.is_dense = cloud.CountFinite() == cloud.size();
    const Eigen::Vector3f origin = cloud.sensor_pose.translation().cast<float>();
    pcl_cloud.sensor_origin_ = Eigen::Vector4f(origin.x(), origin.y(), origin.z(), 0.0f);
    pcl_cloud.sensor_orientation_ = Eigen::Quaternionf(cloud.sensor_pose.linear().cast<float>());
  };
  try {
    if (cloud.has_normals()) {
      pcl::PointCloud<pcl::PointNormal> out;
      out.resize(cloud.size());
      for (std::size_t i = 0; i < cloud.size(); ++i) {
        out[i].getVector3fMap() = cloud.points[i];
        out[i].getNormalVector3fMap() = cloud.normals[i];
      }
      shape(out);
      WriteTyped(temp.string(), out, format);
    } else {
      pcl::PointCloud<pcl::PointXYZ> out;
      out.resize(cloud.size());
      for (std::size_t i = 0; i < cloud.size(); ++i) out[i].getVector3fMap() = cloud.points[i];
      shape(out);
      WriteTyped(temp.string(), out, format);
    }
  } catch (const InputError&) {
    std::error_code ec;
    std::filesystem::remove(temp, ec);
    throw InputError(name + ": cannot write the point cloud (is the folder there and writable?)");
  } catch (const std::exception& error) {
    std::error_code ec;
    std::filesystem::remove(temp, ec);
    throw InputError(name + ": cannot write the point cloud (" + error.what() + ")");
  }
  std::error_code ec;
  std::filesystem::rename(temp, path, ec);
  if (ec) {
    std::filesystem::remove(temp, ec);
    throw InputError(name + ": cannot write the point cloud (" + ec.message() + ")");
  }
}

}  // namespace cairn::perception
