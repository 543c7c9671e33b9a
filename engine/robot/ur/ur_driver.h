#pragma once

// The UR driver (`cairn execute --robot ur://HOST`, issue 17): the executor's
// RobotDriver for a Universal Robots controller (CB3 or e-Series) over its
// real interfaces — RTDE for state, URScript on the secondary interface for
// motion and the gripper, the dashboard server for modes and unlocking.
//
// Each driver call is one URScript program: the grasp (engine/robot/grasp.h)
// and the collision-free joint path (engine/robot/motion.h) are planned here
// in the scene the executor measured (PrepareScene), every target is checked
// against the cell's workspace box and the joint limits before a byte is
// sent, and the call returns when RTDE shows the program ended. A protective
// stop, an emergency stop, a lost connection or a missed deadline ends the
// call as kStopped with its reason, so the executor stops, journaled and
// resumable; a protective stop is unlocked at the next Connect, and only if
// the operator approves.
//
// The stones: Cairn measures real stones with a real camera only from issue
// 20 on; until then the driver mirrors every completed motion into the
// digital twin's cell (a SimDriver), which the executor's sensors measure.
// docs/robot.md says so.

#include <atomic>
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "engine/execution/robot_driver.h"
#include "engine/execution/sim_driver.h"
#include "engine/robot/cell.h"
#include "engine/robot/placement_motion.h"
#include "engine/robot/ur/ur_clients.h"

namespace cairn::robot::ur {

struct UrDriverOptions {
  std::string url;  ///< "ur://HOST..." as given: the driver's name in the journal
  Cell cell;
  /// Fraction of the arm's joint speed and acceleration limits (and of the
  /// tool speed limit) every motion runs at. 0.1 is slow enough for an
  /// operator beside the cell to see a wrong motion coming and stop it.
  double speed = 0.1;
  /// Sends nothing: prints each program to `dry_run_output` and assumes it ran.
  bool dry_run = false;
  std::ostream* dry_run_output = nullptr;
  /// RTDE recipe frequency, Hz (a CB3 serves at most 125).
  double rtde_frequency = 125.0;
  std::chrono::milliseconds connect_timeout{2000};
  /// No RTDE package for this long (wall time) means the connection is lost:
  /// the controller sends 125 a second.
  std::chrono::milliseconds silence_timeout{1000};
  /// The grasp checks and the motion planner's settings.
  PlacementMotionOptions placement;
  /// The gripper closes or opens within this (s): a Robotiq 3-finger
  /// closes its full stroke in about 1.1 s at full speed.
  double gripper_time = 1.2;
  /// Asked at Connect when the robot is in a protective stop: true unlocks
  /// it. Without it, a protective stop is never unlocked.
  std::function<bool(const std::string& question)> confirm_unlock;
  /// Where the driver keeps the grasp of the stone in the gripper, so that a
  /// placement interrupted after its pick resumes with the same grasp (beside
  /// the journal, as the sim cell is). Empty: not kept.
  std::filesystem::path state_file;
};

class UrDriver : public execution::RobotDriver {
 public:
  using DriverResult = execution::DriverResult;

  /// `twin` (not owned) mirrors the cell's stones; `stones` are the cell's.
  /// Throws nothing; Connect reports what went wrong.
  UrDriver(UrDriverOptions options, execution::SimDriver& twin,
           std::vector<const stones::Stone*> stones);
  ~UrDriver() override;

  std::string name() const override { return options_.url; }
  DriverResult Connect() override;
  DriverResult Home() override;
  execution::RobotState ReadState() const override;
  void BeginPlacement(int step, std::uint64_t error_seed) override;
  DriverResult PrepareScene(int stone, const Eigen::Isometry3d& target,
                            const std::vector<Eigen::Isometry3d>& measured,
                            const std::vector<bool>& on_stack) override;
  /// PlacementMotion::Prepare's answer (a grasp at both ends, the arm clear).
  std::string CanPlace(int stone, const Eigen::Isometry3d& target,
                       const std::vector<Eigen::Isometry3d>& measured,
                       const std::vector<bool>& on_stack) override;
  DriverResult Pick(int stone, const Eigen::Isometry3d& measured_mesh_pose) override;
  DriverResult Carry(const Eigen::Isometry3d& target_mesh_pose) override;
  DriverResult Place(const Eigen::Isometry3d& target_mesh_pose) override;
  DriverResult OpenGripper() override;
  DriverResult CloseGripper() override;
  DriverResult WaitForCompletion(double settle_seconds) override;
  void Stop() override;
  void ClearStop() override;

  /// The joints the UR driver homes to: UR's home pose, tool down.
  static Joints HomeJoints() { return ReachOptions{}.home; }
  /// The controller version RTDE reported ("3.15.7.106331"); empty before Connect.
  const std::string& controller_version() const { return controller_version_; }

 private:
  Joints CurrentJoints() const;
  DriverResult CheckTargets(const std::vector<Joints>& joints, const char* what) const;
  DriverResult RunMotion(const std::string& name, const ArmMotion& motion);
  DriverResult Run(const std::string& name, const std::vector<std::string>& lines,
                   const std::vector<Joints>& targets, double expected_seconds);
  DriverResult WaitForProgram(const std::string& name, double deadline);
  DriverResult Unlock(const std::string& safety);
  void SendStopj();
  void WaitAtRest(ControllerState& state, int packages) const;
  void SaveHeldGrasp() const;
  std::optional<GraspCandidate> LoadHeldGrasp(int stone) const;
  std::string ToBase(const Eigen::Isometry3d& tcp_in_cell) const;

  UrDriverOptions options_;
  execution::SimDriver& twin_;
  std::vector<const stones::Stone*> stones_;
  std::unique_ptr<DashboardClient> dashboard_;
  std::unique_ptr<RtdeClient> rtde_;
  std::unique_ptr<ScriptClient> script_;
  std::mutex script_mutex_;  // Stop() sends from another thread
  std::string controller_version_;
  std::atomic<bool> connected_{false};
  std::atomic<bool> stop_{false};
  Joints dry_joints_{};  // the dry run's arm
  bool dry_gripper_closed_ = false;

  PlacementMotion placement_;  // the grasp and the motions, planned here
};

}  // namespace cairn::robot::ur
