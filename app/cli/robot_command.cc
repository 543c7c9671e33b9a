// `cairn robot fk|ik|grasps`: the arm model of engine/robot for inspection
// (issue 17). Poses are UR's p[x, y, z, rx, ry, rz]: metres and a rotation vector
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
#include "app/cli/plan_support.h"
#include "engine/core/error.h"
#include "engine/robot/cell.h"
#include "engine/robot/grasp.h"
#include "engine/robot/grasp_cache.h"
#include "engine/robot/grasp_trial.h"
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
  // grasps
  std::string library;
  std::string stone;
  std::string cache;
  std::string stone_unit = "cm";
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

using robot::PoseFromUr;
using robot::UrFromPose;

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

std::string ShippedCellPath() {
  return std::string(CAIRN_SOURCE_DIR) + "/assets/cells/ur10_table.json";
}

nlohmann::json PoseJson(const Eigen::Isometry3d& pose) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) {
    rows.push_back({pose(r, 0), pose(r, 1), pose(r, 2), pose(r, 3)});
  }
  return rows;
}

// Every stone's best grasp in the acceptance scenario (engine/robot/grasp_trial.h).
void RunGrasps(const RobotArgs& args) {
  const robot::Cell cell = robot::ReadCell(args.cell.empty() ? ShippedCellPath() : args.cell);
  const LoadedPool loaded = LoadPool(args.library, "", args.stone_unit);
  if (!args.stone.empty()) loaded.library->Get(args.stone);  // an unknown id is one line
  if (loaded.pool.size() < 4) {
    throw InputError("library '" + args.library +
                     "': the grasp scenario needs at least 4 usable stones (a tray stone and a "
                     "3-stone tower)");
  }
  // The cache: --cache, else beside a saved library (a folder with a
  // manifest); a bare folder of meshes is not written into.
  std::filesystem::path cache = args.cache;
  std::error_code error;
  if (cache.empty() &&
      std::filesystem::is_regular_file(loaded.library->root() / "manifest.json", error)) {
    cache = robot::DefaultGraspCachePath(*loaded.library);
  }
  // Without a cache, one stone's question needs only that stone's candidates
  // (the others are obstacles).
  robot::LibraryGrasps grasps;
  if (!cache.empty() || args.stone.empty()) {
    grasps =
        robot::LoadOrComputeGrasps(*loaded.library, cell.gripper, robot::GraspOptions{}, cache);
  } else {
    grasps.by_id[args.stone] =
        robot::ComputeGraspCandidates(loaded.library->Get(args.stone), cell.gripper);
    grasps.computed = 1;
  }
  for (const std::string& warning : grasps.warnings) {
    std::cerr << "cairn: warning: " << warning << "\n";
  }
  const robot::GraspSet none;
  std::vector<Eigen::Isometry3d> rests;
  std::vector<const robot::GraspSet*> sets;
  for (const stones::Stone* stone : loaded.pool) {
    rests.push_back(robot::SettleOnTable(*stone));
    const auto it = grasps.by_id.find(stone->id);
    sets.push_back(it == grasps.by_id.end() ? &none : &it->second);
  }
  nlohmann::json out = nlohmann::json::array();
  int found = 0, shown = 0;
  for (size_t i = 0; i < loaded.pool.size(); ++i) {
    if (!args.stone.empty() && loaded.pool[i]->id != args.stone) continue;
    const robot::GraspTrial trial =
        robot::RunGraspTrial(cell, loaded.pool, rests, sets, static_cast<int>(i));
    ++shown;
    const robot::GraspAnswer& answer = trial.answer;
    found += answer.grasp.has_value();
    if (args.json) {
      nlohmann::json entry = {{"id", trial.id},
                              {"candidates", trial.candidates},
                              {"checked", answer.checked},
                              {"reason", answer.reason}};
      if (answer.grasp) {
        const robot::GraspQuality& q = answer.grasp->quality;
        entry["grasp"] = {{"index", answer.index},
                          {"stone_to_tcp", PoseJson(answer.grasp->stone_to_tcp)},
                          {"width_m", answer.grasp->width},
                          {"friction_margin_rad", q.friction_margin},
                          {"com_offset_m", q.com_offset},
                          {"gravity_torque_nm", q.gravity_torque},
                          {"hold_margin", q.hold_margin},
                          {"contact_patch", q.contact_patch},
                          {"width_margin_m", q.width_margin},
                          {"score", q.score},
                          {"tray_joints_rad", answer.reach.tray},
                          {"tower_joints_rad", answer.reach.tower}};
      }
      out.push_back(entry);
      continue;
    }
    char line[256];
    if (answer.grasp) {
      const robot::GraspQuality& q = answer.grasp->quality;
      std::snprintf(line, sizeof line,
                    "%-12s grasp #%d of %d: width %.3f m, friction margin %.1f deg, CoM %.1f mm "
                    "off the axis, hold %.1fx, score %.2f",
                    trial.id.c_str(), answer.index, trial.candidates, answer.grasp->width,
                    q.friction_margin / kDegree, 1000 * q.com_offset, q.hold_margin, q.score);
      std::cout << line << "\n";
    } else {
      std::cout << trial.id << std::string(trial.id.size() < 12 ? 12 - trial.id.size() : 0, ' ')
                << " none: " << answer.reason << "\n";
    }
  }
  if (args.json) {
    std::cout << nlohmann::json{{"gripper", robot::ToString(cell.gripper.kind)},
                                {"cache", cache.string()},
                                {"loaded_from_cache", grasps.loaded},
                                {"stones", out}}
                     .dump(2)
              << "\n";
  } else {
    std::cout << found << " of " << shown << " stones have a reachable, collision-free grasp ("
              << robot::ToString(cell.gripper.kind) << " gripper; tray centre, and on a 3-stone "
              << "tower at the site)";
    if (!cache.empty()) {
      std::cout << "; cache " << cache.string() << " (" << grasps.loaded << " loaded, "
                << grasps.computed << " computed)";
    }
    std::cout << "\n";
  }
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
  CLI::App* grasps = robot->add_subcommand(
      "grasps",
      "Each stone's best grasp: candidates for the cell's gripper (cached beside a saved "
      "library), checked by IK and collision on the tray and atop a 3-stone tower");
  grasps->add_option("library", args->library, "stone library (or a bare folder of meshes)")
      ->required();
  grasps->add_option("--stone", args->stone, "only this stone id");
  grasps->add_option("--cell", args->cell, "cell file (default: assets/cells/ur10_table.json)");
  grasps->add_option("--cache", args->cache,
                     "grasp cache file (default: LIBRARY/cache/grasps.json for a saved library)");
  grasps->add_option("--stone-unit", args->stone_unit, "unit of a bare folder's mesh files")
      ->capture_default_str();
  grasps->add_flag("--json", args->json, "print JSON");
  grasps->callback([args] { RunGrasps(*args); });
});

}  // namespace
}  // namespace cairn::cli
