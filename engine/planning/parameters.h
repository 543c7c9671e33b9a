#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace cairn::planning {

/// Every tunable of the pose search (Section IV of Furrer et al. 2017), SI
/// units. Two presets: `Paper()` is Table I as published; `Default()` keeps the
/// method but with forces and energies sized for ~2 kg stones (docs/planner.md
/// explains each choice and the cost normalisation).
///
/// The cost of a candidate pose is (Eq. 3, normalised):
///   f = w_area     * (area_scale / A)
///     + w_energy   * (E_kin / energy_scale)
///     + w_distance * (|r_PjPi| / distance_scale)
///     + w_normal   * (tilt(n_i, v) / angle_scale)
/// where tilt is the angle in radians between the support normal and the
/// thrust line.
struct PlannerParameters {
  std::string preset = "default";  ///< name of the preset these values started from

  // ---- cost (Eq. 3) ----
  double w_area = 0.179;      ///< w1, weight of the inverse support area
  double w_energy = 0.472;    ///< w2, weight of the kinetic energy after 10 steps
  double w_distance = 0.094;  ///< w3, weight of the distance between the CoMs
  double w_normal = 0.255;    ///< w4, weight of the support normal's tilt from the thrust line
  /// Cairn's mass-order weight (0 in the paper preset): adds
  /// w_mass * (1 - m_i / heaviest available mass) so heavy stones go low.
  double w_mass = 0.5;
  /// Cairn's top weight (0 in the paper preset): adds w_top * top_term, where
  /// top_term = area_scale / max(A_top, area_scale / 5) + (tilt(n_top) /
  /// top_tilt_scale)², A_top and n_top being the flattest broad top of the placed
  /// stone (geometry::ComputeTopPlateau): a stone that leaves a point or a
  /// steep slope on top of the tower costs more. Not applied to the last
  /// stone of a tower.
  double w_top = 0.4;
  /// rad, top tilt that gives a top tilt term of 1; squared because tilted
  /// tops compound: a stone on a 20° top leans its own top further.
  double top_tilt_scale = 0.17;
  double top_band = 0.004;     ///< m, depth of the top plateau below the stone's highest plane
  double top_max_tilt = 0.35;  ///< rad, steepest top plateau considered
  /// Distinct resting orientations (stable faces on flat ground) a stone is
  /// tried in; restart k starts from orientation k mod this count (1: only
  /// the lowest, the paper's "as detected").
  int rest_orientations = 3;
  /// 1: tilt each initial orientation with the top plateau of the stone
  /// below, so it lands flat on it. Off by default: on the scanned protocol
  /// it builds leaning towers (the yaw is always turned so that the stone's
  /// long axis lies along the plateau's).
  int align_to_top = 0;
  /// Restarts (of `restarts`) on a stack that start from the seating search's
  /// poses (planning/seating.h: the stone's underside fitted to the top it
  /// lands on) instead of random ones; the rest stay random. Off (0) by
  /// default: on 22 twin-protocol draws (4 of 4 stones) 4 seated restarts
  /// built 13 complete towers instead of 12, at 3× the search time.
  int seat_restarts = 0;
  /// Bound of the tower search (PlanTower): at most this many placement
  /// searches per requested stone, backtracks included (1: greedy, never
  /// backtrack — the paper's loop).
  int max_searches_per_stone = 30;
  /// Before backing up, a step that found no feasible pose is searched again
  /// this many times with fresh random draws (0: back up at once).
  int retry_rounds = 6;
  /// When the bounded search ends without a complete tower, start it over
  /// from the base with a fresh seed this many more times (each with the
  /// full bound); the deepest tower of all is the result. On 22 draws of 4
  /// of 4 stones, 2 fresh starts built 16 towers instead of 12.
  int tower_restarts = 2;
  /// Placement robustness (Cairn's, not the paper's): each verified
  /// candidate is placed `robust_trials` more times in the model the way the
  /// robot will place it — its pose off by N(0, robust_position_sigma²) per
  /// axis and turned by N(0, robust_rotation_sigma²) per axis about its CoM,
  /// lowered until it touches, let go and settled (PlaceWithError) — and the
  /// step takes, among the first `robust_candidates` verified ones in cost
  /// order, the one with the lowest cost + w_robust × (share of trials it
  /// failed) (one that passes every trial ends the comparison). 0 trials:
  /// the cheapest verified candidate, as the paper.
  int robust_trials = 6;
  int robust_candidates = 4;
  /// How much robustness weighs against the cost: the candidates compared are
  /// ranked by cost + w_robust × (share of trials failed). At 1 (robustness
  /// first) the scanned protocol lost a tower (9 of 11): the cheaper pose's
  /// flat top for the next stone still counts.
  double w_robust = 0.3;
  /// In the tower search, a step whose choice survives fewer trials than
  /// this is searched again with fresh draws (up to retry_rounds) and the
  /// most robust choice of its rounds is taken. At 6 (= robust_trials) every
  /// failed trial is a reason to look again: on the twin's protocol 9 of 11
  /// towers on seeds 1 and 4 instead of 8 and 6, at about twice the search
  /// time (docs/digital-twin.md).
  int robust_retry_below = 6;
  /// Complete towers the tower search compares (each from a fresh start) by
  /// `tower_rollouts` open-loop rollouts of the whole plan with the robot's
  /// error (TowerRollouts); the plan is the one that survives the most (one
  /// that survives all ends the comparison). 1: the first complete tower.
  int tower_candidates = 1;
  /// The last stone must still fit where the robot really leaves the one
  /// before it: when a tower is complete, the penultimate placement is made
  /// `last_fit_trials` more times in the model with the robot's error and
  /// the last stone is searched again on each stack it leaves; it fits when
  /// a pose is found that survives robust_retry_below of its own trials.
  /// While it fits fewer than all, the penultimate step is searched again
  /// with fresh draws, up to `last_fit_rounds` times, and the tower whose
  /// last stone fits most often is kept. 0 trials: off (the paper).
  int last_fit_trials = 0;
  int last_fit_rounds = 3;
  int tower_rollouts = 8;
  double robust_position_sigma = 0.002;                 ///< m, the robot's placement error
  double robust_rotation_sigma = 0.017453292519943295;  ///< rad (1°)
  /// A stone that was never scanned (stones::Stone::estimate) is placed in
  /// its robustness trials with this many times the robot's error: its
  /// shape, and with it where it bears and where its centre of mass is, are
  /// known only to the estimate's accuracy (volume within ~10 % in the
  /// median, its centroid within ~1 cm: docs/perception.md), so only poses
  /// that survive a wider scatter are kept for it — the larger safety margin.
  /// Its benefit is not measurable yet: with one stone unscanned, 1, 2 and 3
  /// completed 4, 3 and 4 of the 6 twin runs that used it (docs/digital-twin.md).
  double estimated_error_scale = 2.0;
  /// After a trial's placement settled, the stack is held this long (s) and
  /// no stone may move farther than `robust_creep` (m) or turn by
  /// verdict_max_rotation meanwhile: a stone still sliding a millimetre a
  /// second does not stand, however slowly it goes.
  double robust_hold_time = 0.5;
  double robust_creep = 0.005;
  /// Margin (Cairn's, issue 16): a verified candidate is refused when the
  /// stack it leaves, judged by rigid-block equilibrium (engine/analysis),
  /// carries a lateral load of less than this fraction of g in some
  /// horizontal direction ("low_load_factor"). 0.05 ≈ a 2.9° tilt table:
  /// a stack a gust, a bump of the robot or a stone's 2 mm misplacement does
  /// not topple, and an engine other than the planner's agrees it stands
  /// (docs/stability.md measures both). 0 turns the check off (the paper).
  double min_load_factor = 0.05;
  /// For a robot (issue 17): a gripper from above turns a stone about the
  /// vertical freely but tilts it little between the tray and the tower
  /// (grasps at most 35° from vertical at either end, engine/robot/grasp.h).
  /// When > 0 (rad), a candidate whose principal axis of largest inertia —
  /// vertical for a stone lying on its broad face, as stones lie in the
  /// tray — is tilted more than this from vertical is refused
  /// ("tilted_from_tray"). 0: any orientation (the paper; plans not meant
  /// for the arm).
  double max_tray_tilt = 0.0;
  double area_scale = 2.0e-3;    ///< m², area that gives an area term of 1
  double energy_scale = 1.0e-3;  ///< J, kinetic energy that gives an energy term of 1
  double distance_scale = 0.03;  ///< m, CoM distance that gives a distance term of 1
  double angle_scale = 0.35;     ///< rad, tilt that gives a normal term of 1

  // ---- search ----
  int restarts = 5;  ///< x, random initial orientations per stone
  /// With few stones left, each gets more restarts so that a step searches
  /// at least this many candidates (stones × restarts; 0: always `restarts`).
  /// The last stones of a tower otherwise get 5 or 10 tries on the narrowest
  /// tops, where most roll off.
  int min_candidates = 20;
  double min_support_area = 1e-5;  ///< A_min, m²: smaller support is infeasible
  double attraction_force = 10.0;  ///< F, N, pulls the stone along the thrust line
  /// Velocity damping of the candidate during the valid pose search
  /// (physics::World::SetDamping, linear and angular; 0 in the paper): a
  /// robot lowers a stone slowly, so it seats itself quasi-statically instead
  /// of bouncing off a narrow top it could rest on.
  double search_damping = 0.9;
  /// E_kin,stable, J: the stone must stay under this (stable_steps in a row,
  /// in contact) for its pose to be valid
  double stable_kinetic_energy = 1e-4;
  /// θ_init, rad: random tilt of the initial orientation (paper π/4; a stone
  /// tilted 45° lands on an end and topples off a 5 cm top, so 0.3 here)
  double initial_angle = 0.3;
  double friction = 0.6;     ///< μ stone–stone and stone–ground in the simulation
  double restitution = 0.0;  ///< stones barely bounce
  double clearance = 0.002;  ///< m, gap between the stack's top and the dropped stone's bottom
  double placement_spread =
      0.01;              ///< m, random horizontal offset of each restart's initial position
  int min_contacts = 3;  ///< contacts with the stack that end the valid pose search
  /// consecutive steps the stone must stay in contact and under
  /// stable_kinetic_energy to be valid (1: the paper's single check)
  int stable_steps = 8;
  int max_search_steps = 480;  ///< steps before the valid pose search gives up (no contact)
  int cost_steps = 10;         ///< steps with the stack mobile while gathering contacts
  double contact_merge_distance = 0.002;  ///< m, contact points closer than this are merged
  /// m, a collision vertex this close to the other stone's hull is part of
  /// the contact region: twice the collision margin (the hulls' resting
  /// gap) plus 0.5 mm.
  double contact_band = 0.0015;

  // ---- local descent (Eq. 4–7) ----
  double descent_position_step = 0.004;  ///< ε_r, m, length of a position step
  double descent_rotation_step = 0.05;   ///< ε_q, rad, angle of a rotation step
  double descent_z_const = 0.002;  ///< z_const, m, lift along the normal before the new search
  double descent_min_improvement = 0.01;   ///< γ: stop when the cost improves by less
  int descent_max_iterations = 8;          ///< hard cap on descent steps per restart
  double gradient_position_delta = 0.002;  ///< m, finite-difference step in position
  double gradient_rotation_delta = 0.03;   ///< rad, finite-difference step in rotation

  // ---- physics ----
  double time_step = 1.0 / 240.0;    ///< s, see physics::WorldOptions
  double collision_margin = 0.0005;  ///< m, see physics::WorldOptions

  // ---- settling and the stability verdict ----
  /// s, each proposed pose is simulated (all mobile) this long and refused
  /// when a stone moves past the verdict thresholds; 0 disables.
  double verify_duration = 3.0;
  int settle_steps = 240;         ///< steps to settle the stack after each accepted placement
  double verdict_duration = 3.0;  ///< s simulated for the stability verdict
  double verdict_max_displacement = 0.005;            ///< m
  double verdict_max_rotation = 0.03490658503988659;  ///< rad (2°)

  /// Table I of the paper (w, x, A_min, F = 100 N, E_kin,stable = 20 J,
  /// θ_init = π/4, μ = 0.1).
  static PlannerParameters Paper();
  /// Physically sensible for 10 cm, ~2 kg stones.
  static PlannerParameters Default();
  /// `name` is "paper" or "default". @throws InputError otherwise.
  static PlannerParameters Preset(const std::string& name);

  /// Sets one parameter by its JSON name (or the paper's aliases w1..w4, x,
  /// A_min, F, E_kin_stable, theta_init, mu) from text.
  /// @throws InputError naming the key for an unknown key or a bad value.
  void Set(const std::string& key, const std::string& value);

  /// Checks ranges (weights ≥ 0, counts ≥ 1, scales > 0 …).
  /// @throws InputError naming the first offending parameter.
  void Validate() const;
};

/// Every parameter as a JSON object (all fields, fixed key order).
nlohmann::json ParametersToJson(const PlannerParameters& parameters);

/// Applies the keys of `object` over `base`; a "preset" key first selects the
/// preset. `source` names the input in error messages.
/// @throws InputError for a non-object, an unknown key or a wrongly typed value.
PlannerParameters ParametersFromJson(const nlohmann::json& object, const PlannerParameters& base,
                                     const std::string& source);

/// Reads a parameter file (a JSON object of parameter names) over `base`.
/// @throws InputError naming the file when it cannot be read or is malformed.
PlannerParameters ReadParametersFile(const std::string& path, const PlannerParameters& base);

/// Names of all parameters, in JSON order.
std::vector<std::string> ParameterNames();

}  // namespace cairn::planning
