#pragma once

// How well a stone lends itself to a vertical stack, from its shape alone:
// the flat support it stands on and the flat top it offers the next stone.
// Used to choose a pool of stones before any search (an architect picks
// blocky stones for a tower; the paper's six were chosen by hand).

#include <vector>

#include "engine/planning/pose_search.h"

namespace cairn::planning {

/// A stone's stackability in its best resting orientation.
struct Stackability {
  /// m²: the smaller of `bottom_area` and `top_area` — a stone is only as
  /// good in a tower as the worse of its two faces.
  double score = 0.0;
  double bottom_area =
      0.0;                ///< m², collision points within 2 mm of its lowest point, lying at rest
  double top_area = 0.0;  ///< m², its top plateau (geometry::ComputeTopPlateau, top_band)
  double height = 0.0;    ///< m, lying in that orientation
  int orientation = 0;    ///< index into PlanningContext::resting_rotations
};

/// The stackability of pool stone `stone_index` of `context`: over its
/// resting orientations, the one with the best score.
/// @throws std::out_of_range for a bad index.
Stackability MeasureStackability(const PlanningContext& context, int stone_index);

/// The `count` most stackable pool indices of `context`, best first (ties to
/// the lower index). @throws InputError unless 1 ≤ count ≤ pool size.
std::vector<int> MostStackable(const PlanningContext& context, int count);

}  // namespace cairn::planning
