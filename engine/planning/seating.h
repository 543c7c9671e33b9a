#pragma once

// Cairn's seating search (not in the paper): before the physics drops a
// stone on the stack, a fast geometric search over height fields finds
// orientations and positions in which the stone's underside fits the top it
// lands on, so the valid pose search starts from a pose that seats instead of
// one that rolls off. The paper's random initial orientations made most
// candidates on rounded scanned stones fall to the ground (`falls_off`).

#include <Eigen/Geometry>
#include <vector>

#include "engine/physics/world.h"

namespace cairn::planning {

class PlanningContext;
struct StackState;

/// How finely the seating search looks. Plain numbers; the defaults suit
/// stones of 5–25 cm.
struct SeatingOptions {
  double cell = 0.004;             ///< m, grid cell of the height fields
  double contact_gap = 0.0015;     ///< m, an underside cell this close to the top bears on it
  double other_clearance = 0.004;  ///< m, closest approach to anything but the stone below
  int yaw_steps = 12;              ///< yaws per resting orientation, 360°/yaw_steps apart
  double tilt = 0.0;               ///< rad, the tilted orientations' tilt (4 azimuths); 0: none
  double shift_range = 0.024;      ///< m, CoM positions searched around the drop point (±)
  double min_margin = 0.002;       ///< m, a seat's CoM must lie this far inside its bearing
  int max_poses = 16;              ///< best seats kept, one per orientation
};

/// One seat: the stone in `rotation` with its centre of mass at
/// `center_of_mass` just touches the stack.
struct SeatingPose {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();    ///< world from body
  Eigen::Vector3d center_of_mass = Eigen::Vector3d::Zero();  ///< world, at first touch
  int rest = 0;  ///< which resting orientation it derives from
  /// m, how far the CoM's vertical projection lies inside the bearing cells'
  /// outline (their support function's minimum over 16 directions).
  double margin = 0.0;
  double bearing_area = 0.0;  ///< m², underside cells within contact_gap of the top
};

/// The seats of pool stone `stone_index` on `stack` (not empty; it rests on
/// the top stone, body `stack.stones.size() - 1`), CoM searched within
/// ±shift_range of `around` (world xy), best margin first. Each resting
/// orientation of the stone is tried at yaw_steps yaws and at each tilted by
/// `tilt` towards 4 azimuths. A seat
/// never comes within other_clearance of the ground or a lower stack stone,
/// and keeps the load on every support polygon of the stack (by min_margin).
/// Deterministic; empty when nothing seats with min_margin.
/// @throws std::out_of_range for a bad stone index.
std::vector<SeatingPose> FindSeatingPoses(const PlanningContext& context, const StackState& stack,
                                          int stone_index, const Eigen::Vector2d& around,
                                          const SeatingOptions& options = {});

}  // namespace cairn::planning
