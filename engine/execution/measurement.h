#pragma once

// Measuring the real scene, and the only door from it to the planner.
//
// A SceneMeasurement is a sensor: it may look at the RealityWorld (its
// meshes and true poses, as a camera would image them) and reports a
// MeasuredScene. The planner-facing side (BeliefStack) takes measured poses
// only — it has no parameter through which reality could reach the planner,
// so the twin cannot plan on the truth by accident.

#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "engine/execution/pose_noise.h"
#include "engine/geometry/support_polygon.h"
#include "engine/planning/pose_search.h"

namespace cairn::stones {
struct Stone;
}

namespace cairn::execution {

class RealityWorld;

/// One stone as a measurement reports it.
struct MeasuredStone {
  int index = 0;  ///< the run's stone index
  std::string id;
  bool found = false;  ///< false: the sensor missed it; `mesh_pose` is then the prior
  Eigen::Isometry3d mesh_pose = Eigen::Isometry3d::Identity();  ///< mesh-file frame, world
  double score = 0.0;  ///< detector fitness (1 for truth measurements)
};

/// Everything a measurement reports, one entry per run stone in index order.
/// One image a camera was asked to take for a measurement.
struct SensorView {
  Eigen::Isometry3d camera = Eigen::Isometry3d::Identity();  ///< optical frame, world
  /// The arm's joints there (rad) for an arm-mounted camera; else empty.
  std::vector<double> joints;
  /// Non-empty: the image was not taken, and why (e.g. the arm cannot reach
  /// the view); the stones only it would see keep their priors.
  std::string refused;
};

struct MeasuredScene {
  std::vector<MeasuredStone> stones;
  /// The images taken (an empty list for sensors without a camera).
  std::vector<SensorView> views;
  double time_s = 0.0;  ///< wall time the measurement took
  int missed = 0;       ///< stones not found
  /// Non-empty: the sensor measured nothing at all, and why ("the camera
  /// returned no frame"); every stone is then missed and keeps its prior.
  std::string failure;
};

/// A stone the sensor has no model of (never scanned), as it estimated it
/// from a first look at the table: the planner places it by this shape.
struct EstimatedStone {
  int index = 0;  ///< the run's stone index of the object it saw
  /// The estimated stone in its own frame (stones::Stone::estimate set).
  std::shared_ptr<const stones::Stone> stone;
  /// Where the estimate's frame was seen, world.
  Eigen::Isometry3d mesh_pose = Eigen::Isometry3d::Identity();
};

/// How a camera gets to a view (the eye-in-hand hook of an arm-mounted
/// camera): given the view wanted and the poses believed (one per stone,
/// index order), the view it really got, or why it got none.
using CameraPlacement = std::function<SensorView(const Eigen::Isometry3d& wanted,
                                                 const std::vector<Eigen::Isometry3d>& priors)>;

/// A sensor of the real scene. Implementations must be deterministic in
/// (reality, priors, seed).
class SceneMeasurement {
 public:
  virtual ~SceneMeasurement() = default;
  /// Looks at the table once before a run and returns the stones it cannot
  /// recognise, each estimated from what it saw; from then on Measure
  /// reports an estimated stone in the estimate's frame. A sensor that
  /// knows every stone (the default) returns none.
  virtual std::vector<EstimatedStone> Survey(const RealityWorld& reality, std::uint64_t seed) {
    (void)reality;
    (void)seed;
    return {};
  }
  /// "truth", "detect", …: recorded in the results.
  virtual std::string name() const = 0;
  /// Sets how the sensor's camera gets to its views (empty: wherever it is
  /// asked to be) and returns the previous way, so that a robot that moves
  /// the camera (robot::SimArmDriver::LookFrom) can lend it for one run. A
  /// sensor without a camera ignores it and returns an empty one.
  virtual CameraPlacement SwapCameraPlacement(CameraPlacement placement) {
    (void)placement;
    return {};
  }
  /// Measures every stone of `reality`. `priors` (one per stone, index order)
  /// are the poses believed before: a stone the sensor misses keeps its prior.
  /// @throws std::invalid_argument when priors.size() != reality.stone_count().
  virtual MeasuredScene Measure(const RealityWorld& reality,
                                const std::vector<Eigen::Isometry3d>& priors,
                                std::uint64_t seed) = 0;
};

/// The true pose with Gaussian error (the `--measure truth` sensor): what a
/// well-calibrated tracker would report, without the detector's misses.
class TruthMeasurement : public SceneMeasurement {
 public:
  explicit TruthMeasurement(const PoseNoise& noise) : noise_(noise) {}
  std::string name() const override { return "truth"; }
  MeasuredScene Measure(const RealityWorld& reality, const std::vector<Eigen::Isometry3d>& priors,
                        std::uint64_t seed) override;

 private:
  PoseNoise noise_;
};

/// A fault injector: another sensor's report with a fixed world-frame
/// translation added to chosen stones (a calibration error, or a test that
/// the planner follows the measurement rather than reality).
class OffsetMeasurement : public SceneMeasurement {
 public:
  /// `inner` non-null. `offsets` maps a stone id to the translation (m)
  /// added to its measured position.
  OffsetMeasurement(std::unique_ptr<SceneMeasurement> inner,
                    std::map<std::string, Eigen::Vector3d> offsets);
  std::string name() const override { return inner_->name() + "+offset"; }
  MeasuredScene Measure(const RealityWorld& reality, const std::vector<Eigen::Isometry3d>& priors,
                        std::uint64_t seed) override;

 private:
  std::unique_ptr<SceneMeasurement> inner_;
  std::map<std::string, Eigen::Vector3d> offsets_;
};

/// A stone of the stack as the planner knows it.
struct BelievedStackStone {
  int pool_index = 0;  ///< index into the PlanningContext's pool
  /// Where it was measured after it was placed (and re-measured since).
  Eigen::Isometry3d measured_mesh_pose = Eigen::Isometry3d::Identity();
  /// The target pose the planner chose for it and the support polygon it
  /// predicted there (world frame).
  Eigen::Isometry3d planned_mesh_pose = Eigen::Isometry3d::Identity();
  geometry::SupportPolygon planned_support;
};

/// The stack the planner plans the next stone on: every stone at its
/// measured pose, and its support polygon (which the measurement cannot see)
/// carried rigidly from the planned pose to the measured one. Only measured
/// and planned quantities go in.
planning::StackState BeliefStack(const std::vector<BelievedStackStone>& stack);

}  // namespace cairn::execution
