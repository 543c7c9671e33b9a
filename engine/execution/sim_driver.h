#pragma once

// The `sim` robot: the digital twin's reality world (reality_world.h) moved
// by a driver. The stone is carried kinematically, placed with the twin's
// placement error model, and the descent ends on the force–torque impact
// check, exactly as RealityWorld::Place does — each phase one driver call.
//
// Persistence: a real cell outlives the process that drives it. With a
// state file, the sim cell writes its whole state (every body bit for bit,
// the stone in the gripper, how often each stone was picked) atomically
// after every call that changed it, and a new SimDriver opened on that file
// continues from there. A process killed in the middle of a call leaves the
// cell as it was after the previous call: a sim motion happens whole or not
// at all, which is what lets `cairn execute --resume` be tested against
// SIGKILL at any moment.

#include <atomic>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "engine/execution/fault_injection.h"
#include "engine/execution/reality_world.h"
#include "engine/execution/robot_driver.h"
#include "engine/planning/random.h"

namespace cairn::execution {

/// The schema tag of the sim cell's state file.
inline constexpr const char* kSimCellSchema = "cairn.sim-cell/1";

class SimDriver : public RobotDriver {
 public:
  /// A fresh cell: `stones` dropped on the table as RealityWorld does.
  /// `state_file`, when not empty, is where the cell persists itself; an
  /// existing file there is loaded (the cell continues), and must have been
  /// written for the same stones.
  /// @throws cairn::InputError when the state file is unreadable, malformed
  ///   or written for other stones (the message names the file).
  /// The robot's error is the planner's model of it (`model`'s
  /// robust_position_sigma and robust_rotation_sigma).
  /// `robot_parts`: the robot's own solids in reality
  /// (RealityWorld::AddRobotParts; robot::ArmParts for the cell's arm),
  /// added before the state file is loaded, which must have as many; they
  /// stand at the cell's origin until the robot poses them.
  SimDriver(const std::vector<const stones::Stone*>& stones,
            const planning::PlannerParameters& model, const RealityOptions& reality,
            const PlacementSettings& placement, std::filesystem::path state_file = {},
            const std::vector<RobotPart>& robot_parts = {});
  ~SimDriver() override;

  std::string name() const override { return "sim"; }
  DriverResult Connect() override;
  /// The error of this placement's Carry is drawn from `error_seed`.
  void BeginPlacement(int step, std::uint64_t error_seed) override;
  DriverResult Home() override;
  RobotState ReadState() const override;
  DriverResult Pick(int stone, const Eigen::Isometry3d& measured_mesh_pose) override;
  DriverResult Carry(const Eigen::Isometry3d& target_mesh_pose) override;
  DriverResult Place(const Eigen::Isometry3d& target_mesh_pose) override;
  DriverResult OpenGripper() override;
  DriverResult CloseGripper() override;
  DriverResult WaitForCompletion(double settle_seconds) override;
  void Stop() override;
  void ClearStop() override;

  /// Robot faults to inject (fault_injection.h; sensor faults are ignored
  /// here), each once, at the placement BeginPlacement names:
  ///   grasp-fails      Pick fails: "the gripper closed empty on <stone> …";
  ///                    nothing moved.
  ///   slip             Carry fails: the stone slips out 15–35 % of the way
  ///                    across the transfer, falls, and the cell settles.
  ///   protective-stop  Pick, Carry or Place (drawn from the fault's seed)
  ///                    is stopped before it moves; every motion is stopped
  ///                    until ClearStop() (the operator's unlock).
  ///   connection-drop  the same call ends "connection lost"; every motion is
  ///                    refused until Connect().
  /// Not persisted: a new process is a cell whose fault has passed.
  void InjectFaults(std::vector<FaultInjection> faults);

  /// How the cell places a stone (release height, descent, settling).
  const PlacementSettings& settings() const { return settings_; }
  /// The reality the sensors look at and the twin's judge reads.
  RealityWorld& reality() { return *reality_; }
  const RealityWorld& reality() const { return *reality_; }
  /// The current placement as RealityWorld::Place would have reported it
  /// (settled pose and physics steps after WaitForCompletion).
  const PlacementExecution& placement() const { return placement_; }
  /// How often each stone was grasped, over the cell's whole life (loaded
  /// with the state file): a stone placed once was picked once.
  const std::vector<int>& pick_counts() const { return pick_counts_; }
  /// Whether this cell was loaded from an existing state file.
  bool restored() const { return restored_; }

 private:
  void Persist() const;
  void Load();

  std::vector<const stones::Stone*> stones_;
  PlacementSettings settings_;
  PoseNoise error_;
  std::unique_ptr<RealityWorld> reality_;
  std::filesystem::path state_file_;
  planning::CandidateRandom random_;
  PlacementExecution placement_;
  long long steps_at_pick_ = 0;
  int picked_ = -1;        // the stone of the current placement
  bool settling_ = false;  // released, its settling not yet recorded
  std::vector<int> pick_counts_;
  bool connected_ = false;
  bool restored_ = false;
  std::atomic<bool> stop_{false};
  // Injected faults (InjectFaults) and which of them already happened.
  const FaultInjection* DueFault(CellFault kind, int call);
  DriverResult InjectedStop(int call);
  std::vector<FaultInjection> faults_;
  std::vector<bool> fault_fired_;
  int step_ = -1;                 // the placement BeginPlacement named
  bool protective_stop_ = false;  // injected; cleared by ClearStop()
};

}  // namespace cairn::execution
