// `cairn robot fk|ik`: the arm model of engine/robot for inspection (issue
// 17). Poses are UR's p[x, y, z, rx, ry, rz]: metres and a rotation vector
// in radians, as the controller's actual_TCP_pose and URScript write them.
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "app/cli/commands.h"
#include "engine/core/error.h"
#include "engine/robot/cell.h"
#include "engine/robot/ur_kinematics.h"

namespace cairn::cli {
namespace {

struct RobotArgs {
  std::string model;
  std::string cell;
  std::string joints;
  std::string current = "0,-90,90,-90,-90,0";  // deg: UR's usual home, tool pointing down
  std::string pose;
  std::string unit = "deg";
  bool json = false;
};

constexpr double kDegree = M_PI / 180.0;

// Six comma-separated numbers of `option`, or one line saying what is wrong.
std::array<double, 6> SixNumbers(const std::string& option, const std::string& text) {
  std::array<double, 6> values{};
  std::stringstream stream(text);
  std::string item;
  size_t count = 0;
  while (std::getline(stream, item, ',')) {
    size_t used = 0;
    double value = 0.0;
    try {
      value = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    while (used < item.size() && item[used] == ' ') ++used;
    if (used == 0 || used != item.size() || !std::isfinite(value) || count == 6) {
      throw InputError(option + " '" + text + "': expected 6 comma-separated numbers");
    }
    values[count++] = value;
  }
  if (count != 6) throw InputError(option + " '" + text + "': expected 6 comma-separated numbers");
  return values;
}

double JointScale(const std::string& unit) {
  if (unit == "deg") return kDegree;
  if (unit == "rad") return 1.0;
  throw InputError("--unit '" + unit + "': deg or rad");
}

robot::ArmModel ChooseModel(const RobotArgs& args) {
  if (!args.model.empty()) return robot::ArmModelByName(args.model);
  if (!args.cell.empty()) return robot::ReadCell(args.cell).model;
  return robot::Ur10();
}

Eigen::Isometry3d PoseFromUr(const std::array<double, 6>& p) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
  const Eigen::Vector3d rotation(p[3], p[4], p[5]);
  if (rotation.norm() > 0.0) {
    pose.linear() = Eigen::AngleAxisd(rotation.norm(), rotation.normalized()).toRotationMatrix();
  }
  return pose;
}

std::array<double, 6> UrFromPose(const Eigen::Isometry3d& pose) {
  const Eigen::AngleAxisd turn(pose.rotation());
  const Eigen::Vector3d r = turn.angle() * turn.axis();
  const Eigen::Vector3d t = pose.translation();
  return {t.x(), t.y(), t.z(), r.x(), r.y(), r.z()};
}

std::string Numbers(const std::array<double, 6>& values, double scale, int decimals) {
  std::string out;
  char buffer[64];
  for (double v : values) {
    std::snprintf(buffer, sizeof buffer, "%s%.*f", out.empty() ? "" : ", ", decimals, v / scale);
    out += buffer;
  }
  return out;
}

void RunFk(const RobotArgs& args) {
  const robot::ArmModel model = ChooseModel(args);
  const double scale = JointScale(args.unit);
  robot::Joints q = SixNumbers("--joints", args.joints);
  for (double& v : q) v *= scale;
  const std::array<double, 6> flange = UrFromPose(robot::ForwardKinematics(model, q));
  if (args.json) {
    nlohmann::json out = {{"model", model.name},
                          {"joints_rad", q},
                          {"flange_pose", flange},
                          {"pose_convention", "p[x, y, z, rx, ry, rz]: m, rotation vector rad"}};
    if (!args.cell.empty()) {
      const robot::Cell cell = robot::ReadCell(args.cell);
      out["tcp_pose_in_cell"] = UrFromPose(robot::TcpPose(model, cell.mount, q));
    }
    std::cout << out.dump(2) << "\n";
    return;
  }
  std::cout << model.name << " flange in base: p[" << Numbers(flange, 1.0, 6) << "]\n";
  if (!args.cell.empty()) {
    const robot::Cell cell = robot::ReadCell(args.cell);
    std::cout << "TCP in the cell (" << args.cell << "): p["
              << Numbers(UrFromPose(robot::TcpPose(model, cell.mount, q)), 1.0, 6) << "]\n";
  }
}

void RunIk(const RobotArgs& args) {
  const robot::ArmModel model = ChooseModel(args);
  const double scale = JointScale(args.unit);
  robot::Joints current = SixNumbers("--current", args.current);
  for (double& v : current) v *= scale;
  const Eigen::Isometry3d target = PoseFromUr(SixNumbers("--pose", args.pose));
  const robot::IkResult result = robot::InverseKinematics(model, target, 1e-9, current[5]);
  const std::optional<robot::Joints> nearest = robot::NearestSolution(result, current);
  if (args.json) {
    nlohmann::json solutions = nlohmann::json::array();
    for (const robot::Joints& q : result.solutions) {
      const robot::PoseError error =
          robot::PoseDifference(robot::ForwardKinematics(model, q), target);
      solutions.push_back({{"joints_rad", q},
                           {"nearest", nearest && *nearest == q},
                           {"position_error_m", error.position},
                           {"rotation_error_rad", error.angle}});
    }
    std::cout << nlohmann::json{{"model", model.name},
                                {"solutions", solutions},
                                {"wrist_singular", result.wrist_singular},
                                {"reason", result.reason}}
                     .dump(2)
              << "\n";
  } else {
    std::cout << model.name << ": " << result.solutions.size() << " solution"
              << (result.solutions.size() == 1 ? "" : "s") << " (joints in " << args.unit
              << (result.wrist_singular ? "; wrist singular, q6 kept from --current" : "") << ")\n";
    for (const robot::Joints& q : result.solutions) {
      const robot::PoseError error =
          robot::PoseDifference(robot::ForwardKinematics(model, q), target);
      char residual[96];
      std::snprintf(residual, sizeof residual, "   FK error %.1e m, %.1e rad", error.position,
                    error.angle);
      std::cout << (nearest && *nearest == q ? "* " : "  ") << Numbers(q, scale, 4) << residual
                << "\n";
    }
    if (nearest) std::cout << "* nearest to --current\n";
  }
  if (result.solutions.empty())
    throw CommandExit{2, "--pose '" + args.pose + "': " + result.reason};
}

const CommandRegistration kRobotCommand(57, [](CLI::App& root) {
  CLI::App* robot = root.add_subcommand(
      "robot", "The arm model: UR10 / UR5e forward and inverse kinematics (docs/robot.md)");
  robot->require_subcommand(1);
  auto args = std::make_shared<RobotArgs>();
  auto common = [args](CLI::App* cmd) {
    cmd->add_option("--model", args->model, "ur10 or ur5e (default: the cell's, else ur10)");
    cmd->add_option("--cell", args->cell, "cell file (assets/cells/ur10_table.json)");
    cmd->add_option("--unit", args->unit, "unit of joint angles: deg or rad")
        ->capture_default_str();
    cmd->add_flag("--json", args->json, "print JSON");
  };
  CLI::App* fk = robot->add_subcommand("fk", "Flange pose in the base frame for given joints");
  fk->add_option("--joints", args->joints, "q1,...,q6")->required();
  common(fk);
  fk->callback([args] { RunFk(*args); });
  CLI::App* ik = robot->add_subcommand(
      "ik", "Every joint solution (up to 8) for a flange pose p[x,y,z,rx,ry,rz] in the base frame");
  ik->add_option("--pose", args->pose, "x,y,z,rx,ry,rz (m, rotation vector rad)")->required();
  ik->add_option("--current", args->current, "joints to choose the nearest solution by")
      ->capture_default_str();
  common(ik);
  ik->footer("Exit status: 0 with solutions, 2 when the pose has none (the reason is printed).");
  ik->callback([args] { RunIk(*args); });
});

}  // namespace
}  // namespace cairn::cli
