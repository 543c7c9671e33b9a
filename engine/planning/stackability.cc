#include "engine/planning/stackability.h"

#include <algorithm>
#include <limits>
#include <numeric>
#include <string>

#include "engine/core/error.h"
#include "engine/geometry/support_polygon.h"

namespace cairn::planning {

Stackability MeasureStackability(const PlanningContext& context, int stone_index) {
  constexpr double kBottomBand = 0.002;  // m: what touches flat ground under a little load
  const PlannerParameters& p = context.parameters();
  const std::vector<Eigen::Vector3d>& body = context.model(stone_index)->body_points();
  const std::vector<Eigen::Matrix3d>& rests = context.resting_rotations(stone_index);
  Stackability best;
  for (size_t r = 0; r < rests.size(); ++r) {
    std::vector<Eigen::Vector3d> points;
    double lowest = std::numeric_limits<double>::infinity();
    double highest = -lowest;
    for (const Eigen::Vector3d& b : body) {
      points.push_back(rests[r] * b);
      lowest = std::min(lowest, points.back().z());
      highest = std::max(highest, points.back().z());
    }
    std::vector<Eigen::Vector3d> bottom;
    for (const Eigen::Vector3d& point : points) {
      if (point.z() < lowest + kBottomBand) bottom.push_back(point);
    }
    Stackability s;
    s.bottom_area = geometry::ComputeSupportPolygon(bottom, p.contact_merge_distance).area;
    s.top_area =
        geometry::ComputeTopPlateau(points, p.top_band, p.top_max_tilt, p.contact_merge_distance)
            .area;
    s.score = std::min(s.bottom_area, s.top_area);
    s.height = highest - lowest;
    s.orientation = static_cast<int>(r);
    if (r == 0 || s.score > best.score) best = s;
  }
  return best;
}

std::vector<int> MostStackable(const PlanningContext& context, int count) {
  if (count < 1 || count > context.pool_size()) {
    throw InputError("stackable pool: cannot choose " + std::to_string(count) + " of " +
                     std::to_string(context.pool_size()) + " stones");
  }
  std::vector<double> score(static_cast<size_t>(context.pool_size()));
  for (int i = 0; i < context.pool_size(); ++i) {
    score[static_cast<size_t>(i)] = MeasureStackability(context, i).score;
  }
  std::vector<int> order(score.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return score[static_cast<size_t>(a)] > score[static_cast<size_t>(b)];
  });
  order.resize(static_cast<size_t>(count));
  return order;
}

}  // namespace cairn::planning
