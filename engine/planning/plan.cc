#include "engine/planning/plan.h"

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <tuple>
#include <utility>

#include "engine/core/atomic_file.h"
#include "engine/core/error.h"
#include "engine/core/json_text.h"

namespace cairn::planning {

using nlohmann::json;

namespace {

json Vec(const Eigen::Vector3d& v) {
  return json::array({v.x(), v.y(), v.z()});
}

// Readers that name the field and the file in their errors.
const json& Member(const json& object, const char* key, const std::string& where) {
  if (!object.is_object()) throw InputError(where + ": expected a JSON object");
  auto it = object.find(key);
  if (it == object.end()) throw InputError(where + ": missing '" + key + "'");
  return *it;
}

double Number(const json& object, const char* key, const std::string& where) {
  const json& value = Member(object, key, where);
  if (!value.is_number()) throw InputError(where + ": '" + key + "' must be a number");
  return value.get<double>();
}

long long Integer(const json& object, const char* key, const std::string& where) {
  const json& value = Member(object, key, where);
  if (!value.is_number_integer()) throw InputError(where + ": '" + key + "' must be an integer");
  return value.get<long long>();
}

// An optional {"trials": N, `counted`: k} member of a placement, 0 of 0 when
// absent (plans written before it have none); k must be in 0..N and N at
// least `min_trials`.
std::pair<int, int> TrialCount(const json& placement, const char* key, const char* counted,
                               int min_trials, const std::string& where) {
  if (!placement.contains(key)) return {0, 0};
  const std::string w = where + "." + key;
  const json& object = Member(placement, key, where);
  const long long trials = Integer(object, "trials", w);
  const long long count = Integer(object, counted, w);
  if (trials < min_trials || trials > 1000000 || count < 0 || count > trials) {
    throw InputError(w + ": '" + counted + "' must be in 0..trials" +
                     (min_trials > 0 ? " and trials at least " + std::to_string(min_trials) : ""));
  }
  return {static_cast<int>(trials), static_cast<int>(count)};
}

std::string Text(const json& object, const char* key, const std::string& where) {
  const json& value = Member(object, key, where);
  if (!value.is_string()) throw InputError(where + ": '" + key + "' must be a string");
  return value.get<std::string>();
}

bool Boolean(const json& object, const char* key, const std::string& where) {
  const json& value = Member(object, key, where);
  if (!value.is_boolean()) throw InputError(where + ": '" + key + "' must be true or false");
  return value.get<bool>();
}

Eigen::Vector3d VecFrom(const json& value, const std::string& where) {
  if (!value.is_array() || value.size() != 3 || !value[0].is_number() || !value[1].is_number() ||
      !value[2].is_number()) {
    throw InputError(where + ": expected [x, y, z]");
  }
  return {value[0].get<double>(), value[1].get<double>(), value[2].get<double>()};
}

const json& ArrayMember(const json& object, const char* key, const std::string& where) {
  const json& value = Member(object, key, where);
  if (!value.is_array()) throw InputError(where + ": '" + key + "' must be an array");
  return value;
}

}  // namespace

json CostToJson(const CostBreakdown& c) {
  return json{{"total", c.total},
              {"terms",
               {{"area", c.area_term},
                {"energy", c.energy_term},
                {"distance", c.distance_term},
                {"normal", c.normal_term},
                {"mass", c.mass_term},
                {"top", c.top_term}}},
              {"raw",
               {{"support_area_m2", c.support_area},
                {"kinetic_energy_j", c.kinetic_energy},
                {"com_distance_m", c.com_distance},
                {"normal_tilt_rad", c.normal_tilt},
                {"top_area_m2", c.top_area},
                {"top_tilt_rad", c.top_tilt},
                {"top_offset_m", c.top_offset}}}};
}

CostBreakdown CostFromJson(const json& j, const std::string& where) {
  CostBreakdown c;
  c.total = Number(j, "total", where);
  const json& terms = Member(j, "terms", where);
  const std::string tw = where + ".terms";
  c.area_term = Number(terms, "area", tw);
  c.energy_term = Number(terms, "energy", tw);
  c.distance_term = Number(terms, "distance", tw);
  c.normal_term = Number(terms, "normal", tw);
  c.mass_term = Number(terms, "mass", tw);
  if (terms.contains("top")) c.top_term = Number(terms, "top", tw);
  const json& raw = Member(j, "raw", where);
  const std::string rw = where + ".raw";
  c.support_area = Number(raw, "support_area_m2", rw);
  c.kinetic_energy = Number(raw, "kinetic_energy_j", rw);
  c.com_distance = Number(raw, "com_distance_m", rw);
  c.normal_tilt = Number(raw, "normal_tilt_rad", rw);
  if (raw.contains("top_area_m2")) c.top_area = Number(raw, "top_area_m2", rw);
  if (raw.contains("top_tilt_rad")) c.top_tilt = Number(raw, "top_tilt_rad", rw);
  if (raw.contains("top_offset_m")) c.top_offset = Number(raw, "top_offset_m", rw);
  return c;
}

json SupportToJson(const geometry::SupportPolygon& s) {
  json points = json::array();
  for (const auto& p : s.points) points.push_back(Vec(p));
  return json{{"points", points},
              {"area_m2", s.area},
              {"normal", Vec(s.normal)},
              {"centroid", Vec(s.centroid)},
              {"contact_count", s.contact_count}};
}

geometry::SupportPolygon SupportFromJson(const json& j, const std::string& where) {
  geometry::SupportPolygon s;
  const json& points = ArrayMember(j, "points", where);
  for (size_t i = 0; i < points.size(); ++i) {
    s.points.push_back(VecFrom(points[i], where + ".points[" + std::to_string(i) + "]"));
  }
  s.area = Number(j, "area_m2", where);
  s.normal = VecFrom(Member(j, "normal", where), where + ".normal");
  s.centroid = VecFrom(Member(j, "centroid", where), where + ".centroid");
  s.contact_count = static_cast<int>(Integer(j, "contact_count", where));
  return s;
}

std::array<WeightedTerm, kCostTerms> WeightedTerms(const CostBreakdown& cost,
                                                   const PlannerParameters& parameters) {
  const auto term = [](const char* name, double value, double weight) {
    return WeightedTerm{name, value, weight, weight * value};
  };
  return {term("area", cost.area_term, parameters.w_area),
          term("energy", cost.energy_term, parameters.w_energy),
          term("distance", cost.distance_term, parameters.w_distance),
          term("normal", cost.normal_term, parameters.w_normal),
          term("mass", cost.mass_term, parameters.w_mass),
          term("top", cost.top_term, parameters.w_top)};
}

double WeightedTotal(const CostBreakdown& cost, const PlannerParameters& parameters) {
  double total = 0.0;
  for (const WeightedTerm& term : WeightedTerms(cost, parameters)) total += term.weighted;
  return total;
}

const char* ToString(PlacementStatus status) {
  switch (status) {
    case PlacementStatus::kProposed:
      return "proposed";
    case PlacementStatus::kAccepted:
      return "accepted";
    case PlacementStatus::kLocked:
      return "locked";
    case PlacementStatus::kExecuted:
      return "executed";
    case PlacementStatus::kFailed:
      return "failed";
  }
  return "proposed";
}

PlacementStatus PlacementStatusFromString(const std::string& text) {
  for (PlacementStatus s :
       {PlacementStatus::kProposed, PlacementStatus::kAccepted, PlacementStatus::kLocked,
        PlacementStatus::kExecuted, PlacementStatus::kFailed}) {
    if (text == ToString(s)) return s;
  }
  throw InputError("placement status '" + text +
                   "': unknown (proposed, accepted, locked, executed, failed)");
}

json PoseToJson(const Eigen::Isometry3d& pose) {
  Eigen::Quaterniond q(pose.rotation());
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  return json{{"position", Vec(pose.translation())},
              {"quaternion", json::array({q.w(), q.x(), q.y(), q.z()})}};
}

Eigen::Isometry3d PoseFromJson(const json& j, const std::string& where) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = VecFrom(Member(j, "position", where), where + ".position");
  const json& q = Member(j, "quaternion", where);
  if (!q.is_array() || q.size() != 4)
    throw InputError(where + ".quaternion: expected [w, x, y, z]");
  for (const auto& c : q) {
    if (!c.is_number()) throw InputError(where + ".quaternion: expected [w, x, y, z]");
  }
  Eigen::Quaterniond quat(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(),
                          q[3].get<double>());
  if (!(quat.norm() > 1e-9)) throw InputError(where + ".quaternion: zero quaternion");
  pose.linear() = quat.normalized().toRotationMatrix();
  return pose;
}

namespace {

json VerdictToJson(const StabilityVerdict& verdict) {
  json stones = json::array();
  for (const StoneStability& s : verdict.stones) {
    stones.push_back({{"stone_id", s.stone_id},
                      {"max_displacement_m", s.max_displacement},
                      {"max_rotation_rad", s.max_rotation},
                      {"stands", s.stands}});
  }
  return {
      {"evaluated", verdict.evaluated},           {"stands", verdict.stands},
      {"duration_s", verdict.duration},           {"max_displacement_m", verdict.max_displacement},
      {"max_rotation_rad", verdict.max_rotation}, {"stones", stones}};
}

StabilityVerdict VerdictFromJson(const json& j, const std::string& where) {
  StabilityVerdict verdict;
  verdict.evaluated = Boolean(j, "evaluated", where);
  verdict.stands = Boolean(j, "stands", where);
  verdict.duration = Number(j, "duration_s", where);
  verdict.max_displacement = Number(j, "max_displacement_m", where);
  verdict.max_rotation = Number(j, "max_rotation_rad", where);
  const json& stones = ArrayMember(j, "stones", where);
  for (size_t i = 0; i < stones.size(); ++i) {
    const std::string w = where + ".stones[" + std::to_string(i) + "]";
    StoneStability s;
    s.stone_id = Text(stones[i], "stone_id", w);
    s.max_displacement = Number(stones[i], "max_displacement_m", w);
    s.max_rotation = Number(stones[i], "max_rotation_rad", w);
    s.stands = Boolean(stones[i], "stands", w);
    verdict.stones.push_back(s);
  }
  return verdict;
}

// A margin that may be undefined: NaN is written as null and read back.
json Margin(double value) {
  return std::isfinite(value) ? json(value) : json(nullptr);
}
double MarginFrom(const json& object, const char* key, const std::string& where) {
  if (object.is_object() && object.contains(key) && object[key].is_null()) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  return Number(object, key, where);
}

json EquilibriumToJson(const EquilibriumVerdict& verdict) {
  json interfaces = json::array();
  for (const InterfaceMargin& i : verdict.interfaces) {
    interfaces.push_back({{"lower", i.lower},
                          {"upper", i.upper},
                          {"area_m2", i.area},
                          {"com_margin_m", Margin(i.com_margin)}});
  }
  json levels = json::array();
  for (const LevelMargin& l : verdict.levels) {
    levels.push_back({{"stone_id", l.stone_id},
                      {"min_com_margin_m", Margin(l.min_com_margin)},
                      {"level_load_factor", Margin(l.level_load_factor)},
                      {"holds", l.holds}});
  }
  return {{"feasible", verdict.feasible},
          {"load_factor", verdict.load_factor},
          {"load_azimuth_rad", verdict.load_azimuth},
          {"tilt_angle_rad", verdict.tilt_angle},
          {"median_load_factor", verdict.median_load_factor},
          {"failure", verdict.failure},
          {"weakest_level", verdict.weakest_level},
          {"interfaces", interfaces},
          {"levels", levels}};
}

EquilibriumVerdict EquilibriumFromJson(const json& j, const std::string& where) {
  EquilibriumVerdict verdict;
  verdict.evaluated = true;
  verdict.feasible = Boolean(j, "feasible", where);
  verdict.load_factor = Number(j, "load_factor", where);
  verdict.load_azimuth = Number(j, "load_azimuth_rad", where);
  verdict.tilt_angle = Number(j, "tilt_angle_rad", where);
  verdict.median_load_factor = Number(j, "median_load_factor", where);
  verdict.failure = Text(j, "failure", where);
  const json& interfaces = ArrayMember(j, "interfaces", where);
  for (size_t i = 0; i < interfaces.size(); ++i) {
    const std::string w = where + ".interfaces[" + std::to_string(i) + "]";
    InterfaceMargin m;
    m.lower = Text(interfaces[i], "lower", w);
    m.upper = Text(interfaces[i], "upper", w);
    m.area = Number(interfaces[i], "area_m2", w);
    m.com_margin = MarginFrom(interfaces[i], "com_margin_m", w);
    verdict.interfaces.push_back(m);
  }
  const json& levels = ArrayMember(j, "levels", where);
  for (size_t i = 0; i < levels.size(); ++i) {
    const std::string w = where + ".levels[" + std::to_string(i) + "]";
    LevelMargin l;
    l.stone_id = Text(levels[i], "stone_id", w);
    l.min_com_margin = MarginFrom(levels[i], "min_com_margin_m", w);
    l.level_load_factor = MarginFrom(levels[i], "level_load_factor", w);
    l.holds = Boolean(levels[i], "holds", w);
    verdict.levels.push_back(l);
  }
  const long long weakest = Integer(j, "weakest_level", where);
  if (weakest < -1 || weakest >= static_cast<long long>(verdict.levels.size())) {
    throw InputError(where + ": 'weakest_level' must be -1 or a level index");
  }
  verdict.weakest_level = static_cast<int>(weakest);
  return verdict;
}

}  // namespace

bool StandsByEveryJudge(const Plan& plan) {
  return plan.stability.evaluated && plan.stability.stands &&
         (!plan.mujoco_stability.evaluated || plan.mujoco_stability.stands) &&
         (!plan.equilibrium.evaluated || plan.equilibrium.feasible);
}

json PlanToJson(const Plan& plan) {
  json stones = json::array();
  for (const PlanStone& s : plan.stones) {
    stones.push_back({{"id", s.id},
                      {"mesh_file", s.mesh_file},
                      {"unit_scale", s.unit_scale},
                      {"mass_kg", s.mass},
                      {"friction", s.friction}});
  }
  json placements = json::array();
  for (const Placement& p : plan.placements) {
    json candidates{{"tried", p.candidates.tried},
                    {"valid", p.candidates.valid},
                    {"rejections", json::object()}};
    for (const auto& [reason, count] : p.candidates.rejections) {
      candidates["rejections"][reason] = count;
    }
    json placement{{"step", p.step},
                   {"stone_id", p.stone_id},
                   {"status", ToString(p.status)},
                   {"pose", PoseToJson(p.pose)},
                   {"settled_pose", PoseToJson(p.settled_pose)},
                   {"supported_by", p.supported_by},
                   {"restart", p.restart},
                   {"cost", CostToJson(p.cost)},
                   {"support_polygon", SupportToJson(p.support)},
                   {"center_of_mass", Vec(p.center_of_mass)},
                   {"contact_count", p.contact_count},
                   {"robustness", {{"trials", p.robust_trials}, {"survived", p.robust_passed}}},
                   {"candidates", candidates},
                   {"simulation_steps", p.simulation_steps}};
    if (!p.rests_on.empty()) placement["rests_on"] = p.rests_on;
    if (p.course >= 0) placement["course"] = p.course;
    if (p.last_fit_trials > 0) {
      placement["last_stone_fit"] = {{"trials", p.last_fit_trials}, {"fitted", p.last_fit_passed}};
    }
    if (plan.record_timing) placement["time_s"] = p.time_s;
    placements.push_back(placement);
  }
  json stability = VerdictToJson(plan.stability);
  if (plan.mujoco_stability.evaluated) stability["mujoco"] = VerdictToJson(plan.mujoco_stability);
  if (plan.equilibrium.evaluated) stability["equilibrium"] = EquilibriumToJson(plan.equilibrium);
  json document{{"schema", kPlanSchema},
                {"library", plan.library},
                {"seed", plan.seed},
                {"requested_count", plan.requested_count},
                {"backtracks", plan.backtracks},
                {"tower_restarts", plan.tower_restarts},
                {"rollouts", {{"runs", plan.rollouts}, {"survived", plan.rollouts_survived}}},
                {"outcome", plan.outcome},
                {"parameters", ParametersToJson(plan.parameters)},
                {"stones", stones},
                {"placements", placements},
                {"stability", stability}};
  if (plan.structure.kind == "wall") {
    document["structure"] = {{"kind", plan.structure.kind},
                             {"length_m", plan.structure.length},
                             {"thickness_m", plan.structure.thickness},
                             {"courses", plan.structure.courses}};
  } else if (plan.structure.kind == "cairn") {
    document["structure"] = {{"kind", plan.structure.kind},
                             {"base", plan.structure.base},
                             {"courses", plan.structure.courses}};
  }
  return document;
}

void CheckStructureKind(const std::string& kind, const std::string& where) {
  if (kind != "tower" && kind != "wall" && kind != "cairn")
    throw InputError(where + ": structure '" + kind + "' is not one of tower, wall, cairn");
}

Plan PlanFromJson(const json& j, const std::string& source) {
  if (!j.is_object()) throw InputError(source + ": a plan must be a JSON object");
  const std::string schema = Text(j, "schema", source);
  if (schema != kPlanSchema) {
    throw InputError(source + ": schema '" + schema + "' is not " + kPlanSchema);
  }
  Plan plan;
  plan.library = Text(j, "library", source);
  const json& seed = Member(j, "seed", source);
  if (!seed.is_number_unsigned() && !(seed.is_number_integer() && seed.get<long long>() >= 0)) {
    throw InputError(source + ": 'seed' must be a non-negative integer");
  }
  plan.seed = seed.get<unsigned long long>();
  plan.requested_count = static_cast<int>(Integer(j, "requested_count", source));
  plan.outcome = Text(j, "outcome", source);
  if (j.contains("backtracks")) {
    plan.backtracks = static_cast<int>(Integer(j, "backtracks", source));
  }
  if (j.contains("rollouts")) {  // optional: plans before it have none
    const json& rj = Member(j, "rollouts", source);
    plan.rollouts = static_cast<int>(Integer(rj, "runs", source + ".rollouts"));
    plan.rollouts_survived = static_cast<int>(Integer(rj, "survived", source + ".rollouts"));
  }
  if (j.contains("tower_restarts")) {
    plan.tower_restarts = static_cast<int>(Integer(j, "tower_restarts", source));
  }
  if (j.contains("structure")) {  // optional: towers before it have none
    const json& st = Member(j, "structure", source);
    const std::string where = source + ": structure";
    if (!st.is_object()) throw InputError(where + " must be an object");
    plan.structure.kind = Text(st, "kind", where);
    CheckStructureKind(plan.structure.kind, where);
    if (plan.structure.kind == "wall") {
      plan.structure.length = Number(st, "length_m", where);
      plan.structure.thickness = Number(st, "thickness_m", where);
    } else if (plan.structure.kind == "cairn") {
      plan.structure.base = static_cast<int>(Integer(st, "base", where));
    }
    plan.structure.courses = static_cast<int>(Integer(st, "courses", where));
  }
  plan.parameters = ParametersFromJson(Member(j, "parameters", source),
                                       PlannerParameters::Default(), source + ": parameters");
  const json& stones = ArrayMember(j, "stones", source);
  for (size_t i = 0; i < stones.size(); ++i) {
    const std::string where = source + ": stones[" + std::to_string(i) + "]";
    PlanStone s;
    s.id = Text(stones[i], "id", where);
    s.mesh_file = Text(stones[i], "mesh_file", where);
    s.unit_scale = Number(stones[i], "unit_scale", where);
    s.mass = Number(stones[i], "mass_kg", where);
    s.friction = Number(stones[i], "friction", where);
    plan.stones.push_back(s);
  }
  const json& placements = ArrayMember(j, "placements", source);
  bool any_timing = false;
  for (size_t i = 0; i < placements.size(); ++i) {
    const std::string where = source + ": placements[" + std::to_string(i) + "]";
    const json& pj = placements[i];
    Placement p;
    p.step = static_cast<int>(Integer(pj, "step", where));
    p.stone_id = Text(pj, "stone_id", where);
    try {
      p.status = PlacementStatusFromString(Text(pj, "status", where));
    } catch (const InputError& error) {
      throw InputError(where + ": " + error.what());
    }
    p.pose = PoseFromJson(Member(pj, "pose", where), where + ".pose");
    p.settled_pose = PoseFromJson(Member(pj, "settled_pose", where), where + ".settled_pose");
    p.supported_by = Text(pj, "supported_by", where);
    p.restart = static_cast<int>(Integer(pj, "restart", where));
    if (pj.contains("rests_on")) {
      const json& rj = ArrayMember(pj, "rests_on", where);
      for (const json& id : rj) {
        if (!id.is_string() || id.get<std::string>().empty())
          throw InputError(where + ": 'rests_on' must list stone ids and \"ground\"");
        p.rests_on.push_back(id.get<std::string>());
      }
    }
    if (pj.contains("course")) p.course = static_cast<int>(Integer(pj, "course", where));
    p.cost = CostFromJson(Member(pj, "cost", where), where + ".cost");
    p.support = SupportFromJson(Member(pj, "support_polygon", where), where + ".support_polygon");
    p.center_of_mass = VecFrom(Member(pj, "center_of_mass", where), where + ".center_of_mass");
    p.contact_count = static_cast<int>(Integer(pj, "contact_count", where));
    std::tie(p.robust_trials, p.robust_passed) = TrialCount(pj, "robustness", "survived", 0, where);
    std::tie(p.last_fit_trials, p.last_fit_passed) =
        TrialCount(pj, "last_stone_fit", "fitted", 1, where);
    const json& cj = Member(pj, "candidates", where);
    const std::string cw = where + ".candidates";
    p.candidates.tried = static_cast<int>(Integer(cj, "tried", cw));
    p.candidates.valid = static_cast<int>(Integer(cj, "valid", cw));
    const json& rejections = Member(cj, "rejections", cw);
    if (!rejections.is_object()) throw InputError(cw + ": 'rejections' must be an object");
    for (auto it = rejections.begin(); it != rejections.end(); ++it) {
      if (!it->is_number_integer()) throw InputError(cw + ".rejections: counts must be integers");
      p.candidates.rejections[it.key()] = it->get<int>();
    }
    p.simulation_steps = Integer(pj, "simulation_steps", where);
    if (pj.contains("time_s")) {
      p.time_s = Number(pj, "time_s", where);
      any_timing = true;
    }
    plan.placements.push_back(p);
  }
  plan.record_timing = any_timing || placements.empty();
  const json& sj = Member(j, "stability", source);
  const std::string sw = source + ": stability";
  plan.stability = VerdictFromJson(sj, sw);
  // Optional: plans made before issue 16 carry Bullet's verdict only.
  if (sj.contains("mujoco")) plan.mujoco_stability = VerdictFromJson(sj["mujoco"], sw + ".mujoco");
  if (sj.contains("equilibrium")) {
    plan.equilibrium = EquilibriumFromJson(sj["equilibrium"], sw + ".equilibrium");
    if (plan.equilibrium.levels.size() != plan.placements.size()) {
      throw InputError(sw + ".equilibrium: " + std::to_string(plan.equilibrium.levels.size()) +
                       " levels for " + std::to_string(plan.placements.size()) + " placements");
    }
  }
  return plan;
}

Plan ReadPlan(const std::filesystem::path& path) {
  const std::string source = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(source + ": cannot read plan file");
  std::stringstream text;
  text << in.rdbuf();
  return PlanFromJson(ParseJson(text.str(), source), source);
}

void WritePlan(const Plan& plan, const std::filesystem::path& path) {
  WriteFileAtomically(path, PlanToJson(plan).dump(2) + "\n");
}

}  // namespace cairn::planning
