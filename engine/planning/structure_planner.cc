#include "engine/planning/structure_planner.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "engine/analysis/verdict.h"
#include "engine/core/error.h"
#include "engine/stones/stone.h"

namespace cairn::planning {

void CheckWallRequest(const WallRequest& request) {
  const auto positive = [](double value, const char* name) {
    if (!std::isfinite(value) || !(value > 0.0))
      throw InputError(std::string("wall: ") + name + " must be a positive number of metres");
  };
  positive(request.length, "length");
  positive(request.thickness, "thickness");
  positive(request.envelope_tolerance, "envelope tolerance");
  positive(request.end_gap, "end gap");
  if (request.courses < 1) throw InputError("wall: courses must be at least 1");
}

void CheckCairnRequest(const CairnRequest& request) {
  if (request.base < 2 || request.base > 64)
    throw InputError("cairn: the base needs 2 to 64 stones, not " + std::to_string(request.base));
  const int most = request.base * (request.base + 1) / 2;
  if (request.count < request.base || request.count > most) {
    throw InputError("cairn: a base of " + std::to_string(request.base) + " carries " +
                     std::to_string(request.base) + " to " + std::to_string(most) +
                     " stones in all, not " + std::to_string(request.count));
  }
  if (!std::isfinite(request.envelope_tolerance) || !(request.envelope_tolerance > 0.0))
    throw InputError("cairn: envelope tolerance must be a positive number of metres");
}

namespace {

// The extent along x of a stack stone's collision hull at its pose.
struct Span {
  double from = std::numeric_limits<double>::infinity();
  double to = -std::numeric_limits<double>::infinity();
};
Span SpanOf(const PlanningContext& context, const StackStone& stone) {
  Span span;
  for (const auto& part : context.stone(stone.pool_index).collision_parts) {
    for (const auto& point : part.points) {
      const double x = (stone.mesh_pose * point).x();
      span.from = std::min(span.from, x);
      span.to = std::max(span.to, x);
    }
  }
  return span;
}

// A cairn's ring sides, in median stone lengths: at 1 the three stones of
// a base of 3 leave a hole in the middle that a top stone falls through
// (falls_off); closer, its stones lean on each other.
constexpr double kRingSide = 0.8;

double MedianOf(std::vector<double> values) {
  if (values.empty()) return 0.0;
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

// What a structure is, for its search: a wall's or a cairn's shape.
struct Shape {
  StructureSpec spec;
  int count = 0;  // cairn: stones in all
  double tolerance = 0.01;
  double end_gap = 0.0;  // wall
};

// One joint of a course: where the stone over it goes, and along what.
struct Joint {
  Eigen::Vector2d point = Eigen::Vector2d::Zero();
  double axis = 0.0;
  Eigen::Vector2d a = Eigen::Vector2d::Zero(), b = Eigen::Vector2d::Zero();  // the two centres
};

// A structure's search, course by course, on one stack: the first course
// on the ground (a wall's line, a cairn's ring), then one stone over each
// joint of the course below.
class CourseSearch {
 public:
  CourseSearch(const PlanningContext& context, const std::vector<const stones::Stone*>& pool,
               const SearchRequest& request, const Shape& shape, const StepObserver& observer,
               int attempt, Plan& plan)
      : context_(context),
        pool_(pool),
        request_(request),
        attempt_(attempt),
        seed_(AttemptSeed(request.seed, attempt)),
        shape_(shape),
        observer_(observer),
        plan_(plan) {
    std::vector<double> heights, lengths;
    for (int i = 0; i < static_cast<int>(pool.size()); ++i) {
      available_.push_back(i);
      const Eigen::Vector2d size = LyingSize(i);
      lengths.push_back(size.x());
      heights.push_back(size.y());
    }
    course_height_ = MedianOf(heights);
    stone_length_ = MedianOf(lengths);
  }

  void Run() {
    if (shape_.spec.kind == "wall") {
      for (int course = 0; course < shape_.spec.courses; ++course) {
        const bool laid = course == 0 ? LayFirstCourse() : BridgeJoints(course);
        if (!laid) return;
        laid_courses_ = course + 1;
      }
      return;
    }
    if (!LayRing()) return;
    laid_courses_ = 1;
    for (int course = 1; Placed() < shape_.count; ++course) {
      if (!BridgeJoints(course)) return;
      laid_courses_ = course + 1;
    }
  }

  // The structure so far, every stone where it came to rest.
  const StackState& stack() const { return stack_; }
  int laid_courses() const { return laid_courses_; }
  bool cancelled() const { return cancelled_; }

 private:
  int Placed() const { return static_cast<int>(stack_.stones.size()); }

  // How long (its longest horizontal extent, of 8 directions) and how tall
  // stone `index` is, lying in its most stable rest.
  Eigen::Vector2d LyingSize(int index) const {
    double low = std::numeric_limits<double>::infinity(), high = -low, length = 0.0;
    std::vector<Eigen::Vector3d> points;
    for (const auto& b : context_.model(index)->body_points()) {
      points.push_back(context_.resting_rotation(index) * b);
      low = std::min(low, points.back().z());
      high = std::max(high, points.back().z());
    }
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3d along(std::cos(k * M_PI / 8), std::sin(k * M_PI / 8), 0.0);
      double from = std::numeric_limits<double>::infinity(), to = -from;
      for (const auto& q : points) {
        from = std::min(from, q.dot(along));
        to = std::max(to, q.dot(along));
      }
      length = std::max(length, to - from);
    }
    return {length, high - low};
  }

  // A course's top line: one median stone height above the middle of the
  // course below's tops (the ground for the first).
  double CourseTop(int course) const {
    std::vector<double> tops;
    for (size_t i = 0; i < stack_.stones.size(); ++i) {
      if (courses_[i] != course - 1) continue;
      double top = -std::numeric_limits<double>::infinity();
      for (const auto& part : context_.stone(stack_.stones[i].pool_index).collision_parts)
        for (const auto& point : part.points)
          top = std::max(top, (stack_.stones[i].mesh_pose * point).z());
      tops.push_back(top);
    }
    if (tops.empty()) return course_height_;
    std::nth_element(tops.begin(), tops.begin() + tops.size() / 2, tops.end());
    return tops[tops.size() / 2] + course_height_;
  }

  // Stone against stone along +x until the end is (nearly) reached.
  bool LayFirstCourse() {
    double end = 0.0;  // where the course so far ends
    while (shape_.spec.length - end >= shape_.end_gap) {
      StepTarget target = Target(0);
      target.point = Eigen::Vector2d(end, 0.0);
      target.anchor = StepTarget::Anchor::kTrailingEnd;
      target.on_ground = true;
      if (!Place(target, 0)) {
        return Fail("course 0 ends " + Centimetres(shape_.spec.length - end) +
                    " short of the wall's end");
      }
      end = std::max(end, SpanOf(context_, stack_.stones.back()).to);
    }
    return true;
  }

  // A cairn's ring: its corners' distance from the centre, the ring's sides
  // kRingSide of the median stone's length.
  double RingRadius() const {
    return kRingSide * stone_length_ / (2.0 * std::sin(M_PI / shape_.spec.base));
  }

  // A cairn's base: `base` stones on the corners of a regular polygon whose
  // sides are the median stone's length, each lying along the ring.
  bool LayRing() {
    const double radius = RingRadius();
    const int n = shape_.spec.base;
    for (int k = 0; k < n; ++k) {
      const double angle = 2.0 * M_PI * k / n;
      StepTarget target = Target(0);
      target.point = radius * Eigen::Vector2d(std::cos(angle), std::sin(angle));
      target.axis = angle + M_PI / 2;
      target.on_ground = true;
      target.counted_supports = {physics::kGround};  // on the ground, not on its neighbour
      if (!Place(target, 0)) {
        return Fail("no stone fits corner " + std::to_string(k + 1) + " of the cairn's base");
      }
    }
    return true;
  }

  // The joints of `course`, in order: a wall's along +x (between facing
  // ends), a cairn's round its ring (between neighbours' centres; the last
  // stone and the first are not joined, so each course has one fewer).
  std::vector<Joint> JointsOf(int course) const {
    struct Laid {
      Span span;
      Eigen::Vector2d centre;
      double order = 0.0;
    };
    std::vector<Laid> laid;
    for (size_t i = 0; i < stack_.stones.size(); ++i) {
      if (courses_[i] != course) continue;
      const StackStone& s = stack_.stones[i];
      const Eigen::Vector2d centre =
          (s.mesh_pose * context_.stone(s.pool_index).mass.center_of_mass).head<2>();
      const Span span = SpanOf(context_, s);
      laid.push_back({span, centre,
                      shape_.spec.kind == "wall" ? span.from : std::atan2(centre.y(), centre.x())});
    }
    std::sort(laid.begin(), laid.end(),
              [](const Laid& a, const Laid& b) { return a.order < b.order; });
    std::vector<Joint> joints;
    for (size_t j = 0; j + 1 < laid.size(); ++j) {
      Joint joint;
      joint.a = laid[j].centre;
      joint.b = laid[j + 1].centre;
      if (shape_.spec.kind == "wall") {
        joint.point = Eigen::Vector2d(0.5 * (laid[j].span.to + laid[j + 1].span.from), 0.0);
      } else {
        joint.point = 0.5 * (joint.a + joint.b);
        joint.axis = std::atan2(joint.b.y() - joint.a.y(), joint.b.x() - joint.a.x());
      }
      joints.push_back(joint);
    }
    return joints;
  }

  // One stone centred over each joint of the course below, on two stones
  // (a cairn: until it has its stones).
  bool BridgeJoints(int course) {
    std::vector<int> course_below;  // stack indices
    for (size_t i = 0; i < stack_.stones.size(); ++i) {
      if (courses_[i] == course - 1) course_below.push_back(static_cast<int>(i));
    }
    const std::vector<Joint> joints = JointsOf(course - 1);
    if (joints.empty()) return Fail("course " + std::to_string(course - 1) + " has no joint");
    for (size_t j = 0; j < joints.size(); ++j) {
      if (shape_.spec.kind == "cairn" && Placed() >= shape_.count) break;
      StepTarget target = Target(course);
      target.point = joints[j].point;
      target.axis = joints[j].axis;
      target.anchor = StepTarget::Anchor::kCentre;
      target.min_supports = 2;
      target.counted_supports = course_below;
      if (!Place(target, course)) {
        return Fail("no stone bridges joint " + std::to_string(j + 1) + " of course " +
                    std::to_string(course - 1) + " (at x " + Centimetres(target.point.x()) +
                    ", y " + Centimetres(target.point.y()) + ")");
      }
    }
    return true;
  }

  // The envelope every stone stays in, open upwards, `tolerance` wider on
  // every side: a wall's box; a cairn's footprint, its ring's corners and
  // half a stone round them.
  StepTarget Target(int course) const {
    StepTarget target;
    target.active = true;
    target.axis = 0.0;
    target.top = CourseTop(course);
    const double t = shape_.tolerance;
    const double up = std::numeric_limits<double>::max();
    if (shape_.spec.kind == "wall") {
      target.envelope = Eigen::AlignedBox3d(
          Eigen::Vector3d(-t, -0.5 * shape_.spec.thickness - t, -t),
          Eigen::Vector3d(shape_.spec.length + t, 0.5 * shape_.spec.thickness + t, up));
    } else {
      const double reach = RingRadius() + 0.5 * stone_length_ + t;
      target.envelope = Eigen::AlignedBox3d(Eigen::Vector3d(-reach, -reach, -t),
                                            Eigen::Vector3d(reach, reach, up));
    }
    return target;
  }

  // Searches the step (again with fresh draws up to retry_rounds when it
  // finds nothing) and places its best stone. False: none fits.
  bool Place(const StepTarget& target, int course) {
    const int step = static_cast<int>(stack_.stones.size());
    const int rounds = 1 + context_.parameters().retry_rounds;
    for (int round = 0; round < rounds; ++round) {
      if (available_.empty()) return false;
      StepSearchOptions options;
      options.step = step;
      options.seed = RoundSeed(seed_, round);
      options.threads = request_.threads;
      options.cancel = request_.cancel;
      options.target = target;
      PlacementSearchResult result = SearchNextPlacement(context_, stack_, available_, options);
      result.tower_attempt = attempt_;
      if (result.cancelled) {
        cancelled_ = true;
        return false;
      }
      if (result.found) {
        Accept(result, step, course);
        return true;
      }
      if (observer_) observer_(StepEvent{StepEvent::Kind::kNoPose, step, nullptr, result});
    }
    return false;
  }

  void Accept(const PlacementSearchResult& result, int step, int course) {
    Placement placement = PlacementFromSearch(result, stack_, pool_, step);
    placement.course = course;
    placement.supported_by.clear();
    for (const int body : result.best.rests_on) {
      placement.rests_on.push_back(
          body < 0 ? "ground"
                   : pool_[static_cast<size_t>(stack_.stones[static_cast<size_t>(body)].pool_index)]
                         ->id);
      placement.supported_by +=
          (placement.supported_by.empty() ? "" : "+") + placement.rests_on.back();
    }
    stack_ = result.settled;
    placement.settled_pose = stack_.stones.back().mesh_pose;
    courses_.push_back(course);
    available_.erase(std::find(available_.begin(), available_.end(), result.best.stone_index));
    plan_.placements.push_back(placement);
    if (observer_) observer_(StepEvent{StepEvent::Kind::kPlaced, step, &placement, result});
  }

  bool Fail(const std::string& why) {
    plan_.outcome = cancelled_ ? "cancelled"
                               : "no feasible pose at step " +
                                     std::to_string(stack_.stones.size()) + ": " + why;
    return false;
  }

  static std::string Centimetres(double metres) {
    char text[32];
    std::snprintf(text, sizeof text, "%.1f cm", metres * 100.0);
    return text;
  }

  const PlanningContext& context_;
  const std::vector<const stones::Stone*>& pool_;
  const SearchRequest& request_;
  const int attempt_;  // which fresh start of the search (tower_restarts)
  const unsigned long long seed_;
  const Shape& shape_;
  const StepObserver& observer_;
  Plan& plan_;
  StackState stack_;
  std::vector<int> courses_;    // each stack stone's course
  std::vector<int> available_;  // pool indices not yet placed
  double course_height_ = 0.0;  // m, the pool's median stone, lying …
  double stone_length_ = 0.0;   // … and its length
  int laid_courses_ = 0;
  bool cancelled_ = false;
};

}  // namespace

namespace {

// An attempt's plan, finished: each stone's settled pose as the last
// placement left it (earlier stones shift while later ones settle, as in a
// tower), and the judges' verdicts when asked for.
void FinishAttempt(const PlanningContext& context, const SearchRequest& request,
                   const StackState& stack, Plan& plan) {
  for (size_t i = 0; i < plan.placements.size(); ++i) {
    plan.placements[i].settled_pose = stack.stones[i].mesh_pose;
  }
  if (request.evaluate_stability && !plan.placements.empty()) {
    analysis::RecordVerdicts(analysis::JudgeTower(context, stack), plan);
  }
}

// How good an attempt's plan is: complete and standing by every judge, then
// complete, then the most stones.
std::pair<int, size_t> Merit(const Plan& plan) {
  const bool complete = plan.outcome == "complete";
  return {complete ? (StandsByEveryJudge(plan) ? 2 : 1) : 0, plan.placements.size()};
}

// The structure's search, started over from the ground with a fresh seed
// (AttemptSeed) up to tower_restarts times while it ends incomplete or,
// judged, a judge says it falls (the planner searched in Bullet alone, and
// MuJoCo disagrees on a third of the cairns); the best by Merit wins, the
// first on a tie.
Plan PlanStructure(const std::vector<const stones::Stone*>& pool, const SearchRequest& request,
                   const Shape& shape, const StepObserver& observer) {
  PlanningContext context(pool, request.parameters);
  Plan blank = StartPlan(context, pool, request);
  blank.structure = shape.spec;
  Plan plan;
  const int attempts = 1 + context.parameters().tower_restarts;
  for (int attempt = 0; attempt < attempts; ++attempt) {
    Plan tried = blank;
    CourseSearch search(context, pool, request, shape, observer, attempt, tried);
    search.Run();
    if (shape.spec.kind == "cairn") tried.structure.courses = search.laid_courses();
    FinishAttempt(context, request, search.stack(), tried);
    if (attempt == 0 || Merit(tried) > Merit(plan)) plan = tried;
    plan.tower_restarts = attempt;
    if (search.cancelled()) break;
    if (plan.outcome == "complete" && (!request.evaluate_stability || StandsByEveryJudge(plan)))
      break;
  }
  plan.requested_count =
      shape.spec.kind == "cairn" ? shape.count : static_cast<int>(plan.placements.size());
  return plan;
}

}  // namespace

Plan PlanWall(const std::vector<const stones::Stone*>& pool, const WallRequest& request,
              const StepObserver& observer) {
  CheckWallRequest(request);
  Shape shape;
  shape.spec.kind = "wall";
  shape.spec.length = request.length;
  shape.spec.thickness = request.thickness;
  shape.spec.courses = request.courses;
  shape.tolerance = request.envelope_tolerance;
  shape.end_gap = request.end_gap;
  return PlanStructure(pool, request, shape, observer);
}

Plan PlanCairn(const std::vector<const stones::Stone*>& pool, const CairnRequest& request,
               const StepObserver& observer) {
  CheckCairnRequest(request);
  Shape shape;
  shape.spec.kind = "cairn";
  shape.spec.base = request.base;
  shape.count = request.count;
  shape.tolerance = request.envelope_tolerance;
  return PlanStructure(pool, request, shape, observer);
}

}  // namespace cairn::planning
