#pragma once

// The robot as the executor sees it. Every call returns a DriverResult with
// its own status and reason (never a bare bool), so a face can tell "the
// operator stopped it" from "the gripper lost the stone". The executor
// (executor.h) calls a driver only for a placement the operator approved;
// nothing here checks approvals — that gate lives in one place, the executor.
//
// The first driver is `sim` (sim_driver.h): the digital twin's reality world
// with the stone carried kinematically. The UR driver over RTDE + URScript
// (engine/robot/ur/ur_driver.h) implements the same interface.

#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace cairn::execution {

/// How a driver call ended.
enum class DriverStatus {
  kOk,  ///< done as asked
  /// Stop() or the robot's own safety interrupted it (a protective stop, an
  /// emergency stop, a lost connection, a missed deadline): the robot holds
  /// still where it was; the executor stops, resumable once it is cleared.
  kStopped,
  kFault,    ///< the robot could not do it (lost the stone, protective stop, …): see reason
  kRefused,  ///< not attempted: the call made no sense in the robot's state (see reason)
};
/// "ok", "stopped", "fault", "refused".
const char* ToString(DriverStatus status);

/// The result of one driver call.
struct DriverResult {
  DriverStatus status = DriverStatus::kOk;
  std::string reason;               ///< empty when ok; otherwise one line for the operator
  double robot_time = 0.0;          ///< s the motion took (simulated time for `sim`)
  bool impact_detected = false;     ///< Place: the force–torque threshold ended the descent
  double peak_contact_force = 0.0;  ///< Place: N, the largest contact force felt
  /// Pick: the grasp used, the stone's mesh frame -> TCP (journaled), when
  /// the driver plans grasps.
  std::optional<Eigen::Isometry3d> grasp = std::nullopt;
  bool ok() const { return status == DriverStatus::kOk; }
  static DriverResult Ok(double robot_time = 0.0) { return {DriverStatus::kOk, "", robot_time}; }
  static DriverResult Refused(std::string why) { return {DriverStatus::kRefused, std::move(why)}; }
  static DriverResult Stopped(std::string why) { return {DriverStatus::kStopped, std::move(why)}; }
  static DriverResult Fault(std::string why) { return {DriverStatus::kFault, std::move(why)}; }
};

/// What the robot reports about itself.
struct RobotState {
  bool connected = false;
  std::vector<double> joints;  ///< rad, empty for a driver without an arm model
  Eigen::Isometry3d tool_pose = Eigen::Isometry3d::Identity();  ///< TCP, world
  bool gripper_closed = false;
  int held_stone = -1;  ///< the cell's stone index in the gripper, -1 for none
  bool moving = false;
  bool stopped = false;  ///< Stop() was called and not yet cleared by ClearStop()
  std::vector<std::string> faults;
};

/// Everything that moves a robot. Calls other than Stop() come from one
/// thread (the executor's); Stop() may come from any thread at any time and
/// interrupts a motion in progress within one control cycle.
class RobotDriver {
 public:
  virtual ~RobotDriver() = default;
  /// "sim", "ur://host", …: recorded in the journal, which refuses to resume
  /// with another robot.
  virtual std::string name() const = 0;
  virtual DriverResult Connect() = 0;
  /// Moves to the home pose (clear of the stack and the tray).
  virtual DriverResult Home() = 0;
  virtual RobotState ReadState() const = 0;
  /// The executor names the placement that follows (its step) before the
  /// first motion of it, with a seed for a simulated robot's error draws;
  /// a real robot ignores it.
  virtual void BeginPlacement(int step, std::uint64_t error_seed) {
    (void)step;
    (void)error_seed;
  }
  /// After BeginPlacement, before the first motion: what the executor
  /// believes about the cell — every stone's measured mesh pose (`measured`,
  /// by the cell's index) and which of them stand on the stack — and the
  /// placement's stone and target, so that a driver that plans grasps and
  /// collision-free motions plans them in the measured scene. A refusal
  /// (no grasp, no path) fails the placement before anything moves. The sim
  /// driver needs none of it.
  virtual DriverResult PrepareScene(int stone, const Eigen::Isometry3d& target_mesh_pose,
                                    const std::vector<Eigen::Isometry3d>& measured,
                                    const std::vector<bool>& on_stack) {
    (void)stone;
    (void)target_mesh_pose;
    (void)measured;
    (void)on_stack;
    return DriverResult::Ok();
  }
  /// Whether the robot could place `stone` at `target_mesh_pose` in the
  /// measured cell (as PrepareScene's arguments): empty when it can, else
  /// why not ("no grasp of stone_004: ..."). The executor asks before it
  /// chooses a candidate (ExecutionSettings::check_reach), so that the
  /// planner never proposes a placement the robot cannot make. Moves
  /// nothing; may replace what PrepareScene prepared (it is called again for
  /// the chosen placement). A robot without an arm model places anything.
  virtual std::string CanPlace(int stone, const Eigen::Isometry3d& target_mesh_pose,
                               const std::vector<Eigen::Isometry3d>& measured,
                               const std::vector<bool>& on_stack) {
    (void)stone;
    (void)target_mesh_pose;
    (void)measured;
    (void)on_stack;
    return "";
  }
  /// Grasps stone `stone` (the cell's index) where it was measured.
  virtual DriverResult Pick(int stone, const Eigen::Isometry3d& measured_mesh_pose) = 0;
  /// Carries the held stone to the start of the final descent above
  /// `target_mesh_pose` (where its mesh-file frame should end up).
  virtual DriverResult Carry(const Eigen::Isometry3d& target_mesh_pose) = 0;
  /// Descends with the held stone towards the target until the release
  /// height or the force–torque threshold; the gripper stays closed.
  virtual DriverResult Place(const Eigen::Isometry3d& target_mesh_pose) = 0;
  virtual DriverResult OpenGripper() = 0;
  virtual DriverResult CloseGripper() = 0;
  /// Waits until the last motion ended and the cell came to rest for
  /// `settle_seconds` (the stack settling after a release).
  virtual DriverResult WaitForCompletion(double settle_seconds) = 0;
  /// Stops at once (thread safe). Later motion calls are refused until
  /// ClearStop().
  virtual void Stop() = 0;
  virtual void ClearStop() = 0;
};

}  // namespace cairn::execution
