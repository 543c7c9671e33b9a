#pragma once

// Faults injected into the cell, so that every way a real cell goes wrong
// can be run on purpose, on a seed, and the executor's answer to it tested
// (docs/reliability.md, "Fault injection"). A fault is named for what the
// cell does, not for how the executor should react: the executor is not
// told that a fault was injected, it meets it exactly as it would meet the
// real one — through a driver result or a measurement.
//
// Robot faults are injected by the sim driver (SimDriver::InjectFaults);
// sensor faults by FaultySensor, wrapped around any sensor. The UR
// emulator injects its own (protective stops and dropped connections on
// the wire: `cairn robot emulate --inject`, docs/robot.md).

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "engine/execution/measurement.h"

namespace cairn::execution {

enum class CellFault {
  // The robot (sim driver):
  kSlip,            ///< the stone slips out of the gripper during the carry and falls
  kGraspFails,      ///< the gripper closes empty: no stone is grasped
  kProtectiveStop,  ///< the robot's safety stops it at the start of a motion
  kConnectionDrop,  ///< the connection to the robot drops at the start of a motion
  // The sensor (FaultySensor):
  kNoFrame,         ///< the camera returns no frame
  kHole,            ///< a frame with a large hole: nothing inside it is seen
  kDetectorEmpty,   ///< a frame, but the detector finds no stone in it
  kMeasurementFar,  ///< the stone placed last is reported 5 cm from where it is
};
/// "slip", "grasp-fails", "protective-stop", "connection-drop", "no-frame",
/// "hole", "detector-empty", "measurement-far".
const char* ToString(CellFault fault);
/// Every fault, in the order above.
const std::vector<CellFault>& AllCellFaults();
/// Whether FaultySensor (not the robot) injects it.
bool IsSensorFault(CellFault fault);

/// One fault, at one placement.
struct FaultInjection {
  CellFault kind = CellFault::kSlip;
  /// The placement (step, 0 = the first stone) it hits. A robot fault hits
  /// one driver call of that placement; a sensor fault hits the measurement
  /// that judges it — the (placement + 1)-th of the execution, counting the
  /// table's first one as 0, in an execution where nothing else was
  /// measured again before.
  int placement = 0;
  /// Sensor faults: how many measurements in a row it hits, from that one
  /// (the executor measures again when one cannot judge). Robot faults: 1.
  int measurements = 1;
  /// Draws where the fault hits: the driver call a stop or a drop
  /// interrupts (pick, carry or place), where along the carry a stone
  /// slips, the hole's centre, the direction of a far measurement.
  std::uint64_t seed = 1;
};

/// "KIND@PLACEMENT" or "KIND@PLACEMENTxMEASUREMENTS" (e.g. "slip@2",
/// "no-frame@1x3"), with `seed`.
/// @throws cairn::InputError "--inject 'TEXT': …" naming what is wrong.
FaultInjection ParseFaultInjection(const std::string& text, std::uint64_t seed = 1);

/// A sensor with faults: `inner`'s report, except at the measurements the
/// faults hit (FaultInjection::placement). It counts its own calls.
class FaultySensor : public SceneMeasurement {
 public:
  /// `inner` non-null. Robot faults in `faults` are ignored here.
  FaultySensor(std::unique_ptr<SceneMeasurement> inner, std::vector<FaultInjection> faults);
  std::string name() const override { return inner_->name() + "+faults"; }
  MeasuredScene Measure(const RealityWorld& reality, const std::vector<Eigen::Isometry3d>& priors,
                        std::uint64_t seed) override;
  /// Measurements taken so far.
  int measurements() const { return calls_; }

 private:
  std::unique_ptr<SceneMeasurement> inner_;
  std::vector<FaultInjection> faults_;
  std::vector<int> fault_stone_;           // the stone each fault hit at its first measurement
  std::vector<Eigen::Vector3d> last_com_;  // every stone's true centre of mass, last call
  int calls_ = 0;
};

}  // namespace cairn::execution
