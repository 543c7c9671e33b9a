#include "engine/planning/seating.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "engine/planning/pose_search.h"
#include "engine/stones/stone.h"

namespace cairn::planning {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kVertical = 1e-9;  // |n_z| below this: a vertical face

// A convex part's faces as seen from vertical lines: upward faces bound the
// top, downward faces the bottom, vertical faces the outline.
struct VerticalPlanes {
  std::vector<Eigen::Vector4d> up, down, side;
};

std::vector<VerticalPlanes> Transform(const std::vector<std::vector<Eigen::Vector4d>>& parts,
                                      const Eigen::Matrix3d& rotation,
                                      const Eigen::Vector3d& translation) {
  std::vector<VerticalPlanes> out;
  for (const auto& planes : parts) {
    VerticalPlanes v;
    for (const Eigen::Vector4d& plane : planes) {
      const Eigen::Vector3d n = rotation * plane.head<3>();
      const Eigen::Vector4d moved(n.x(), n.y(), n.z(), plane.w() + n.dot(translation));
      (n.z() > kVertical ? v.up : n.z() < -kVertical ? v.down : v.side).push_back(moved);
    }
    out.push_back(std::move(v));
  }
  return out;
}

// Where the vertical line through (x, y) enters and leaves the convex part:
// false when it misses it.
bool Span(const VerticalPlanes& part, double x, double y, double* bottom, double* top) {
  for (const Eigen::Vector4d& p : part.side) {
    if (p.x() * x + p.y() * y > p.w()) return false;
  }
  double low = -kInf, high = kInf;
  for (const Eigen::Vector4d& p : part.up)
    high = std::min(high, (p.w() - p.x() * x - p.y() * y) / p.z());
  for (const Eigen::Vector4d& p : part.down)
    low = std::max(low, (p.w() - p.x() * x - p.y() * y) / p.z());
  if (!(low <= high)) return false;
  *bottom = low;
  *top = high;
  return true;
}

// The stack seen from above on a grid: the highest surface over each cell
// centre and the body it belongs to (the ground at z = 0 where no stone is).
struct StackField {
  double x0 = 0.0, y0 = 0.0, cell = 0.004;
  int nx = 0, ny = 0;
  std::vector<double> top;
  std::vector<int> owner;
  double At(int i, int j) const { return top[static_cast<size_t>(j) * nx + i]; }
  int OwnerAt(int i, int j) const { return owner[static_cast<size_t>(j) * nx + i]; }
};

StackField BuildStackField(const PlanningContext& context, const StackState& stack,
                           const Eigen::Vector2d& center, double half_width, double cell) {
  StackField f;
  f.cell = cell;
  f.nx = f.ny = 2 * static_cast<int>(std::ceil(half_width / cell)) + 1;
  // Cell (i, j) has its centre at (x0 + i·cell, y0 + j·cell); `center` is a cell centre.
  f.x0 = center.x() - cell * (f.nx / 2);
  f.y0 = center.y() - cell * (f.ny / 2);
  f.top.assign(static_cast<size_t>(f.nx) * f.ny, 0.0);
  f.owner.assign(static_cast<size_t>(f.nx) * f.ny, physics::kGround);
  for (size_t k = 0; k < stack.stones.size(); ++k) {
    const auto& model = context.model(stack.stones[k].pool_index);
    const Eigen::Isometry3d body = stack.stones[k].mesh_pose * model->mesh_from_body();
    Eigen::Vector2d low(kInf, kInf), high(-kInf, -kInf);
    for (const Eigen::Vector3d& b : model->body_points()) {
      const Eigen::Vector3d w = body * b;
      low = low.cwiseMin(w.head<2>());
      high = high.cwiseMax(w.head<2>());
    }
    const int i0 = std::max(0, static_cast<int>(std::floor((low.x() - f.x0) / cell)));
    const int i1 = std::min(f.nx - 1, static_cast<int>(std::ceil((high.x() - f.x0) / cell)));
    const int j0 = std::max(0, static_cast<int>(std::floor((low.y() - f.y0) / cell)));
    const int j1 = std::min(f.ny - 1, static_cast<int>(std::ceil((high.y() - f.y0) / cell)));
    const auto parts = Transform(model->part_planes(), body.rotation(), body.translation());
    for (int j = j0; j <= j1; ++j) {
      for (int i = i0; i <= i1; ++i) {
        const double x = f.x0 + i * cell, y = f.y0 + j * cell;
        for (const VerticalPlanes& part : parts) {
          double bottom = 0.0, top = 0.0;
          const size_t at = static_cast<size_t>(j) * f.nx + i;
          if (Span(part, x, y, &bottom, &top) && top > f.top[at]) {
            f.top[at] = top;
            f.owner[at] = static_cast<int>(k);
          }
        }
      }
    }
  }
  return f;
}

// The stone's underside in one orientation, CoM at the origin: the lowest
// point over each cell centre (a·cell, b·cell).
struct Underside {
  int a0 = 0, b0 = 0, na = 0, nb = 0;
  std::vector<double> bottom;  // +inf where the stone is not
};

Underside BuildUnderside(const physics::StoneBodyModel& model, const Eigen::Matrix3d& rotation,
                         double cell) {
  Underside u;
  Eigen::Vector2d low(kInf, kInf), high(-kInf, -kInf);
  for (const Eigen::Vector3d& b : model.body_points()) {
    const Eigen::Vector3d w = rotation * b;
    low = low.cwiseMin(w.head<2>());
    high = high.cwiseMax(w.head<2>());
  }
  u.a0 = static_cast<int>(std::floor(low.x() / cell));
  u.b0 = static_cast<int>(std::floor(low.y() / cell));
  u.na = static_cast<int>(std::ceil(high.x() / cell)) - u.a0 + 1;
  u.nb = static_cast<int>(std::ceil(high.y() / cell)) - u.b0 + 1;
  u.bottom.assign(static_cast<size_t>(u.na) * u.nb, kInf);
  const auto parts = Transform(model.part_planes(), rotation, Eigen::Vector3d::Zero());
  for (int b = 0; b < u.nb; ++b) {
    for (int a = 0; a < u.na; ++a) {
      const double x = (u.a0 + a) * cell, y = (u.b0 + b) * cell;
      double& lowest = u.bottom[static_cast<size_t>(b) * u.na + a];
      for (const VerticalPlanes& part : parts) {
        double bottom = 0.0, top = 0.0;
        if (Span(part, x, y, &bottom, &top)) lowest = std::min(lowest, bottom);
      }
    }
  }
  return u;
}

}  // namespace

std::vector<SeatingPose> FindSeatingPoses(const PlanningContext& context, const StackState& stack,
                                          int stone_index, const Eigen::Vector2d& around,
                                          const SeatingOptions& options) {
  if (stone_index < 0 || stone_index >= context.pool_size()) {
    throw std::out_of_range("FindSeatingPoses: stone index " + std::to_string(stone_index));
  }
  std::vector<SeatingPose> seats;
  if (stack.stones.empty()) return seats;
  const physics::StoneBodyModel& model = *context.model(stone_index);
  const int below = static_cast<int>(stack.stones.size()) - 1;
  const double cell = options.cell;
  double radius = 0.0;
  for (const Eigen::Vector3d& b : model.body_points()) radius = std::max(radius, b.norm());
  const int shifts = static_cast<int>(std::floor(options.shift_range / cell));
  // The field is centred on a cell centre at `around`, wide enough for the
  // stone at every shift.
  const StackField field =
      BuildStackField(context, stack, around, radius + (shifts + 2) * cell, cell);
  const int ci = field.nx / 2, cj = field.ny / 2;

  // Each stack stone k with what rests on it: mass and moment, for the
  // check that the load with the new stone stays on S_k (as the valid pose
  // search's LoadsStayOnSupports).
  const double mass = model.mass();
  std::vector<double> load_mass(stack.stones.size(), 0.0);
  std::vector<Eigen::Vector3d> load_moment(stack.stones.size(), Eigen::Vector3d::Zero());
  {
    double m = 0.0;
    Eigen::Vector3d moment = Eigen::Vector3d::Zero();
    for (int k = below; k >= 0; --k) {
      const StackStone& s = stack.stones[static_cast<size_t>(k)];
      const double mk = context.model(s.pool_index)->mass();
      m += mk;
      moment += mk * (s.mesh_pose * context.stone(s.pool_index).mass.center_of_mass);
      load_mass[static_cast<size_t>(k)] = m;
      load_moment[static_cast<size_t>(k)] = moment;
    }
  }
  auto loads_stay_on_supports = [&](const Eigen::Vector3d& com) {
    for (size_t k = 0; k < stack.stones.size(); ++k) {
      const geometry::SupportPolygon& support = stack.stones[k].support;
      if (!(support.area > 0.0)) continue;
      const Eigen::Vector3d combined = (load_moment[k] + mass * com) / (load_mass[k] + mass);
      if (!support.ContainsProjection(combined, -Eigen::Vector3d::UnitZ(), -options.min_margin))
        return false;
    }
    return true;
  };

  // Directions of the bearing outline's support function.
  constexpr int kDirections = 16;
  Eigen::Vector2d directions[kDirections];
  for (int k = 0; k < kDirections; ++k) {
    directions[k] =
        Eigen::Vector2d(std::cos(2 * M_PI * k / kDirections), std::sin(2 * M_PI * k / kDirections));
  }

  std::vector<double> yaws;
  const int yaw_steps = std::max(1, options.yaw_steps);
  for (int k = 0; k < yaw_steps; ++k) yaws.push_back(2 * M_PI * k / yaw_steps);
  std::vector<Eigen::Matrix3d> tilts{Eigen::Matrix3d::Identity()};
  if (options.tilt > 0.0) {
    for (int k = 0; k < 4; ++k) {
      const double azimuth = M_PI / 2 * k;
      tilts.push_back(
          Eigen::AngleAxisd(options.tilt, Eigen::Vector3d(std::cos(azimuth), std::sin(azimuth), 0))
              .toRotationMatrix());
    }
  }

  const std::vector<Eigen::Matrix3d>& rests = context.resting_rotations(stone_index);
  for (size_t r = 0; r < rests.size(); ++r) {
    for (double yaw : yaws) {
      for (const Eigen::Matrix3d& tilt : tilts) {
        const Eigen::Matrix3d rotation =
            tilt * Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * rests[r];
        const Underside under = BuildUnderside(model, rotation, cell);
        SeatingPose best;
        best.margin = -kInf;
        for (int sj = -shifts; sj <= shifts; ++sj) {
          for (int si = -shifts; si <= shifts; ++si) {
            // The CoM over field cell (ci + si, cj + sj); underside cell (a, b)
            // over field cell (ci + si + a0 + a, …).
            const int oi = ci + si + under.a0, oj = cj + sj + under.b0;
            if (oi < 0 || oj < 0 || oi + under.na > field.nx || oj + under.nb > field.ny) continue;
            double lift = -kInf;  // CoM height at first touch
            for (int b = 0; b < under.nb; ++b) {
              for (int a = 0; a < under.na; ++a) {
                const double bottom = under.bottom[static_cast<size_t>(b) * under.na + a];
                if (bottom == kInf) continue;
                lift = std::max(lift, field.At(oi + a, oj + b) - bottom);
              }
            }
            if (lift == -kInf) continue;
            double support[kDirections];
            std::fill(support, support + kDirections, -kInf);
            int bearing = 0;
            bool clear = true;
            for (int b = 0; b < under.nb && clear; ++b) {
              for (int a = 0; a < under.na; ++a) {
                const double bottom = under.bottom[static_cast<size_t>(b) * under.na + a];
                if (bottom == kInf) continue;
                const double gap = bottom + lift - field.At(oi + a, oj + b);
                if (field.OwnerAt(oi + a, oj + b) != below) {
                  if (gap < options.other_clearance) {
                    clear = false;
                    break;
                  }
                  continue;
                }
                if (gap >= options.contact_gap) continue;
                ++bearing;
                const Eigen::Vector2d q((under.a0 + a) * cell, (under.b0 + b) * cell);
                for (int k = 0; k < kDirections; ++k)
                  support[k] = std::max(support[k], q.dot(directions[k]));
              }
            }
            if (!clear || bearing < 3) continue;
            double margin = kInf;
            for (int k = 0; k < kDirections; ++k) margin = std::min(margin, support[k]);
            if (margin <= best.margin) continue;
            const Eigen::Vector3d com(field.x0 + (ci + si) * cell, field.y0 + (cj + sj) * cell,
                                      lift);
            if (!loads_stay_on_supports(com)) continue;
            best.rotation = rotation;
            best.center_of_mass = com;
            best.rest = static_cast<int>(r);
            best.margin = margin;
            best.bearing_area = bearing * cell * cell;
          }
        }
        if (best.margin >= options.min_margin) seats.push_back(best);
      }
    }
  }
  std::stable_sort(seats.begin(), seats.end(), [](const SeatingPose& a, const SeatingPose& b) {
    if (a.margin != b.margin) return a.margin > b.margin;
    return a.bearing_area > b.bearing_area;
  });
  if (static_cast<int>(seats.size()) > options.max_poses)
    seats.resize(static_cast<size_t>(options.max_poses));
  return seats;
}

}  // namespace cairn::planning
