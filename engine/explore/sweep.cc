#include "engine/explore/sweep.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

#include "engine/core/atomic_file.h"
#include "engine/core/error.h"
#include "engine/core/json_text.h"
#include "engine/core/text.h"
#include "engine/execution/pose_noise.h"
#include "engine/stones/stone_library.h"

namespace cairn::explore {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Every message of the reader: "<spec>: <where>: <what>".
[[noreturn]] void Refuse(const fs::path& source, const std::string& where,
                         const std::string& what) {
  throw InputError(source.string() + ": " + where + ": " + what);
}

void OnlyKeys(const json& object, const std::set<std::string>& known, const fs::path& source,
              const std::string& where) {
  for (auto it = object.begin(); it != object.end(); ++it) {
    if (known.count(it.key()) == 0) {
      std::string list;
      for (const std::string& key : known) list += (list.empty() ? "" : ", ") + key;
      Refuse(source, where.empty() ? it.key() : where + "." + it.key(),
             "unknown key (known: " + list + ")");
    }
  }
}

int WholeField(const json& value, const fs::path& source, const std::string& where, int low,
               int high) {
  int number = 0;
  try {
    number = WholeNumber(value);
  } catch (const json::exception&) {
    Refuse(source, where, "must be a whole number, not " + DumpJson(value));
  }
  if (number < low || number > high) {
    Refuse(
        source, where,
        std::to_string(number) + " is not in " + std::to_string(low) + ".." + std::to_string(high));
  }
  return number;
}

// An axis is a list of values or, for numbers, {"from", "to", "count"}
// (evenly spaced, both ends included); never empty.
std::vector<json> AxisValues(const json& value, const fs::path& source, const std::string& where) {
  if (value.is_array()) {
    if (value.empty()) Refuse(source, where, "empty range: give at least one value");
    return {value.begin(), value.end()};
  }
  if (value.is_object()) {
    OnlyKeys(value, {"from", "to", "count"}, source, where);
    if (!value.contains("from") || !value.contains("count"))
      Refuse(source, where, "a range needs 'from' and 'count' (and 'to' unless count is 1)");
    const int count = WholeField(value["count"], source, where + ".count", 0, 100000);
    if (count == 0) Refuse(source, where, "empty range: count is 0");
    const json& from = value["from"];
    const json to = value.contains("to") ? value["to"] : from;
    if (!from.is_number() || !to.is_number())
      Refuse(source, where, "'from' and 'to' must be numbers");
    if (count > 1 && !value.contains("to"))
      Refuse(source, where, "a range of count > 1 needs 'to'");
    std::vector<json> values;
    const bool whole = from.is_number_integer() && to.is_number_integer();
    for (int i = 0; i < count; ++i) {
      const double t = count == 1 ? 0.0 : static_cast<double>(i) / (count - 1);
      const double v = from.get<double>() + t * (to.get<double>() - from.get<double>());
      if (whole && count > 1 && (to.get<long long>() - from.get<long long>()) % (count - 1) == 0) {
        values.emplace_back(static_cast<long long>(std::llround(v)));
      } else {
        values.emplace_back(v);
      }
    }
    return values;
  }
  return {value};  // a single value is an axis of one
}

// A parameter value as PlannerParameters::Set reads it: integers as
// integers, other numbers with all their digits.
std::string ValueText(const json& value, const fs::path& source, const std::string& where) {
  if (value.is_number_integer()) return std::to_string(value.get<long long>());
  if (value.is_number()) {
    char text[40];
    std::snprintf(text, sizeof text, "%.17g", value.get<double>());
    return text;
  }
  if (value.is_string()) return value.get<std::string>();
  Refuse(source, where, "must be a number, not " + DumpJson(value));
}

std::vector<StructureChoice> ReadStructures(const json& value, const fs::path& source) {
  std::vector<StructureChoice> structures;
  int i = 0;
  for (const json& item : AxisValues(value, source, "structures")) {
    const std::string where = "structures[" + std::to_string(i++) + "]";
    if (!item.is_object())
      Refuse(source, where, "must be an object like {\"kind\": \"tower\", \"stones\": 4}");
    OnlyKeys(item, {"kind", "stones"}, source, where);
    StructureChoice structure;
    if (item.contains("kind")) {
      if (!item["kind"].is_string()) Refuse(source, where + ".kind", "must be a string");
      structure.kind = item["kind"].get<std::string>();
    }
    if (structure.kind == "cairn" || structure.kind == "wall") {
      Refuse(source, where + ".kind",
             "'" + structure.kind +
                 "': Cairn plans single-file towers only so far (cairns and walls are not built "
                 "yet); use \"tower\"");
    }
    if (structure.kind != "tower")
      Refuse(source, where + ".kind", "'" + structure.kind + "' is not a structure (tower)");
    if (item.contains("stones"))
      structure.stones = WholeField(item["stones"], source, where + ".stones", 1, 1000);
    structures.push_back(structure);
  }
  return structures;
}

std::vector<PoolChoice> ReadPools(const json& value, const fs::path& source) {
  std::vector<PoolChoice> pools;
  int i = 0;
  for (const json& item : AxisValues(value, source, "pools")) {
    const std::string where = "pools[" + std::to_string(i++) + "]";
    if (!item.is_object())
      Refuse(source, where, "must be an object like {\"select\": \"random\", \"size\": 6}");
    OnlyKeys(item, {"select", "size", "ids"}, source, where);
    PoolChoice pool;
    if (item.contains("ids")) {
      pool.select = "ids";
      if (!item["ids"].is_array() || item["ids"].empty())
        Refuse(source, where + ".ids", "must be a non-empty list of stone ids");
      for (const json& id : item["ids"]) {
        if (!id.is_string()) Refuse(source, where + ".ids", "must be stone ids (strings)");
        pool.ids.push_back(id.get<std::string>());
      }
    }
    if (item.contains("select")) {
      if (!item["select"].is_string()) Refuse(source, where + ".select", "must be a string");
      const std::string select = item["select"].get<std::string>();
      if (select != "all" && select != "random" && select != "stackable" && select != "ids")
        Refuse(source, where + ".select", "'" + select + "' is not all, random, stackable or ids");
      if ((select == "ids") != (pool.select == "ids"))
        Refuse(source, where, "'ids' goes with select \"ids\" (or no select) only");
      pool.select = select;
    }
    if (pool.select == "random" || pool.select == "stackable") {
      if (!item.contains("size"))
        Refuse(source, where, "select '" + pool.select + "' needs a 'size'");
      pool.size = WholeField(item["size"], source, where + ".size", 1, 100000);
    } else if (item.contains("size")) {
      Refuse(source, where + ".size", "only random and stackable pools have a size");
    }
    pools.push_back(pool);
  }
  return pools;
}

std::vector<unsigned long long> ReadSeeds(const json& value, const fs::path& source) {
  std::vector<unsigned long long> seeds;
  if (value.is_object()) {  // {"from": F, "count": N}: F, F+1, …
    OnlyKeys(value, {"from", "count"}, source, "seeds");
    if (!value.contains("from") || !value.contains("count"))
      Refuse(source, "seeds", "a range of seeds needs 'from' and 'count'");
    const int from = WholeField(value["from"], source, "seeds.from", 0, 2000000000);
    const int count = WholeField(value["count"], source, "seeds.count", 0, 100000);
    if (count == 0) Refuse(source, "seeds", "empty range: count is 0");
    for (int i = 0; i < count; ++i) seeds.push_back(static_cast<unsigned long long>(from) + i);
    return seeds;
  }
  int i = 0;
  for (const json& item : AxisValues(value, source, "seeds")) {
    seeds.push_back(static_cast<unsigned long long>(
        WholeField(item, source, "seeds[" + std::to_string(i++) + "]", 0, 2000000000)));
  }
  return seeds;
}

TwinCheck ReadTwin(const json& value, const fs::path& source) {
  TwinCheck twin;
  if (value.is_boolean()) {
    twin.enabled = value.get<bool>();
    return twin;
  }
  if (!value.is_object())
    Refuse(source, "twin", "must be true, false or {\"runs\": R, \"noise\": …}");
  OnlyKeys(value, {"runs", "noise", "measure_noise"}, source, "twin");
  twin.enabled = true;
  if (value.contains("runs")) twin.runs = WholeField(value["runs"], source, "twin.runs", 1, 1000);
  for (const auto& [key, field] : {std::pair<const char*, std::string*>{"noise", &twin.noise},
                                   {"measure_noise", &twin.measure_noise}}) {
    if (!value.contains(key)) continue;
    if (!value[key].is_string())
      Refuse(source, std::string("twin.") + key, "must be a string like \"pos=2mm,rot=1deg\"");
    *field = value[key].get<std::string>();
    try {
      execution::ParsePoseNoise(*field);
    } catch (const InputError& error) {
      Refuse(source, std::string("twin.") + key, error.what());
    }
  }
  return twin;
}

}  // namespace

std::string PoolChoice::Describe() const {
  if (select == "ids") {
    std::string list;
    for (const std::string& id : ids) list += (list.empty() ? "" : ",") + id;
    return "ids " + list;
  }
  if (select == "all") return "all";
  return select + " " + std::to_string(size);
}

SweepSpec SweepSpecFromJson(const json& document, const fs::path& source) {
  if (!document.is_object()) Refuse(source, "the spec", "must be a JSON object");
  OnlyKeys(document,
           {"schema", "library", "unit", "structures", "pools", "presets", "parameters", "seeds",
            "variants", "twin", "thumbnail"},
           source, "");
  SweepSpec spec;
  spec.source = source;
  spec.document = document;
  if (!document.contains("schema") || document["schema"] != kSweepSchema)
    Refuse(source, "schema", std::string("must be \"") + kSweepSchema + "\"");
  if (!document.contains("library") || !document["library"].is_string() ||
      document["library"].get<std::string>().empty())
    Refuse(source, "library", "give the stone library's folder");
  const fs::path library = document["library"].get<std::string>();
  spec.library = library.is_absolute() ? library : source.parent_path() / library;
  if (document.contains("unit")) {
    if (!document["unit"].is_string()) Refuse(source, "unit", "must be a string (cm, mm, m)");
    spec.unit = document["unit"].get<std::string>();
  }
  spec.structures =
      ReadStructures(document.value("structures", json::array({json::object()})), source);
  spec.pools = ReadPools(document.value("pools", json::array({json{{"select", "all"}}})), source);

  int i = 0;
  for (const json& preset :
       AxisValues(document.value("presets", json::array({"default"})), source, "presets")) {
    const std::string where = "presets[" + std::to_string(i++) + "]";
    if (!preset.is_string()) Refuse(source, where, "must be a preset name");
    try {
      planning::PlannerParameters::Preset(preset.get<std::string>());
    } catch (const InputError& error) {
      Refuse(source, where, error.what());
    }
    spec.presets.push_back(preset.get<std::string>());
  }

  if (document.contains("parameters")) {
    const json& parameters = document["parameters"];
    if (!parameters.is_object())
      Refuse(source, "parameters", "must be an object of planner parameter: values");
    for (auto it = parameters.begin(); it != parameters.end(); ++it) {
      const std::string where = "parameters." + it.key();
      if (it.key() == "preset") Refuse(source, where, "sweep presets with \"presets\"");
      std::vector<std::string> values;
      for (const json& value : AxisValues(it.value(), source, where))
        values.push_back(ValueText(value, source, where));
      // Each value must be one the planner takes, with every preset.
      for (const std::string& preset : spec.presets) {
        for (const std::string& value : values) {
          planning::PlannerParameters check = planning::PlannerParameters::Preset(preset);
          try {
            check.Set(it.key(), value);
            check.Validate();
          } catch (const InputError& error) {
            const std::string what = error.what();
            if (what.find("': unknown") != std::string::npos)
              Refuse(source, where, "unknown planner parameter (docs/planner.md lists them)");
            Refuse(source, where, what + " (with preset " + preset + ")");
          }
        }
      }
      spec.parameters.emplace_back(it.key(), values);
    }
  }

  spec.seeds = ReadSeeds(document.value("seeds", json::array({1})), source);
  if (document.contains("variants")) {
    spec.variants = WholeField(document["variants"], source, "variants", 1, 1000);
    if (spec.variants > 1) {
      Refuse(source, "variants",
             std::to_string(spec.variants) +
                 ": a sweep task makes one plan (design variants of one request are `cairn plan "
                 "--variants K`); sweep 'seeds' for alternatives");
    }
  }
  if (document.contains("twin")) spec.twin = ReadTwin(document["twin"], source);
  if (document.contains("thumbnail")) {
    const json& thumbnail = document["thumbnail"];
    if (!thumbnail.is_object())
      Refuse(source, "thumbnail", "must be {\"width\": W, \"height\": H}");
    OnlyKeys(thumbnail, {"width", "height"}, source, "thumbnail");
    if (thumbnail.contains("width"))
      spec.thumbnail_width = WholeField(thumbnail["width"], source, "thumbnail.width", 64, 2048);
    if (thumbnail.contains("height"))
      spec.thumbnail_height = WholeField(thumbnail["height"], source, "thumbnail.height", 64, 2048);
  }
  return spec;
}

SweepSpec ReadSweepSpec(const fs::path& path) {
  if (!fs::is_regular_file(path)) throw InputError(path.string() + ": no such spec file");
  return SweepSpecFromJson(ParseJson(ReadFile(path), path.string()), path);
}

stones::StoneLibrary OpenSweepLibrary(const SweepSpec& spec) {
  stones::StoneLibrary library;
  try {
    library = stones::StoneLibrary::Open(spec.library, spec.unit);
  } catch (const InputError& error) {
    Refuse(spec.source, "library", error.what());
  }
  int usable = 0;
  for (const stones::Stone& stone : library.stones())
    if (stone.status != stones::StoneStatus::kRefused) ++usable;
  int most_stones = 0;
  for (const StructureChoice& structure : spec.structures)
    most_stones = std::max(most_stones, structure.stones);
  for (size_t i = 0; i < spec.pools.size(); ++i) {
    const PoolChoice& pool = spec.pools[i];
    const std::string where = "pools[" + std::to_string(i) + "]";
    for (const std::string& id : pool.ids) {
      try {
        if (library.Get(id).status == stones::StoneStatus::kRefused)
          Refuse(spec.source, where + ".ids", "stone '" + id + "' was refused by the library");
      } catch (const InputError& error) {
        if (std::string(error.what()).rfind(spec.source.string(), 0) == 0) throw;
        Refuse(spec.source, where + ".ids", error.what());
      }
    }
    const int size = pool.select == "ids"   ? static_cast<int>(pool.ids.size())
                     : pool.select == "all" ? usable
                                            : pool.size;
    if (size > usable) {
      Refuse(spec.source, where + ".size",
             std::to_string(size) + " stones, but " + spec.library.string() + " has " +
                 std::to_string(usable) + " usable");
    }
    if (most_stones > size) {
      Refuse(spec.source, where,
             "a pool of " + std::to_string(size) + " stones is too small for a structure of " +
                 std::to_string(most_stones));
    }
  }
  return library;
}

json ExploreTask::ToJson() const {
  json sets_json = json::object();
  for (const auto& [key, value] : sets) sets_json[key] = value;
  return json{{"id", id},
              {"index", index},
              {"structure", json{{"kind", structure.kind}, {"stones", structure.stones}}},
              {"pool", pool.Describe()},
              {"preset", preset},
              {"parameters", sets_json},
              {"seed", seed}};
}

planning::PlannerParameters ExploreTask::Parameters() const {
  planning::PlannerParameters parameters = planning::PlannerParameters::Preset(preset);
  for (const auto& [key, value] : sets) parameters.Set(key, value);
  parameters.Validate();
  return parameters;
}

std::vector<ExploreTask> ExpandTasks(const SweepSpec& spec) {
  // The parameter grid, the first parameter varying slowest.
  std::vector<std::vector<std::pair<std::string, std::string>>> grid{{}};
  for (const auto& [key, values] : spec.parameters) {
    std::vector<std::vector<std::pair<std::string, std::string>>> next;
    for (const auto& point : grid) {
      for (const std::string& value : values) {
        next.push_back(point);
        next.back().emplace_back(key, value);
      }
    }
    grid = std::move(next);
  }
  const size_t total = spec.structures.size() * spec.pools.size() * spec.presets.size() *
                       grid.size() * spec.seeds.size();
  const int digits = std::max(4, static_cast<int>(std::to_string(total - 1).size()));
  std::vector<ExploreTask> tasks;
  tasks.reserve(total);
  for (const StructureChoice& structure : spec.structures)
    for (const PoolChoice& pool : spec.pools)
      for (const std::string& preset : spec.presets)
        for (const auto& sets : grid)
          for (unsigned long long seed : spec.seeds) {
            ExploreTask task;
            task.index = static_cast<int>(tasks.size());
            char id[24];
            std::snprintf(id, sizeof id, "%0*d", digits, task.index);
            task.id = id;
            task.structure = structure;
            task.pool = pool;
            task.preset = preset;
            task.sets = sets;
            task.seed = seed;
            tasks.push_back(std::move(task));
          }
  return tasks;
}

Shard ParseShard(const std::string& text) {
  const auto slash = text.find('/');
  const auto index =
      slash == std::string::npos ? std::nullopt : ParseInteger(text.substr(0, slash));
  const auto count =
      slash == std::string::npos ? std::nullopt : ParseInteger(text.substr(slash + 1));
  if (!index || !count || *count < 1 || *index < 0 || *index >= *count || *count > 1000000)
    throw InputError("--shard '" + text + "': expected I/N with 0 <= I < N");
  return Shard{static_cast<int>(*index), static_cast<int>(*count)};
}

}  // namespace cairn::explore
