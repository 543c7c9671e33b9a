#include "engine/robot/motion.h"

#include <ompl/base/goals/GoalState.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace cairn::robot {
namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();

// Joints closer than this (rad) are the same waypoint.
constexpr double kSameJoints = 1e-9;

// A Cartesian line is sampled every `step` of travel or every this much turn
// of the TCP (rad), whichever gives more samples: a pure rotation still gets
// samples. 0.01 rad turns a point 10 cm off the TCP by 1 mm, one step.
constexpr double kCartesianTurnStep = 0.01;

// The Cartesian segment's joint rates and accelerations per unit of line
// come from finite differences between samples; what lies between them can
// be a little more. 25 % covers a curvature change of that much per sample.
constexpr double kCartesianRateMargin = 1.25;

std::string Number(double value, int precision = 3) {
  std::ostringstream out;
  out.precision(precision);
  out << value;
  return out.str();
}

void CheckFinite(const Joints& q, const std::string& what) {
  for (double angle : q) {
    if (!std::isfinite(angle)) throw std::invalid_argument(what + ": joint is not finite");
  }
}

void CheckClearance(const ClearanceOptions& c) {
  if (!(c.clearance >= 0) || !std::isfinite(c.clearance) || !(c.self_clearance >= 0) ||
      !std::isfinite(c.self_clearance)) {
    throw std::invalid_argument("clearances must be finite and >= 0");
  }
}

// Empty when inside; else "q2 = 7 rad beyond [-6.283, 6.283]".
std::string OutsideLimits(const ArmModel& model, const Joints& q) {
  for (int i = 0; i < 6; ++i) {
    if (q[i] < model.position_min[i] || q[i] > model.position_max[i]) {
      return "q" + std::to_string(i + 1) + " = " + Number(q[i], 4) + " rad beyond [" +
             Number(model.position_min[i], 4) + ", " + Number(model.position_max[i], 4) + "]";
    }
  }
  return "";
}

std::string Describe(const CollisionHit& hit) {
  return hit.moving + " hits " + hit.obstacle + " (" + Number(hit.distance) + " m)";
}

double JointDistance(const Joints& a, const Joints& b) {
  double sum = 0;
  for (int i = 0; i < 6; ++i) sum += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(sum);
}

double MaxJointDifference(const Joints& a, const Joints& b) {
  double most = 0;
  for (int i = 0; i < 6; ++i) most = std::max(most, std::abs(a[i] - b[i]));
  return most;
}

Joints Lerp(const Joints& a, const Joints& b, double s) {
  Joints q;
  for (int i = 0; i < 6; ++i) q[i] = a[i] + s * (b[i] - a[i]);
  return q;
}

// The TCP pose a fraction s along the line: position linear, rotation slerp.
Eigen::Isometry3d LinePose(const Eigen::Isometry3d& from, const Eigen::Isometry3d& to, double s) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = (1 - s) * from.translation() + s * to.translation();
  const Eigen::Quaterniond a(from.linear()), b(to.linear());
  pose.linear() = a.slerp(s, b).toRotationMatrix();
  return pose;
}

// The validity of one state: limits, then the scene, then the arm itself.
// Empty when valid.
std::string StateProblem(const ArmSetup& arm, ArmBody& body, const CollisionScene& scene,
                         const Joints& q, const ClearanceOptions& c) {
  const std::string limits = OutsideLimits(arm.model, q);
  if (!limits.empty()) return "outside joint limits: " + limits;
  if (arm.tcp_box) {
    const Eigen::Vector3d tcp = TcpPose(arm.model, arm.mount, q).translation();
    if (!arm.tcp_box->contains(tcp)) {
      char text[128];
      std::snprintf(text, sizeof text, "TCP (%.0f, %.0f, %.0f) mm outside the workspace box",
                    tcp.x() * 1e3, tcp.y() * 1e3, tcp.z() * 1e3);
      return text;
    }
  }
  body.SetJoints(q);
  if (auto hit = body.FirstHit(scene, c.clearance, c.self_clearance)) return Describe(*hit);
  return "";
}

// A sampler seeded per plan. OMPL's RNG() takes its seed from a process-wide
// generator (ompl::RNG::setSeed may be called once, before any RNG exists),
// so two plans in one process would differ; each sampler of a plan instead
// gets the plan's seed through RNG::setLocalSeed on the protected rng_.
class SeededSampler : public ob::RealVectorStateSampler {
 public:
  SeededSampler(const ob::StateSpace* space, std::uint32_t seed) : RealVectorStateSampler(space) {
    rng_.setLocalSeed(seed);
  }
};

// The same for OMPL's simplifier, whose shortcuts are random.
class SeededSimplifier : public og::PathSimplifier {
 public:
  SeededSimplifier(const ob::SpaceInformationPtr& si, std::uint32_t seed) : PathSimplifier(si) {
    rng_.setLocalSeed(seed);
  }
};

Joints ToJoints(const ob::State* state) {
  const auto* v = state->as<ob::RealVectorStateSpace::StateType>();
  Joints q;
  for (int i = 0; i < 6; ++i) q[i] = v->values[i];
  return q;
}

// One plan attempt at a given planning resolution.
struct Attempt {
  bool solved = false;
  std::vector<Joints> path;
  int raw_waypoints = 0;
  int checks = 0;
};

Attempt RunPlanner(const ArmSetup& arm, const CollisionScene& scene, const Joints& start,
                   const Joints& goal, const JointPathOptions& options, double resolution) {
  auto space = std::make_shared<ob::RealVectorStateSpace>(6);
  ob::RealVectorBounds bounds(6);
  for (int i = 0; i < 6; ++i) {
    const double low = std::min(start[i], goal[i]) - options.joint_window;
    const double high = std::max(start[i], goal[i]) + options.joint_window;
    bounds.setLow(i, std::max(low, arm.model.position_min[i]));
    bounds.setHigh(i, std::min(high, arm.model.position_max[i]));
    if (bounds.low[i] == bounds.high[i]) bounds.high[i] += 1e-12;  // OMPL wants low < high
  }
  space->setBounds(bounds);
  const std::uint32_t seed = options.seed;
  space->setStateSamplerAllocator(
      [seed](const ob::StateSpace* s) { return std::make_shared<SeededSampler>(s, seed); });

  auto si = std::make_shared<ob::SpaceInformation>(space);
  ArmBody body(arm.model, arm.mount, arm.tool);
  Attempt attempt;
  si->setStateValidityChecker([&](const ob::State* state) {
    ++attempt.checks;
    const Joints q = ToJoints(state);
    return StateProblem(arm, body, scene, q, options.clearance).empty();
  });
  // DiscreteMotionValidator checks a motion every fraction x the space's
  // extent (the Euclidean diagonal of the bounds).
  si->setStateValidityCheckingResolution(resolution / space->getMaximumExtent());
  si->setup();

  auto pdef = std::make_shared<ob::ProblemDefinition>(si);
  ob::ScopedState<> from(space), to(space);
  for (int i = 0; i < 6; ++i) {
    from[i] = start[i];
    to[i] = goal[i];
  }
  pdef->setStartAndGoalStates(from, to);

  auto planner = std::make_shared<og::RRTConnect>(si);
  planner->setProblemDefinition(pdef);
  planner->setup();
  const ob::PlannerStatus status = planner->solve(
      ob::plannerOrTerminationCondition(ob::PlannerTerminationCondition([&attempt, &options] {
                                          return attempt.checks >= options.max_state_checks;
                                        }),
                                        ob::timedPlannerTerminationCondition(options.time_limit)));
  if (status != ob::PlannerStatus::EXACT_SOLUTION) return attempt;

  auto path = std::static_pointer_cast<og::PathGeometric>(pdef->getSolutionPath());
  og::PathGeometric result = *path;
  attempt.raw_waypoints = static_cast<int>(result.getStateCount());
  if (options.simplify) {
    // Not PathSimplifier::simplify: it ends with a B-spline smoothing that
    // adds many vertices (each a stop in the time parameterisation) and it
    // stops on wall-clock time. These three are deterministic given the seed.
    SeededSimplifier simplifier(si, seed);
    for (int round = 0; round < 5; ++round) {
      bool changed = simplifier.reduceVertices(result);
      changed = simplifier.shortcutPath(result) || changed;
      changed = simplifier.collapseCloseVertices(result) || changed;
      if (!changed) break;
    }
  }
  for (std::size_t i = 0; i < result.getStateCount(); ++i) {
    attempt.path.push_back(ToJoints(result.getState(i)));
  }
  // The endpoints exactly as given (OMPL copies them; this keeps the bits).
  attempt.path.front() = start;
  attempt.path.back() = goal;
  attempt.solved = true;
  return attempt;
}

}  // namespace

std::vector<Joints> DenseJointSamples(const std::vector<Joints>& path, double max_joint_step,
                                      std::vector<int>* stretches) {
  if (path.empty()) throw std::invalid_argument("DenseJointSamples: empty path");
  if (!(max_joint_step > 0) || !std::isfinite(max_joint_step)) {
    throw std::invalid_argument("DenseJointSamples: max_joint_step must be > 0");
  }
  std::vector<Joints> samples = {path[0]};
  if (stretches != nullptr) *stretches = {0};
  for (std::size_t s = 1; s < path.size(); ++s) {
    const int n = std::max(
        1, static_cast<int>(std::ceil(MaxJointDifference(path[s - 1], path[s]) / max_joint_step)));
    for (int k = 1; k <= n; ++k) {
      samples.push_back(Lerp(path[s - 1], path[s], double(k) / n));
      if (stretches != nullptr) stretches->push_back(static_cast<int>(s));
    }
  }
  return samples;
}

PathValidation ValidateJointPath(const ArmSetup& arm, const CollisionScene& scene,
                                 const std::vector<Joints>& path, const ClearanceOptions& clearance,
                                 double max_joint_step) {
  if (path.empty()) throw std::invalid_argument("ValidateJointPath: empty path");
  if (!(max_joint_step > 0) || !std::isfinite(max_joint_step)) {
    throw std::invalid_argument("ValidateJointPath: max_joint_step must be > 0");
  }
  CheckClearance(clearance);
  for (const Joints& q : path) CheckFinite(q, "ValidateJointPath");

  PathValidation v;
  v.nearest.distance = kInfinity;
  v.min_self_distance = kInfinity;
  ArmBody body(arm.model, arm.mount, arm.tool);
  std::vector<int> stretches;
  const std::vector<Joints> samples = DenseJointSamples(path, max_joint_step, &stretches);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const Joints& q = samples[i];
    ++v.samples_checked;
    const std::string problem = StateProblem(arm, body, scene, q, clearance);
    if (!problem.empty()) {
      v.reason = "sample " + std::to_string(i) + " of " + std::to_string(samples.size()) +
                 " (segment " + std::to_string(stretches[i]) + "): " + problem;
      v.failed_sample = static_cast<int>(i);
      return v;
    }
    const CollisionHit nearest = body.NearestObstacle(scene);
    if (nearest.distance < v.nearest.distance) v.nearest = nearest;
    v.min_self_distance = std::min(v.min_self_distance, body.NearestSelf().distance);
  }
  v.valid = true;
  return v;
}

namespace {

// The straight line, else RRT-Connect, from `start` to `goal` (both valid):
// true with result.waypoints and result.validation set, else false with
// result.reason. result.validity_checks accumulates.
bool SearchPath(const ArmSetup& arm, const CollisionScene& scene, const Joints& start,
                const Joints& goal, const JointPathOptions& options, JointPathResult& result) {
  // The straight line first: often free, and then no sampling is needed.
  const std::vector<Joints> straight = {start, goal};
  PathValidation direct =
      ValidateJointPath(arm, scene, straight, options.clearance, options.validation_step);
  result.validity_checks += direct.samples_checked;
  if (direct.valid) {
    result.ok = true;
    result.waypoints = straight;
    result.raw_waypoints = 2;
    result.validation = direct;
    return true;
  }

  // Plan at the planning resolution; if the dense check then finds a gap the
  // coarser check missed, plan once more checking motions as finely as the
  // dense validation does.
  for (double resolution : {options.planning_resolution, options.validation_step}) {
    Attempt attempt = RunPlanner(arm, scene, start, goal, options, resolution);
    result.validity_checks += attempt.checks;
    if (!attempt.solved) {
      // What blocks the straight path is what the search could not get round.
      result.reason =
          (attempt.checks >= options.max_state_checks
               ? "no path found in " + std::to_string(attempt.checks) + " states checked"
               : "no path found in " + Number(options.time_limit) + " s, " +
                     std::to_string(attempt.checks) + " states checked") +
          " (the straight path: " + direct.reason + ")";
      return false;
    }
    result.raw_waypoints = attempt.raw_waypoints;
    result.validation =
        ValidateJointPath(arm, scene, attempt.path, options.clearance, options.validation_step);
    if (result.validation.valid) {
      result.ok = true;
      result.waypoints = std::move(attempt.path);
      return true;
    }
    if (resolution <= options.validation_step) break;
  }
  result.reason = "planned path fails dense validation: " + result.validation.reason;
  return false;
}

}  // namespace

JointPathResult PlanJointPath(const ArmSetup& arm, const CollisionScene& scene, const Joints& start,
                              const Joints& goal, const JointPathOptions& options) {
  CheckFinite(start, "PlanJointPath start");
  CheckFinite(goal, "PlanJointPath goal");
  CheckClearance(options.clearance);
  if (!(options.time_limit > 0) || !std::isfinite(options.time_limit) ||
      !(options.max_state_checks > 0) || !(options.planning_resolution > 0) ||
      !(options.validation_step > 0) || !(options.joint_window >= 0)) {
    throw std::invalid_argument(
        "PlanJointPath: time_limit, max_state_checks, planning_resolution and validation_step "
        "must be > 0, joint_window >= 0");
  }
  // OMPL logs to the console by default (process-wide); Cairn reports
  // through results, so only OMPL's errors remain.
  ompl::msg::setLogLevel(ompl::msg::LOG_ERROR);

  const auto clock_start = std::chrono::steady_clock::now();
  JointPathResult result;
  auto finish = [&](JointPathResult& r) -> JointPathResult& {
    r.planning_time =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - clock_start).count();
    for (std::size_t i = 1; i < r.waypoints.size(); ++i) {
      r.path_length += JointDistance(r.waypoints[i - 1], r.waypoints[i]);
    }
    return r;
  };

  ArmBody body(arm.model, arm.mount, arm.tool);
  // The sampler's own validity check, so that an invalid end is named
  // rather than left to OMPL (which then finds "no path").
  for (const auto& [what, q] : {std::pair{"start", &start}, std::pair{"goal", &goal}}) {
    const std::string problem = StateProblem(arm, body, scene, *q, options.clearance);
    if (!problem.empty()) {
      const bool placement = problem.rfind("outside", 0) == 0 || problem.rfind("TCP", 0) == 0;
      result.reason = std::string(what) + (placement ? " " : " in collision: ") + problem;
      return finish(result);
    }
  }

  // The goal as given, then the same pose a turn of the base the other way
  // round: the goal's base angle decides which way the arm swings past its
  // base, and one way may leave the workspace box or meet the cell.
  std::vector<Joints> goals = {goal};
  for (double turn : {2 * M_PI, -2 * M_PI}) {
    Joints other = goal;
    other[0] += turn;
    if (other[0] >= arm.model.position_min[0] && other[0] <= arm.model.position_max[0]) {
      goals.push_back(other);
    }
  }
  std::string first_reason;
  for (const Joints& end : goals) {
    if (SearchPath(arm, scene, start, end, options, result)) return finish(result);
    if (first_reason.empty()) first_reason = result.reason;
  }
  result.reason = first_reason + (goals.size() > 1 ? "; nor a turn of the base the other way" : "");
  return finish(result);
}

CartesianPathResult PlanCartesianLine(const ArmSetup& arm, const CollisionScene& scene,
                                      const Joints& start, const Eigen::Isometry3d& goal_pose,
                                      const CartesianOptions& options) {
  CheckFinite(start, "PlanCartesianLine start");
  if (!goal_pose.matrix().allFinite()) {
    throw std::invalid_argument("PlanCartesianLine: goal pose is not finite");
  }
  if (!(options.step > 0) || !(options.max_joint_step > 0)) {
    throw std::invalid_argument("PlanCartesianLine: step and max_joint_step must be > 0");
  }
  CheckClearance(options.clearance);

  CartesianPathResult r;
  r.nearest.distance = kInfinity;
  r.start_pose = TcpPose(arm.model, arm.mount, start);
  r.goal_pose = goal_pose;
  r.length = (goal_pose.translation() - r.start_pose.translation()).norm();
  const double turn = PoseDifference(r.start_pose, goal_pose).angle;
  // (1e-9: 0.15 m / 1 mm is 150, not 150.00000000000003.)
  const int n = std::max({1, static_cast<int>(std::ceil(r.length / options.step - 1e-9)),
                          static_cast<int>(std::ceil(turn / kCartesianTurnStep - 1e-9))});
  ArmBody body(arm.model, arm.mount, arm.tool);
  auto at = [&](int k) { return Number(100.0 * k / n, 3) + "% of the line"; };

  Joints previous = start;
  for (int k = 0; k <= n; ++k) {
    Joints q = start;
    if (k > 0) {
      const double s = double(k) / n;
      const IkResult ik =
          JointsForTcp(arm.model, arm.mount, LinePose(r.start_pose, goal_pose, s), previous);
      if (ik.solutions.empty()) {
        r.reason = "no inverse kinematics at " + at(k) + ": " + ik.reason;
        return r;
      }
      q = ik.solutions.front();  // nearest `previous`: the same branch
      for (int i = 0; i < 6; ++i) {
        const double move = std::abs(q[i] - previous[i]);
        r.max_joint_step = std::max(r.max_joint_step, move);
        if (move > options.max_joint_step) {
          r.reason = "joint " + std::to_string(i + 1) + " moves " + Number(move) + " rad in one " +
                     Number(1000 * r.length / n) + " mm step at " + at(k) +
                     " (a singularity or a branch change; the bound is " +
                     Number(options.max_joint_step) + " rad)";
          return r;
        }
      }
    }
    ++r.samples_checked;
    const std::string problem = StateProblem(arm, body, scene, q, options.clearance);
    if (!problem.empty()) {
      r.reason = (problem.rfind("outside", 0) == 0 ? "" : "collision ") + std::string("at ") +
                 at(k) + ": " + problem;
      return r;
    }
    const CollisionHit nearest = body.NearestObstacle(scene);
    if (nearest.distance < r.nearest.distance) r.nearest = nearest;
    r.waypoints.push_back(q);
    previous = q;
  }
  r.ok = true;
  return r;
}

// ---- Trajectory ----

namespace {

// A rest-to-rest trapezoidal profile of s from 0 to 1 under a peak rate and
// acceleration: (duration, peak rate actually reached).
std::pair<double, double> Profile(double rate, double acceleration) {
  if (rate * rate / acceleration >= 1.0) {  // never reaches `rate`: a triangle
    const double ramp = std::sqrt(1.0 / acceleration);
    return {2 * ramp, acceleration * ramp};
  }
  return {1.0 / rate + rate / acceleration, rate};
}

void CheckFraction(double speed_fraction) {
  if (!(speed_fraction > 0) || !(speed_fraction <= 1)) {
    throw std::invalid_argument("speed_fraction must be in (0, 1]");
  }
}

}  // namespace

double Trajectory::Segment::S(double t) const {
  if (duration <= 0) return 1.0;
  const double ramp = rate / acceleration;
  if (t <= 0) return 0.0;
  if (t >= duration) return 1.0;
  if (t < ramp) return 0.5 * acceleration * t * t;
  if (t > duration - ramp) {
    const double left = duration - t;
    return 1.0 - 0.5 * acceleration * left * left;
  }
  return 0.5 * acceleration * ramp * ramp + rate * (t - ramp);
}

double Trajectory::Segment::TimeOf(double s) const {
  if (duration <= 0 || s <= 0) return 0.0;
  if (s >= 1) return duration;
  const double ramp = rate / acceleration;
  const double ramp_s = 0.5 * acceleration * ramp * ramp;
  if (s < ramp_s) return std::sqrt(2 * s / acceleration);
  if (s > 1 - ramp_s) return duration - std::sqrt(2 * (1 - s) / acceleration);
  return ramp + (s - ramp_s) / rate;
}

Joints Trajectory::Segment::At(double s) const {
  if (!cartesian) return Lerp(from, to, s);
  const int n = static_cast<int>(samples.size()) - 1;
  if (n <= 0) return samples.front();
  const double x = std::clamp(s, 0.0, 1.0) * n;
  const int k = std::min(n - 1, static_cast<int>(std::floor(x)));
  const Joints guess = Lerp(samples[k], samples[k + 1], x - k);
  if (s <= 0) return samples.front();
  if (s >= 1) return samples.back();
  // On the line itself: the IK solution nearest the samples' interpolation.
  const IkResult ik = JointsForTcp(model, mount, LinePose(start_pose, goal_pose, s), guess);
  return ik.solutions.empty() ? guess : ik.solutions.front();
}

void Trajectory::Push(Segment segment, const std::vector<Joints>& points) {
  segment.start_time = duration();
  const int n = static_cast<int>(points.size()) - 1;
  for (int k = (waypoints_.empty() ? 0 : 1); k <= n; ++k) {
    waypoints_.push_back(points[k]);
    times_.push_back(segment.start_time + segment.TimeOf(n == 0 ? 1.0 : double(k) / n));
  }
  segments_.push_back(std::move(segment));
}

void Trajectory::AppendJointPath(const ArmModel& model, const std::vector<Joints>& path,
                                 double speed_fraction) {
  CheckFraction(speed_fraction);
  if (path.empty()) throw std::invalid_argument("AppendJointPath: empty path");
  for (const Joints& q : path) CheckFinite(q, "AppendJointPath");
  if (!waypoints_.empty() && MaxJointDifference(waypoints_.back(), path.front()) > kSameJoints) {
    throw std::invalid_argument("AppendJointPath: path does not start where the trajectory ends");
  }
  if (waypoints_.empty() && path.size() == 1) {
    Segment still;
    still.from = still.to = path.front();
    Push(still, path);
    return;
  }
  for (std::size_t i = 1; i < path.size(); ++i) {
    Segment segment;
    segment.from = path[i - 1];
    segment.to = path[i];
    // s' and s'' limits: the joint that reaches its own limit first sets them.
    double rate = kInfinity, acceleration = kInfinity;
    for (int j = 0; j < 6; ++j) {
      const double delta = std::abs(segment.to[j] - segment.from[j]);
      if (delta <= 0) continue;
      rate = std::min(rate, speed_fraction * model.velocity_limit[j] / delta);
      acceleration = std::min(acceleration, speed_fraction * model.acceleration_limit[j] / delta);
    }
    if (std::isfinite(rate)) {
      std::tie(segment.duration, segment.rate) = Profile(rate, acceleration);
      segment.acceleration = acceleration;
    }
    Push(segment, {segment.from, segment.to});
  }
}

void Trajectory::AppendCartesian(const ArmSetup& arm, const CartesianPathResult& line,
                                 double speed_fraction) {
  CheckFraction(speed_fraction);
  if (!line.ok || line.waypoints.empty()) {
    throw std::invalid_argument("AppendCartesian: the line was not planned (" + line.reason + ")");
  }
  if (!waypoints_.empty() &&
      MaxJointDifference(waypoints_.back(), line.waypoints.front()) > kSameJoints) {
    throw std::invalid_argument("AppendCartesian: line does not start where the trajectory ends");
  }
  Segment segment;
  segment.cartesian = true;
  segment.samples = line.waypoints;
  segment.model = arm.model;
  segment.mount = arm.mount;
  segment.start_pose = line.start_pose;
  segment.goal_pose = line.goal_pose;
  segment.from = line.waypoints.front();
  segment.to = line.waypoints.back();
  const int n = static_cast<int>(line.waypoints.size()) - 1;
  // |dq/ds| and |d2q/ds2| per joint, from the samples (s steps 1 / n).
  Joints first{}, second{};
  for (int k = 0; k < n; ++k) {
    for (int j = 0; j < 6; ++j) {
      first[j] = std::max(first[j], std::abs(line.waypoints[k + 1][j] - line.waypoints[k][j]) * n);
      if (k > 0) {
        const double d2 =
            line.waypoints[k + 1][j] - 2 * line.waypoints[k][j] + line.waypoints[k - 1][j];
        second[j] = std::max(second[j], std::abs(d2) * n * n);
      }
    }
  }
  // q' = q_s s' and q'' = q_ss s'^2 + q_s s''. The peak rate of s is the
  // joints' speed limit, or lower where the curvature term s'^2 q_ss alone
  // would take more than half a joint's acceleration; s'' gets what is left.
  Joints v{}, a{}, k1{}, k2{};
  double rate = kInfinity;
  for (int j = 0; j < 6; ++j) {
    v[j] = speed_fraction * arm.model.velocity_limit[j];
    a[j] = speed_fraction * arm.model.acceleration_limit[j];
    k1[j] = kCartesianRateMargin * first[j];
    k2[j] = kCartesianRateMargin * second[j];
    if (k1[j] > 0) rate = std::min(rate, v[j] / k1[j]);
    if (k2[j] > 0) rate = std::min(rate, std::sqrt(a[j] / (2 * k2[j])));
  }
  double acceleration = kInfinity;
  for (int j = 0; j < 6; ++j) {
    if (k1[j] > 0) acceleration = std::min(acceleration, (a[j] - k2[j] * rate * rate) / k1[j]);
  }
  if (std::isfinite(rate) && std::isfinite(acceleration)) {
    std::tie(segment.duration, segment.rate) = Profile(rate, acceleration);
    segment.acceleration = acceleration;
  }
  Push(segment, line.waypoints);
}

double Trajectory::duration() const {
  return segments_.empty() ? 0.0 : segments_.back().start_time + segments_.back().duration;
}

Joints Trajectory::Sample(double t) const {
  if (segments_.empty()) throw std::logic_error("Trajectory::Sample: empty trajectory");
  if (!(t > 0)) return segments_.front().At(0.0);  // also NaN
  // The last segment starting at or before t.
  auto it = std::upper_bound(segments_.begin(), segments_.end(), t,
                             [](double time, const Segment& s) { return time < s.start_time; });
  const Segment& segment = *std::prev(it);
  return segment.At(segment.S(t - segment.start_time));
}

}  // namespace cairn::robot
