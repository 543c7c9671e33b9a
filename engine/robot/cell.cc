#include "engine/robot/cell.h"

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "engine/core/error.h"
#include "engine/core/json_text.h"

namespace cairn::robot {
namespace {

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

using Json = nlohmann::json;

// Reads fields of one file, naming the file and the field in each error.
class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void Fail(const std::string& what) const { throw InputError(file_ + ": " + what); }

  const Json& Field(const Json& object, const std::string& parent, const std::string& key) const {
    const std::string name = parent.empty() ? key : parent + "." + key;
    if (!object.is_object()) Fail("'" + parent + "' must be an object");
    auto it = object.find(key);
    if (it == object.end()) Fail("'" + name + "' is missing");
    return *it;
  }

  template <int N>
  Eigen::Matrix<double, N, 1> Numbers(const Json& object, const std::string& parent,
                                      const std::string& key) const {
    const std::string name = parent.empty() ? key : parent + "." + key;
    const Json& value = Field(object, parent, key);
    bool ok = value.is_array() && value.size() == static_cast<size_t>(N);
    for (size_t i = 0; ok && i < value.size(); ++i) ok = value[i].is_number();
    if (!ok) Fail("'" + name + "' must be " + std::to_string(N) + " numbers");
    Eigen::Matrix<double, N, 1> numbers;
    for (int i = 0; i < N; ++i) numbers[i] = value[static_cast<size_t>(i)].get<double>();
    return numbers;
  }

  double Number(const Json& object, const std::string& parent, const std::string& key) const {
    const Json& value = Field(object, parent, key);
    if (!value.is_number())
      Fail("'" + (parent.empty() ? key : parent + "." + key) + "' must be a number");
    return value.get<double>();
  }

  Eigen::Isometry3d Pose(const Json& root, const std::string& key) const {
    const Json& pose = Field(root, "", key);
    if (!pose.is_object()) Fail("'" + key + "' must be an object {\"position\", \"rpy_deg\"}");
    Eigen::Isometry3d result = Eigen::Isometry3d::Identity();
    result.translation() = Numbers<3>(pose, key, "position");
    result.linear() = RotationFromRpyDeg(Numbers<3>(pose, key, "rpy_deg"));
    return result;
  }

 private:
  std::string file_;
};

Gripper ReadGripper(const Reader& reader, const Json& root) {
  const Json& object = reader.Field(root, "", "gripper");
  if (!object.is_object()) reader.Fail("'gripper' must be an object");
  Gripper gripper;
  const Json& kind = reader.Field(object, "gripper", "kind");
  const std::string name = kind.is_string() ? kind.get<std::string>() : kind.dump();
  if (name == "parallel") {
    gripper.kind = Gripper::Kind::kParallel;
  } else if (name == "three_finger") {
    gripper.kind = Gripper::Kind::kThreeFinger;
  } else {
    reader.Fail("unknown gripper kind '" + name + "' (parallel or three_finger)");
  }
  auto positive = [&](const std::string& key) {
    const double value = reader.Number(object, "gripper", key);
    if (!(value > 0)) reader.Fail("'gripper." + key + "' must be a positive number");
    return value;
  };
  gripper.stroke = positive("stroke");
  gripper.finger_width = positive("finger_width");
  gripper.finger_thickness = positive("finger_thickness");
  gripper.finger_depth = positive("finger_depth");
  gripper.friction = positive("friction");
  gripper.max_grip_force = positive("max_grip_force");
  gripper.max_payload = positive("max_payload");
  gripper.palm_size = reader.Numbers<3>(object, "gripper", "palm_size");
  if ((gripper.palm_size.array() <= 0).any()) {
    reader.Fail("'gripper.palm_size' must be 3 positive numbers");
  }
  if (gripper.kind == Gripper::Kind::kThreeFinger) {
    gripper.finger_spacing = positive("finger_spacing");
    // B and C side by side must not overlap.
    if (gripper.finger_spacing < gripper.finger_width) {
      reader.Fail("'gripper.finger_spacing' must be at least 'gripper.finger_width'");
    }
  }
  return gripper;
}

}  // namespace

const char* ToString(Gripper::Kind kind) {
  return kind == Gripper::Kind::kParallel ? "parallel" : "three_finger";
}

Eigen::Matrix3d RotationFromRpyDeg(const Eigen::Vector3d& rpy_deg) {
  const Eigen::Vector3d rpy = rpy_deg * kDegToRad;
  return (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Cell ReadCell(const std::filesystem::path& path) {
  const Reader reader(path.filename().string());
  std::ifstream in(path);
  if (!in) reader.Fail("cannot open (" + path.string() + ")");
  std::stringstream text;
  text << in.rdbuf();
  const Json root = ParseJson(text.str(), path.filename().string());
  if (!root.is_object()) reader.Fail("must be a JSON object");

  Cell cell;
  const Json& model = reader.Field(root, "", "model");
  if (!model.is_string()) reader.Fail("'model' must be a string (ur10 or ur5e)");
  try {
    cell.model = ArmModelByName(model.get<std::string>());
  } catch (const InputError& error) {
    reader.Fail(error.what());
  }
  cell.mount.base_in_cell = reader.Pose(root, "base_pose");
  cell.mount.flange_to_tcp = reader.Pose(root, "flange_to_tcp");
  cell.flange_to_camera = reader.Pose(root, "camera_mount");

  const Json& table = reader.Field(root, "", "table");
  cell.table.centre = reader.Numbers<3>(table, "table", "centre");
  cell.table.size = reader.Numbers<3>(table, "table", "size");
  if ((cell.table.size.array() <= 0).any()) reader.Fail("'table.size' must be 3 positive numbers");

  const Json& tray = reader.Field(root, "", "tray_area");
  cell.tray_area.min = reader.Numbers<2>(tray, "tray_area", "min");
  cell.tray_area.max = reader.Numbers<2>(tray, "tray_area", "max");
  if ((cell.tray_area.min.array() >= cell.tray_area.max.array()).any()) {
    reader.Fail("'tray_area': min must be below max in x and y");
  }

  const Json& site = reader.Field(root, "", "stacking_site");
  cell.stacking_site_xy = reader.Numbers<2>(site, "stacking_site", "xy");
  cell.stacking_site_z = reader.Number(site, "stacking_site", "z");

  const Json& box = reader.Field(root, "", "workspace_box");
  cell.workspace_min = reader.Numbers<3>(box, "workspace_box", "min");
  cell.workspace_max = reader.Numbers<3>(box, "workspace_box", "max");
  if ((cell.workspace_min.array() >= cell.workspace_max.array()).any()) {
    reader.Fail("'workspace_box': min must be below max in x, y and z");
  }
  cell.gripper = ReadGripper(reader, root);
  return cell;
}

}  // namespace cairn::robot
