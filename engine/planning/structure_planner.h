// Structures beyond the single-file tower: a dry-stone wall and a cairn,
// course by course, their upper stones each bridging a joint of the course
// below ("one over two", as masons lay them). Every step is the tower's step search
// (SearchNextPlacement) with a StepTarget: where the structure wants the
// stone, what it may bear on, the envelope it must stay in.
#pragma once

#include <atomic>
#include <string>
#include <vector>

#include "engine/planning/parameters.h"
#include "engine/planning/plan.h"
#include "engine/planning/pose_search.h"
#include "engine/planning/tower_planner.h"

namespace cairn::stones {
struct Stone;
}

namespace cairn::planning {

/// A wall along +x from the origin, centred on y = 0, on flat ground.
struct WallRequest : SearchRequest {
  double length = 0.6;  ///< m, from x = 0
  /// m: the envelope's depth (y in ±thickness/2, plus envelope_tolerance).
  double thickness = 0.16;
  int courses = 2;
  /// m: how far a stone may stand out of the envelope (the ends, the faces):
  /// a rough stone's face is not a plane.
  double envelope_tolerance = 0.01;
  /// m: a first course is full when less than this is left at its end.
  double end_gap = 0.06;
};

/// @throws InputError naming the field for a length, thickness, tolerance or
///   end gap that is not a positive finite number, or courses < 1.
void CheckWallRequest(const WallRequest& request);

/// A cairn on flat ground around the origin: `base` stones in a ring, each
/// course above one stone fewer, until `count` stones.
struct CairnRequest : SearchRequest {
  int base = 3;   ///< stones on the ground
  int count = 6;  ///< stones in all
  /// m: how far a stone may stand out of the cairn's footprint.
  double envelope_tolerance = 0.01;
};

/// @throws InputError for a base outside 2..64, count < base, a count the base cannot
///   reach (base + (base − 1) + … + 1), or a tolerance that is not positive.
void CheckCairnRequest(const CairnRequest& request);

/// Plans a wall. The first course is laid stone against stone along +x on
/// the ground, each stone's trailing end at the end of the one before
/// (StepTarget::Anchor::kTrailingEnd), until less than `end_gap` is left or
/// no stone left fits the rest of the envelope. Each higher course puts one
/// stone centred over each joint of the course below, bearing on at least
/// two stones (min_supports 2): a stone bridging a joint ties the course
/// together. A step with no feasible pose is searched again with fresh draws
/// (retry_rounds); a first course that cannot be filled, or a joint with no
/// bridging stone, ends the search there (the outcome says which). A search
/// that ends incomplete, or judged (evaluate_stability) falling by a judge,
/// starts over from the ground with a fresh seed up to tower_restarts times;
/// complete and standing by every judge beats complete beats more stones.
/// Every placement records its course and what it rests on. Deterministic
/// in (pool, request) for any thread count.
/// @throws InputError for a bad request (CheckWallRequest), or unusable
///   stones or parameters.
Plan PlanWall(const std::vector<const stones::Stone*>& pool, const WallRequest& request,
              const StepObserver& observer = {});

/// Plans a cairn: the base ring first, each stone centred on its corner of
/// a regular polygon whose sides are the pool's median stone length, lying
/// along the ring, on the ground; then, course by course, one stone over
/// each joint between neighbours of the course below (in order round the
/// ring, the ring left open at its last joint), bearing on both and lying
/// across the joint, until `count` stones — a cairn of 3 and 6 is 3, 2, 1.
/// Courses keep a line as the wall's do. Same determinism, retries,
/// outcomes and records as PlanWall.
/// @throws InputError for a bad request (CheckCairnRequest), or unusable
///   stones or parameters.
Plan PlanCairn(const std::vector<const stones::Stone*>& pool, const CairnRequest& request,
               const StepObserver& observer = {});

}  // namespace cairn::planning
