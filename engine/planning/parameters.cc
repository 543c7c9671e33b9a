#include "engine/planning/parameters.h"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "engine/core/error.h"
#include "engine/core/json_text.h"

namespace cairn::planning {

namespace {

// One row per parameter: its JSON name, an optional paper alias, and the
// member it sets. Keeps JSON, --set and validation in one place.
struct Field {
  const char* name;
  const char* alias;
  double PlannerParameters::*real = nullptr;
  int PlannerParameters::*integer = nullptr;
};

const std::vector<Field>& Fields() {
  using P = PlannerParameters;
  static const std::vector<Field> fields = {
      {"w_area", "w1", &P::w_area},
      {"w_energy", "w2", &P::w_energy},
      {"w_distance", "w3", &P::w_distance},
      {"w_normal", "w4", &P::w_normal},
      {"w_mass", nullptr, &P::w_mass},
      {"w_top", nullptr, &P::w_top},
      {"top_tilt_scale", nullptr, &P::top_tilt_scale},
      {"top_band", nullptr, &P::top_band},
      {"top_max_tilt", nullptr, &P::top_max_tilt},
      {"rest_orientations", nullptr, nullptr, &P::rest_orientations},
      {"align_to_top", nullptr, nullptr, &P::align_to_top},
      {"seat_restarts", nullptr, nullptr, &P::seat_restarts},
      {"max_searches_per_stone", nullptr, nullptr, &P::max_searches_per_stone},
      {"retry_rounds", nullptr, nullptr, &P::retry_rounds},
      {"tower_restarts", nullptr, nullptr, &P::tower_restarts},
      {"robust_trials", nullptr, nullptr, &P::robust_trials},
      {"robust_candidates", nullptr, nullptr, &P::robust_candidates},
      {"w_robust", nullptr, &P::w_robust},
      {"robust_retry_below", nullptr, nullptr, &P::robust_retry_below},
      {"tower_candidates", nullptr, nullptr, &P::tower_candidates},
      {"tower_rollouts", nullptr, nullptr, &P::tower_rollouts},
      {"last_fit_trials", nullptr, nullptr, &P::last_fit_trials},
      {"last_fit_rounds", nullptr, nullptr, &P::last_fit_rounds},
      {"robust_position_sigma", nullptr, &P::robust_position_sigma},
      {"robust_rotation_sigma", nullptr, &P::robust_rotation_sigma},
      {"estimated_error_scale", nullptr, &P::estimated_error_scale},
      {"robust_hold_time", nullptr, &P::robust_hold_time},
      {"robust_creep", nullptr, &P::robust_creep},
      {"min_load_factor", nullptr, &P::min_load_factor},
      {"max_tray_tilt", nullptr, &P::max_tray_tilt},
      {"area_scale", nullptr, &P::area_scale},
      {"energy_scale", nullptr, &P::energy_scale},
      {"distance_scale", nullptr, &P::distance_scale},
      {"angle_scale", nullptr, &P::angle_scale},
      {"restarts", "x", nullptr, &P::restarts},
      {"min_candidates", nullptr, nullptr, &P::min_candidates},
      {"min_support_area", "A_min", &P::min_support_area},
      {"attraction_force", "F", &P::attraction_force},
      {"search_damping", nullptr, &P::search_damping},
      {"stable_kinetic_energy", "E_kin_stable", &P::stable_kinetic_energy},
      {"initial_angle", "theta_init", &P::initial_angle},
      {"friction", "mu", &P::friction},
      {"restitution", nullptr, &P::restitution},
      {"clearance", nullptr, &P::clearance},
      {"placement_spread", nullptr, &P::placement_spread},
      {"min_contacts", nullptr, nullptr, &P::min_contacts},
      {"stable_steps", nullptr, nullptr, &P::stable_steps},
      {"max_search_steps", nullptr, nullptr, &P::max_search_steps},
      {"cost_steps", nullptr, nullptr, &P::cost_steps},
      {"contact_merge_distance", nullptr, &P::contact_merge_distance},
      {"contact_band", nullptr, &P::contact_band},
      {"descent_position_step", "epsilon_r", &P::descent_position_step},
      {"descent_rotation_step", "epsilon_q", &P::descent_rotation_step},
      {"descent_z_const", "z_const", &P::descent_z_const},
      {"descent_min_improvement", "gamma", &P::descent_min_improvement},
      {"descent_max_iterations", nullptr, nullptr, &P::descent_max_iterations},
      {"gradient_position_delta", nullptr, &P::gradient_position_delta},
      {"gradient_rotation_delta", nullptr, &P::gradient_rotation_delta},
      {"time_step", nullptr, &P::time_step},
      {"collision_margin", nullptr, &P::collision_margin},
      {"verify_duration", nullptr, &P::verify_duration},
      {"settle_steps", nullptr, nullptr, &P::settle_steps},
      {"verdict_duration", nullptr, &P::verdict_duration},
      {"verdict_max_displacement", nullptr, &P::verdict_max_displacement},
      {"verdict_max_rotation", nullptr, &P::verdict_max_rotation},
  };
  return fields;
}

const Field* FindField(const std::string& key) {
  for (const Field& field : Fields()) {
    if (key == field.name || (field.alias != nullptr && key == field.alias)) return &field;
  }
  return nullptr;
}

}  // namespace

PlannerParameters PlannerParameters::Default() {
  return PlannerParameters{};
}

PlannerParameters PlannerParameters::Paper() {
  PlannerParameters p;
  p.preset = "paper";
  p.w_area = 0.179;
  p.w_energy = 0.472;
  p.w_distance = 0.094;
  p.w_normal = 0.255;
  p.restarts = 5;
  p.min_support_area = 1e-5;
  p.attraction_force = 100.0;
  p.stable_kinetic_energy = 20.0;
  p.initial_angle = M_PI / 4.0;
  p.friction = 0.1;
  p.stable_steps = 1;
  p.w_mass = 0.0;
  p.w_top = 0.0;
  p.rest_orientations = 1;
  p.align_to_top = 0;
  p.seat_restarts = 0;
  p.search_damping = 0.0;
  p.max_searches_per_stone = 1;
  p.retry_rounds = 0;
  p.tower_restarts = 0;
  p.robust_trials = 0;
  p.min_candidates = 0;
  p.last_fit_trials = 0;
  p.min_load_factor = 0.0;
  return p;
}

PlannerParameters PlannerParameters::Preset(const std::string& name) {
  if (name == "paper") return Paper();
  if (name == "default") return Default();
  throw InputError("preset '" + name + "': unknown (use 'paper' or 'default')");
}

void PlannerParameters::Set(const std::string& key, const std::string& value) {
  if (key == "preset") {
    *this = Preset(value);
    return;
  }
  const Field* field = FindField(key);
  if (field == nullptr) throw InputError("parameter '" + key + "': unknown");
  const char* begin = value.c_str();
  char* end = nullptr;
  if (field->real != nullptr) {
    const double parsed = std::strtod(begin, &end);
    if (value.empty() || *end != '\0' || !std::isfinite(parsed)) {
      throw InputError("parameter '" + key + "': '" + value + "' is not a number");
    }
    this->*(field->real) = parsed;
  } else {
    const long parsed = std::strtol(begin, &end, 10);
    if (value.empty() || *end != '\0') {
      throw InputError("parameter '" + key + "': '" + value + "' is not an integer");
    }
    this->*(field->integer) = static_cast<int>(parsed);
  }
}

void PlannerParameters::Validate() const {
  auto require = [](bool ok, const char* name, const char* what) {
    if (!ok) throw InputError(std::string("parameter '") + name + "': " + what);
  };
  require(w_area >= 0, "w_area", "must be >= 0");
  require(w_energy >= 0, "w_energy", "must be >= 0");
  require(w_distance >= 0, "w_distance", "must be >= 0");
  require(w_normal >= 0, "w_normal", "must be >= 0");
  require(w_mass >= 0, "w_mass", "must be >= 0");
  require(w_top >= 0, "w_top", "must be >= 0");
  require(top_band > 0, "top_band", "must be > 0");
  require(top_tilt_scale > 0, "top_tilt_scale", "must be > 0");
  require(top_max_tilt >= 0 && top_max_tilt < M_PI / 2, "top_max_tilt", "must be in [0, pi/2)");
  require(search_damping >= 0 && search_damping <= 1, "search_damping", "must be in [0, 1]");
  require(max_searches_per_stone >= 1, "max_searches_per_stone", "must be >= 1");
  require(retry_rounds >= 0, "retry_rounds", "must be >= 0");
  require(tower_restarts >= 0, "tower_restarts", "must be >= 0");
  require(seat_restarts >= 0, "seat_restarts", "must be >= 0");
  require(robust_trials >= 0, "robust_trials", "must be >= 0");
  require(min_candidates >= 0, "min_candidates", "must be >= 0");
  require(tower_candidates >= 1, "tower_candidates", "must be >= 1");
  require(tower_rollouts >= 0, "tower_rollouts", "must be >= 0");
  require(last_fit_trials >= 0, "last_fit_trials", "must be >= 0");
  require(last_fit_rounds >= 0, "last_fit_rounds", "must be >= 0");
  require(robust_candidates >= 1, "robust_candidates", "must be >= 1");
  require(w_robust >= 0, "w_robust", "must be >= 0");
  require(robust_retry_below >= 0, "robust_retry_below", "must be >= 0");
  require(robust_position_sigma >= 0, "robust_position_sigma", "must be >= 0");
  require(robust_rotation_sigma >= 0, "robust_rotation_sigma", "must be >= 0");
  require(estimated_error_scale >= 1, "estimated_error_scale", "must be >= 1");
  require(robust_hold_time >= 0, "robust_hold_time", "must be >= 0");
  require(robust_creep > 0, "robust_creep", "must be > 0");
  require(min_load_factor >= 0 && min_load_factor <= 1, "min_load_factor", "must be in 0..1");
  require(max_tray_tilt >= 0 && max_tray_tilt <= M_PI, "max_tray_tilt", "must be in 0..pi");
  require(rest_orientations >= 1 && rest_orientations <= 6, "rest_orientations", "must be in 1..6");
  require(area_scale > 0, "area_scale", "must be > 0");
  require(energy_scale > 0, "energy_scale", "must be > 0");
  require(distance_scale > 0, "distance_scale", "must be > 0");
  require(angle_scale > 0, "angle_scale", "must be > 0");
  require(restarts >= 1, "restarts", "must be >= 1");
  require(min_support_area >= 0, "min_support_area", "must be >= 0");
  require(attraction_force >= 0, "attraction_force", "must be >= 0");
  require(stable_kinetic_energy > 0, "stable_kinetic_energy", "must be > 0");
  require(initial_angle >= 0 && initial_angle <= M_PI, "initial_angle", "must be in [0, pi]");
  require(friction >= 0, "friction", "must be >= 0");
  require(restitution >= 0 && restitution <= 1, "restitution", "must be in [0, 1]");
  require(clearance >= 0, "clearance", "must be >= 0");
  require(placement_spread >= 0, "placement_spread", "must be >= 0");
  require(min_contacts >= 1, "min_contacts", "must be >= 1");
  require(stable_steps >= 1, "stable_steps", "must be >= 1");
  require(max_search_steps >= 1, "max_search_steps", "must be >= 1");
  require(cost_steps >= 1, "cost_steps", "must be >= 1");
  require(contact_merge_distance >= 0, "contact_merge_distance", "must be >= 0");
  require(contact_band >= 0, "contact_band", "must be >= 0");
  require(descent_position_step >= 0, "descent_position_step", "must be >= 0");
  require(descent_rotation_step >= 0, "descent_rotation_step", "must be >= 0");
  require(descent_z_const >= 0, "descent_z_const", "must be >= 0");
  require(descent_min_improvement >= 0, "descent_min_improvement", "must be >= 0");
  require(descent_max_iterations >= 0, "descent_max_iterations", "must be >= 0");
  require(gradient_position_delta > 0, "gradient_position_delta", "must be > 0");
  require(gradient_rotation_delta > 0, "gradient_rotation_delta", "must be > 0");
  require(time_step > 0 && time_step <= 0.02, "time_step", "must be in (0, 0.02] s");
  require(collision_margin > 0 && collision_margin <= 0.01, "collision_margin",
          "must be in (0, 0.01] m");
  require(verify_duration >= 0, "verify_duration", "must be >= 0");
  require(settle_steps >= 0, "settle_steps", "must be >= 0");
  require(verdict_duration > 0, "verdict_duration", "must be > 0");
  require(verdict_max_displacement > 0, "verdict_max_displacement", "must be > 0");
  require(verdict_max_rotation > 0, "verdict_max_rotation", "must be > 0");
}

nlohmann::json ParametersToJson(const PlannerParameters& parameters) {
  // nlohmann::json objects sort keys, which keeps the output byte-stable.
  nlohmann::json out = nlohmann::json::object();
  out["preset"] = parameters.preset;
  for (const Field& field : Fields()) {
    if (field.real != nullptr) {
      out[field.name] = parameters.*(field.real);
    } else {
      out[field.name] = parameters.*(field.integer);
    }
  }
  return out;
}

PlannerParameters ParametersFromJson(const nlohmann::json& object, const PlannerParameters& base,
                                     const std::string& source) {
  if (!object.is_object()) throw InputError(source + ": parameters must be a JSON object");
  PlannerParameters p = base;
  if (auto it = object.find("preset"); it != object.end()) {
    if (!it->is_string()) throw InputError(source + ": 'preset' must be a string");
    try {
      p = PlannerParameters::Preset(it->get<std::string>());
    } catch (const InputError& error) {
      throw InputError(source + ": " + error.what());
    }
  }
  for (auto it = object.begin(); it != object.end(); ++it) {
    if (it.key() == "preset") continue;
    const Field* field = FindField(it.key());
    if (field == nullptr) throw InputError(source + ": unknown parameter '" + it.key() + "'");
    if (field->real != nullptr) {
      if (!it->is_number()) throw InputError(source + ": '" + it.key() + "' must be a number");
      p.*(field->real) = it->get<double>();
    } else {
      if (!it->is_number_integer()) {
        throw InputError(source + ": '" + it.key() + "' must be an integer");
      }
      p.*(field->integer) = it->get<int>();
    }
  }
  try {
    p.Validate();
  } catch (const InputError& error) {
    throw InputError(source + ": " + error.what());
  }
  return p;
}

PlannerParameters ReadParametersFile(const std::string& path, const PlannerParameters& base) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot read parameter file");
  std::stringstream text;
  text << in.rdbuf();
  return ParametersFromJson(ParseJson(text.str(), path), base, path);
}

std::vector<std::string> ParameterNames() {
  std::vector<std::string> names{"preset"};
  for (const Field& field : Fields()) names.emplace_back(field.name);
  return names;
}

}  // namespace cairn::planning
