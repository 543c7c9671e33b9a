#include "engine/robot/placement_motion.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "engine/robot/gripper.h"

namespace cairn::robot {

std::vector<Joints> ArmMotion::Targets() const {
  std::vector<Joints> targets;
  for (const MotionSegment& segment : segments) {
    if (segment.kind == MotionSegment::Kind::kJointPath) {
      targets.insert(targets.end(), segment.joints.begin() + (segment.joints.empty() ? 0 : 1),
                     segment.joints.end());
    } else if (segment.kind == MotionSegment::Kind::kLine && !segment.joints.empty()) {
      targets.push_back(segment.joints.back());
    }
  }
  return targets;
}

std::vector<Eigen::Vector3d> ArmMotion::TcpPath(const ArmModel& model, const ArmMount& mount,
                                                double max_joint_step) const {
  std::vector<Eigen::Vector3d> path;
  const auto add = [&](const Joints& q) { path.push_back(TcpPose(model, mount, q).translation()); };
  for (const MotionSegment& segment : segments) {
    if (segment.joints.empty()) continue;
    if (segment.kind == MotionSegment::Kind::kLine) {
      for (const Joints& q : segment.joints) add(q);
      continue;
    }
    add(segment.joints.front());
    for (size_t i = 1; i < segment.joints.size(); ++i) {
      const Joints& a = segment.joints[i - 1];
      const Joints& b = segment.joints[i];
      double widest = 0.0;
      for (size_t j = 0; j < a.size(); ++j) widest = std::max(widest, std::abs(b[j] - a[j]));
      const int samples = std::max(1, static_cast<int>(std::ceil(widest / max_joint_step)));
      for (int k = 1; k <= samples; ++k) {
        Joints q;
        for (size_t j = 0; j < a.size(); ++j) q[j] = a[j] + (b[j] - a[j]) * k / samples;
        add(q);
      }
    }
  }
  return path;
}

double LineSeconds(double length, double speed) {
  const double v = speed * kToolSpeedLimit, a = speed * kToolAccelerationLimit;
  return length / v + v / a;
}

double ArmMotion::Seconds(const ArmModel& model, double speed, double gripper_time) const {
  double seconds = 0.0;
  for (const MotionSegment& segment : segments) {
    switch (segment.kind) {
      case MotionSegment::Kind::kJointPath:
        if (segment.joints.size() > 1) {
          Trajectory timed;
          timed.AppendJointPath(model, segment.joints, speed);
          seconds += timed.duration();
        }
        break;
      case MotionSegment::Kind::kLine:
        seconds += LineSeconds(segment.length, speed);
        break;
      case MotionSegment::Kind::kCloseGripper:
      case MotionSegment::Kind::kOpenGripper:
        seconds += gripper_time;
        break;
    }
  }
  return seconds;
}

PlacementMotion::PlacementMotion(Cell cell, std::vector<const stones::Stone*> stones,
                                 PlacementMotionOptions options)
    : cell_(std::move(cell)), stones_(std::move(stones)), options_(std::move(options)) {}

CollisionScene PlacementMotion::SceneWithout(int skip, bool include_target) const {
  std::vector<PlacedStone> obstacles;
  for (size_t i = 0; i < measured_.size() && i < stones_.size(); ++i) {
    if (static_cast<int>(i) == skip || static_cast<int>(i) == stone_) continue;
    obstacles.push_back({stones_[i], measured_[i]});
  }
  if (include_target && stone_ >= 0) {
    obstacles.push_back({stones_[static_cast<size_t>(stone_)], target_});
  }
  return CellScene(cell_, obstacles);
}

ArmSetup PlacementMotion::Arm(double opening, bool carrying) const {
  ArmSetup arm;
  arm.model = cell_.model;
  arm.mount = cell_.mount;
  arm.tool.tool = GripperSolids(cell_.gripper, std::clamp(opening, 0.0, cell_.gripper.stroke));
  arm.tcp_box = Eigen::AlignedBox3d(cell_.workspace_min, cell_.workspace_max);
  if (carrying && grasp_ && stone_ >= 0) {
    ToolGeometry::Carried carried;
    carried.name = stones_[static_cast<size_t>(stone_)]->id;
    for (const stones::ConvexPart& part : stones_[static_cast<size_t>(stone_)]->collision_parts) {
      carried.hull_points.insert(carried.hull_points.end(), part.points.begin(), part.points.end());
    }
    carried.tcp_to_stone = grasp_->stone_to_tcp.inverse();
    arm.tool.stone = carried;
  }
  return arm;
}

double PlacementMotion::Opening() const {
  return std::min(cell_.gripper.stroke, grasp_->width + options_.opening_margin);
}

Eigen::Isometry3d PlacementMotion::ReleaseTcp() const {
  Eigen::Isometry3d release = target_;
  release.translation().z() += options_.release_height;
  return release * grasp_->stone_to_tcp;
}

std::string PlacementMotion::Prepare(int stone, const Eigen::Isometry3d& target,
                                     const std::vector<Eigen::Isometry3d>& measured,
                                     const std::vector<bool>& on_stack) {
  if (stone < 0 || stone >= static_cast<int>(stones_.size()) ||
      stone >= static_cast<int>(measured.size())) {
    return "no stone " + std::to_string(stone) + " in the cell";
  }
  stone_ = stone;
  target_ = target;
  measured_ = measured;
  grasp_.reset();
  released_ = false;
  const stones::Stone& s = *stones_[static_cast<size_t>(stone)];
  auto found = grasp_sets_.find(stone);
  if (found == grasp_sets_.end()) {
    found = grasp_sets_.emplace(stone, ComputeGraspCandidates(s, cell_.gripper)).first;
  }
  std::vector<PlacedStone> table, stack;
  for (size_t i = 0; i < measured.size() && i < stones_.size(); ++i) {
    if (static_cast<int>(i) == stone) continue;
    const bool stacked = i < on_stack.size() && on_stack[i];
    (stacked ? stack : table).push_back({stones_[i], measured[i]});
  }
  const CollisionScene tray_scene = CellScene(cell_, table);
  const CollisionScene tower_scene = CellScene(cell_, stack);
  const GraspSite tray{"tray", measured[static_cast<size_t>(stone)], &tray_scene};
  const GraspSite tower{"tower", target, &tower_scene};
  // In score order: a candidate that works at both ends (grasp.h) must
  // also have IK branches whose links clear the cell (the grasp check clears
  // the gripper only); the first that has is taken. Branches are looked for
  // on at most kReachableTried working candidates.
  constexpr int kReachableTried = 40;
  const GraspSet& set = found->second;
  if (set.candidates.empty()) {
    return "no grasp of " + s.id + ": " + (set.reason.empty() ? "no grasp candidates" : set.reason);
  }
  GraspReach closest;  // the refused candidate that passed the most checks
  closest.stage = -1;
  int reachable = 0;
  std::string first_miss;
  for (size_t i = 0; i < set.candidates.size() && reachable < kReachableTried; ++i) {
    const GraspReach reach = CheckGrasp(cell_, s, set.candidates[i], tray, tower, options_.reach);
    if (!reach.ok()) {
      if (reach.stage > closest.stage) closest = reach;
      continue;
    }
    ++reachable;
    grasp_ = set.candidates[i];
    const std::string miss = ChooseBranches(measured[static_cast<size_t>(stone)]);
    if (miss.empty()) return "";
    if (first_miss.empty()) first_miss = miss;
  }
  grasp_.reset();
  if (reachable == 0) return "no grasp of " + s.id + ": " + closest.reason;
  return "no grasp of " + s.id + " leaves the arm clear: " + first_miss;
}

std::string PlacementMotion::CanPlace(int stone, const Eigen::Isometry3d& target,
                                      const std::vector<Eigen::Isometry3d>& measured,
                                      const std::vector<bool>& on_stack, int held) {
  if (held >= 0 && held == stone) return "";
  return Prepare(stone, target, measured, on_stack);
}

std::string PlacementMotion::PrepareHeld(int stone, const GraspCandidate& grasp,
                                         const Eigen::Isometry3d& target,
                                         const std::vector<Eigen::Isometry3d>& measured,
                                         const Joints& current) {
  stone_ = stone;
  target_ = target;
  measured_ = measured;
  grasp_ = grasp;
  released_ = false;
  const Eigen::Isometry3d above =
      ReleaseTcp() * Eigen::Translation3d(0, 0, -options_.reach.approach_distance);
  const IkResult ik = JointsForTcp(cell_.model, cell_.mount, above, current);
  if (ik.solutions.empty()) return "the approach above the target is " + ik.reason;
  const CollisionScene around = SceneWithout(stone_, false);
  for (const Joints& q : ik.solutions) {
    if (ValidateJointPath(Arm(grasp.width, true), around, {q}, options_.motion.clearance,
                          options_.motion.validation_step)
            .valid) {
      reach_.tower_approach = q;
      return "";
    }
  }
  return "above the target: no IK branch leaves the arm clear of the cell";
}

// Joints for the four poses of the placement — above the stone, at the
// grasp, above the target, at the release — each an IK branch whose links,
// gripper and (when carrying) stone clear the cell. Empty when found (in
// reach_); else the first reason.
std::string PlacementMotion::ChooseBranches(const Eigen::Isometry3d& pose) {
  const double back = options_.reach.approach_distance;
  const CollisionScene everything = SceneWithout(-1, false);
  const CollisionScene around = SceneWithout(stone_, false);
  const Eigen::Isometry3d tcp_grasp = pose * grasp_->stone_to_tcp;
  const Eigen::Isometry3d tcp_release = ReleaseTcp();
  std::string why;
  // Above a stone the arm keeps the transit's clearance; at the grasp and the
  // release the fingers are next to the stones and the table by design, and
  // keep the grasp check's (the lines between them are checked for contact).
  const ClearanceOptions away = options_.motion.clearance;
  ClearanceOptions near_stones = away;
  near_stones.clearance = std::min(away.clearance, options_.reach.clearance);
  // A branch at `tcp`, nearest `near` first, whose arm clears `scene`.
  const auto branch = [&](const Eigen::Isometry3d& tcp, const Joints& near, const ArmSetup& arm,
                          const CollisionScene& scene, const ClearanceOptions& clearance,
                          const char* where) {
    const IkResult ik = JointsForTcp(cell_.model, cell_.mount, tcp, near);
    std::string first;
    for (const Joints& q : ik.solutions) {
      const PathValidation check =
          ValidateJointPath(arm, scene, {q}, clearance, options_.motion.validation_step);
      if (check.valid) return std::optional<Joints>(q);
      if (first.empty()) first = check.reason;
    }
    why = std::string(where) + ": " + (ik.solutions.empty() ? ik.reason : first);
    return std::optional<Joints>();
  };
  // Nearest home, not nearest wherever the arm stands: the camera's views
  // leave it in whichever branch reached them, and a pick branch chosen next
  // to a view's sat in a pocket no path from the view, nor from home, reached
  // (run 5 of the arm protocol, seed 1). Home is the hub every transit can
  // fall back on (PlanTransit).
  const auto above = branch(tcp_grasp * Eigen::Translation3d(0, 0, -back), options_.reach.home,
                            Arm(Opening(), false), everything, away, "above the stone");
  if (!above) return why;
  const auto at_grasp =
      branch(tcp_grasp, *above, Arm(Opening(), false), around, near_stones, "at the grasp");
  if (!at_grasp) return why;
  const auto above_target = branch(tcp_release * Eigen::Translation3d(0, 0, -back), *above,
                                   Arm(grasp_->width, true), around, away, "above the target");
  if (!above_target) return why;
  const auto at_release = branch(tcp_release, *above_target, Arm(grasp_->width, false), around,
                                 near_stones, "at the release");
  if (!at_release) return why;
  reach_.tray_approach = *above;
  reach_.tray = *at_grasp;
  reach_.tower_approach = *above_target;
  reach_.tower = *at_release;
  return "";
}

namespace {

MotionSegment JointSegment(std::vector<Joints> waypoints) {
  MotionSegment segment;
  segment.kind = MotionSegment::Kind::kJointPath;
  segment.joints = std::move(waypoints);
  return segment;
}

MotionSegment LineSegment(const CartesianPathResult& line) {
  MotionSegment segment;
  segment.kind = MotionSegment::Kind::kLine;
  segment.joints = line.waypoints;
  segment.tcp_goal = line.goal_pose;
  segment.length = line.length;
  return segment;
}

MotionSegment GripperSegment(bool close) {
  MotionSegment segment;
  segment.kind = close ? MotionSegment::Kind::kCloseGripper : MotionSegment::Kind::kOpenGripper;
  return segment;
}

// The straight lines next to the stones come within millimetres of them by
// design (the fingers reach around a stone; a stone comes down onto its
// support): checked for contact, with no clearance.
CartesianOptions Touching() {
  CartesianOptions line;
  line.clearance.clearance = 0.0;
  return line;
}

ArmMotion Refusal(std::string why) {
  ArmMotion motion;
  motion.reason = std::move(why);
  return motion;
}

}  // namespace

ArmMotion PlacementMotion::Pick(const Joints& current,
                                const Eigen::Isometry3d& measured_pose) const {
  if (!grasp_) return Refusal("Pick without Prepare");
  const Eigen::Isometry3d tcp_grasp = measured_pose * grasp_->stone_to_tcp;
  const Eigen::Isometry3d tcp_above = TcpPose(cell_.model, cell_.mount, reach_.tray_approach);
  // Transit to the approach pose among every stone; the descent and the lift
  // only near the stone itself (the grasp check cleared the open gripper).
  std::string why;
  const std::vector<MotionSegment> transit =
      TransitToPose(Arm(Opening(), false), SceneWithout(-1, false), current, reach_.tray_approach,
                    tcp_above, Opening(), false, &why);
  if (transit.empty()) {
    return Refusal("no collision-free path to " + stones_[static_cast<size_t>(stone_)]->id + ": " +
                   why);
  }
  const CollisionScene around = SceneWithout(stone_, false);
  const CartesianPathResult down = PlanCartesianLine(
      Arm(Opening(), false), around, transit.back().joints.back(), tcp_grasp, Touching());
  if (!down.ok) return Refusal("approach to the grasp: " + down.reason);
  // The lift: off the support with the gripper alone, then with the stone.
  const double unstick = std::clamp(options_.unstick_lift, 0.0, options_.reach.approach_distance);
  const Eigen::Isometry3d tcp_unstuck = tcp_grasp * Eigen::Translation3d(0, 0, -unstick);
  const CartesianPathResult off = PlanCartesianLine(Arm(grasp_->width, false), around,
                                                    down.waypoints.back(), tcp_unstuck, Touching());
  if (!off.ok) return Refusal("lift after the grasp: " + off.reason);
  const CartesianPathResult up = PlanCartesianLine(Arm(grasp_->width, true), around,
                                                   off.waypoints.back(), tcp_above, Touching());
  if (!up.ok) return Refusal("lift after the grasp: " + up.reason);
  ArmMotion motion;
  motion.segments = transit;
  motion.segments.insert(
      motion.segments.end(),
      {Annotated(LineSegment(down), Opening(), false, false), GripperSegment(true),
       Annotated(LineSegment(off), grasp_->width, false, false),
       Annotated(LineSegment(up), grasp_->width, true, false)});
  return motion;
}

ArmMotion PlacementMotion::Carry(const Joints& current) const {
  if (!grasp_) return Refusal("Carry without a grasp");
  const ArmSetup carrying = Arm(grasp_->width, true);
  const CollisionScene scene = SceneWithout(-1, false);
  Eigen::Isometry3d lifted = TcpPose(cell_.model, cell_.mount, current);
  lifted.translation().z() += options_.transfer_lift;
  const CartesianPathResult lift = PlanCartesianLine(carrying, scene, current, lifted, Touching());
  if (!lift.ok) return Refusal("lift before the transfer: " + lift.reason);
  std::string why;
  const std::vector<MotionSegment> transfer = TransitToPose(
      carrying, scene, lift.waypoints.back(), reach_.tower_approach,
      TcpPose(cell_.model, cell_.mount, reach_.tower_approach), grasp_->width, true, &why);
  if (transfer.empty()) return Refusal("no collision-free transfer to the stack: " + why);
  ArmMotion motion;
  motion.segments = {Annotated(LineSegment(lift), grasp_->width, true, false)};
  motion.segments.insert(motion.segments.end(), transfer.begin(), transfer.end());
  return motion;
}

ArmMotion PlacementMotion::Place(const Joints& current) const {
  if (!grasp_) return Refusal("Place without a grasp");
  // The descent checks the arm and the gripper; the carried stone comes down
  // onto its support by design, within the planner's verified pose.
  const CartesianPathResult down = PlanCartesianLine(
      Arm(grasp_->width, false), SceneWithout(-1, false), current, ReleaseTcp(), Touching());
  if (!down.ok) return Refusal("descent to the target: " + down.reason);
  ArmMotion motion;
  motion.segments = {Annotated(LineSegment(down), grasp_->width, false, false)};
  return motion;
}

ArmMotion PlacementMotion::Release(const Joints& current) const {
  if (!grasp_) return Refusal("nothing to release");
  // Open as little as clears the placed stone, as planned.
  const CollisionScene placed = SceneWithout(-1, true);
  ClearanceOptions contact = options_.motion.clearance;
  contact.clearance = 0.0;
  double opening = cell_.gripper.stroke;
  const double step = options_.opening_margin > 0.0 ? options_.opening_margin : opening;
  for (double o = grasp_->width + step; o < cell_.gripper.stroke; o += step) {
    if (ValidateJointPath(Arm(o, false), placed, {current}, contact,
                          options_.motion.validation_step)
            .valid) {
      opening = o;
      break;
    }
  }
  // Back out along the approach (the TCP's -z: out of the fingers): the
  // fingers slide off the stone first (checked without it), then clear it.
  const double back = options_.reach.approach_distance;
  const double unstick = std::clamp(options_.unstick_lift, 0.0, back);
  const Eigen::Isometry3d tcp_release = TcpPose(cell_.model, cell_.mount, current);
  const CartesianPathResult off =
      PlanCartesianLine(Arm(opening, false), SceneWithout(-1, false), current,
                        tcp_release * Eigen::Translation3d(0, 0, -unstick), Touching());
  if (!off.ok) return Refusal("retreat after the release: " + off.reason);
  const CartesianPathResult up =
      PlanCartesianLine(Arm(opening, false), placed, off.waypoints.back(),
                        tcp_release * Eigen::Translation3d(0, 0, -back), Touching());
  if (!up.ok) return Refusal("retreat after the release: " + up.reason);
  ArmMotion motion;
  motion.segments = {GripperSegment(false), Annotated(LineSegment(off), opening, false, false),
                     Annotated(LineSegment(up), opening, false, true)};
  return motion;
}

ArmMotion PlacementMotion::Home(const Joints& current, const Joints& home, bool carrying) const {
  const bool with_stone = carrying && grasp_;
  const double opening = with_stone ? grasp_->width : cell_.gripper.stroke;
  // A stone released at the target stands there now (measured_ still has it
  // on the tray until the next placement's scene).
  const bool placed = released_ && stone_ >= 0;
  std::string why;
  ArmMotion motion;
  motion.segments = PlanTransit(Arm(opening, with_stone), SceneWithout(-1, placed), current, home,
                                opening, with_stone, placed, &why);
  if (motion.segments.empty()) return Refusal("no collision-free path home: " + why);
  return motion;
}

ArmMotion PlacementMotion::MoveTo(const Joints& current, const Joints& goal,
                                  const std::vector<Eigen::Isometry3d>& believed) const {
  std::vector<PlacedStone> obstacles;
  for (size_t i = 0; i < believed.size() && i < stones_.size(); ++i) {
    obstacles.push_back({stones_[i], believed[i]});
  }
  const double opening = cell_.gripper.stroke;
  std::string why;
  ArmMotion motion;
  motion.segments = PlanTransit(Arm(opening, false), CellScene(cell_, obstacles), current, goal,
                                opening, false, true, &why);
  if (motion.segments.empty()) return Refusal("no collision-free path: " + why);
  return motion;
}

std::vector<MotionSegment> PlacementMotion::TransitToPose(
    const ArmSetup& arm, const CollisionScene& scene, const Joints& current,
    const Joints& preferred, const Eigen::Isometry3d& pose, double opening, bool carrying,
    std::string* why) const {
  std::vector<MotionSegment> transit =
      PlanTransit(arm, scene, current, preferred, opening, carrying, false, why);
  if (!transit.empty()) return transit;
  // The branch chosen for `pose` when the placement was prepared may sit in
  // a pocket no path reaches; the same pose in another branch may not.
  for (const Joints& q : JointsForTcp(cell_.model, cell_.mount, pose, current).solutions) {
    if (q == preferred || !ValidateJointPath(arm, scene, {q}, options_.motion.clearance,
                                             options_.motion.validation_step)
                               .valid) {
      continue;
    }
    const JointPathResult other = PlanJointPath(arm, scene, current, q, options_.motion);
    if (other.ok) return {Annotated(JointSegment(other.waypoints), opening, carrying, false)};
    *why += "; nor to another IK branch of the same pose: " + other.reason;
    break;
  }
  return {};
}

std::vector<MotionSegment> PlacementMotion::PlanTransit(
    const ArmSetup& arm, const CollisionScene& scene, const Joints& current, const Joints& goal,
    double opening, bool carrying, bool target_in_scene, std::string* why) const {
  // Where the joint path may start and end: at `current` and `goal`, or
  // transfer_lift straight above them, reached by a vertical line (up from
  // `current`, down onto `goal`). Next to a stone the gripper just let go of,
  // or above a stone among close neighbours in the tray, the way in or out
  // can be a pocket too narrow for the sampler; the line is not.
  struct End {
    Joints joints;
    std::optional<CartesianPathResult> line;
  };
  const auto lifted = [&](const Joints& q) {
    Eigen::Isometry3d pose = TcpPose(cell_.model, cell_.mount, q);
    pose.translation().z() += options_.transfer_lift;
    return pose;
  };
  std::vector<End> starts{{current, std::nullopt}};
  std::vector<End> ends{{goal, std::nullopt}};
  const std::string above =
      std::to_string(static_cast<int>(std::lround(options_.transfer_lift * 100))) + " cm above";
  std::string notes;
  const CartesianPathResult rise =
      PlanCartesianLine(arm, scene, current, lifted(current), Touching());
  if (rise.ok) {
    starts.push_back({rise.waypoints.back(), rise});
  } else {
    notes += "; no line up from the start: " + rise.reason;
  }
  const IkResult over = JointsForTcp(cell_.model, cell_.mount, lifted(goal), goal);
  if (!over.solutions.empty()) {
    const CartesianPathResult descent = PlanCartesianLine(
        arm, scene, over.solutions.front(), TcpPose(cell_.model, cell_.mount, goal), Touching());
    if (descent.ok) {
      ends.push_back({over.solutions.front(), descent});
    } else {
      notes += "; no line down onto the goal: " + descent.reason;
    }
  } else {
    notes += "; " + above + " the goal is " + over.reason;
  }
  for (const End& to : ends) {
    for (const End& from : starts) {
      const JointPathResult path =
          PlanJointPath(arm, scene, from.joints, to.joints, options_.motion);
      if (!path.ok) {
        if (why->empty()) {
          *why = path.reason;
        } else {
          *why += std::string("; nor ") + (from.line ? "from " + above + " the start" : "") +
                  (from.line && to.line ? " " : "") + (to.line ? "to " + above + " the goal" : "") +
                  ": " + path.reason;
        }
        continue;
      }
      std::vector<MotionSegment> segments;
      if (from.line) segments.push_back(LineSegment(*from.line));
      segments.push_back(JointSegment(path.waypoints));
      if (to.line) segments.push_back(LineSegment(*to.line));
      for (MotionSegment& segment : segments) {
        segment = Annotated(std::move(segment), opening, carrying, target_in_scene);
      }
      return segments;
    }
  }
  // Last, by way of home (UR's home, tool down: the hub the cell's paths are
  // easiest from), when the goal is not home itself.
  const Joints& hub = options_.reach.home;
  if (goal != hub) {
    for (const End& from : starts) {
      const JointPathResult out = PlanJointPath(arm, scene, from.joints, hub, options_.motion);
      if (!out.ok) continue;
      const JointPathResult in =
          PlanJointPath(arm, scene, out.waypoints.back(), goal, options_.motion);
      if (!in.ok) {
        *why += "; nor by way of home: " + in.reason;
        break;
      }
      std::vector<MotionSegment> segments;
      if (from.line) segments.push_back(LineSegment(*from.line));
      segments.push_back(JointSegment(out.waypoints));
      segments.push_back(JointSegment(in.waypoints));
      for (MotionSegment& segment : segments) {
        segment = Annotated(std::move(segment), opening, carrying, target_in_scene);
      }
      return segments;
    }
  }
  *why += notes;
  return {};
}

MotionSegment PlacementMotion::Annotated(MotionSegment segment, double opening, bool carrying,
                                         bool target_in_scene) const {
  segment.opening = opening;
  segment.carrying = carrying;
  if (!target_in_scene && stone_ >= 0) segment.ignored = {stone_};
  return segment;
}

std::string SegmentLabel(const ArmMotion& motion, int k) {
  const MotionSegment& segment = motion.segments.at(static_cast<size_t>(k));
  const char* kind = segment.kind == MotionSegment::Kind::kLine        ? "line"
                     : segment.kind == MotionSegment::Kind::kJointPath ? "joint path"
                                                                       : "gripper";
  return "segment " + std::to_string(k + 1) + " of " + std::to_string(motion.segments.size()) +
         " (" + kind + ")";
}

PathValidation PlacementMotion::CheckSegment(const MotionSegment& segment,
                                             const std::vector<Eigen::Isometry3d>& poses,
                                             double clearance) const {
  ClearanceOptions check;
  check.clearance = clearance;
  check.self_clearance = 0.0;
  std::vector<PlacedStone> obstacles;
  for (size_t i = 0; i < poses.size() && i < stones_.size(); ++i) {
    const bool ignored = std::find(segment.ignored.begin(), segment.ignored.end(),
                                   static_cast<int>(i)) != segment.ignored.end();
    if (!ignored) obstacles.push_back({stones_[i], poses[i]});
  }
  return ValidateJointPath(Arm(segment.opening, segment.carrying), CellScene(cell_, obstacles),
                           segment.joints, check, options_.motion.validation_step);
}

PathValidation PlacementMotion::CheckMotion(const ArmMotion& motion,
                                            const std::vector<Eigen::Isometry3d>& poses,
                                            double clearance) const {
  PathValidation result;
  result.valid = true;
  result.nearest.distance = std::numeric_limits<double>::infinity();
  result.min_self_distance = std::numeric_limits<double>::infinity();
  for (int k = 0; k < static_cast<int>(motion.segments.size()); ++k) {
    const MotionSegment& segment = motion.segments[static_cast<size_t>(k)];
    if (segment.joints.empty()) continue;  // the gripper: the arm holds still
    const PathValidation part = CheckSegment(segment, poses, clearance);
    result.samples_checked += part.samples_checked;
    if (part.nearest.distance < result.nearest.distance) result.nearest = part.nearest;
    result.min_self_distance = std::min(result.min_self_distance, part.min_self_distance);
    if (!part.valid && result.valid) {
      result.valid = false;
      result.failed_sample = part.failed_sample;
      result.reason = SegmentLabel(motion, k) + ": " + part.reason;
    }
  }
  return result;
}

}  // namespace cairn::robot
