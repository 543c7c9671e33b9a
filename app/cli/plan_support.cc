#include "app/cli/plan_support.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <sstream>

#include "engine/core/error.h"
#include "engine/planning/tower_planner.h"

namespace cairn::cli {

std::vector<std::string> FirstStoneIds(const std::string& dir, int count) {
  namespace fs = std::filesystem;
  std::error_code error;
  if (!fs::is_directory(dir, error)) throw InputError("library '" + dir + "': no such folder");
  std::vector<std::string> ids;
  if (fs::is_regular_file(fs::path(dir) / "manifest.json", error)) {
    const stones::StoneLibrary library = stones::StoneLibrary::Load(dir);
    for (const auto& stone : library.stones()) {
      if (stone.status != stones::StoneStatus::kRefused) ids.push_back(stone.id);
    }
  } else {
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(dir, error)) {
      if (entry.is_regular_file() && stones::IsMeshFile(entry.path()))
        files.push_back(entry.path());
    }
    std::sort(files.begin(), files.end());
    for (const auto& f : files) ids.push_back(f.stem().string());
  }
  if (static_cast<int>(ids.size()) > count) ids.resize(static_cast<size_t>(count));
  return ids;
}

LoadedPool LoadPool(const std::string& dir, const std::string& pool_csv, const std::string& unit) {
  namespace fs = std::filesystem;
  std::error_code error;
  if (!fs::is_directory(dir, error)) throw InputError("library '" + dir + "': no such folder");
  LoadedPool loaded;
  if (!fs::is_regular_file(fs::path(dir) / "manifest.json", error) && !pool_csv.empty()) {
    // A bare folder and a pool: import only the pool's files (id = file stem).
    stones::ImportOptions options;
    options.unit = unit;
    std::vector<stones::Stone> picked;
    std::stringstream list(pool_csv);
    std::string id;
    while (std::getline(list, id, ',')) {
      if (id.empty()) continue;
      fs::path found;
      for (const auto& entry : fs::directory_iterator(dir, error)) {
        if (entry.path().stem() == id && stones::IsMeshFile(entry.path())) found = entry.path();
      }
      if (found.empty()) throw InputError("unknown stone id '" + id + "' in library " + dir);
      bool twice = false;
      for (const auto& s : picked) twice = twice || s.id == id;
      if (twice) throw InputError("--pool: stone '" + id + "' is listed twice");
      picked.push_back(stones::ImportStone(found, options));
    }
    loaded.library =
        std::make_unique<stones::StoneLibrary>(stones::StoneLibrary::FromStones(std::move(picked)));
  } else {
    loaded.library = std::make_unique<stones::StoneLibrary>(stones::StoneLibrary::Open(dir, unit));
  }
  if (pool_csv.empty()) {
    for (const stones::Stone& stone : loaded.library->stones()) {
      if (stone.status != stones::StoneStatus::kRefused) loaded.pool.push_back(&stone);
    }
  } else {
    std::stringstream list(pool_csv);
    std::string id;
    while (std::getline(list, id, ',')) {
      if (id.empty()) continue;
      const stones::Stone& stone = loaded.library->Get(id);
      if (stone.status == stones::StoneStatus::kRefused) {
        throw InputError("stone '" + id + "' is refused by the library: " + stone.refusal);
      }
      for (const stones::Stone* already : loaded.pool) {
        if (already == &stone) throw InputError("--pool: stone '" + id + "' is listed twice");
      }
      loaded.pool.push_back(&stone);
    }
  }
  if (loaded.pool.empty()) throw InputError("library '" + dir + "': no usable stones");
  return loaded;
}

double TopOfStone(const LoadedPool& loaded, const planning::Placement& placement) {
  return planning::TopOfPlacement(loaded.pool, placement);
}

double Median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

std::string BenchLibrary() {
  const std::filesystem::path scanned =
      std::filesystem::path(CAIRN_SOURCE_DIR) / ".." / "shared" / "stones" / "scanned" / "clean";
  std::error_code error;
  if (std::filesystem::is_directory(scanned, error)) return scanned.lexically_normal().string();
  return (std::filesystem::path(CAIRN_SOURCE_DIR) / "assets" / "stones" / "default").string();
}

}  // namespace cairn::cli
